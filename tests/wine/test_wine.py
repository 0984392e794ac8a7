"""The win64 binaries, run under wine: every FMU of the packager carries linux64 and win64
binaries and validates; each win64 DLL describes itself exactly as the packaged
modelDescription.xml (generated from the linux64 library); the plant and controller in the
nominal closed loop for 2 s, by one C master (tests/wine/master.c) built with MinGW-w64 and
run under wine, and built with gcc and run natively, give the same outputs; the Windows runs
load the bundled URDF through a Windows resource URI (file:///Z:/..., wine's drive for /), and
one without the URDF fails naming the path.

Needs MinGW-w64, wine and the win64 cross toolchain (AMFMU_WIN64=1 source tools/setup.sh, as
root). With AMFMU_WIN64=1 (tools/test.sh, CI) a missing piece is a failure; without it the
tests are skipped when something is missing. The wine prefix lives in target/wine (created
headless on first use); the bcryptprimitives.dll stand-in (bcryptprimitives.c) is built here."""
import fcntl
import functools
import os
import shutil
import subprocess
import urllib.parse
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import ROOT, build_fmu

HERE = Path(__file__).resolve().parent
REQUIRED = os.environ.get("AMFMU_WIN64") == "1"
WINE_PREFIX = ROOT / "target" / "wine"
PLANT, CONTROLLER = "AerialManipulatorPlant", "AerialManipulatorController"
H, STEPS = 1e-3, 2000  # the nominal loop, 2 s
TOLERANCE = 1e-12  # relative, per output: max |linux - win64| / max |linux|
URDF = "aerial_manipulator.urdf"


def missing(what):
    if REQUIRED:
        pytest.fail(f"AMFMU_WIN64=1 but {what}")
    pytest.skip(what)


def find_wine():
    for cand in (shutil.which("wine64"), "/usr/lib/wine/wine64", shutil.which("wine")):
        if cand and Path(cand).is_file():
            return Path(cand)
    return None


def find_wineserver(wine):
    for cand in (wine.parent / "wineserver", wine.parent / "wineserver64", shutil.which("wineserver")):
        if cand and Path(cand).is_file():
            return Path(cand)
    return None


def wine_env():
    """Headless and quiet: no display, no debug channels, no Mono/Gecko installers."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(WINEPREFIX=str(WINE_PREFIX), WINEARCH="win64", WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    return env


def winpath(p: Path) -> str:
    """The path as wine sees it through its Z: drive (the Unix root)."""
    return "Z:" + str(Path(p).resolve()).replace("/", "\\")


def win_uri(p: Path) -> str:
    """The standard Windows form of a file URI, file:///Z:/a/b%20c (RFC 8089)."""
    return "file:///Z:" + urllib.parse.quote(str(Path(p).resolve()))


@pytest.fixture(scope="module")
def tools():
    gcc, mingw = shutil.which("gcc"), shutil.which("x86_64-w64-mingw32-gcc")
    wine = find_wine()
    if not (gcc and mingw and wine):
        missing("gcc, x86_64-w64-mingw32-gcc and wine64 are needed (AMFMU_WIN64=1 source tools/setup.sh, as root)")
    server = find_wineserver(wine)
    if not server:
        missing(f"no wineserver next to {wine}")
    return {"gcc": gcc, "mingw": mingw, "wine": wine, "wineserver": server}


@pytest.fixture(scope="module")
def prefix(tools):
    """target/wine, initialized once (wineboot, headless; under a lock, marked when complete:
    an interrupted initialization is redone)."""
    env = wine_env()
    WINE_PREFIX.parent.mkdir(parents=True, exist_ok=True)
    ready = WINE_PREFIX / ".amfmu-ready"
    with open(WINE_PREFIX.parent / "wine.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not ready.is_file():
            shutil.rmtree(WINE_PREFIX, ignore_errors=True)
            r = subprocess.run([str(tools["wine"]), "wineboot", "--init"], env=env, capture_output=True, text=True,
                               timeout=600, stdin=subprocess.DEVNULL)
            # wait for wineboot's processes to finish writing the prefix
            subprocess.run([str(tools["wineserver"]), "-w"], env=env, timeout=600, capture_output=True)
            if r.returncode != 0 or not (WINE_PREFIX / "system.reg").is_file():
                pytest.fail(f"wineboot failed ({r.returncode}): {r.stderr[-2000:]}")
            ready.write_text(subprocess.run([str(tools["wine"]), "--version"], capture_output=True, text=True).stdout)
    return env


@pytest.fixture(scope="module")
def programs(tools, tmp_path_factory):
    """The master and describe programs for both platforms, and the bcryptprimitives.dll
    stand-in next to the Windows ones (where the loader looks first)."""
    d = tmp_path_factory.mktemp("wine-programs")
    flags = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{HERE / 'fmi2'}"]
    for name in ("master", "describe"):
        subprocess.run([tools["gcc"], *flags, "-o", str(d / name), str(HERE / f"{name}.c"), "-ldl"], check=True)
        subprocess.run([tools["mingw"], *flags, "-o", str(d / f"{name}.exe"), str(HERE / f"{name}.c")], check=True)
    subprocess.run([tools["mingw"], "-O2", "-shared", "-Wall", "-Werror", "-o", str(d / "bcryptprimitives.dll"),
                    str(HERE / "bcryptprimitives.c"), "-ladvapi32"], check=True)
    return d


@functools.cache
def packaged(identifier):
    """The FMU as the packager builds it (win64 too: the toolchain is there or required)."""
    path = build_fmu(identifier)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    if f"binaries/win64/{identifier}.dll" not in names:
        missing(f"{path.name} has no win64 binary: the packager found no cross toolchain")
    assert f"binaries/linux64/{identifier}.so" in names, names
    return path


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory):
    """The plant and controller FMUs unpacked under a folder whose name has a space (so the
    resource URIs carry %20)."""
    base = tmp_path_factory.mktemp("wine") / "unpacked fmus"
    out = {}
    for ident in (PLANT, CONTROLLER):
        d = base / ident
        zipfile.ZipFile(packaged(ident)).extractall(d)
        out[ident] = d
    return out


def variables(fmu_dir):
    root = ET.parse(fmu_dir / "modelDescription.xml").getroot()
    out = {}
    for v in root.find("ModelVariables"):
        kind = next(c.tag for c in v if c.tag in ("Real", "Integer", "Boolean", "String", "Enumeration"))
        out[v.get("name")] = (int(v.get("valueReference")), v.get("causality", "local"), kind)
    return root.get("guid"), out


def loop_config(unpacked, platform, out_dir, resources=None):
    """The master's configuration: both FMUs, the connection by name (value references from
    each modelDescription.xml), every output of both recorded. Returns (text, output names)."""
    win = platform == "win64"
    p = (lambda x: winpath(x)) if win else str
    uri = win_uri if win else (lambda d: Path(d).resolve().as_uri())
    lines = [f"h {H!r}", f"steps {STEPS}", f"log {p(out_dir / 'log.txt')}", f"out {p(out_dir / 'out.bin')}"]
    tables = {}
    for i, ident in enumerate((PLANT, CONTROLLER)):
        d = unpacked[ident]
        guid, vars_ = variables(d)
        tables[i] = vars_
        lib = d / "binaries" / platform / f"{ident}.{'dll' if win else 'so'}"
        res = (resources or {}).get(ident, d / "resources")
        lines += [f"fmu {ident}", f"library {p(lib)}", f"guid {guid}", f"resources {uri(res)}"]
    plant, ctl = tables[0], tables[1]
    to_ctl = [(n, plant[n][0], ctl[n][0]) for n, (_, c, k) in plant.items()
              if c == "output" and k == "Real" and n in ctl and ctl[n][1] == "input"]
    to_plant = [(n, ctl[n][0], plant[n][0]) for n, (_, c, k) in ctl.items()
                if c == "output" and k == "Real" and n in plant and plant[n][1] == "input"]
    # every controller input but the reference (traj.*, unused with the default
    # reference.external = false) is fed by the plant, and the commands reach the plant
    assert {n for n, _, _ in to_ctl} == {n for n, (_, c, _) in ctl.items() if c == "input" and not n.startswith("traj.")}
    assert {n for n, _, _ in to_plant} >= {"thrust", "torque[1]", "tau[7]"}
    lines += [f"connect 0 {a} 1 {b}" for _, a, b in to_ctl]
    lines += [f"connect 1 {a} 0 {b}" for _, a, b in to_plant]
    names = []
    for i, table in tables.items():
        for n, (vr, c, k) in table.items():
            if c == "output" and k in ("Real", "Integer", "Boolean"):
                lines.append(f"record {i} {k[0].lower()} {vr}")
                names.append(f"{(PLANT, CONTROLLER)[i]}.{n}")
    return "\n".join(lines) + "\n", names


def run_loop(unpacked, platform, out_dir, programs, env=None, resources=None, expect_ok=True):
    out_dir.mkdir(parents=True, exist_ok=True)
    text, names = loop_config(unpacked, platform, out_dir, resources)
    cfg = out_dir / "loop.cfg"
    cfg.write_text(text)
    if platform == "win64":
        cmd = [str(find_wine()), str(programs / "master.exe"), winpath(cfg)]
    else:
        cmd = [str(programs / "master"), str(cfg)]
    r = subprocess.run(cmd, env=env, cwd=programs, capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    log = (out_dir / "log.txt").read_text(errors="replace").splitlines() if (out_dir / "log.txt").is_file() else []
    if expect_ok:
        assert r.returncode == 0, f"{platform} master failed ({r.returncode}): {r.stderr[-3000:]}\n" + "\n".join(log[-20:])
        data = np.fromfile(out_dir / "out.bin", dtype="<f8")
        assert data.size == (STEPS + 1) * len(names), (data.size, len(names))
        return data.reshape(STEPS + 1, len(names)), names, log
    return r, log


def messages(log, instance):
    """The messages of one instance's log lines ("<instance> <status> <category> <message>")."""
    out = []
    for line in log:
        parts = line.split(" ", 3)
        if len(parts) == 4 and parts[0] == instance:
            out.append((int(parts[1]), parts[3]))
    return out


@pytest.fixture(scope="module")
def loops(unpacked, programs, prefix, tmp_path_factory):
    d = tmp_path_factory.mktemp("loops")
    linux = run_loop(unpacked, "linux64", d / "linux64", programs)
    win = run_loop(unpacked, "win64", d / "win64", programs, env=prefix)
    return linux, win


def test_every_fmu_has_both_platforms_validates_and_describes_itself_alike_on_win64(tools, programs, prefix, tmp_path):
    """For each FMU of the packager: binaries/linux64 and binaries/win64 inside, FMPy's
    validator reports nothing, and the win64 DLL (under wine) writes, for the packaged
    generationDateAndTime, byte for byte the packaged modelDescription.xml."""
    idents = subprocess.run(["cargo", "run", "--release", "-q", "-p", "fmu-packager", "--", "--list"], cwd=ROOT,
                            check=True, capture_output=True, text=True).stdout.split()
    assert {PLANT, CONTROLLER} <= set(idents), idents
    args, expected = [], {}
    for ident in idents:
        path = packaged(ident)
        assert validate_fmu(str(path)) == [], ident
        d = tmp_path / ident
        zipfile.ZipFile(path).extractall(d)
        xml = (d / "modelDescription.xml").read_bytes()
        date = ET.fromstring(xml).get("generationDateAndTime")
        assert date, ident
        out = tmp_path / f"{ident}.win64.xml"
        args += [winpath(d / "binaries/win64" / f"{ident}.dll"), date, winpath(out)]
        expected[ident] = (xml, out)
        # the DLL imports only Windows' own DLLs (no MinGW runtime to ship)
        dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(d / "binaries/win64" / f"{ident}.dll")],
                              capture_output=True, text=True).stdout if shutil.which("x86_64-w64-mingw32-objdump") else ""
        imports = {line.split(":", 1)[1].strip().lower() for line in dump.splitlines() if "DLL Name:" in line}
        assert not {i for i in imports if "gcc" in i or "pthread" in i or "stdc++" in i}, imports
    r = subprocess.run([str(tools["wine"]), str(programs / "describe.exe"), *args], env=prefix, cwd=programs,
                       capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr[-3000:]
    for ident, (xml, out) in expected.items():
        assert out.read_bytes() == xml, f"{ident}: the win64 DLL's model description differs from the packaged one"


def test_closed_loop_win64_under_wine_equals_linux64(loops):
    (a, names, _), (b, names_b, _) = loops
    assert names == names_b
    # the loop ran: the plant moved and the controller commanded hover-level thrust
    thrust = a[:, names.index(f"{CONTROLLER}.thrust")]
    assert 400 < thrust[-1] < 800, thrust[-1]
    assert np.ptp(a[:, names.index(f"{PLANT}.base.position[3]")]) > 0
    assert np.isfinite(b).all()
    scale = np.maximum(np.abs(a).max(axis=0), 1e-300)
    rel = np.abs(a - b).max(axis=0) / scale
    worst = int(np.argmax(rel))
    k = int(np.argmax(np.abs(a[:, worst] - b[:, worst])))
    print(f"\nwin64 vs linux64 over {STEPS} steps, {len(names)} outputs: max relative difference {rel[worst]:.3e} "
          f"({names[worst]}, t = {k * H:.3f} s, linux64 {float(a[k, worst])!r}, win64 {float(b[k, worst])!r}); "
          f"{int((rel == 0).sum())} outputs bit-identical")
    assert rel[worst] <= TOLERANCE, f"{names[worst]} differs by {rel[worst]:.3e} relative (t = {k * H:.3f} s)"


def test_windows_resource_uri_loads_the_bundled_urdf(loops, unpacked):
    """fmuResourceLocation file:///Z:/.../unpacked%20fmus/<id>/resources: both FMUs log the
    bundled URDF's Windows path (decoded: Z:\\...\\unpacked fmus\\...), not the compiled-in copy."""
    (_, _, linux_log), (_, _, win_log) = loops
    for ident, what in ((PLANT, "robot '"), (CONTROLLER, "controller for '")):
        urdf = unpacked[ident] / "resources" / URDF
        for log, path in ((win_log, winpath(urdf)), (linux_log, str(urdf.resolve()))):
            msgs = [m for _, m in messages(log, ident)]
            assert any(m.startswith(what) and f" from {path}" in m for m in msgs), (path, msgs[:5])
            assert not any("compiled-in" in m for m in msgs), msgs
        assert any(f"resources at {winpath(urdf.parent)}" in m for _, m in messages(win_log, ident))


def test_missing_urdf_under_a_windows_uri_is_an_error_naming_the_path(unpacked, programs, prefix, tmp_path):
    empty = tmp_path / "no urdf" / "resources"
    empty.mkdir(parents=True)
    r, log = run_loop(unpacked, "win64", tmp_path / "run", programs, env=prefix, resources={PLANT: empty}, expect_ok=False)
    assert r.returncode == 3, r.stderr
    assert "fmi2ExitInitializationMode returned status 3" in r.stderr, r.stderr
    errors = [m for s, m in messages(log, PLANT) if s == 3]
    assert any(winpath(empty / URDF) in m and "cannot be read" in m for m in errors), errors
