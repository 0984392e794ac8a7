"""What runs on a worker: one task (run_task: the perturbed URDF, the SSP, the co-simulation
with the native master or FMPy, the summary), with the FMUs the client read once
(fmu_snapshot) and the engine the client chose (engine_available).

A run's failure is either the model's (a result: the row's `error`) or the machinery's
(infrastructure: retried here, RETRIES times, then the run is not computed). Infrastructure
(infrastructure()): the native server died or hung past the run's wall-clock limit
(native.ServerFault; run_timeout), an OSError or MemoryError here, an I/O error the binary
reports (INFRA_ERRNOS: a full or failing scratch disk). Everything else a run raises as
HarnessError or ValueError (divergence is not an error but a summary; an FMU's non-OK status
with its message, a parameter an FMU or the harness refuses) is the model's."""
import copy
import errno
import hashlib
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from .. import cosim, interface, make_urdf, metrics, native, ssp
from ..fmu import HarnessError
from .parameters import Task


def urdf_text(kwargs: dict) -> str:
    """The perturbed robot's URDF (amfmu.make_urdf's urdf())."""
    return make_urdf.urdf(**kwargs)


def fmu_snapshot(fmu_dir) -> dict:
    """{"digest": a short hash, "files": {file name: bytes}} of the FMUs a sweep runs, read
    once by the client: the sweep runs these bytes on every worker (FmuCache), whatever
    rebuilds target/fmu meanwhile and whether or not the workers share its file system."""
    files = {f"{m}.fmu": (Path(fmu_dir) / f"{m}.fmu").read_bytes() for m in interface.COMPONENTS.values()}
    h = hashlib.sha256()
    for name, data in files.items():
        h.update(name.encode() + hashlib.sha256(data).digest())
    return {"digest": h.hexdigest()[:12], "files": files}


def fmu_digest(fmu_dir) -> str:
    """The snapshot digest of the FMUs in `fmu_dir` as they are now."""
    return fmu_snapshot(fmu_dir)["digest"]


def _fmu_cache(snapshot: dict) -> Path:
    """The worker's folder of a snapshot's FMUs (temp dir, one per digest), written once."""
    d = Path(tempfile.gettempdir()) / f"amfmu-fmus-{snapshot['digest']}"
    if not all((d / n).is_file() for n in snapshot["files"]):
        d.mkdir(parents=True, exist_ok=True)
        for name, data in snapshot["files"].items():
            tmp = d / f".{name}.{os.getpid()}.tmp"
            tmp.write_bytes(data)
            os.replace(tmp, d / name)
    return d


def _native():
    """amfmu.native when its binary is there or can be built, else None (a broken build too:
    the FMPy harness instead)."""
    try:
        return native if native.available() else None
    except Exception:  # noqa: BLE001
        return None


def engine_available(engine: str) -> str:
    """The engine a task asking for `engine` gets here: "native" or "fmpy"."""
    if engine == "fmpy":
        return "fmpy"
    nat = _native()
    if nat is None and engine == "native":
        raise HarnessError("the native master (amfmu.native) is not available here")
    return "fmpy" if nat is None else "native"


def summary_of(res, sc) -> dict:
    """summary.json's dict of a run (as results.run_one writes it, without files)."""
    s = metrics.summary(res)
    s["checks"] = [{"name": n, "limit": lim, "value": v, "passed": ok} for (n, lim, v, ok) in metrics.checks(s, sc.checks)]
    s["report_only"] = sc.report_only
    s["divergence_time_s"] = s["t_end"] if s["diverged"] else None
    return s


RETRIES = 2  # a run's infrastructure failures retried on the worker before it is not computed
# the native server's wall-clock limit for a run: TIMEOUT_PER_SIM_S per simulated second (a
# native run is 10-100x faster than real time), at least TIMEOUT_MIN_S (AMFMU_RUN_TIMEOUT_MIN_S
# overrides it: a slower machine, or a test's hang)
TIMEOUT_MIN_S = 60.0
TIMEOUT_PER_SIM_S = 10.0
# the binary's I/O errors that are the machine's (Rust's io::Error shows "(os error N)"): a
# full disk or quota, a failing device, a read-only or out-of-memory file system
INFRA_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS, errno.ENOMEM)
_OS_ERROR = re.compile(r"\(os error (\d+)\)")


def run_timeout(sc) -> float:
    """The wall-clock limit (s) of a native run of the scenario `sc` (its horizon)."""
    lo = float(os.environ.get("AMFMU_RUN_TIMEOUT_MIN_S") or TIMEOUT_MIN_S)
    return max(lo, TIMEOUT_PER_SIM_S * sc.t_end)


def infrastructure(e: BaseException) -> bool:
    """Whether a run's exception is the machinery's fault (retried), not the model's (a row)."""
    if isinstance(e, native.ServerFault | OSError | MemoryError):
        return True
    return isinstance(e, HarnessError) and any(int(n) in INFRA_ERRNOS for n in _OS_ERROR.findall(str(e)))


def run_task(task: Task, fmus: dict | None = None, retries: int | None = None) -> dict:
    """One run on a worker: the perturbed URDF and the SSP written to a temporary folder, the
    co-simulation (native master or FMPy), the summary. `fmus`: the client's snapshot
    (fmu_snapshot; None: the FMUs of task.fmu_dir as they are). The model's failures become
    the row's `error` (a deterministic result, kept); an infrastructure failure
    (infrastructure()) is retried up to `retries` (None: RETRIES) times (a server that died
    or hung is started again at the next attempt), then the result has `not_computed` (the
    reason; the client writes no part: a re-run retries it); `attempts`, `faults`: the
    attempts made, the infrastructure failures met. Anything else raises (the run is not
    computed either)."""
    t0, c0 = time.perf_counter(), _cpu()
    server_c0 = native.shared_server_cpu_s()
    out = {"run_id": task.run_id, "worker": f"{os.uname().nodename}:{os.getpid()}", "error": None, "summary": None,
           "engine": None, "fmu_digest": None, "not_computed": None, "attempts": 0, "faults": []}
    while True:
        out["attempts"] += 1
        try:
            out["engine"] = engine = engine_available(task.engine)
        except HarnessError as e:  # this worker cannot run it: not computed, retrying here will not help
            out["not_computed"] = f"{type(e).__name__}: {e}"
            break
        try:
            _attempt(task, fmus, engine, out)
            break
        except Exception as e:  # noqa: BLE001
            if not infrastructure(e):
                raise
            out["faults"].append(f"{type(e).__name__}: {e}")
            if len(out["faults"]) > (RETRIES if retries is None else retries):
                out["not_computed"] = out["faults"][-1]
                break
            time.sleep(0.1 * len(out["faults"]))
    out["task_wall_s"] = time.perf_counter() - t0
    # this process, its finished children and this process's native server: the cost without contention
    out["task_cpu_s"] = _cpu() - c0 + native.shared_server_cpu_s() - server_c0
    return out


def _attempt(task: Task, fmus: dict | None, engine: str, out: dict):
    """One attempt at the run: out's summary or (the model's failure) error, or raises."""
    out["error"] = out["summary"] = None
    tmp = native.scratch_dir("amfmu-sweep-")
    try:
        sc = copy.deepcopy(task.scenario)
        if fmus is None:
            fmu_dir, out["fmu_digest"] = task.fmu_dir, fmu_digest(task.fmu_dir)
        else:
            fmu_dir, out["fmu_digest"] = str(_fmu_cache(fmus)), fmus["digest"]
        try:
            if task.urdf is not None:
                p = tmp / "plant.urdf"
                p.write_text(urdf_text(task.urdf))
                sc.plant["robotDescription"] = str(p)
            path = ssp.write_scenario(sc, tmp / "system.ssp", fmu_dir)
            if engine == "native":
                # in this process's long-lived native master: no process start, FMU unpacking
                # or library loading per run
                res = native.run(sc, fmu_dir=fmu_dir, master=task.master, ssp_path=path, time_fmus=False,
                                 server=native.shared_server(), columns="summary", timeout=run_timeout(sc))
            else:
                res = cosim.run(sc, fmu_dir=fmu_dir, master=task.master, ssp_path=path)
            s = summary_of(res, sc)
            s["ssp"] = None  # a temporary one
            out["summary"] = s
        except (HarnessError, ValueError) as e:
            if infrastructure(e):
                raise
            out["error"] = f"{type(e).__name__}: {e}"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def noop(x):
    return x
