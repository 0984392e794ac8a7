"""The set-up knows the versions it needs (tools/setup_checks.sh, sourced by tools/setup.sh).

- The workspace declares one rust-version, inherited by every crate, and it covers every locked
  dependency (cargo metadata's rust_version of each package in Cargo.lock's resolution, for the
  host and the win64 target): a dependency update that needs a newer Rust fails here, not on a
  fresh machine whose Debian Rust is older.
- The checks themselves, run with fake tools in a temporary directory that is the whole PATH
  (with links to a few basic utilities): a rustc that reports 1.85 gets the one message naming
  the version found, the version needed and the command that fixes it; 1.96 passes; as root, an
  old Debian toolchain is upgraded after one apt-get update (a fake apt-get: no test runs apt).
- The win64 Rust the set-up checks is the one the packager will use (tools/packager)."""
import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKS = ROOT / "tools" / "setup_checks.sh"
BASH = shutil.which("bash")
# what the checks and the fakes run, linked into the PATH of each run (nothing else is on it:
# no real apt-get, apt-cache, dpkg-query, rustc, cargo, wine or chromium)
UTILITIES = ("sh", "cat", "grep", "head", "awk", "sed", "basename", "readlink", "id", "mkdir", "touch", "ln", "rm")


def version(v: str) -> tuple[int, int, int]:
    """A rust-version as (major, minor, patch): "1.89" is 1.89.0."""
    major, minor, patch = ([int(x) for x in v.split(".")] + [0, 0])[:3]
    return major, minor, patch


def declared_rust_version() -> str:
    with open(ROOT / "Cargo.toml", "rb") as f:
        return tomllib.load(f)["workspace"]["package"]["rust-version"]


NEED = declared_rust_version()


# -- the declared rust-version -------------------------------------------------------------------

def cargo_metadata(*args: str) -> dict:
    r = subprocess.run(["cargo", "metadata", "--format-version", "1", "--locked", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)


def test_every_crate_inherits_the_one_rust_version():
    with open(ROOT / "Cargo.toml", "rb") as f:
        members = tomllib.load(f)["workspace"]["members"]
    for member in members:
        with open(ROOT / member / "Cargo.toml", "rb") as f:
            package = tomllib.load(f)["package"]
        assert package.get("rust-version") == {"workspace": True}, f"{member}/Cargo.toml: rust-version.workspace = true"
    meta = cargo_metadata("--no-deps")
    assert len(meta["packages"]) == len(members)
    assert {p["name"]: p["rust_version"] for p in meta["packages"]} == {p["name"]: NEED for p in meta["packages"]}


def test_the_rust_version_covers_every_locked_dependency():
    host = next(line.split()[1] for line in subprocess.run(["rustc", "-vV"], capture_output=True, text=True,
                                                           check=True).stdout.splitlines() if line.startswith("host:"))
    meta = cargo_metadata("--filter-platform", host, "--filter-platform", "x86_64-pc-windows-gnu")
    with open(ROOT / "Cargo.lock", "rb") as f:
        locked = {(p["name"], p["version"]) for p in tomllib.load(f)["package"]}
    members = set(meta["workspace_members"])
    deps = [p for p in meta["packages"] if p["id"] not in members]
    assert len(deps) > 100, "the resolution has the dependencies"
    for p in deps:
        assert (p["name"], p["version"]) in locked, f"{p['name']} {p['version']} is not the locked one"
    needs = {f"{p['name']} {p['version']}": p["rust_version"] for p in deps if p.get("rust_version")}
    highest = max(needs.values(), key=version)
    too_new = {k: v for k, v in needs.items() if version(v) > version(NEED)}
    assert not too_new, (f"locked dependencies need a newer Rust than the declared rust-version {NEED}: {too_new}; raise "
                         f"rust-version in Cargo.toml's [workspace.package] to {highest} (tools/setup.sh then checks the "
                         "toolchains against it), or keep the older dependency (cargo update --precise)")


# -- the checks, with fake tools ---------------------------------------------------------------

@pytest.fixture
def box(tmp_path):
    """A PATH of fakes (bin/) and the basic utilities (utils/); state/ for the fakes."""
    (tmp_path / "bin").mkdir()
    (tmp_path / "utils").mkdir()
    (tmp_path / "state").mkdir()
    for name in UTILITIES:
        (tmp_path / "utils" / name).symlink_to(shutil.which(name))
    return tmp_path


def fake(path: Path, body: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)
    return path


def run(box: Path, script: str, env: dict | None = None) -> subprocess.CompletedProcess:
    """SCRIPT after sourcing the checks, under set -euo pipefail as in tools/setup.sh."""
    e = {"PATH": f"{box / 'bin'}:{box / 'utils'}", "HOME": str(box), "LANG": "C.UTF-8", "STATE": str(box / "state"),
         **(env or {})}
    return subprocess.run([BASH, "-c", f'set -euo pipefail; source "{CHECKS}"; AMFMU_RUST_NEED={NEED}; {script}'],
                          env=e, capture_output=True, text=True, timeout=60)


def fake_rust(bindir: Path, rust_version: str, sysroot: Path | None = None) -> None:
    """rustc and cargo reporting RUST_VERSION (state: a file, so that a fake apt-get can upgrade
    them), rustc --print sysroot giving SYSROOT."""
    state = bindir / f".rust-version-{bindir.name}"
    bindir.mkdir(parents=True, exist_ok=True)
    state.write_text(rust_version + "\n")
    sysroot = sysroot or bindir.parent
    fake(bindir / "rustc", f'case "$1" in\n  --version) echo "rustc $(cat "{state}") (4d91de4e4 2025-02-17) '
                           f'(built from a source tarball)" ;;\n  --print) echo "{sysroot}" ;;\n  *) exit 1 ;;\nesac\n')
    fake(bindir / "cargo", f'[ "$1" = --version ] && echo "cargo $(cat "{state}") (2024-12-31)"\n')


def failed_with(r: subprocess.CompletedProcess, *parts: str) -> str:
    """The run failed with one message (one line) that has every part."""
    assert r.returncode != 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for part in parts:
        assert part in lines[0], f"{part!r} not in {lines[0]!r}"
    return lines[0]


def passed(r: subprocess.CompletedProcess) -> None:
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_versions_compare_as_numbers():
    pairs = [("1.96.0", "1.89", True), ("1.89", "1.89.0", True), ("1.89.0", "1.89", True), ("1.85.0", "1.89", False),
             ("1.100", "1.99", True), ("1.9", "1.10", False), ("1.08", "1.8", True), ("148.0.7778.167", "92", True),
             ("91.0.4472.101", "92", False), ("8.0", "8.0", True), ("7.22", "8.0", False), ("3.11.7", "3.11", True),
             ("3.9.18", "3.11", False), ("2.0", "1.99.99", True)]
    script = "; ".join(f'if amfmu_version_ge {a} {b}; then echo 1; else echo 0; fi' for a, b, _ in pairs)
    r = subprocess.run([BASH, "-c", f'set -euo pipefail; source "{CHECKS}"; {script}'], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["1" if ge else "0" for _, _, ge in pairs]


@pytest.mark.parametrize("text, fn, want", [
    ("rustc 1.85.0 (4d91de4e4 2025-02-17) (built from a source tarball)", "amfmu_version_of", "1.85.0"),
    ("cargo 1.96.0 (2025-12-01)", "amfmu_version_of", "1.96.0"),
    ("rustc 1.97.0-nightly (abc 2026-05-01)", "amfmu_version_of", "1.97.0"),
    ("wine-8.0 (Debian 8.0~repack-4)", "amfmu_version_of", "8.0"),
    ("wine-9.0-rc1", "amfmu_version_of", "9.0"),
    ("Chromium 148.0.7778.167 built on Debian GNU/Linux 12 (bookworm)", "amfmu_version_of", "148.0.7778.167"),
    ("no version here", "amfmu_version_of", ""),
    ("1.85.0+dfsg3-1~deb12u3", "amfmu_deb_upstream", "1.85.0"),
    ("1.96.0+dfsg1-1~deb12u1", "amfmu_deb_upstream", "1.96.0"),
    ("8.0~repack-4", "amfmu_deb_upstream", "8.0"),
    ("1:2.4.1-1", "amfmu_deb_upstream", "2.4.1"),
    ("(none)", "amfmu_deb_upstream", ""),
])
def test_versions_read_from_what_the_tools_print(text, fn, want):
    r = subprocess.run([BASH, "-c", f'set -euo pipefail; source "{CHECKS}"; {fn} "$1"', "-", text],
                       capture_output=True, text=True)
    assert (r.returncode, r.stdout.strip()) == (0, want), r.stderr


def test_the_set_up_reads_the_rust_version_cargo_reads():
    r = subprocess.run([BASH, "-c", f'source "{CHECKS}"; amfmu_rust_version "{ROOT}"'], capture_output=True, text=True)
    assert r.stdout.strip() == NEED


def test_the_python_minimum_is_the_package_s():
    with open(ROOT / "pyproject.toml", "rb") as f:
        requires = tomllib.load(f)["project"]["requires-python"]
    r = subprocess.run([BASH, "-c", f'source "{CHECKS}"; echo "$AMFMU_PYTHON_MIN"'], capture_output=True, text=True)
    assert requires == ">=" + r.stdout.strip()


def test_a_host_rustc_too_old_stops_with_the_fix(box):
    fake_rust(box / "bin", "1.85.0")
    failed_with(run(box, f"amfmu_check_host_rust {NEED}"), f"{box}/bin/rustc (the build's rustc) is 1.85.0",
                f"needs >= {NEED}", "rust-version in Cargo.toml", "rustup toolchain install stable && rustup default stable")
    # with rustup there, just its command
    fake(box / "bin" / "rustup", "exit 0\n")
    msg = failed_with(run(box, f"amfmu_check_host_rust {NEED}"), "is 1.85.0", f">= {NEED}")
    assert msg.endswith(": rustup toolchain install stable && rustup default stable")


def test_a_host_rust_new_enough_passes(box):
    fake_rust(box / "bin", "1.96.0")
    passed(run(box, f"amfmu_check_host_rust {NEED}"))
    passed(run(box, f"amfmu_check_host_rust {NEED}", {"RUSTC": str(box / "bin" / "rustc")}))


def test_the_host_cargo_is_checked_too(box):
    fake_rust(box / "bin", "1.96.0")
    fake(box / "bin" / "cargo", 'echo "cargo 1.80.1 (2024-07-31)"\n')
    failed_with(run(box, f"amfmu_check_host_rust {NEED}"), "(the build's cargo) is 1.80.1", f">= {NEED}")


def test_no_rust_at_all(box):
    failed_with(run(box, f"amfmu_check_host_rust {NEED}"), "no rustc on PATH", f"Rust >= {NEED}", "rustup")


def test_the_win64_rust_is_the_packager_s(box):
    """The packager's order (tools/packager, Win64Toolchain::detect): AMFMU_WIN64_RUSTC and
    AMFMU_WIN64_CARGO, a rustup Rust with the target's std, Debian's /usr/bin/rustc."""
    packager = (ROOT / "tools" / "packager" / "src" / "lib.rs").read_text()
    for needle in ('"AMFMU_WIN64_CARGO"', '"AMFMU_WIN64_RUSTC"', 'std::env::var_os("RUSTC")', 'join("bin/rustc")',
                   'PathBuf::from("/usr/bin/cargo"), PathBuf::from("/usr/bin/rustc")',
                   'join("lib/rustlib").join(WIN64_TARGET).join("lib").is_dir()',
                   'pub const WIN64_TARGET: &str = "x86_64-pc-windows-gnu"'):
        assert needle in packager, f"the packager's choice changed ({needle}): change amfmu_win64_pick with it"
    show = 'amfmu_win64_pick; echo "$AMFMU_W64_KIND $AMFMU_W64_RUSTC $AMFMU_W64_CARGO"'
    # the build's rustc without the win64 std: Debian's
    fake_rust(box / "bin", "1.95.0", box / "toolchain")
    r = run(box, show)
    assert r.stdout.split() == ["debian", "/usr/bin/rustc", "/usr/bin/cargo"], r.stderr
    # with it (rustup target add x86_64-pc-windows-gnu): the real rustc of that sysroot
    (box / "toolchain" / "lib" / "rustlib" / "x86_64-pc-windows-gnu" / "lib").mkdir(parents=True)
    fake_rust(box / "toolchain" / "bin", "1.95.0", box / "toolchain")
    r = run(box, show)
    assert r.stdout.split() == ["rustup", str(box / "toolchain" / "bin" / "rustc"), str(box / "bin" / "cargo")], r.stderr
    # given
    r = run(box, show, {"AMFMU_WIN64_RUSTC": "/opt/rust/bin/rustc", "AMFMU_WIN64_CARGO": "/opt/rust/bin/cargo"})
    assert r.stdout.split() == ["env", "/opt/rust/bin/rustc", "/opt/rust/bin/cargo"], r.stderr
    failed_with(run(box, show, {"AMFMU_WIN64_RUSTC": "/opt/rust/bin/rustc"}), "only one of", "set both, or neither")


def debian(box: Path, rust_version: str, src_version: str | None = None) -> Path:
    """Debian's rustc-web, cargo-web and rust-web-src as fakes under box/usr (sysroot box/usr):
    the std sources in usr/src/rustc-<version>, linked from usr/lib/rustlib/src/rust."""
    usr = box / "usr"
    fake_rust(usr / "bin", rust_version, usr)
    src = usr / "src" / f"rustc-{src_version or rust_version}" / "library" / "std"
    src.mkdir(parents=True)
    (src / "Cargo.toml").touch()
    (usr / "lib" / "rustlib" / "src").mkdir(parents=True)
    (usr / "lib" / "rustlib" / "src" / "rust").symlink_to(src.parent.parent)
    return usr


def fake_apt(box: Path, lists: str, after_update: str, simulate: str = "") -> Path:
    """apt-get, apt-cache and dpkg-query as fakes: the package lists have rustc-web LISTS, after
    apt-get update AFTER_UPDATE; apt-get install -s prints SIMULATE; apt-get install installs the
    lists' version into box/usr (rustc, cargo, the std sources). Every call is logged."""
    state, usr = box / "state", box / "usr"
    (state / "lists").write_text(lists + "\n")
    (state / "simulate").write_text(simulate)
    log = state / "apt.log"
    fake(box / "bin" / "apt-get", f'''echo "apt-get $*" >> "{log}"
case " $* " in
  *" update "*) cat "{state}/after-update" > "{state}/lists" ;;
  *" -s "*) cat "{state}/simulate" ;;
  *" install "*)
    v=$(cat "{state}/lists")
    echo "$v" > "{usr}/bin/.rust-version-bin"
    mkdir -p "{usr}/src/rustc-$v/library/std" && touch "{usr}/src/rustc-$v/library/std/Cargo.toml"
    rm "{usr}/lib/rustlib/src/rust" && ln -s "{usr}/src/rustc-$v" "{usr}/lib/rustlib/src/rust" ;;
esac
''')
    (state / "after-update").write_text(after_update + "\n")
    fake(box / "bin" / "apt-cache", f'''echo "apt-cache $*" >> "{log}"
echo "$2:"
echo "  Installed: 1.85.0+dfsg3-1~deb12u3"
echo "  Candidate: $(cat "{state}/lists")+dfsg1-1~deb12u1"
''')
    fake(box / "bin" / "dpkg-query", 'echo "install ok installed"\n')
    return log


def win64(box: Path, root: bool) -> str:
    """The set-up's win64 Rust check, with Debian's toolchain in box/usr, as root or not."""
    return (f'AMFMU_DEBIAN_BIN="{box}/usr/bin"; amfmu_is_root() {{ {"true" if root else "false"}; }}; '
            'amfmu_win64_pick; amfmu_repair amfmu_check_win64_rust "the win64 cross toolchain" "${AMFMU_RUST_DEBS[@]}"')


def test_an_old_debian_rustc_stops_with_the_command_that_fixes_it(box):
    debian(box, "1.85.0")
    msg = failed_with(run(box, win64(box, root=False)),
                      f"{box}/usr/bin/rustc (the win64 cross toolchain's rustc, Debian's rustc-web) is 1.85.0",
                      f"the workspace (rust-version in Cargo.toml) needs >= {NEED}",
                      "apt-get update && apt-get install --no-install-recommends rustc-web cargo-web rust-web-src",
                      "AMFMU_WIN64=0")
    assert msg.startswith("setup: ")


def test_a_new_debian_rustc_passes(box):
    debian(box, "1.96.0")
    passed(run(box, win64(box, root=False)))


def test_std_sources_of_another_version_stop_too(box):
    debian(box, "1.96.0", src_version="1.85.0")
    failed_with(run(box, win64(box, root=False)), "the std sources in", "are 1.85.0", "is 1.96.0",
                "apt-get install --no-install-recommends rustc-web cargo-web rust-web-src")


def test_as_root_an_old_debian_rustc_is_upgraded_after_one_apt_get_update(box):
    debian(box, "1.85.0")
    log = fake_apt(box, lists="1.85.0", after_update="1.96.0")
    r = run(box, win64(box, root=True) + ' && amfmu_apt_install "again" rustc-web && echo CHECKED')
    assert r.returncode == 0 and r.stdout.strip() == "CHECKED", r.stderr
    calls = log.read_text().splitlines()
    assert [c for c in calls if c.startswith("apt-get update")] == ["apt-get update -qq"], calls
    assert calls[0].startswith("apt-get update"), "the lists refreshed before anything else"
    assert "apt-get install -y -qq --no-install-recommends rustc-web cargo-web rust-web-src" in calls
    assert "is 1.85.0" in r.stderr and "installing Debian's rustc-web cargo-web rust-web-src" in r.stderr
    passed(run(box, win64(box, root=False)))


def test_as_root_lists_that_stay_old_stop_before_installing(box):
    debian(box, "1.85.0")
    log = fake_apt(box, lists="1.85.0", after_update="1.85.0")
    lines = run(box, win64(box, root=True)).stderr.strip().splitlines()
    assert lines[-1].startswith("setup: Debian's rustc-web is 1.85.0+dfsg1-1~deb12u1 in the package lists, even after "
                                f"apt-get update; this needs rustc-web >= {NEED}: "), lines
    assert "bookworm-security" in lines[-1]
    assert not [c for c in log.read_text().splitlines() if c.startswith("apt-get install -y")]


def test_as_root_nothing_is_removed(box):
    debian(box, "1.85.0")
    log = fake_apt(box, lists="1.85.0", after_update="1.96.0", simulate="Remv rustc [1.63.0+dfsg1-2]\n")
    r = run(box, win64(box, root=True))
    assert r.returncode != 0
    assert "would remove rustc" in r.stderr.strip().splitlines()[-1]
    assert not [c for c in log.read_text().splitlines() if c.startswith("apt-get install -y")]


def test_a_python_too_old_stops_with_the_fix(box):
    fake(box / "bin" / "python3", 'echo 3.9.18\n')
    failed_with(run(box, "amfmu_check_python python3"), "python3 (Python) is 3.9.18", "needs >= 3.11", "PYTHON=")
    fake(box / "bin" / "python3", 'echo 3.11.2\n')
    passed(run(box, "amfmu_check_python python3"))
    passed(run(box, f'amfmu_check_python "{sys.executable}"'))  # the one running the tests


def test_wine_too_old_stops_with_the_fix(box):
    fake(box / "bin" / "wine64", 'echo "wine-7.0 (Debian 7.0~repack-10)"\n')
    failed_with(run(box, "amfmu_check_wine"), f"{box}/bin/wine64 (wine) is 7.0", "tests/wine needs >= 8.0",
                "apt-get update && apt-get install --no-install-recommends wine64", "AMFMU_WIN64=0")
    fake(box / "bin" / "wine64", 'echo "wine-8.0 (Debian 8.0~repack-4)"\n')
    passed(run(box, "amfmu_check_wine"))


def test_wine_where_debian_puts_it_and_none(box):
    """Debian's wine64 is not on PATH: /usr/lib/wine/wine64, as tests/wine looks for it."""
    assert '"/usr/lib/wine/wine64"' in (ROOT / "tests" / "wine" / "test_wine.py").read_text()
    r = subprocess.run([BASH, "-c", f'source "{CHECKS}"; echo "$AMFMU_DEBIAN_WINE"'], capture_output=True, text=True)
    assert r.stdout.strip() == "/usr/lib/wine/wine64"
    wine = fake(box / "usr" / "lib" / "wine" / "wine64", 'echo "wine-8.0 (Debian 8.0~repack-4)"\n')
    passed(run(box, f'AMFMU_DEBIAN_WINE="{wine}"; amfmu_check_wine'))
    failed_with(run(box, f'AMFMU_DEBIAN_WINE="{box}/none"; amfmu_check_wine'), "no wine", ">= 8.0",
                "apt-get install --no-install-recommends wine64")


def test_chromium_too_old_stops_with_the_fix(box):
    fake(box / "bin" / "chromium", 'echo "Chromium 90.0.4430.212 built on Debian GNU/Linux 11 (bullseye)"\n')
    failed_with(run(box, "amfmu_check_chromium"), f"{box}/bin/chromium (Chromium) is 90.0.4430.212",
                "needs >= 92", "apt-get update && apt-get install chromium", "CHROMIUM")
    fake(box / "bin" / "chromium", 'printf "Chromium 148.0.7778.167 built on Debian GNU/Linux 12 (bookworm)"\n')
    passed(run(box, "amfmu_check_chromium"))
    # CHROMIUM, as the harness (tools/amfmu/browser.py) takes it
    chrome = fake(box / "opt" / "chrome", 'echo "Google Chrome 120.0.6099.109"\n')
    (box / "bin" / "chromium").unlink()
    passed(run(box, "amfmu_check_chromium", {"CHROMIUM": str(chrome)}))
    failed_with(run(box, "amfmu_check_chromium"), "no Chromium", ">= 92")
