"""The native master (the Rust crate tools/master, binary `amfmu-master`) as the harness calls
it: `run` is cosim.run with the co-simulation loop in Rust, and gives the same cosim.Result.

The binary runs the SSP file itself, with the same three protocols as cosim.py (master.py) and the same
fmi2 calls in the same order with the same values (tools/master/src/master.rs), so that the same
protocol gives the FMPy harness's trajectory. What the harness adds to the SSP system it gets
here as a plan (JSON): the time series' columns as cosim.SOURCES names them (cosim.COLUMNS), the
reads cosim.EXTRA_READS adds, the reference x_ed (reference.py, computed here, handed over as
little-endian f64) with the divergence threshold cosim.EE_DIVERGED_M, the controller's
sampling.lawTime, the plant's jointLimit[k] flags, the controller's limits (read in
initialization mode) and its order outputs (read after the loop). The binary writes the rows
(data.f64) and the rest (result.json); the Result built from them goes through the same summary
and metric code (metrics.py) as the FMPy harness's.

The binary is target/release/amfmu-master (AMFMU_MASTER overrides it), built with
`cargo build --release -p amfmu-master` when it is missing or older than the crate's sources.
The `amfmu native` subcommands (run, bench, compare) are native_cli.py."""

import atexit
import json
import math
import os
import shutil
import subprocess
import tempfile
import threading
import zipfile
from pathlib import Path

import numpy as np

from . import cosim, interface, metrics, reference, results, ssp
from .fmu import HarnessError
from .interface import ROOT
from .scenario import Scenario

CRATE = "amfmu-master"
CRATE_DIR = ROOT / "tools" / "master"
BINARY = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / CRATE
# the summary fields that measure the machine, not the run (equal runs differ in these)
TIMING_KEYS = ("wall_time_s", "time_in_fmus_s", "real_time_factor")

_built: Path | None = None
# where a run's temporary files go (the SSP, the plan, the binary's output): a RAM file system
# when there is one (the rows of a 20 s run are MBs, written and read once), else the default
SCRATCH_CANDIDATES = ("/dev/shm",)
SCRATCH_MIN_FREE = 512 * 2**20  # bytes a candidate must have free (a container's /dev/shm may be 64 MB)


def _roomy(d: str) -> bool:
    try:
        st = os.statvfs(d)
    except OSError:
        return False
    return os.path.isdir(d) and os.access(d, os.W_OK) and st.f_bavail * st.f_frsize >= SCRATCH_MIN_FREE


def scratch_dir(prefix: str) -> Path:
    """A new temporary folder for a run's files: under $AMFMU_SCRATCH when set, else the
    first writable SCRATCH_CANDIDATES folder (tmpfs) with SCRATCH_MIN_FREE free, else the
    system's temporary folder."""
    env = os.environ.get("AMFMU_SCRATCH")
    roots = [env] if env else [d for d in SCRATCH_CANDIDATES if _roomy(d)]
    return Path(tempfile.mkdtemp(prefix=prefix, dir=roots[0] if roots else None))


class NativeUnavailable(HarnessError):
    """The native master cannot be run here (no binary and no cargo to build it)."""


def _sources():
    """What the binary is built from (its dependencies' versions and the build profile included)."""
    yield from (CRATE_DIR / "Cargo.toml", ROOT / "Cargo.toml", ROOT / "Cargo.lock")
    yield from (CRATE_DIR / "src").rglob("*.rs")


def _stale(binary: Path) -> bool:
    if not binary.is_file():
        return True
    built = binary.stat().st_mtime
    return any(p.is_file() and p.stat().st_mtime > built for p in _sources())


def binary() -> Path:
    """The amfmu-master binary: $AMFMU_MASTER, or target/release/amfmu-master, built (once per
    process) when it is missing or older than the crate's sources; NativeUnavailable when it
    can be neither found nor built."""
    global _built
    env = os.environ.get("AMFMU_MASTER")
    if env:
        p = Path(env)
        if not p.is_file():
            raise NativeUnavailable(f"AMFMU_MASTER={env}: no such file")
        return p
    if _built is not None:
        return _built
    if _stale(BINARY):
        cargo = shutil.which("cargo")
        if cargo is None:
            if BINARY.is_file():
                _built = BINARY  # stale, but nothing can rebuild it
                return _built
            raise NativeUnavailable(f"{BINARY} is missing and there is no cargo to build it "
                                    f"(cargo build --release -p {CRATE})")
        p = subprocess.run([cargo, "build", "--release", "-q", "-p", CRATE], cwd=ROOT, capture_output=True, text=True)
        if p.returncode != 0 or not BINARY.is_file():
            tail = "\n".join(p.stderr.strip().splitlines()[-20:])
            raise NativeUnavailable(f"cargo build --release -p {CRATE} failed:\n{tail}")
        if _stale(BINARY):
            os.utime(BINARY)  # cargo found it up to date (a change elsewhere in Cargo.lock): so it is
    _built = BINARY
    return _built


def available() -> bool:
    """Whether the native master can run (its binary is there or can be built)."""
    try:
        binary()
        return True
    except NativeUnavailable:
        return False


def _row_time(t: float) -> float:
    return float(f"{t:.12g}")  # cosim._row_time: a communication point as the time series writes it


class ServerFault(HarnessError):
    """The server, not the run, failed: it died (killed, out of memory) or did not answer in
    time (and was killed). A fault of the machinery: a sweep's worker retries the run."""


class Server:
    """A long-lived `amfmu-master serve` process that runs `run`s one after another: no
    process start, FMU unpacking or library loading per run (the binary caches the FMU
    imports by their bytes). A sweep's worker keeps one (shared_server). `call(args)` runs
    one `run` with the arguments `args` (without the binary) and raises HarnessError with the
    binary's message when it fails, as a one-off process would, ServerFault when the server
    died or hung (`timeout`); a server that died is started again at the next call. `pid`:
    its process while one is up. Thread-safe (one run at a time)."""

    def __init__(self, path=None):
        self.path = Path(path) if path is not None else binary()
        self._proc = None
        self._stderr = None
        self._lock = threading.Lock()
        self.runs = 0
        self.cpu_s = 0.0  # the server's CPU time over every request so far (loading, runs, writing)
        self._out = None
        self._timed_out = False

    @property
    def pid(self) -> int | None:
        """The server process's id (None: none started or it has exited)."""
        p = self._proc
        return None if p is None or p.poll() is not None else p.pid

    def _start(self):
        self._stderr = tempfile.TemporaryFile()
        self._proc = subprocess.Popen([str(self.path), "serve"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=self._stderr, text=True, bufsize=1)

    def _died(self) -> str:
        rc = self._proc.wait()
        self._stderr.seek(0)
        tail = "\n".join(self._stderr.read().decode(errors="replace").strip().splitlines()[-10:]) or "(no output)"
        self._proc = None
        return f"{CRATE} serve exited (status {rc}) during a run: {tail}"

    def _hung(self, proc):
        self._timed_out = True
        proc.kill()

    def out_dir(self) -> Path:
        """This server's own output folder (tmpfs when there is one), the same for every run:
        its files are overwritten in place, their pages reused (read them in `call`'s `then`)."""
        if self._out is None:
            self._out = scratch_dir("amfmu-serve-")
        return self._out

    def call(self, args: list[str], then=None, timeout: float | None = None):
        """The binary's message; with `then`, what `then()` returns, called while the server
        is still this caller's (before another run can overwrite out_dir()). `timeout` (s):
        a server that has not answered by then is killed (ServerFault)."""
        with self._lock:
            if self._proc is None or self._proc.poll() is not None:
                self._start()
            self._timed_out = False
            timer = None
            if timeout is not None:
                timer = threading.Timer(timeout, self._hung, args=(self._proc,))
                timer.daemon = True
                timer.start()
            try:
                self._proc.stdin.write(json.dumps(["run", *args[1:]] if args[:1] == ["run"] else args) + "\n")
                self._proc.stdin.flush()
                line = self._proc.stdout.readline()
            except (BrokenPipeError, OSError):
                line = ""
            finally:
                if timer is not None:
                    timer.cancel()
            if not line:
                died = self._died()
                if self._timed_out:
                    raise ServerFault(f"{CRATE} serve did not answer within {timeout:g} s: killed")
                raise ServerFault(died)
            self.runs += 1
            r = json.loads(line)
            self.cpu_s += float(r.get("cpu_s") or 0.0)
            if not r["ok"]:
                raise HarnessError(r["error"])
            return r["message"] if then is None else then()

    def close(self):
        with self._lock:
            if self._out is not None:
                shutil.rmtree(self._out, ignore_errors=True)
                self._out = None
            p, self._proc = self._proc, None
            if p is None:
                return
            try:
                p.stdin.close()
                p.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                p.kill()
                p.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_shared: Server | None = None
_shared_lock = threading.Lock()


def shared_server_cpu_s() -> float:
    """The CPU time this process's Server (shared_server) has reported so far (0: none yet)."""
    return 0.0 if _shared is None else _shared.cpu_s


def shared_server() -> Server:
    """This process's Server (started at its first run, closed when the process exits)."""
    global _shared
    with _shared_lock:
        if _shared is None:
            _shared = Server()
            atexit.register(_shared.close)
        return _shared


def _call(args: list[str]) -> None:
    p = subprocess.run([str(binary()), *args], capture_output=True, text=True)
    if p.returncode == 0:
        return
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    errors = [ln[len("error: "):] for ln in lines if ln.startswith("error: ")]
    if p.returncode == 2 and errors:
        raise HarnessError(errors[-1])
    tail = "\n".join(lines[-10:]) or "(no output)"
    raise HarnessError(f"{CRATE} failed (exit status {p.returncode}): {tail}")


def run(scenario: Scenario, fmu_dir=interface.FMU_DIR, progress=None, t_end=None, master="feedthrough", strict=False,
        ssp_path=None, clock="kh", time_fmus=True, server: Server | None = None,
        columns: str = "all", timeout: float | None = None) -> cosim.Result:
    """cosim.run with the native master: one co-simulation of `scenario`, its SSP system
    (`ssp_path`, or one written from the scenario to a temporary folder with the FMUs of
    `fmu_dir`), under `master` (cosim.MASTERS). `strict`, `clock` as in cosim.run;
    `time_fmus`: time every fmi2 call (Result.time_in_fmus; off for benchmarks, 0 then);
    `server`: run it in that Server (None: in a process of its own); `columns`: "all" (the
    time series of cosim.COLUMNS) or "summary" (only the columns metrics.summary reads,
    metrics.summary_columns(), logged; the others are NaN: what a sweep's run needs);
    `timeout` (s): the server's wall-clock limit for the run (Server.call; with a server only)."""
    if master not in cosim.MASTERS:
        raise HarnessError(f"unknown master '{master}' (one of {', '.join(cosim.MASTERS)})")
    sc = scenario
    if ssp_path is not None:
        return run_ssp(ssp_path, sc, progress=progress, t_end=t_end, master=master, strict=strict, keep=True,
                       clock=clock, time_fmus=time_fmus, server=server, columns=columns, timeout=timeout)
    d = scratch_dir("amfmu-native-")
    try:
        path = ssp.write_scenario(sc, d / f"{sc.name}.ssp", fmu_dir)
        return run_ssp(path, sc, progress=progress, t_end=t_end, master=master, strict=strict, keep=False,
                       clock=clock, time_fmus=time_fmus, server=server, columns=columns, timeout=timeout)
    finally:
        shutil.rmtree(d, ignore_errors=True)


_ARCHIVE_MDS = interface.Lru(interface.MD_CACHE_SIZE)


def _archive_model_description(z: zipfile.ZipFile, ssp_name: str, role: str, src: str, work: Path):
    """The ModelDescription of the FMU `src` inside the SSP archive `z`: read once per FMU
    version (cached by its name, CRC-32 and size in the archive), extracted to `work` only
    when it is not cached yet."""
    try:
        info = z.getinfo(src)
    except KeyError:
        raise HarnessError(f"{ssp_name}: component '{role}': no {src} in the archive") from None
    return _ARCHIVE_MDS.get((src, info.CRC, info.file_size),
                            lambda: interface.model_description(z.extract(src, work / role)))


def run_ssp(path, scenario: Scenario, progress=None, t_end=None, master="feedthrough", strict=False, keep=True,
            clock="kh", time_fmus=True, raw: dict | None = None, server: Server | None = None,
            columns: str = "all", timeout: float | None = None) -> cosim.Result:
    """cosim.run_ssp with the native master. `raw`: a dict to fill with the binary's
    result.json (e.g. its `cpu_time`, the loop's CPU time); `server`, `columns`, `timeout`: as in run."""
    if master not in cosim.MASTERS:
        raise HarnessError(f"unknown master '{master}' (one of {', '.join(cosim.MASTERS)})")
    if columns not in ("all", "summary"):
        raise HarnessError(f"columns '{columns}': 'all' or 'summary'")
    logged = list(cosim.COLUMNS) if columns == "all" else metrics.summary_columns()
    path = Path(path)
    if not path.is_file():
        raise HarnessError(f"{path}: no such SSP file")
    system = cosim.read_run_system(path, scenario)
    work = scratch_dir("amfmu-native-")
    try:
        with zipfile.ZipFile(path) as z:
            roles = [r for r in ("plant", "controller", "trajectory") if r in system.components]
            mds = {role: _archive_model_description(z, path.name, role, system.components[role], work) for role in roles}
            try:
                ref_source = reference.source(system, mds.__getitem__)
            except KeyError as e:
                raise HarnessError(str(e).strip('"')) from None
            if ref_source[0] == "trajectory":  # the Trajectory FMU run alone gives x_ed
                ref_source += (z.extract(system.components["trajectory"], work / "x_ed"),)
        plan, layout = _plan(system, scenario, mds, t_end, clock, work, logged, ref_source)
        (work / "plan.json").write_text(json.dumps(plan))
        # a server writes into its own folder, over the last run's files
        out = work / "out" if server is None else server.out_dir()
        args = ["run", str(path), "--master", master, "--plan", str(work / "plan.json"), "--out", str(out)]
        if t_end is not None:
            args += ["--t-end", repr(float(t_end))]
        if strict:
            args.append("--strict")
        if not time_fmus:
            args.append("--no-fmu-time")
        if server is not None:
            (out / "result.json").unlink(missing_ok=True)
            r, data = server.call(["run", *args[1:]], then=lambda: _read_out(out, logged), timeout=timeout)
        else:
            _call(args)
            r, data = _read_out(out, logged)
        if raw is not None:
            raw.update(r)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if progress is not None and not r["diverged"]:
        progress(layout["n"], layout["n"])
    lim, nt = r["init_reads"][0], layout["n_torque"]
    limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:2 + nt]],
              "tau": [float(x) for x in lim[2 + nt:]]}
    reals, booleans = r["final_reals"], r["final_booleans"]
    order = None if reals is None else float(reals[0])
    predicting = None if booleans is None else bool(booleans[0])
    warnings = dict(r["warnings"])
    return cosim.Result(scenario=scenario, data=data, diverged=bool(r["diverged"]), reason=r["reason"],
                        wall_time=float(r["wall_time"]), time_in_fmus=float(r["time_in_fmus"]),
                        plant_warnings=list(warnings.get("plant", [])), limits=limits,
                        joint_limits={j: _row_time(t) for j, t in r["joint_limits"]}, master=master,
                        law_time_offset=float(r["law_time_offset"]),
                        controller_order={"predicting": predicting, "order_coefficient": order},
                        ssp=str(path) if keep else None, lag_where=None if scenario.lag is None else "plant")


_X_ED = interface.Lru(8)


def _x_ed(times, params: dict, key) -> np.ndarray:
    """reference.x_ed at `times` as little-endian f64, cached (read-only) by `key` (what
    determines the times: a sweep's runs share them) and the parameters; None: not cached."""
    def make():
        x = np.ascontiguousarray(reference.x_ed(times, params), dtype="<f8")
        x.setflags(write=False)
        return x

    return make() if key is None else _X_ED.get((key, tuple(sorted(params.items()))), make)


def _read_out(out: Path, logged: list[str]) -> tuple[dict, np.ndarray]:
    """(result.json, the rows with every cosim.COLUMNS column: those not `logged` NaN) of a
    run written to `out`; the rows are copied out of data.f64 (a server overwrites it)."""
    r = json.loads((out / "result.json").read_text())
    ncols = len(logged)
    if r["columns"] and len(r["columns"]) != ncols:
        raise HarnessError(f"{CRATE} wrote {len(r['columns'])} columns, not {ncols}")
    if r["rows"] == 0:
        return r, np.full((0, len(cosim.COLUMNS)), np.nan)
    rows = np.fromfile(out / "data.f64", dtype="<f8", count=r["rows"] * ncols).reshape(r["rows"], ncols)
    if logged == list(cosim.COLUMNS):
        return r, rows
    # column-major, filled row by row of the transpose: no strided scatter, and the metrics
    # read whole columns
    idx = [cosim.COL[c] for c in logged]
    full_t = np.empty((len(cosim.COLUMNS), r["rows"]))
    full_t[np.setdiff1d(np.arange(len(cosim.COLUMNS)), idx)] = np.nan
    full_t[idx] = rows.T
    return r, full_t.T


def _plan(system, sc, mds, t_end, clock, work, logged, ref_source) -> tuple[dict, dict]:
    """The plan of a run (see the module's description) and what building the Result needs.
    `mds`: the plant's and the controller's ModelDescription; `logged`: the columns;
    `ref_source`: reference.source(...), with the Trajectory FMU's path when it gives x_ed."""
    pvars = [v.name for v in mds["plant"].modelVariables]
    cvars = [v.name for v in mds["controller"].modelVariables]
    files = {role: system.components[role].rsplit("/", 1)[-1] for role in mds}

    def array(variables, base, role):
        try:
            return interface.array(variables, base)
        except KeyError:
            raise HarnessError(f"{files[role]} has no variable '{base}[...]'") from None

    joint_flags = array(pvars, "jointLimit", "plant")
    lim_torque = array(cvars, "limits.torque", "controller")
    lim_tau = array(cvars, "limits.tau", "controller")
    t0, dt = system.start_time, system.step
    t_stop = system.stop_time if t_end is None else t_end
    n = int(round((t_stop - t0) / dt))
    if n < 0:
        raise HarnessError(f"t_end {t_stop} s is before the start time {t0} s")
    clock_files = {}
    if clock == "kh":  # t0 + k h and h: the binary's own clock
        times = t0 + np.arange(n + 1) * dt
    else:
        points = getattr(cosim, "communication_points", None)
        if points is None:
            raise HarnessError(f"clock '{clock}': this harness has only the clock 'kh'")
        # one point and one step more than the rows: the Gauss-Seidel master steps its
        # feedthrough components once more at the last row
        times, steps = points(clock, t0, dt, n + 1)
        for name, v in (("times", times), ("steps", steps)):
            clock_files[name] = str(work / f"{name}.f64")
            np.ascontiguousarray(v, dtype="<f8").tofile(clock_files[name])
        times = times[:n + 1]
    xfile = work / "x_ed.f64"
    if ref_source[0] == "paper":
        _x_ed(times, ref_source[1], (clock, t0, dt, n) if clock == "kh" else None).tofile(xfile)
    else:
        np.ascontiguousarray(reference.trajectory_x_ed(ref_source[2], ref_source[1], times), dtype="<f8").tofile(xfile)
    plan = {
        "columns": [list(cosim.source(c)) for c in logged],
        "extra_reads": [[c, list(names)] for c, names in cosim.EXTRA_READS.items() if c in system.components],
        "reference": {"component": "plant", "outputs": array(pvars, "ee.position", "plant"), "file": str(xfile),
                      "limit": cosim.EE_DIVERGED_M},
        "law_time": ["controller", "sampling.lawTime"],
        "joint_flags": {"component": "plant", "names": joint_flags,
                        "labels": ["q" + name[len("jointLimit"):] for name in joint_flags]},
        "init_reads": [["controller", ["limits.thrustMin", "limits.thrustMax"] + lim_torque + lim_tau]],
        "final_reads": {"component": "controller", "reals": ["sampling.orderCoefficient"], "booleans": ["flag.predicting"]},
        **clock_files,
    }
    return plan, {"n": n, "n_torque": len(lim_torque)}


# -------------------------------------------------------------------------- the outputs, comparisons


def write_outputs(res: cosim.Result, sc: Scenario, out_root: Path, make_plots=True) -> dict:
    """out_root/<name>/ as `amfmu run` writes it for the FMPy harness (results.write_results);
    returns the summary."""
    return results.write_results(res, sc, out_root, make_plots)


# the Result fields compare() checks beyond the time series and the summary
RESULT_FIELDS = ("diverged", "reason", "plant_warnings", "limits", "joint_limits", "master", "law_time_offset",
                 "controller_order", "ssp", "lag_where")


def compare(a: cosim.Result, b: cosim.Result) -> dict:
    """How two runs differ: the largest absolute difference over the time series (NaN where
    both are NaN counts as equal), whether they are bitwise equal, the summary keys whose
    values differ (the timing keys left out) and the other Result fields that differ
    (RESULT_FIELDS)."""
    same_shape = a.data.shape == b.data.shape
    if same_shape:
        both_nan = np.isnan(a.data) & np.isnan(b.data)
        d = np.where(both_nan, 0.0, np.abs(a.data - b.data))
        max_diff = float(np.max(d)) if d.size else 0.0
        bitwise = bool(np.array_equal(a.data.view(np.int64), b.data.view(np.int64)))
    else:
        max_diff, bitwise = math.inf, False
    sa, sb = metrics.summary(a), metrics.summary(b)
    keys = [k for k in sa.keys() | sb.keys() if k not in TIMING_KEYS and sa.get(k) != sb.get(k)]
    fields = [f for f in RESULT_FIELDS if getattr(a, f) != getattr(b, f)]
    return {"rows": (a.data.shape[0], b.data.shape[0]), "max_abs_diff": max_diff, "bitwise": bitwise,
            "summary_differs": sorted(keys), "result_differs": fields}
