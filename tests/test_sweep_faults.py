"""Sweeps lose nothing to a fault of the machinery (amfmu.sweep.worker.infrastructure): the
native server killed at a random point of a run, a server that hangs (SIGSTOP: killed at the
run's wall-clock limit), a full scratch disk (a real 1 MB tmpfs; with FMPy too), a worker
process killed, the scheduler killed. Each time every row of the sweep ends up present and bit-identical to an
undisturbed sweep's (the machine's columns aside), the summary's counts say what was retried
and what was not computed, and what was not computed is computed by a re-run. The model's
failures (a value an FMU refuses) stay rows, run once."""
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time

import pyarrow.parquet as pq
import pytest

from amfmu import cosim, interface, native, sweep
from amfmu.fmu import HarnessError
from amfmu.sweep import worker
from conftest import build_fmu, dask_processes, stop_processes

# a run's columns that measure the machine or where it ran, not the run
MACHINE = {"worker", "task_wall_s", "task_cpu_s", *native.TIMING_KEYS}
SPEC = {"name": "faults", "base": "nominal", "set": {"t_end": 4.0, "metrics.from": 0.5},
        "grid": {"controller.kR": [240.0, 250.0, 260.0, 270.0]}}
N = 4


@pytest.fixture(scope="module")
def fmu_dir():
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    if sweep.engine_available("auto") != "native":
        pytest.skip("no native master here")
    return cosim.FMU_DIR


@pytest.fixture(scope="module")
def client(fmu_dir):
    """A cluster whose one worker is a thread of this process: its native server
    (native.shared_server) is this process's, its pid at hand, its environment this one's."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def rows(out) -> dict:
    """{run_id: the row without the machine's columns, as JSON text (floats exact)}."""
    return {r["run_id"]: json.dumps({k: v for k, v in r.items() if k not in MACHINE}, sort_keys=True)
            for r in pq.read_table(out / "results.parquet").to_pylist()}


@pytest.fixture(scope="module")
def undisturbed(fmu_dir, client, tmp_path_factory):
    out = tmp_path_factory.mktemp("undisturbed")
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    assert (o.computed, o.retried, o.failed, o.errors) == (N, 0, 0, 0)
    return rows(out)


def _during_a_run(action, times=1, seed=0):
    """A thread that does `action(pid)` to this process's native server `times` times, each
    at a random point (seeded) of a run in progress."""
    rng = random.Random(seed)
    done = []

    def watch():
        deadline = time.monotonic() + 60
        while len(done) < times and time.monotonic() < deadline:
            s = native._shared
            pid = None if s is None else s.pid
            if pid is None or not s._lock.locked():  # no run in progress
                time.sleep(0.002)
                continue
            time.sleep(rng.uniform(0.0, 0.03))
            if s._lock.locked() and s.pid == pid:
                action(pid)
                done.append(pid)
                while s.pid == pid:  # the next attempt's server is another process
                    time.sleep(0.002)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t, done


def test_a_killed_native_server_is_restarted_and_the_run_retried(fmu_dir, client, undisturbed, tmp_path):
    out = tmp_path / "kill-server"
    t, killed = _during_a_run(lambda pid: os.kill(pid, signal.SIGKILL), times=2, seed=1)
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    t.join(5)
    assert len(killed) == 2
    assert (o.computed, o.failed, o.errors, o.rows) == (N, 0, 0, N) and 1 <= o.retried <= 2
    assert "retried, 0 not computed" in o.report()
    assert rows(out) == undisturbed


def test_a_run_whose_server_keeps_dying_is_not_computed_and_a_rerun_computes_it(fmu_dir, client, undisturbed, tmp_path,
                                                                                 monkeypatch):
    """RETRIES + 1 kills in one run: no row for it (not an error row); the next invocation runs it."""
    out = tmp_path / "kill-server-thrice"
    monkeypatch.setattr(worker, "RETRIES", 1)
    spec = dict(SPEC, grid={"controller.kR": SPEC["grid"]["controller.kR"][:1]})
    t, killed = _during_a_run(lambda pid: os.kill(pid, signal.SIGKILL), times=2, seed=2)
    o = sweep.run(sweep.parse(spec), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    t.join(5)
    assert len(killed) == 2 and (o.computed, o.retried, o.failed, o.rows) == (0, 1, 1, 0)
    assert "0 computed now, 1 retried, 1 not computed (re-run to retry), 0 with errors" in o.report()
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    assert (o.skipped, o.computed, o.retried, o.failed) == (0, N, 0, 0)
    assert rows(out) == undisturbed


def test_a_hung_server_is_killed_at_the_runs_limit_and_the_run_retried(fmu_dir, client, undisturbed, tmp_path,
                                                                        monkeypatch):
    """SIGSTOP of the real server mid-run: killed at the run's wall-clock limit (here its
    minimum lowered to 3 s, the horizon's share 0.4 s), counted as retried."""
    monkeypatch.setenv("AMFMU_RUN_TIMEOUT_MIN_S", "3")
    monkeypatch.setattr(worker, "TIMEOUT_PER_SIM_S", 0.1)
    out = tmp_path / "hang"
    t, stopped = _during_a_run(lambda pid: os.kill(pid, signal.SIGSTOP), times=1, seed=3)
    t0 = time.perf_counter()
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    t.join(5)
    assert len(stopped) == 1 and time.perf_counter() - t0 >= 3.0
    assert (o.computed, o.retried, o.failed, o.errors) == (N, 1, 0, 0)
    assert rows(out) == undisturbed


def test_the_run_timeout_follows_the_horizon(monkeypatch):
    monkeypatch.delenv("AMFMU_RUN_TIMEOUT_MIN_S", raising=False)
    sc = sweep._base("nominal")
    sc.t_end = 1.0
    assert worker.run_timeout(sc) == worker.TIMEOUT_MIN_S
    sc.t_end = 100.0
    assert worker.run_timeout(sc) == 100.0 * worker.TIMEOUT_PER_SIM_S


@pytest.fixture
def small_tmpfs(tmp_path):
    d = tmp_path / "scratch"
    d.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(d)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], check=False)


def test_a_full_scratch_disk_is_not_a_result(fmu_dir, client, undisturbed, tmp_path, small_tmpfs, monkeypatch):
    """Scratch on a full 1 MB tmpfs: every run fails to write its files (OSError ENOSPC),
    is retried, then not computed (no row); with room again a re-run computes them all."""
    monkeypatch.setenv("AMFMU_SCRATCH", str(small_tmpfs))
    out = tmp_path / "full"
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    assert (o.computed, o.retried, o.failed, o.errors, o.rows) == (0, N, N, 0, 0)
    assert not list((out / "parts").iterdir()) and not list(small_tmpfs.iterdir())  # nothing left behind
    monkeypatch.delenv("AMFMU_SCRATCH")
    o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    assert (o.skipped, o.computed, o.failed) == (0, N, 0)
    assert rows(out) == undisturbed


def test_a_full_scratch_disk_is_not_a_result_for_fmpy_either(fmu_dir, client, tmp_path, small_tmpfs, monkeypatch):
    monkeypatch.setenv("AMFMU_SCRATCH", str(small_tmpfs))
    o = sweep.run(sweep.parse(SPEC), tmp_path / "full-fmpy", fmu_dir=fmu_dir, client=client, quiet=True, plots=False,
                  engine="fmpy")
    assert (o.computed, o.retried, o.failed, o.errors, o.rows) == (0, N, N, 0, 0)


def test_the_models_failures_are_rows_and_not_retried(fmu_dir, client, tmp_path):
    """A value an FMU refuses, a perturbed robot make_urdf refuses: rows with their error,
    one attempt each, not run again by a re-run."""
    spec = {"name": "model", "base": "nominal", "set": {"t_end": 0.2},
            "variants": {"ok": {}, "substeps 0": {"plant.integrator.substeps": 0},
                         "negative mass": {"urdf.heli_mass_scale": -1.0}}}
    out = tmp_path / "model"
    o = sweep.run(sweep.parse(spec), out, fmu_dir=fmu_dir, client=client, quiet=True, plots=False)
    assert (o.computed, o.retried, o.failed, o.errors, o.rows) == (3, 0, 0, 2, 3)
    errors = {r["variant"]: r["error"] for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert errors["ok"] is None and "value 0 for 'integrator.substeps' is outside [1, 100000]" in errors["substeps 0"]
    assert errors["negative mass"].startswith("ValueError: heli_mass_scale must be > 0")
    assert sweep.run(sweep.parse(spec), out, fmu_dir=fmu_dir, quiet=True, plots=False).computed == 0


def test_the_binarys_io_errors_are_infrastructure(fmu_dir, tmp_path, small_tmpfs):
    """The binary's own write to a full disk (its output on the 1 MB tmpfs, filled) gives its
    io::Error text, which infrastructure() tells from the model's failures."""
    (small_tmpfs / "filler").write_bytes(b"\0" * (1024 * 1024))  # as full as it gets
    sc = sweep._base("nominal")
    sc.t_end = 2.0
    path = native.ssp.write_scenario(sc, tmp_path / "s.ssp", fmu_dir)
    with native.Server() as srv:
        srv._out = small_tmpfs / "out"
        srv._out.mkdir()
        with pytest.raises(HarnessError) as e:
            native.run_ssp(path, sc, server=srv, columns="summary")
    assert "(os error 28)" in str(e.value) and worker.infrastructure(e.value)
    assert worker.infrastructure(native.ServerFault("died")) and worker.infrastructure(OSError(28, "full"))
    for model in (HarnessError("plant: fmi2DoStep returned fmi2Error: singular mass matrix"),
                  ValueError("controller.kR: not a number"), HarnessError("x.urdf: No such file (os error 2)")):
        assert not worker.infrastructure(model)


def test_a_killed_worker_process_is_retried_by_the_cluster(fmu_dir, undisturbed, tmp_path):
    """A LocalCluster of 2 worker processes, one SIGKILLed mid-sweep: its runs are run again
    elsewhere (counted as retried), every row as undisturbed."""
    c, cluster = sweep._client(None, 2)
    killed = []

    def kill_one(cl, done, _total):
        if done == 1 and not killed:  # a worker running a task (the scheduler's view)
            busy = [w for w, keys in cl.processing().items() if keys]
            pid = cl.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    try:
        out = tmp_path / "kill-worker"
        o = sweep.run(sweep.parse(SPEC), out, fmu_dir=fmu_dir, client=c, on_result=kill_one, quiet=True, plots=False)
    finally:
        c.close()
        cluster.close()
    assert killed and (o.computed, o.failed, o.errors, o.rows) == (N, 0, 0, N) and o.retried >= 1
    assert rows(out) == undisturbed


def test_a_killed_scheduler_stops_the_client_non_zero_and_a_rerun_resumes(fmu_dir, undisturbed, tmp_path):
    """`dask scheduler` + `dask worker` processes and `amfmu sweep --scheduler`: the scheduler
    SIGKILLed after the first part; the client says so and exits non-zero; with a new
    scheduler, a re-run computes only the rest."""
    bindir = os.path.dirname(sys.executable)
    toml = tmp_path / "faults.toml"
    toml.write_text('name = "faults"\nbase = "nominal"\n[set]\nt_end = 4.0\n"metrics.from" = 0.5\n'
                    '[grid]\n"controller.kR" = [240.0, 250.0, 260.0, 270.0]\n')
    out = tmp_path / "out"

    def sweep_cmd(address):
        return subprocess.Popen([f"{bindir}/amfmu", "sweep", str(toml), "--scheduler", address, "--out", str(out),
                                 "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    procs, address = dask_processes(tmp_path, 1, "a")
    try:
        p = sweep_cmd(address)
        parts = out / "parts"
        deadline = time.monotonic() + 120
        while not (parts.is_dir() and any(parts.glob("*.json"))) and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.01)
        procs[0].kill()
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 1, stdout + stderr
        assert "lost the connection to the scheduler" in stderr and "[scheduler lost]" in stdout, stdout + stderr
        first = len(list(parts.glob("*.json")))
        assert 1 <= first <= N
    finally:
        stop_processes(procs)
    procs, address = dask_processes(tmp_path, 1, "b")
    try:
        p = sweep_cmd(address)
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 0, stdout + stderr
        assert f"{first} finished before, {N - first} computed now, 0 retried, 0 not computed" in stdout, stdout
    finally:
        stop_processes(procs)
    assert rows(out) == undisturbed

