"""Command line (`amfmu` or `python -m amfmu`): `run [all | SCENARIO ...]`, `masters`, `list`, `bench`."""
import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import cosim, metrics, plots, scenario
from .fmu import HarnessError
from .interface import ROOT


def _progress(label):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None, lambda: None
    bar = tqdm(total=100, desc=label, unit="%", leave=False, disable=not sys.stderr.isatty())
    state = {"last": 0}

    def update(k, n):
        pct = int(100 * k / n)
        if pct > state["last"]:
            bar.update(pct - state["last"])
            state["last"] = pct

    return update, bar.close


def run_one(sc, out_root, fmu_dir, make_plots=True, t_end=None, master="feedthrough", strict=False):
    update, close = _progress(sc.name)
    try:
        res = cosim.run(sc, fmu_dir=fmu_dir, progress=update, t_end=t_end, master=master, strict=strict)
    finally:
        close()
    s = metrics.summary(res)
    s["checks"] = [{"name": n, "limit": lim, "value": v, "passed": ok} for (n, lim, v, ok) in metrics.checks(s, sc.checks)]
    s["report_only"] = sc.report_only
    out = out_root / sc.name
    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "timeseries.csv", res.data, delimiter=",", header=",".join(cosim.COLUMNS), comments="", fmt="%.12g")
    if make_plots:
        s["figures"] = [p.name for p in plots.figures(res, out)]
    (out / "summary.json").write_text(json.dumps(s, indent=2))
    return s


def fmt(v, unit=""):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.3g}{unit}"


def _mm(v):
    return "-" if v is None else f"{1e3 * v:.3g} mm"


def _peak_label(windows, what):
    """"EE peak 4-6 s" when every scenario has that window, else "EE peak (`what`)"."""
    if windows and windows[0] is not None and all(w == windows[0] for w in windows):
        return f"EE peak {windows[0][0]:g}-{windows[0][1]:g} s [m]"
    return f"EE peak ({what}) [m]"


def table(summaries, metrics=None):
    """The closing table; `metrics`: the scenarios' scenario.Metrics (for the peak windows' labels)."""
    metrics = metrics or []
    rows = [
        ("diverged", "diverged", ""),
        ("t_end [s]", "t_end", ""),
        ("EE err max [m]", "ee_position_error_max_m", ""),
        ("EE err rms [m]", "ee_position_error_rms_m", ""),
        (_peak_label([m.peak_heli_push for m in metrics], "push"), "ee_position_peak_heli_push_m", ""),
        (_peak_label([m.peak_ee_wrench for m in metrics], "wrench"), "ee_position_peak_ee_wrench_m", ""),
        ("EE orient. max [rad]", "ee_orientation_error_max_rad", ""),
        ("CoM err max [m]", "com_error_max_m", ""),
        ("UAV e_R max", "uav_attitude_error_max_rad", ""),
        ("saturated after 1 s", "saturated_fraction_after_1s", ""),
        ("cond(J3) max", "j3_condition_max", ""),
        ("real-time factor", "real_time_factor", "x"),
    ]
    names = [s["scenario"] for s in summaries]
    w = max(14, *(len(n) + 2 for n in names))
    lines = ["".ljust(22) + "".join(n.rjust(w) for n in names)]
    for label, key, unit in rows:
        lines.append(label.ljust(22) + "".join(fmt(s.get(key), unit).rjust(w) for s in summaries))
    verdicts = []
    for s in summaries:
        if s["report_only"]:
            verdicts.append("reported")
        elif not s["checks"]:
            verdicts.append("-")
        else:
            verdicts.append("PASS" if all(c["passed"] for c in s["checks"]) else "FAIL")
    lines.append("checks".ljust(22) + "".join(v.rjust(w) for v in verdicts))
    return "\n".join(lines)


def _value(text):
    """A parameter value from the command line: true/false, an int, a float, else a string."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _overrides(items, what):
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise HarnessError(f"--{what} expects NAME=VALUE, got '{item}'")
        out[name.strip()] = _value(value)
    return out


def cmd_run(args):
    names = scenario.available() if (not args.scenarios or args.scenarios == ["all"]) else args.scenarios
    scs = [scenario.load(n) for n in names]
    for sc in scs:
        sc.controller.update(_overrides(args.controller, "controller"))
        sc.plant.update(_overrides(args.plant, "plant"))
    out_root = Path(args.out)
    summaries = []
    for sc in scs:
        print(f"running {sc.name} ({args.master}): {sc.description}", flush=True)
        s = run_one(sc, out_root, args.fmu_dir, make_plots=not args.no_plots, t_end=args.t_end, master=args.master,
                    strict=args.strict)
        if s["diverged"]:
            print(f"  {sc.name} stopped: diverged ({s['divergence']})", flush=True)
        for c in s["checks"]:
            if not c["passed"]:
                print(f"  {sc.name}: check {c['name']} failed: {fmt(c['value'])} > {c['limit']:g}", flush=True)
        summaries.append(s)
    print()
    print(table(summaries, [sc.metrics for sc in scs]))
    print(f"\nresults in {out_root}/<scenario>/ (timeseries.csv, summary.json, fig3..fig6 PNG)")
    failed = [s["scenario"] for s in summaries if not s["report_only"] and not all(c["passed"] for c in s["checks"])]
    return 1 if failed else 0


# the harness's masters, each with the controller setting it needs (README)
MASTER_RUNS = [("feedthrough", {}), ("gs", {}), ("gs", {"sampling.predict": False}), ("jacobi", {})]
MASTER_SCENARIOS = ["nominal", "disturbances", "disturbed-robust"]


def cmd_masters(args):
    """Every scenario through every master of the harness (and, for nominal, the SSP system
    through libcosim, ecos and FMPy's simulate_ssp): EE error max and RMS, a markdown table."""
    from . import engines, ssp

    names = args.scenarios or MASTER_SCENARIOS
    rows = []
    for name in names:
        for master, params in MASTER_RUNS:
            sc = scenario.load(name)
            sc.controller.update(params)
            s = metrics.summary(cosim.run(sc, fmu_dir=args.fmu_dir, master=master))
            label = master + "".join(f", {k} = {str(v).lower()}" for k, v in params.items())
            rows.append({"scenario": name, "master": label, "diverged": s["diverged"],
                         "ee_position_error_max_m": s["ee_position_error_max_m"],
                         "ee_position_error_rms_m": s["ee_position_error_rms_m"]})
            print(f"  {name} / {label}: EE max {fmt(s['ee_position_error_max_m'])} m", flush=True)
    if "nominal" in names and not args.no_engines:
        with tempfile.TemporaryDirectory() as d:
            path = ssp.write_ssp(Path(d) / "nominal.ssp", args.fmu_dir)
            for engine in engines.ENGINES:
                try:
                    r = engines.run(engine, path, isolated=True)
                    row = {"scenario": "nominal", "master": f"{engine} (SSP)", "diverged": not r.completed,
                           "ee_position_error_max_m": r.ee_error_max_m if r.completed else None, "ee_position_error_rms_m": None,
                           "error": r.error or None}
                except engines.EngineUnavailable as e:
                    row = {"scenario": "nominal", "master": f"{engine} (SSP)", "diverged": None, "ee_position_error_max_m": None,
                           "ee_position_error_rms_m": None, "error": f"unavailable: {e}"}
                rows.append(row)
                ee_max = fmt(row["ee_position_error_max_m"])
                print(f"  nominal / {row['master']}: EE max {ee_max} m {row.get('error') or ''}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "masters.json").write_text(json.dumps(rows, indent=2))
    lines = ["| scenario | master | EE max [2, 20] s (outside the windows) | EE RMS |", "|---|---|---|---|"]
    for r in rows:
        state = "diverged" if r["diverged"] else _mm(r["ee_position_error_max_m"])
        lines.append(f"| {r['scenario']} | {r['master']} | {state} | {_mm(r['ee_position_error_rms_m'])} |")
    print("\n".join(lines))
    print(f"\n(also in {out / 'masters.json'})")
    bad = [r for r in rows if r["diverged"]]
    return 1 if bad else 0


def cmd_bench(args):
    sc = scenario.load("nominal")
    res = cosim.run(sc, fmu_dir=args.fmu_dir, master=args.master)
    sim = res.col("t")[-1]
    print(f"nominal {sim:.1f} s ({args.master}): wall {res.wall_time:.3f} s, real-time factor {sim / res.wall_time:.1f}x, "
          f"inside the FMUs {res.time_in_fmus:.3f} s ({100 * res.time_in_fmus / res.wall_time:.0f} %), "
          f"{1e6 * res.wall_time / len(res.data):.1f} us per communication step")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="amfmu", description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-dir", default=str(cosim.FMU_DIR), help="folder with the two .fmu files (default target/fmu)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run scenarios (default: all) and write results/<scenario>/")
    r.add_argument("scenarios", nargs="*", help="scenario names or .toml paths, or 'all'")
    r.add_argument("--out", default=str(ROOT / "results"))
    r.add_argument("--t-end", type=float, default=None, help="override the horizon, s")
    r.add_argument("--no-plots", action="store_true")
    r.add_argument("--master", choices=cosim.MASTERS, default="feedthrough",
                   help="how the calls are ordered: " + "; ".join(f"{k}: {v}" for k, v in cosim.MASTER_HELP.items()))
    r.add_argument("--controller", action="append", metavar="NAME=VALUE",
                   help="set a controller parameter (repeatable), e.g. sampling.predict=false")
    r.add_argument("--plant", action="append", metavar="NAME=VALUE", help="set a plant parameter (repeatable)")
    r.add_argument("--strict", action="store_true", help="stop on any status other than fmi2OK (as PyFMI's master does)")
    m = sub.add_parser("masters", help="scenarios x masters (and nominal in libcosim, ecos, FMPy-SSP): EE errors as a table")
    m.add_argument("scenarios", nargs="*", help=f"default: {' '.join(MASTER_SCENARIOS)}")
    m.add_argument("--out", default=str(ROOT / "results"))
    m.add_argument("--no-engines", action="store_true", help="only the harness's masters")
    sub.add_parser("list", help="list the scenarios")
    b = sub.add_parser("bench", help="wall time of the 20 s nominal scenario and the share inside the FMUs")
    b.add_argument("--master", choices=cosim.MASTERS, default="feedthrough")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "list":
            for n in scenario.available():
                print(f"{n:14s} {scenario.load(n).description}")
            return 0
        if args.cmd == "bench":
            return cmd_bench(args)
        if args.cmd == "masters":
            return cmd_masters(args)
        return cmd_run(args)
    except HarnessError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
