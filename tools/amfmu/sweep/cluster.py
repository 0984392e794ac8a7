"""The client: a sweep's unfinished runs on dask.distributed (run: a LocalCluster of this
machine, or any cluster by its scheduler's address; a part written per finished run, then
results.parquet and the figures) and its benchmark (bench)."""
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import cosim
from .parameters import tasks
from .spec import RESULTS_DIR, Sweep, expand
from .store import PART, PARTS_OLD, _part_digest, finished, merge, read_results, write_part
from .worker import engine_available, fmu_snapshot, noop, run_task

DEFAULT_WORKERS = 2



@dataclass
class Outcome:
    sweep: str
    runs: int  # in the expansion
    unique: int  # distinct run ids
    skipped: int  # finished before
    computed: int  # finished now (a part written)
    failed: int  # not computed: lost to the infrastructure after its retries (no part; a re-run retries them)
    errors: int  # runs the model failed (rows with `error`: a result)
    wall_s: float
    simulated_s: float  # over the runs computed now
    task_wall_s: float  # sum over the runs computed now, inside run_task
    sim_wall_s: float  # sum of the co-simulation loops' wall time over the runs computed now
    task_cpu_s: float  # sum over the runs computed now: CPU time of the task (with the native master's process)
    workers: int
    engines: dict
    parquet: Path | None
    rows: int
    out: Path
    figures: list = field(default_factory=list)
    interrupted: bool = False
    retried: int = 0  # runs an infrastructure failure hit that were run again (the worker's retries, a lost worker's)
    scheduler_lost: bool = False  # the client lost the scheduler: the runs not finished then were not computed

    def report(self) -> str:
        rate = self.simulated_s / self.wall_s if self.wall_s > 0 else float("nan")
        per = (self.wall_s * self.workers - self.task_wall_s) / self.computed if self.computed else float("nan")
        lines = [f"{self.sweep}: {self.runs} runs ({self.unique} distinct), {self.skipped} finished before, "
                 f"{self.computed} computed now, {self.retried} retried, {self.failed} not computed (re-run to retry), "
                 f"{self.errors} with errors" + (" [interrupted]" if self.interrupted else "")
                 + (" [scheduler lost]" if self.scheduler_lost else "")]
        if self.computed:
            lines.append(f"  wall {self.wall_s:.1f} s on {self.workers} workers: {self.simulated_s:.0f} simulated s, "
                         f"{rate:.1f} simulated s per wall s; engines {self.engines}; per task: "
                         f"{self.task_wall_s / self.computed:.3f} s in the task ({self.sim_wall_s / self.computed:.3f} s "
                         f"co-simulation loop), {per:.3f} s of worker time outside it (scheduling, transfer, idle tail)")
        if self.parquet is not None:
            lines.append(f"  {self.rows} rows in {self.parquet}")
        return "\n".join(lines)


# what the LocalCluster's processes do besides the runs, made rarer: on 2 cores, every process
# of the cluster (scheduler, 2 nannies, 2 workers) takes its CPU from the runs. The workers'
# statistical profiler (a stack sample every 10 ms, for the dashboard, which is off), the
# event loops' blocking check (every 20 ms), the memory and system monitors (psutil, every
# 0.1 / 0.5 s; a run's worker holds a few MB)
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
# glibc's allocator in the workers (and their native masters): dask starts workers with
# MALLOC_TRIM_THRESHOLD_ = 64 kB, which (as setting any of these does) also pins the mmap
# threshold at 128 kB: every array of a run's rows (MBs) is then mapped fresh and its pages
# faulted in and zeroed again, run after run (~17 ms per run on this VM). With these, such
# arrays come from the heap and their memory stays with the process for the next run.
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": str(32 * 2**20), "MALLOC_TRIM_THRESHOLD_": str(256 * 2**20)}


def _client(scheduler, workers):
    """(client, cluster): of the cluster at `scheduler`, or of a new LocalCluster of `workers`
    processes with LOCAL_CLUSTER_CONFIG and MALLOC_ENV (AMFMU_DASK_DEFAULTS=1: dask's own
    defaults, to compare)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    import logging

    import dask

    quiet = dict(LOCAL_CLUSTER_CONFIG)
    quiet.update({f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in MALLOC_ENV.items()})
    if os.environ.get("AMFMU_DASK_DEFAULTS") == "1":
        quiet = {}
    with dask.config.set(quiet):  # the workers get it from their nannies
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _bar(total, initial, label):
    """A tqdm bar with ETA on a terminal; None otherwise (the caller prints a line every 10 %)."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    if not sys.stderr.isatty():
        return None
    return tqdm(total=total, initial=initial, desc=label, unit="run", smoothing=0.1, dynamic_ncols=True)


def run(sw: Sweep, out: Path | None = None, scheduler=None, workers=DEFAULT_WORKERS, engine="auto", fmu_dir=None,
        limit=None, fresh=False, plots=True, on_result=None, client=None, quiet=False, rerun_stale=False) -> Outcome:
    """Runs the sweep's unfinished runs (all with `fresh`; the first `limit` runs of the
    expansion only, with `limit`; with `rerun_stale` also those computed with other FMUs than
    `fmu_dir` has now) on a LocalCluster of `workers` processes (1 thread each) or
    the cluster at `scheduler` (or an existing dask `client`), writing a part per finished run,
    then results.parquet and the figures. `on_result(client, done, total)` is called after each
    part (tests use it to kill a worker or interrupt)."""
    fmu_dir = Path(fmu_dir or cosim.FMU_DIR)
    out = Path(out or RESULTS_DIR / sw.name)
    parts = out / "parts"
    if fresh and parts.exists():
        shutil.rmtree(parts)
    parts.mkdir(parents=True, exist_ok=True)
    runs = expand(sw)
    if limit is not None:
        runs = runs[:limit]
    ts, resolved = tasks(sw, runs, fmu_dir, engine)
    unique = list({t.run_id: t for t in ts}.values())
    done = finished(parts)
    if any(t.run_id not in done for t in unique):
        # decided here, once (building the native master if it is stale), not by every worker
        engine = engine_available(engine)
        for t in ts:
            t.engine = engine
    snap = fmu_snapshot(fmu_dir)
    stale_ids = [t.run_id for t in unique if t.run_id in done and _part_digest(parts, t.run_id) != snap["digest"]]
    if stale_ids and rerun_stale:
        for i in stale_ids:
            for suffix in (PART, *PARTS_OLD):
                (parts / f"{i}{suffix}").unlink(missing_ok=True)
        done -= set(stale_ids)
    elif stale_ids and not quiet:
        print(f"{sw.name}: {len(stale_ids)} finished runs were computed with other FMUs than {fmu_dir} has now "
              f"(fmu_digest {snap['digest']}): kept; --rerun-stale recomputes them", flush=True)
    todo = [t for t in unique if t.run_id not in done]
    skipped = len(unique) - len(todo)
    t0 = time.perf_counter()
    computed = failed = errors = retried = 0
    scheduler_lost = False
    sim_s = task_s = loop_s = cpu_s = 0.0
    engines: dict[str, int] = {}
    n_workers = workers
    interrupted = False
    own = client is None and bool(todo)
    cluster = None
    if not quiet:
        print(f"{sw.name}: {len(runs)} runs, {len(unique)} distinct, {skipped} finished before, {len(todo)} to run", flush=True)
    try:
        if todo:
            if own:
                client, cluster = _client(scheduler, workers)
            from dask.distributed import as_completed

            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers)
            token = os.urandom(4).hex()  # keys unique per call: a cancelled earlier call's keys may linger
            (fmus,) = client.scatter([snap], broadcast=True, hash=False)  # sent to each worker once
            futures = [client.submit(run_task, t, fmus, key=f"amfmu-run-{t.run_id}-{token}", pure=False) for t in todo]
            bar = _bar(len(unique), skipped, sw.name) if not quiet else None
            step = max(1, len(todo) // 10)
            try:
                pending = {f.key: f for f in futures}
                del futures
                for fut in as_completed(list(pending.values())):
                    # released once read: a worker that dies later holds nothing the cluster would recompute
                    pending.pop(fut.key, None)
                    try:
                        r = fut.result()
                        rescheduled = _rescheduled(client, fut.key)  # asked before the release forgets it
                    except Exception as e:  # noqa: BLE001  (lost to the cluster: no part, retried by a re-run)
                        if _scheduler_gone(client, e):
                            scheduler_lost = True
                            break
                        failed += 1
                        if not quiet:
                            print(f"  a run was not computed: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
                        continue
                    finally:
                        fut.release()
                    if r.get("attempts", 1) > 1 or rescheduled:
                        retried += 1
                        if not quiet and r.get("attempts", 1) > 1:
                            print(f"  run {r['run_id']}: {len(r['faults'])} infrastructure failures, run again: "
                                  f"{r['faults'][0]}", file=sys.stderr, flush=True)
                    if r.get("not_computed"):
                        failed += 1
                        if not quiet:
                            print(f"  run {r['run_id']} not computed after {r['attempts']} attempts: {r['not_computed']}",
                                  file=sys.stderr, flush=True)
                        continue
                    write_part(parts, r)
                    computed += 1
                    engines[r["engine"]] = engines.get(r["engine"], 0) + 1
                    task_s += r["task_wall_s"]
                    cpu_s += r.get("task_cpu_s") or 0.0
                    if r["error"]:
                        errors += 1
                    else:
                        sim_s += r["summary"]["t_end"]
                        loop_s += r["summary"]["wall_time_s"]
                    if bar is not None:
                        bar.update(1)
                    elif not quiet and (computed % step == 0 or computed == len(todo)):
                        el = time.perf_counter() - t0
                        eta = el / computed * (len(todo) - computed)
                        print(f"  {skipped + computed}/{len(unique)} runs, {el:.0f} s, ETA {eta:.0f} s", flush=True)
                    if on_result is not None:
                        on_result(client, computed, len(todo))
            finally:
                if bar is not None:
                    bar.close()
                if pending and not scheduler_lost:  # what is left of an interrupted call
                    client.cancel(list(pending.values()))
    except KeyboardInterrupt:
        interrupted = True
        if not quiet:
            print(f"\n{sw.name}: interrupted; {computed} runs finished now are kept (re-run to continue)", flush=True)
    finally:
        if scheduler_lost:
            import logging

            logging.getLogger("distributed.client").setLevel(logging.CRITICAL)  # its reconnection's tracebacks
        if scheduler_lost and not quiet:
            print(f"{sw.name}: lost the connection to the scheduler {scheduler or ''}; {computed} runs finished now are "
                  f"kept, {len(todo) - computed} not computed (re-run to continue)", file=sys.stderr, flush=True)
        if own and client is not None:
            client.close(timeout=10 if scheduler_lost else None)
        if cluster is not None:
            cluster.close()
    if scheduler_lost:
        failed = len(todo) - computed
    wall = time.perf_counter() - t0
    path, nrows = merge(sw, runs, ts, resolved, out)
    meta = {"sweep": sw.name, "description": sw.description, "file": str(sw.path) if sw.path else None,
            "runs": len(runs), "rows": nrows, "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "last": {"computed": computed, "skipped": skipped, "failed": failed, "retried": retried, "errors": errors,
                     "scheduler_lost": scheduler_lost, "wall_s": wall,
                     "simulated_s": sim_s, "workers": n_workers, "engines": engines}}
    (out / "sweep.json").write_text(json.dumps(meta, indent=2))
    figures = []
    if plots and nrows:
        from .plots import figures as draw

        figures = draw(sw, read_results(path), out)
    return Outcome(sw.name, len(runs), len(unique), skipped, computed, failed, errors, wall, sim_s, task_s, loop_s, cpu_s,
                   n_workers, engines, path if nrows else None, nrows, out, figures, interrupted, retried, scheduler_lost)


def _suspicious(key, dask_scheduler=None):
    ts = dask_scheduler.tasks.get(key)
    return 0 if ts is None else ts.suspicious


def _rescheduled(client, key) -> bool:
    """Whether the scheduler ran the task again after a worker died running it (False when
    the scheduler cannot say: the next result tells whether it is gone)."""
    try:
        return bool(client.run_on_scheduler(_suspicious, key))
    except Exception:  # noqa: BLE001
        return False


def _scheduler_gone(client, e: BaseException) -> bool:
    """Whether a future's failure is the client's lost connection to the scheduler."""
    from concurrent.futures import CancelledError

    return isinstance(e, CancelledError | OSError) and client.status != "running" or "scheduler-connection-lost" in str(e)



# ------------------------------------------------------------------------------ benchmark


def bench(sw: Sweep, runs=200, scheduler=None, workers=DEFAULT_WORKERS, engine="auto", fmu_dir=None, noops=400,
          baseline=4) -> dict:
    """The first `runs` runs of the sweep, from scratch into a temporary folder, on a fresh
    cluster: simulated seconds per wall second in total, the time per task outside the
    simulation, and the scheduler's round trip for `noops` empty tasks on the same cluster;
    first `baseline` runs one after the other in this process (no scheduler: one core's rate).
    The load average before and after says how busy the machine was."""
    fmu_dir = Path(fmu_dir or cosim.FMU_DIR)
    load0 = os.getloadavg()
    # the baseline: a few runs one after the other in this process, no scheduler
    base_runs = expand(sw)[:baseline]
    ts, _ = tasks(sw, base_runs, fmu_dir, engine)
    snap = fmu_snapshot(fmu_dir)
    eng = engine_available(engine)
    b0 = time.perf_counter()
    base = [run_task(dataclasses.replace(t, engine=eng), snap) for t in ts]
    base_wall = time.perf_counter() - b0
    base_sim = sum(r["summary"]["t_end"] for r in base if r["summary"])
    out = Path(tempfile.mkdtemp(prefix=f"amfmu-bench-{sw.name}-"))
    c0 = time.perf_counter()
    client, cluster = _client(scheduler, workers)
    startup = time.perf_counter() - c0
    try:
        n_workers = len(client.scheduler_info()["workers"])
        client.submit(noop, 0, pure=False).result()  # warm up
        t0 = time.perf_counter()
        futs = client.map(noop, range(noops), pure=False)
        client.gather(futs)
        noop_s = (time.perf_counter() - t0) / noops
        o = run(sw, out, engine=engine, fmu_dir=fmu_dir, limit=runs, fresh=True, plots=False, client=client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        shutil.rmtree(out, ignore_errors=True)
    return {"sweep": sw.name, "runs": o.computed, "workers": n_workers, "engines": o.engines, "wall_s": o.wall_s,
            "simulated_s": o.simulated_s, "simulated_s_per_wall_s": o.simulated_s / o.wall_s,
            "per_worker_real_time_factor": o.sim_wall_s and o.simulated_s / o.sim_wall_s,
            "task_s_mean": o.task_wall_s / o.computed, "loop_s_mean": o.sim_wall_s / o.computed,
            "in_task_outside_loop_s": (o.task_wall_s - o.sim_wall_s) / o.computed,
            "worker_time_outside_task_s": (o.wall_s * n_workers - o.task_wall_s) / o.computed,
            "noop_task_s": noop_s, "errors": o.errors, "failed": o.failed, "cluster_startup_s": startup,
            "baseline_runs": len(base), "baseline_simulated_s_per_wall_s": base_sim / base_wall,
            "baseline_task_s_mean": base_wall / len(base), "load_average_before": load0,
            "task_cpu_s_mean": o.task_cpu_s / o.computed, "simulated_s_per_cpu_s": o.simulated_s / o.task_cpu_s,
            "projected_simulated_s_per_wall_s_on_idle_workers": n_workers * o.simulated_s / o.task_cpu_s,
            "load_average_after": os.getloadavg(), "cpus": os.cpu_count()}
