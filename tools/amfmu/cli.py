"""Command line (`amfmu` or `python -m amfmu`): `run [all | SCENARIO ...]`, `ssp`, `masters`, `list`, `bench`."""
import argparse
import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from . import cosim, hashes, metrics, native, plots, replay, scenario, ssp, sweep
from .fmu import HarnessError
from .interface import ROOT, SSP_DIR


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


def _shown(path):
    """A path as the outputs name it: relative to the checkout when inside it."""
    if path is None:
        return None
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def run_one(sc, out_root, fmu_dir, make_plots=True, t_end=None, master="feedthrough", strict=False, ssp_path=None, lag=None):
    """Runs scenario `sc` (its SSP `ssp_path`, or one written to a temporary folder) and writes
    out_root/<name>/: timeseries.csv, summary.json (with the checks), the figures."""
    update, close = _progress(sc.name)
    try:
        res = cosim.run(sc, fmu_dir=fmu_dir, progress=update, t_end=t_end, master=master, strict=strict, lag=lag,
                        ssp_path=ssp_path)
    finally:
        close()
    return write_results(res, sc, out_root, make_plots)


def write_results(res, sc, out_root, make_plots=True):
    """out_root/<name>/ of a run `res` of scenario `sc` (any master: cosim.run, native.run):
    timeseries.csv, summary.json (with the checks), the figures and the replay; returns the
    summary."""
    s = metrics.summary(res)
    s["ssp"] = _shown(res.ssp)
    s["checks"] = [{"name": n, "limit": lim, "value": v, "passed": ok} for (n, lim, v, ok) in metrics.checks(s, sc.checks)]
    s["report_only"] = sc.report_only
    out = Path(out_root) / sc.name
    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "timeseries.csv", res.data, delimiter=",", header=",".join(cosim.COLUMNS), comments="", fmt="%.12g")
    if make_plots:
        s["figures"] = [p.name for p in plots.figures(res, out)]
        # the 3D replay, one self-contained page (replay.py)
        s["replay"] = replay.write(out, summary=s).name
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


def _system(sc, args, overridden):
    """The SSP a command runs for scenario `sc`: ssp-dir/<name>.ssp (written or reused) when the
    scenario is as its file says; None (a temporary one) when the command line changed it."""
    if overridden:
        return None
    path, written = ssp.scenario_ssp(sc, args.fmu_dir, args.ssp_dir)
    print(f"  system {_shown(path)} ({'written' if written else 'up to date'})", flush=True)
    return path


def cmd_run(args, natively=False):
    """`amfmu run` (the FMPy harness), or with `natively` `amfmu native run` (the same
    scenarios and files through the native master, amfmu.native)."""
    names = scenario.available() if (not args.scenarios or args.scenarios == ["all"]) else args.scenarios
    scs = [scenario.load(n) for n in names]
    ctl_over, plant_over = _overrides(args.controller, "controller"), _overrides(args.plant, "plant")
    out_root = Path(args.out)
    summaries = []
    for sc in scs:
        lag = args.lag if sc.lag is not None else None
        if args.lag and sc.lag is None:
            print(f"  {sc.name} has no [lag]: --lag {args.lag} does not apply", flush=True)
        sc.controller.update(ctl_over)
        sc.plant.update(plant_over)
        overridden = bool(ctl_over or plant_over) or (lag is not None and lag != sc.lag.where)
        where = f", lag in the {lag or sc.lag.where}" if sc.lag else ""
        how = "natively, " if natively else ""
        print(f"running {sc.name} ({how}{args.master}{where}): {sc.description}", flush=True)
        kw = {"t_end": args.t_end, "master": args.master, "strict": args.strict, "ssp_path": _system(sc, args, overridden),
              "lag": lag}
        if natively:
            res = native.run(sc, fmu_dir=args.fmu_dir, **kw)
            s = write_results(res, sc, out_root, make_plots=not args.no_plots)
        else:
            s = run_one(sc, out_root, args.fmu_dir, make_plots=not args.no_plots, **kw)
        if s["diverged"]:
            print(f"  {sc.name} stopped: diverged ({s['divergence']})", flush=True)
        for c in s["checks"]:
            if not c["passed"]:
                print(f"  {sc.name}: check {c['name']} failed: {fmt(c['value'])} > {c['limit']:g}", flush=True)
        summaries.append(s)
    print()
    print(table(summaries, [sc.metrics for sc in scs]))
    print(f"\nresults in {out_root}/<scenario>/ (timeseries.csv, summary.json, fig3..fig6 PNG, replay.html)")
    failed = [s["scenario"] for s in summaries if not s["report_only"] and not all(c["passed"] for c in s["checks"])]
    return 1 if failed else 0


def cmd_ssp(args):
    """Writes (or keeps, when up to date) each scenario's SSP in --out and validates it."""
    names = scenario.available() if (not args.scenarios or args.scenarios == ["all"]) else args.scenarios
    status = 0
    for name in names:
        sc = scenario.load(name)
        path, written = ssp.scenario_ssp(sc, args.fmu_dir, args.out)
        errors = ssp.validate(path)
        note = "" if sc.lag is None or sc.lag.where == "plant" else " (the [lag] is the harness's: not in the SSP)"
        print(f"{_shown(path)}: {'written' if written else 'up to date'}, "
              f"{'valid SSP 1.0' if not errors else 'INVALID'}{note}", flush=True)
        for e in errors:
            print(f"  {e}", flush=True)
        status = status or (1 if errors else 0)
    return status


# the harness's masters, each with the controller setting it needs (README)
MASTER_RUNS = [("feedthrough", {}), ("gs", {}), ("gs", {"sampling.predict": False}), ("jacobi", {})]
ENGINE_LABELS = {"libcosim": "libcosim (SSP)", "ecos": "ecos (SSP)", "fmpy": "FMPy simulate_ssp (SSP)"}
METRIC_KEYS = ["ee_position_error_max_m", "ee_position_error_rms_m", "ee_position_peak_heli_push_m",
               "ee_position_peak_ee_wrench_m"]


def _row(name, label, engine, lag, m, error=None):
    row = {"scenario": name, "master": label, "engine": engine, "actuator_lag": lag, "diverged": m.get("diverged"),
           "divergence_time_s": m.get("divergence_time_s"), "divergence": m.get("divergence")}
    row.update({k: m.get(k) for k in METRIC_KEYS})
    if error:
        row["error"] = error
    return row


def _harness_row(sc, res, label):
    s = metrics.summary(res)
    s["divergence_time_s"] = float(res.col("t")[-1]) if s["diverged"] else None
    return _row(sc.name, label, "amfmu", res.lag_where, s)


def _state(r) -> str:
    if r["diverged"] is None:
        return f"not run: {r.get('error')}"
    if r["diverged"]:
        t = r.get("divergence_time_s")
        return "diverged" + (f" at {t:.3f} s" if t is not None else "") + (f" ({r['error']})" if r.get("error") else "")
    return f"EE max {fmt(r['ee_position_error_max_m'])} m, RMS {fmt(r['ee_position_error_rms_m'])} m"


def masters_table(rows) -> str:
    """The markdown table of `amfmu masters` (results/masters.json)."""
    lines = ["| scenario | master / engine | EE max | EE RMS | EE peak, push | EE peak, EE wrench | diverges |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("diverged") is None:
            cells = ["—"] * 4 + [f"({r.get('error') or 'not run'})"]
        elif r["diverged"]:
            t = r.get("divergence_time_s")
            cells = ["—"] * 4 + [f"at {t:.2f} s" if t is not None else "yes"]
        else:
            cells = [_mm(r.get(k)) for k in METRIC_KEYS] + ["—"]
        lines.append(f"| {r['scenario']} | {r['master']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cmd_masters(args):
    """Every scenario's SSP through every master of the harness (and, for a scenario with a
    [lag], with the harness's lag instead), and in libcosim, ecos and FMPy's simulate_ssp: the
    harness's end-effector metrics over the scenario's windows, a markdown table."""
    from . import engines

    out = Path(args.out)
    if args.table:
        print(masters_table(json.loads((out / "masters.json").read_text())))
        return 0
    names = args.scenarios or scenario.available()
    scs = [scenario.load(n) for n in names]
    paths = {sc.name: _system(sc, args, False) for sc in scs}
    # the engines in child processes, side by side with the harness's runs here
    jobs = [] if args.no_engines else [(sc, e) for sc in scs for e in engines.ENGINES]
    pool = ThreadPoolExecutor(max_workers=max(1, (os.cpu_count() or 2) - 1))
    futures = [pool.submit(engines.run_many, [(e, paths[sc.name])], 1) for sc, e in jobs]  # one child each
    rows = []
    try:
        for sc in scs:
            runs = [(m, p, None) for m, p in MASTER_RUNS]
            if sc.lag is not None:
                other = "harness" if sc.lag.where == "plant" else "plant"
                runs += [(m, {}, other) for m in cosim.MASTERS]
            for master, params, lag in runs:
                s2 = scenario.load(sc.path)
                s2.controller.update(params)
                res = cosim.run(s2, fmu_dir=args.fmu_dir, master=master, lag=lag,
                                ssp_path=None if (params or lag) else paths[sc.name])
                label = master + "".join(f", {k} = {str(v).lower()}" for k, v in params.items())
                if lag is not None:
                    label += f", lag in the {lag}"
                rows.append(_harness_row(s2, res, label))
                print(f"  {sc.name} / {label}: {_state(rows[-1])}", flush=True)
            for (sc_j, engine), fut in zip(jobs, futures, strict=True):
                if sc_j is not sc:
                    continue
                (r,) = fut.result()
                label = ENGINE_LABELS[engine]
                if isinstance(r, engines.EngineUnavailable):
                    rows.append(_row(sc.name, label, engine, None, {}, f"unavailable: {r}"))
                else:
                    # the SSP as written: the plant's lag, or none when the scenario's lag is the harness's
                    lag = "plant" if sc.lag is not None and sc.lag.where == "plant" else None
                    rows.append(_row(sc.name, label, engine, lag, r.metrics(sc.metrics), r.error or None))
                print(f"  {sc.name} / {label}: {_state(rows[-1])}", flush=True)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "masters.json").write_text(json.dumps(rows, indent=2))
    print(masters_table(rows))
    print(f"\n(also in {out / 'masters.json'}; the EE metrics over each scenario's [metrics] windows)")
    # a failure: a scenario that is not report-only diverging somewhere, or an engine missing
    report_only = {sc.name for sc in scs if sc.report_only}
    bad = [r for r in rows if r["scenario"] not in report_only and (r["diverged"] or r["diverged"] is None)]
    return 1 if bad else 0


def cmd_bench(args):
    sc = scenario.load("nominal")
    res = cosim.run(sc, fmu_dir=args.fmu_dir, master=args.master, ssp_path=_system(sc, args, False))
    sim = res.col("t")[-1]
    print(f"nominal {sim:.1f} s ({args.master}): wall {res.wall_time:.3f} s, real-time factor {sim / res.wall_time:.1f}x, "
          f"inside the FMUs {res.time_in_fmus:.3f} s ({100 * res.time_in_fmus / res.wall_time:.0f} %), "
          f"{1e6 * res.wall_time / len(res.data):.1f} us per communication step")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="amfmu", description=__doc__.splitlines()[0])
    ap.add_argument("--fmu-dir", default=str(cosim.FMU_DIR), help="folder with the .fmu files (default target/fmu)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run scenarios (default: all) from their SSP files and write results/<scenario>/")
    r.add_argument("scenarios", nargs="*", help="scenario names or .toml paths, or 'all'")
    r.add_argument("--out", default=str(ROOT / "results"))
    r.add_argument("--ssp-dir", default=str(SSP_DIR), help="where the scenarios' SSP files are written or reused "
                   "(default target/ssp); a run the command line changes uses a temporary one")
    r.add_argument("--t-end", type=float, default=None, help="override the horizon, s")
    r.add_argument("--no-plots", action="store_true")
    r.add_argument("--master", choices=cosim.MASTERS, default="feedthrough",
                   help="how the calls are ordered: " + "; ".join(f"{k}: {v}" for k, v in cosim.MASTER_HELP.items()))
    r.add_argument("--controller", action="append", metavar="NAME=VALUE",
                   help="set a controller parameter (repeatable), e.g. sampling.predict=false")
    r.add_argument("--plant", action="append", metavar="NAME=VALUE", help="set a plant parameter (repeatable)")
    r.add_argument("--lag", choices=scenario.LAG_WHERE, default=None,
                   help="who applies a scenario's [lag]: the plant's lag.* parameters (in the SSP, what every engine runs) or "
                        "the harness's FirstOrderLag between controller and plant (not in the SSP: engines cannot reproduce "
                        "it); default: the scenario's [lag] where")
    r.add_argument("--strict", action="store_true", help="stop on any status other than fmi2OK (as PyFMI's master does)")
    w = sub.add_parser("ssp", help="write each scenario's SSP 1.0 file (default: all) and validate it")
    w.add_argument("scenarios", nargs="*", help="scenario names or .toml paths, or 'all'")
    w.add_argument("--out", default=str(SSP_DIR), help="default target/ssp")
    m = sub.add_parser("masters", help="scenarios x masters and engines (libcosim, ecos, FMPy-SSP): EE errors as a table")
    m.add_argument("scenarios", nargs="*", help="default: all")
    m.add_argument("--out", default=str(ROOT / "results"))
    m.add_argument("--ssp-dir", default=str(SSP_DIR))
    m.add_argument("--no-engines", action="store_true", help="only the harness's masters")
    m.add_argument("--table", action="store_true", help="only print the table of --out/masters.json (no runs)")
    sub.add_parser("list", help="list the scenarios")
    b = sub.add_parser("bench", help="wall time of the 20 s nominal scenario and the share inside the FMUs")
    b.add_argument("--master", choices=cosim.MASTERS, default="feedthrough")
    b.add_argument("--ssp-dir", default=str(SSP_DIR))
    replay.add_parser(sub)
    sweep.add_parser(sub)
    hashes.add_parser(sub)
    native.add_parser(sub)
    args = ap.parse_args(argv)
    try:
        if args.cmd == "native":
            return native.cmd(args)
        if args.cmd == "view":
            return replay.cmd_view(args)
        if args.cmd == "sweep":
            return sweep.cmd(args)
        if args.cmd == "hashes":
            return hashes.cmd(args)
        if args.cmd == "list":
            for n in scenario.available():
                print(f"{n:18s} {scenario.load(n).description}")
            return 0
        if args.cmd == "bench":
            return cmd_bench(args)
        if args.cmd == "masters":
            return cmd_masters(args)
        if args.cmd == "ssp":
            return cmd_ssp(args)
        return cmd_run(args)
    except HarnessError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
