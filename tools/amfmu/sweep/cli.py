"""`amfmu sweep [NAME]`: registered by amfmu.cli with the other subcommands (add_parser), run
by cmd: list the sweeps, a dry run, a benchmark, only the merge and figures, or the sweep."""
import json
from pathlib import Path

from .. import cosim
from .cluster import DEFAULT_WORKERS, bench, run
from .parameters import tasks
from .spec import DESCRIPTION, RESULTS_DIR, available, expand, load
from .store import merge, read_results

ENGINES = ("auto", "native", "fmpy")



def add_parser(sub):
    """`amfmu sweep`: registered by cli.main with the other subcommands."""
    s = sub.add_parser("sweep", help="run a parameter sweep (sweeps/<name>.toml) on dask.distributed; results/sweeps/<name>/",
                       description=DESCRIPTION)
    s.add_argument("name", nargs="?", help="a sweep name or .toml path (none: list the sweeps)")
    s.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask scheduler (tcp://host:8786); default: a "
                   "LocalCluster of --workers processes, 1 thread each")
    s.add_argument("--workers", type=int, default=DEFAULT_WORKERS, help=f"LocalCluster workers (default {DEFAULT_WORKERS})")
    s.add_argument("--engine", choices=ENGINES, default="auto", help="auto: the native master when available, else FMPy")
    s.add_argument("--out", help="default results/sweeps/<name>")
    s.add_argument("--t-end", type=float, help="override every run's horizon (s): a different run, hashed as such")
    s.add_argument("--limit", type=int, help="only the first N runs of the expansion")
    s.add_argument("--fresh", action="store_true", help="forget finished runs (delete the parts) first")
    s.add_argument("--rerun-stale", action="store_true", help="recompute finished runs whose FMUs differ from --fmu-dir's now")
    s.add_argument("--no-run", action="store_true", help="only merge the parts and draw the figures")
    s.add_argument("--no-plots", action="store_true")
    s.add_argument("--dry-run", action="store_true", help="print the runs, run nothing")
    s.add_argument("--bench", action="store_true", help="benchmark: the first --limit (200) runs from scratch in a temporary "
                   "folder, simulated s per wall s and the overhead per task; results/sweeps/<name>/bench-<engine>.json")
    return s


def cmd(args) -> int:
    if not args.name:
        for n in available():
            sw = load(n)
            print(f"{n:22s} {len(expand(sw)):5d} runs  {sw.description}")
        return 0
    sw = load(args.name)
    if args.t_end is not None:
        sw.set["t_end"] = args.t_end
    fmu_dir = getattr(args, "fmu_dir", None) or cosim.FMU_DIR
    if args.dry_run:
        runs = expand(sw)[:args.limit] if args.limit else expand(sw)
        ts, resolved = tasks(sw, runs, fmu_dir, args.engine)
        for r, t, p in zip(runs, ts, resolved, strict=True):
            print(f"{r.index:5d} {t.run_id} {r.variant!r} {r.point} sample={r.sample} {p}")
        return 0
    if args.bench:
        b = bench(sw, runs=args.limit or 200, scheduler=args.scheduler, workers=args.workers, engine=args.engine,
                  fmu_dir=fmu_dir)
        out = Path(args.out or RESULTS_DIR / sw.name)
        out.mkdir(parents=True, exist_ok=True)
        tag = "-".join(sorted(b["engines"])) or args.engine
        (out / f"bench-{tag}.json").write_text(json.dumps(b, indent=2))
        print(f"{sw.name}: {b['runs']} runs on {b['workers']} workers ({b['engines']}): wall {b['wall_s']:.1f} s, "
              f"{b['simulated_s']:.0f} simulated s, {b['simulated_s_per_wall_s']:.1f} simulated s per wall s "
              f"({b['per_worker_real_time_factor']:.1f}x real time per co-simulation loop); per task "
              f"{b['task_s_mean']:.3f} s in the task, of which {b['in_task_outside_loop_s']:.3f} s outside the loop (SSP, "
              f"URDF, FMU load, summary); {1e3 * b['worker_time_outside_task_s']:.1f} ms of worker time outside the task "
              f"(scheduling, transfer, idle tail); an empty task's round trip {1e3 * b['noop_task_s']:.2f} ms")
        print(f"  CPU per task {b['task_cpu_s_mean']:.3f} s (the task's process and the native master's): "
              f"{b['simulated_s_per_cpu_s']:.1f} simulated s per CPU s, "
              f"{b['projected_simulated_s_per_wall_s_on_idle_workers']:.0f} simulated s per wall s on {b['workers']} idle "
              "workers")
        print(f"  one process, no scheduler ({b['baseline_runs']} runs): {b['baseline_simulated_s_per_wall_s']:.1f} simulated s "
              f"per wall s, {b['baseline_task_s_mean']:.3f} s per run; cluster start-up {b['cluster_startup_s']:.1f} s; "
              f"load average {b['load_average_before'][0]:.1f} before, {b['load_average_after'][0]:.1f} after "
              f"({b['cpus']} CPUs)")
        print(f"  ({out / f'bench-{tag}.json'})")
        return 0
    out = Path(args.out or RESULTS_DIR / sw.name)
    if args.no_run:
        runs = expand(sw)[:args.limit] if args.limit else expand(sw)
        ts, resolved = tasks(sw, runs, fmu_dir, args.engine)
        path, n = merge(sw, runs, ts, resolved, out)
        print(f"{n} rows in {path}")
        if n and not args.no_plots:
            from .plots import figures

            for f in figures(sw, read_results(path), out):
                print(f"  {f}")
        return 0
    o = run(sw, out, scheduler=args.scheduler, workers=args.workers, engine=args.engine, fmu_dir=fmu_dir, limit=args.limit,
            fresh=args.fresh, plots=not args.no_plots, rerun_stale=args.rerun_stale)
    print(o.report())
    for f in o.figures:
        print(f"  {f}")
    return 130 if o.interrupted else (1 if o.failed or o.scheduler_lost else 0)
