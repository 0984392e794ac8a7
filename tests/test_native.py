"""The native master (tools/master, amfmu.native) against the FMPy harness: the same protocol
gives the same trajectory, bit for bit, and the same summary; its CLI runs without Python; a
bad SSP file gets a clear error."""
import csv
import json
import os
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from amfmu import cosim, interface, native, reference, results, scenario, ssp
from amfmu.fmu import HarnessError
from conftest import build_fmu

# s: the push on the helicopter (4-5 s) and every divergence of `disturbed` (the plant's lag:
# feedthrough 6.0 s, gs 1.38 s, jacobi 1.17 s)
T_END = 6.5


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    """Every scenario's SSP file, written from FMUs built here."""
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    assert native.available(), "the native master cannot be built"
    d = tmp_path_factory.mktemp("ssp")
    return {name: ssp.scenario_ssp(scenario.load(name), cosim.FMU_DIR, d)[0] for name in scenario.available()}


def assert_same(a: cosim.Result, b: cosim.Result):
    c = native.compare(a, b)
    assert c["rows"][0] == c["rows"][1], c
    assert c["bitwise"], c  # 1e-12 would do; the protocols agree to the last bit
    assert not c["summary_differs"] and not c["result_differs"], c


@pytest.mark.parametrize("master", cosim.MASTERS)
@pytest.mark.parametrize("name", scenario.available())
def test_native_gives_the_harness_trajectory(systems, name, master):
    sc = scenario.load(name)
    a = native.run(sc, master=master, t_end=T_END, ssp_path=systems[name])
    b = cosim.run(sc, master=master, t_end=T_END, ssp_path=systems[name])
    assert_same(a, b)
    assert a.data.shape[1] == len(cosim.COLUMNS)
    if name == "disturbed":
        assert a.diverged and a.reason.startswith("end-effector error")
    else:
        assert not a.diverged and a.col("t")[-1] == pytest.approx(T_END)


@pytest.mark.parametrize("kw", [{"strict": True, "master": "gs"}, {"clock": "ns", "master": "jacobi"}],
                         ids=["strict", "clock-ns"])
def test_native_strict_and_clock_as_the_harness(systems, kw):
    sc = scenario.load("disturbed")
    path = systems["disturbed"]
    a = native.run(sc, t_end=2.0, ssp_path=path, **kw)
    b = cosim.run(sc, t_end=2.0, ssp_path=path, **kw)
    assert_same(a, b)
    assert a.diverged
    if kw.get("strict"):
        assert "returned WARNING" in a.reason, a.reason


def test_native_writes_the_harness_files(systems, tmp_path):
    """summary.json and timeseries.csv as `amfmu run` writes them (results.run_one), timing aside."""
    sc = scenario.load("disturbances")
    s_fmpy = results.run_one(sc, tmp_path / "fmpy", cosim.FMU_DIR, make_plots=False, t_end=T_END, master="gs",
                         ssp_path=systems["disturbances"])
    res = native.run(sc, t_end=T_END, master="gs", ssp_path=systems["disturbances"])
    s_native = native.write_outputs(res, sc, tmp_path / "native", make_plots=False)

    def strip(s):
        return {k: v for k, v in s.items() if k not in native.TIMING_KEYS}

    assert strip(s_native) == strip(s_fmpy)
    saved = [json.loads((tmp_path / w / sc.name / "summary.json").read_text()) for w in ("native", "fmpy")]
    assert strip(saved[0]) == strip(saved[1])
    csv = [(tmp_path / w / sc.name / "timeseries.csv").read_text() for w in ("native", "fmpy")]
    assert csv[0] == csv[1]


def test_the_cli_runs_without_python(systems, tmp_path):
    """The binary alone: t and every output connector, named in the header, the values in
    full precision (the FMPy harness's ee.position to the last bit)."""
    out = tmp_path / "out"
    p = subprocess.run([str(native.binary()), "run", str(systems["nominal"]), "--master", "jacobi", "--t-end", "1",
                        "--out", str(out)], capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    assert "nominal (jacobi): 1001 rows" in p.stdout
    lines = (out / "timeseries.csv").read_text().splitlines()
    header = next(csv.reader(lines[:1]))  # base.R[1,1] and the like are quoted
    assert header[0] == "t" and "plant.ee.position[1]" in header and "controller.thrust" in header
    assert "wrench.ee.force[1]" in header and "plant.base.R[1,2]" in header and len(lines) == 1002
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    res = cosim.run(scenario.load("nominal"), master="jacobi", t_end=1.0, ssp_path=systems["nominal"])
    for k in (1, 2, 3):
        assert np.array_equal(data[:, header.index(f"plant.ee.position[{k}]")], res.col(f"ee[{k}]"))
    result = json.loads((out / "result.json").read_text())
    assert result["rows"] == 1001 and not result["diverged"]


def test_a_bad_ssp_gets_a_clear_error(systems, tmp_path):
    exe = str(native.binary())

    def cli_error(path):
        p = subprocess.run([exe, "run", str(path), "--out", str(tmp_path / "o")], capture_output=True, text=True)
        assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)  # an error, not a crash
        assert p.stderr.startswith("error: ") and "panicked" not in p.stderr, p.stderr
        return p.stderr.strip()[len("error: "):]

    junk = tmp_path / "junk.ssp"
    junk.write_bytes(b"not a zip")
    assert "junk.ssp: not an SSP archive" in cli_error(junk)
    with zipfile.ZipFile(systems["nominal"]) as z:
        ssd = z.read("SystemStructure.ssd").decode()

    def variant(name, text, drop=None):
        path = tmp_path / name
        with zipfile.ZipFile(systems["nominal"]) as src, zipfile.ZipFile(path, "w") as dst:
            for item in src.infolist():
                if item.filename == "SystemStructure.ssd":
                    dst.writestr(item, text)
                elif item.filename != drop:
                    dst.writestr(item, src.read(item))
        return path

    assert "SystemStructure.ssd: not well-formed XML" in cli_error(variant("cut.ssp", ssd[: len(ssd) // 2]))
    nested = ssd.replace("<ssd:Elements>", '<ssd:Elements><ssd:System name="inner"/>', 1)
    assert "element 'inner' is a System: only a flat system of FMU components is supported" in cli_error(
        variant("nested.ssp", nested))
    wrong = ssd.replace('endConnector="thrust"', 'endConnector="thrust.nope"', 1)
    wrong_ssp = variant("wrong.ssp", wrong)
    assert "connection plant.thrust.nope: not a Real input of AerialManipulatorPlant.fmu" in cli_error(wrong_ssp)
    gone = variant("gone.ssp", ssd, drop="resources/WrenchSource.fmu")
    assert "component 'wrench': no resources/WrenchSource.fmu in the archive" in cli_error(gone)
    # through the Python entry: a HarnessError with the message, for what the harness's reader accepts too
    with pytest.raises(HarnessError, match="not a Real input of AerialManipulatorPlant.fmu"):
        native.run_ssp(wrong_ssp, scenario.load("nominal"), t_end=0.01)
    with pytest.raises(HarnessError, match="no such SSP file"):
        native.run_ssp(tmp_path / "missing.ssp", scenario.load("nominal"))
    with pytest.raises(HarnessError, match="unknown master"):
        native.run(scenario.load("nominal"), master="euler", ssp_path=systems["nominal"])


@pytest.mark.parametrize("master", ["feedthrough", "jacobi"])
def test_the_server_runs_as_a_process_of_its_own_does(systems, master, tmp_path):
    """`amfmu-master serve` (native.Server, what a sweep's worker keeps): runs one after the
    other, each the one-off process's run to the last bit, with the FMUs imported once; a
    rebuilt FMU (other bytes under the same name) is imported anew; an error is the run's
    error and the server goes on; a killed server is started again at the next run."""
    sc = scenario.load("disturbances")
    one_off = native.run(sc, master=master, t_end=2.0, ssp_path=systems["disturbances"])
    with native.Server() as srv:
        for _ in range(2):
            assert_same(native.run(sc, master=master, t_end=2.0, ssp_path=systems["disturbances"], server=srv), one_off)
        # a system of other FMU bytes: the controller with another default (a "rebuild")
        other = tmp_path / "other.ssp"
        with zipfile.ZipFile(systems["disturbances"]) as src, zipfile.ZipFile(other, "w") as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename.endswith(f"{interface.CONTROLLER}.fmu"):
                    data = data + b"\0"  # other bytes, the same FMU (a zip reader skips trailing data)
                dst.writestr(item, data)
        c = native.compare(native.run(sc, master=master, t_end=2.0, ssp_path=other, server=srv), one_off)
        assert c["bitwise"] and c["summary_differs"] == c["result_differs"] == ["ssp"], c  # the file's name only
        with pytest.raises(HarnessError, match="no such SSP file"):
            native.run_ssp(tmp_path / "missing.ssp", sc, server=srv)
        with pytest.raises(HarnessError, match="unknown option --bogus"):
            srv.call(["run", str(systems["nominal"]), "--bogus"])
        runs = srv.runs
        srv._proc.kill()
        srv._proc.wait()
        assert_same(native.run(sc, master=master, t_end=2.0, ssp_path=systems["disturbances"], server=srv), one_off)
        assert srv.runs == runs + 1


def test_a_server_reuses_its_files_and_buffers_without_leftovers(systems):
    """A server writes every run into the same folder and the same row buffer (memory
    reused): a shorter run after a longer one, or one with fewer columns, has exactly its own
    rows, as a process of its own writes them; a failed run leaves no result to be read."""
    from amfmu import metrics

    sc = scenario.load("disturbances")
    path = systems["disturbances"]
    short = native.run(sc, t_end=0.5, ssp_path=path)
    short_summary = native.run(sc, t_end=0.5, ssp_path=path, columns="summary")
    with native.Server() as srv:
        long = native.run(sc, t_end=1.5, ssp_path=path, server=srv)
        assert long.data.shape[0] == 1501
        assert_same(native.run(sc, t_end=0.5, ssp_path=path, server=srv), short)
        c = native.compare(native.run(sc, t_end=0.5, ssp_path=path, server=srv, columns="summary"), short_summary)
        assert c["bitwise"] and c["rows"] == (501, 501), c
        assert (srv.out_dir() / "data.f64").stat().st_size == 501 * len(metrics.summary_columns()) * 8  # cut to length
        with pytest.raises(HarnessError, match="unknown option --bogus"):
            srv.call(["run", str(path), "--bogus"], then=lambda: pytest.fail("then() after a failed run"))
        out = srv.out_dir()
    assert not out.exists()  # removed with the server


def test_the_server_answers_every_line(systems):
    """The serve protocol itself: one JSON answer per request line, errors named, the end of
    the input ends it with status 0."""
    reqs = [json.dumps(["run", str(systems["nominal"]), "--t-end", "0.01", "--out", "/dev/null/x"]), "not json",
            json.dumps(["bench", str(systems["nominal"])]), "", json.dumps(["run", "/nonexistent.ssp"])]
    p = subprocess.run([str(native.binary()), "serve"], input="\n".join(reqs) + "\n", capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    answers = [json.loads(ln) for ln in p.stdout.splitlines()]
    assert len(answers) == 4 and not any(a["ok"] for a in answers), answers
    assert "/dev/null/x" in answers[0]["error"]
    assert "a request is a JSON array of strings" in answers[1]["error"]
    assert answers[2]["error"] == "serve runs only 'run', not 'bench'"
    assert "/nonexistent.ssp" in answers[3]["error"]


@pytest.mark.parametrize("name", ["disturbances", "disturbed"])
def test_summary_columns_give_the_full_summary(systems, name):
    """columns="summary" (a sweep's runs) logs only metrics.summary_columns(): the same
    summary as the full time series, the logged columns bit for bit, the others NaN."""
    from amfmu import metrics

    sc = scenario.load(name)
    full = native.run(sc, t_end=T_END, ssp_path=systems[name])
    part = native.run(sc, t_end=T_END, ssp_path=systems[name], columns="summary")
    keep = [cosim.COL[c] for c in metrics.summary_columns()]
    assert np.array_equal(part.data[:, keep], full.data[:, keep])
    rest = [i for i in range(len(cosim.COLUMNS)) if i not in keep]
    assert rest and np.isnan(part.data[:, rest]).all()
    assert native.compare(part, full)["summary_differs"] == []
    with pytest.raises(HarnessError, match="'all' or 'summary'"):
        native.run(sc, t_end=0.01, ssp_path=systems[name], columns="some")


def test_scratch_folders(tmp_path, monkeypatch):
    """A run's temporary files go to $AMFMU_SCRATCH, else to a roomy tmpfs, else to the
    system's temporary folder; nothing is left behind."""
    monkeypatch.setenv("AMFMU_SCRATCH", str(tmp_path))
    d = native.scratch_dir("x-")
    assert d.parent == tmp_path and d.is_dir()
    monkeypatch.delenv("AMFMU_SCRATCH")
    monkeypatch.setattr(native, "SCRATCH_CANDIDATES", (str(tmp_path / "missing"),))
    assert native.scratch_dir("x-").parent == Path(tempfile.gettempdir())
    monkeypatch.setattr(native, "SCRATCH_CANDIDATES", (str(tmp_path),))
    monkeypatch.setattr(native, "SCRATCH_MIN_FREE", 2**62)  # no file system has that much free
    assert native.scratch_dir("x-").parent == Path(tempfile.gettempdir())
    monkeypatch.setattr(native, "SCRATCH_MIN_FREE", 1)
    assert native.scratch_dir("x-").parent == tmp_path
    before = set(tmp_path.iterdir())
    native.run(scenario.load("nominal"), t_end=0.05)  # writes its SSP and output there
    assert set(tmp_path.iterdir()) == before


def test_the_reference_cache_is_keyed_by_times_and_parameters():
    """native._x_ed (the plan's x_ed, cached for a sweep's runs) is reference.x_ed, and other
    parameters or another horizon are another entry."""
    params = reference.parameters()
    t = np.arange(2001) * 1e-3
    a = native._x_ed(t, params, ("kh", 0.0, 1e-3, 2000))
    assert np.array_equal(a, reference.x_ed(t, params)) and not a.flags.writeable
    assert native._x_ed(t, dict(params), ("kh", 0.0, 1e-3, 2000)) is a
    other = dict(params, **{"reference.center[3]": params["reference.center[3]"] + 0.5})
    b = native._x_ed(t, other, ("kh", 0.0, 1e-3, 2000))
    assert np.array_equal(b, reference.x_ed(t, other)) and not np.array_equal(a, b)
    c = native._x_ed(t[:1001], params, ("kh", 0.0, 1e-3, 1000))
    assert np.array_equal(c, a[:1001]) and c.shape == (1001, 3)


def test_the_caches_keep_the_most_recently_used():
    """interface.Lru (the model descriptions', archives', x_ed's caches): a value is made once
    per key, the least recently used goes first, and file_version tells a rewritten file."""
    made = []
    c = interface.Lru(2)

    def make(k):
        return lambda: made.append(k) or k * 10

    assert [c.get(k, make(k)) for k in (1, 2, 1, 3, 1, 2)] == [10, 20, 10, 30, 10, 20]
    assert made == [1, 2, 3, 2]  # 1 was used after 2, so 2 went when 3 came
    p = Path(tempfile.mkdtemp()) / "f"
    p.write_bytes(b"a")
    v = interface.file_version(p)
    assert interface.file_version(p) == v
    p.write_bytes(b"b")  # same size, rewritten in place, a second later
    os.utime(p, ns=(v[1] + 10**9, v[1] + 10**9))
    assert interface.file_version(p) != v
    q = p.with_name("g")
    q.write_bytes(b"b")
    os.replace(q, p)  # replaced by another file of the same size
    assert interface.file_version(p)[3] != v[3]
