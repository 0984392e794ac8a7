"""Shared fixtures: FMUs are built by the project's packager (cargo), once per session.

The harness is the installed package `amfmu` (tools/setup.sh installs it into the venv); this
folder's helpers (conftest, fmi2raw) are on the path by pyproject.toml's pytest settings."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FMU_DIR = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "fmu"


def build_fmu(identifier: str) -> Path:
    subprocess.run(["cargo", "run", "--release", "-q", "-p", "fmu-packager", "--", identifier],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    path = FMU_DIR / f"{identifier}.fmu"
    assert path.is_file(), path
    return path


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """The folder of every FMU of the scenarios' systems (interface.COMPONENTS), built by the
    packager first (incremental: quick when nothing changed)."""
    from amfmu import interface

    for model in interface.COMPONENTS.values():
        build_fmu(model)
    return FMU_DIR


@pytest.fixture(scope="session")
def lag_fmu() -> Path:
    return build_fmu("FirstOrderLag")


def dask_processes(tmp_path, nworkers: int, tag: str = "") -> tuple[list, str]:
    """`dask scheduler` (a free port) and `dask worker --nworkers N --nthreads 1` as processes
    of their own on localhost: (the processes, the scheduler's address); stop_processes ends them."""
    import json
    import sys
    import time

    bindir = os.path.dirname(sys.executable)
    sched_file = tmp_path / f"scheduler{tag}.json"
    procs = [subprocess.Popen([f"{bindir}/dask", "scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
    except BaseException:
        stop_processes(procs)
        raise
    procs.append(subprocess.Popen([f"{bindir}/dask", "worker", address, "--nworkers", str(nworkers), "--nthreads", "1",
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    return procs, address


def stop_processes(procs):
    """Terminates `procs` (last first), killing those that do not end within 30 s."""
    for proc in reversed(procs):
        proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
