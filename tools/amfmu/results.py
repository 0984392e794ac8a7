"""Running scenarios and writing their files: `amfmu run` (and `amfmu native run`), `amfmu ssp`,
`amfmu bench`; out_root/<scenario>/ (timeseries.csv, summary.json with the checks, the figures,
the replay) of any run (write_results) and the closing table.

run_one and write_results are the library calls (the tests use them); cmd_run takes the
function that runs one scenario (cosim.run, or native.run for `amfmu native run`), so this
module does not depend on the native master."""
import json
import sys
from pathlib import Path

import numpy as np

from . import cosim, metrics, plots, replay, scenario, ssp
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


def _shown(path):
    """A path as the outputs name it: relative to the checkout when inside it."""
    if path is None:
        return None
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def run_one(sc, out_root, fmu_dir, make_plots=True, t_end=None, master="feedthrough", strict=False, ssp_path=None):
    """Runs scenario `sc` (its SSP `ssp_path`, or one written to a temporary folder) and writes
    out_root/<name>/: timeseries.csv, summary.json (with the checks), the figures."""
    update, close = _progress(sc.name)
    try:
        res = cosim.run(sc, fmu_dir=fmu_dir, progress=update, t_end=t_end, master=master, strict=strict,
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


def scenario_names(names):
    """The scenarios a command names: all of them for none or ['all']."""
    return scenario.available() if (not names or names == ["all"]) else names


def system(sc, args, overridden):
    """The SSP a command runs for scenario `sc`: ssp-dir/<name>.ssp (written or reused) when the
    scenario is as its file says; None (a temporary one) when the command line changed it."""
    if overridden:
        return None
    path, written = ssp.scenario_ssp(sc, args.fmu_dir, args.ssp_dir)
    print(f"  system {_shown(path)} ({'written' if written else 'up to date'})", flush=True)
    return path


def cmd_run(args, run=None):
    """`amfmu run` (the FMPy harness), or with `run` (native.run) `amfmu native run`: the same
    scenarios and files through that function."""
    scs = [scenario.load(n) for n in scenario_names(args.scenarios)]
    ctl_over, plant_over = _overrides(args.controller, "controller"), _overrides(args.plant, "plant")
    out_root = Path(args.out)
    summaries = []
    for sc in scs:
        sc.controller.update(ctl_over)
        sc.plant.update(plant_over)
        reference = getattr(args, "reference", None)
        if reference is not None:
            sc.reference = reference
        overridden = bool(ctl_over or plant_over or reference)
        where = ", lag in the plant" if sc.lag else ""
        how = "natively, " if run is not None else ""
        print(f"running {sc.name} ({how}{args.master}{where}): {sc.description}", flush=True)
        kw = {"t_end": args.t_end, "master": args.master, "strict": args.strict, "ssp_path": system(sc, args, overridden)}
        if run is not None:
            res = run(sc, fmu_dir=args.fmu_dir, **kw)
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
    status = 0
    for name in scenario_names(args.scenarios):
        sc = scenario.load(name)
        path, written = ssp.scenario_ssp(sc, args.fmu_dir, args.out)
        errors = ssp.validate(path)
        print(f"{_shown(path)}: {'written' if written else 'up to date'}, "
              f"{'valid SSP 1.0' if not errors else 'INVALID'}", flush=True)
        for e in errors:
            print(f"  {e}", flush=True)
        status = status or (1 if errors else 0)
    return status


def cmd_list(args):
    for n in scenario.available():
        print(f"{n:18s} {scenario.load(n).description}")
    return 0


def cmd_bench(args):
    sc = scenario.load("nominal")
    res = cosim.run(sc, fmu_dir=args.fmu_dir, master=args.master, ssp_path=system(sc, args, False))
    sim = res.col("t")[-1]
    print(f"nominal {sim:.1f} s ({args.master}): wall {res.wall_time:.3f} s, real-time factor {sim / res.wall_time:.1f}x, "
          f"inside the FMUs {res.time_in_fmus:.3f} s ({100 * res.time_in_fmus / res.wall_time:.0f} %), "
          f"{1e6 * res.wall_time / len(res.data):.1f} us per communication step")
    return 0
