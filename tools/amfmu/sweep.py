"""Parameter sweeps (`amfmu sweep NAME`): a base scenario run many times, over a grid or a
seeded Monte-Carlo of any scenario parameter, for named variants of the controller, on
dask.distributed (a LocalCluster on this machine, or any cluster by its scheduler's address).

A sweep is data, `sweeps/<name>.toml`:

    name = "lag-bandwidth"
    description = "..."
    base = "disturbed"              # a scenario name (scenarios/) or a .toml path (relative to this file)
    master = "feedthrough"          # default protocol (a parameter too: "master")

    [set]                           # every run
    "controller.robust.sampleTime" = "=dt"        # "=ADDRESS": the value of another parameter of the run

    [variants."paper law"]          # named variants, each a set of parameters (default: one, "default")
    [variants.robustified]
    "controller.robust.observerGain" = 10.0

    [grid]                          # axes, crossed; each a list of values, {linspace = [a, b, n]} or
    "lag.time_constant" = {linspace = [0.0, 0.1, 11]}     # {logspace = [a, b, n]} (10^a..10^b) ...
    [grid.attitude]                 # ... or a choice axis: label -> a set of parameters
    "Table II" = {}
    "20 rad/s" = {"attitude.bandwidth" = 20.0}

    [montecarlo]                    # crossed with the grid: `runs` samples per grid point and variant
    runs = 200
    seed = 14                       # sample i draws from numpy's default_rng([seed, i]) in the order listed:
    [montecarlo.parameters]         # the same seed gives the same runs, and adding runs keeps the first ones
    "urdf.payload_mass" = {uniform = [0.0, 2.0]}    # uniform, loguniform [lo, hi]; normal [mean, sd];
                                                    # integers [lo, hi] (inclusive); choice [v1, v2, ...]
    [plot]                          # optional: the figures' axes and metric (default the EE error RMS),
    x = "attitude"                  # axis labels, and factors for numeric tick labels (1000: s as ms)
    y = "lag.time_constant"
    y_label = "lag time constant [ms]"
    y_scale = 1000
    metric = "ee_position_error_rms_m"

Parameters (ADDRESS = value), applied to a copy of the base scenario in this order: [set], the
variant, the grid point, the Monte-Carlo sample (a later one wins), references last:

- `plant.<variable>`, `controller.<variable>`: the FMUs' parameters (checked against their
  modelDescriptions before anything runs);
- `t_end`, `dt` (s), `master` (cosim.MASTERS), `scenario` (another base scenario, e.g. per variant),
  `metrics.from` (s: the start of the metrics' window, scenario.Metrics);
- `lag.time_constant` (s; 0: no lag; the plant's `lag.thrust`, `lag.torque[k]` through the
  scenario's [lag], on thrust and body torques unless the base says otherwise), `lag.channels`,
  `lag.where`;
- `wrench.scale` (every window's force and moment), `wrench[k].scale`, `wrench[k].t_start`,
  `.t_stop`, `.target`, `.force[j]`, `.moment[j]` (k, j from 1);
- `attitude.bandwidth` (rad/s): the attitude loop with a double pole at -w on every axis,
  `LambdaBar2[k] = 1`, `kR = w^2`, `kOmega = 2 w` (as disturbed-robust has it at 20 rad/s);
  explicit `controller.*` values win;
- `urdf.*`: model mismatch. The plant loads a perturbed URDF (amfmu.make_urdf, written on
  the worker for the run) through its `robotDescription`; the controller keeps the nominal
  robot. `urdf.heli_mass_scale`, `urdf.heli_inertia_scale` (all three moments) or
  `urdf.heli_inertia_scale[k]`, `urdf.heli_com_shift[k]` (m, body frame), `urdf.arm_com_shift[k]`
  (m, every arm link's CoM in its own frame), `urdf.payload_mass` (kg, at the end-effector),
  `urdf.payload_offset[k]` (m, ee frame), `urdf.payload_radius` (m).

Results, `results/sweeps/<name>/`: `parts/<run_id>.json` (one row per finished run, written
by the client as each result arrives: an interrupted sweep or a killed worker loses nothing
finished), merged into `results.parquet` (pyarrow) at the end: one row per run with its labels
(`variant`, `sample`, `axis.<name>`), its parameters (`param.<address>`), every summary.json key
(flattened: `inputs.thrust.min`, `limits.torque[1]`; lists of records as JSON text), and how it
ran (`engine`, `worker`, `task_wall_s`, `fmu_digest`, `error`). `run_id` is a hash of everything
that determines the run (the resolved scenario, the perturbed robot, master, horizon): a re-run
computes only the runs whose id has no part yet. Figures and `summary.md` (sweep_plots.py).

The client reads the FMUs once (fmu_snapshot) and sends them to every worker, so one sweep runs
one build even while target/fmu is rebuilt, on workers with or without a shared file system
(each row's `fmu_digest` names it; finished rows of another build are kept unless
`--rerun-stale`). Each run uses the native master (amfmu.native) when it is available, FMPy
(cosim.run) otherwise, decided once by the client (`--engine` to choose); a worker that cannot
run the chosen engine loses the run (no row) rather than writing an error. A native run goes
to the worker process's long-lived `amfmu-master serve` (native.shared_server: the FMUs are
imported once per worker, not per run), writes its files to tmpfs (native.scratch_dir) and
logs only the columns the summary reads (`columns="summary"`).
"""
import copy
import dataclasses
import hashlib
import json
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import cosim, interface, make_urdf, metrics, native, scenario, ssp
from .fmu import HarnessError

SWEEP_DIR = interface.ROOT / "sweeps"
RESULTS_DIR = interface.ROOT / "results" / "sweeps"
HASH_VERSION = 1  # bump when what a run computes changes for the same inputs
DEFAULT_WORKERS = 2
DEFAULT_LAG_CHANNELS = ["thrust", "torque[1]", "torque[2]", "torque[3]"]
ENGINES = ("auto", "native", "fmpy")
METRIC = "ee_position_error_rms_m"

URDF_SCALARS = {"heli_mass_scale": 1.0, "payload_mass": 0.0, "payload_radius": 0.02}
URDF_VECTORS = {"heli_inertia_scale": 1.0, "heli_com_shift": 0.0, "arm_com_shift": 0.0, "payload_offset": 0.0}
WRENCH_FIELDS = ("scale", "t_start", "t_stop", "target", "force", "moment")
PLOT_KEYS = {"x", "y", "metric", "x_label", "y_label", "x_scale", "y_scale"}
TOP_KEYS = {"name", "description", "base", "master", "set", "variants", "grid", "montecarlo", "plot"}


class SweepError(HarnessError):
    """A sweep file or parameter that cannot be used (the message says why)."""


# ------------------------------------------------------------------------------ the file


@dataclass
class Axis:
    """One grid axis: `name` (the address of a numeric axis, the key of a choice axis), the
    labels of its values and, per value, the parameters it sets."""

    name: str
    labels: list
    sets: list[dict]
    choice: bool = False


@dataclass
class Sweep:
    name: str
    description: str
    base: str
    path: Path | None = None
    master: str = "feedthrough"
    set: dict = field(default_factory=dict)
    variants: dict[str, dict] = field(default_factory=lambda: {"default": {}})
    axes: list[Axis] = field(default_factory=list)
    mc_runs: int = 0  # 0: no Monte-Carlo
    mc_seed: int = 0
    mc_parameters: dict[str, dict] = field(default_factory=dict)
    plot: dict = field(default_factory=dict)


@dataclass
class Run:
    """One run of a sweep: its place (variant, grid labels, Monte-Carlo sample) and parameters."""

    index: int
    variant: str
    point: dict  # axis name -> label
    sample: int | None
    params: dict  # address -> value, as the file gives them (references unresolved)


def available() -> list[str]:
    return sorted(p.stem for p in SWEEP_DIR.glob("*.toml"))


def _address_ok(addr: str) -> bool:
    if addr in ("t_end", "dt", "master", "scenario", "metrics.from", "lag.time_constant", "lag.channels", "lag.where",
                "wrench.scale", "attitude.bandwidth"):
        return True
    head, _, rest = addr.partition(".")
    if head in ("plant", "controller"):
        return bool(rest)
    if head == "urdf":
        base, _, idx = rest.partition("[")
        if base in URDF_SCALARS:
            return not idx
        return base in URDF_VECTORS and (not idx or idx in ("1]", "2]", "3]"))
    if addr.startswith("wrench["):
        k, sep, fld = addr[len("wrench["):].partition("].")
        base, _, j = fld.partition("[")
        if not (sep and k.isdigit() and int(k) >= 1 and base in WRENCH_FIELDS):
            return False
        return (base in ("force", "moment") and j in ("1]", "2]", "3]")) or (not j and base not in ("force", "moment"))
    return False


def _check_params(d, where) -> dict:
    if not isinstance(d, dict):
        raise SweepError(f"{where}: expected a table of ADDRESS = value, not {d!r}")
    for addr in d:
        if not _address_ok(addr):
            raise SweepError(f"{where}: unknown parameter '{addr}' (plant.*, controller.*, t_end, dt, master, scenario, "
                             "lag.time_constant, lag.channels, lag.where, wrench.scale, wrench[k].<field>, attitude.bandwidth, "
                             f"urdf.<{'|'.join([*URDF_SCALARS, *URDF_VECTORS])}>)")
    return dict(d)


def _axis_values(spec, where) -> list:
    if isinstance(spec, list):
        if not spec:
            raise SweepError(f"{where}: an axis needs at least one value")
        return list(spec)
    if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in ("linspace", "logspace"):
        kind, args = next(iter(spec.items()))
        if not (isinstance(args, list) and len(args) == 3 and isinstance(args[2], int) and args[2] >= 1):
            raise SweepError(f"{where}: {kind} takes [start, stop, count], not {args!r}")
        xs = np.linspace(args[0], args[1], args[2]) if kind == "linspace" else np.logspace(args[0], args[1], args[2])
        return [float(f"{x:.12g}") for x in xs]  # 0.1 as 0.1, not 0.10000000000000002
    raise SweepError(f"{where}: an axis is a list of values, {{linspace = [a, b, n]}}, {{logspace = [a, b, n]}} "
                     f"or a table label -> parameters, not {spec!r}")


DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")


def _distribution(spec, where) -> dict:
    if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS):
        raise SweepError(f"{where}: a distribution is one of {{uniform|loguniform|normal|integers = [a, b]}} or "
                         f"{{choice = [values]}}, not {spec!r}")
    kind, args = next(iter(spec.items()))
    if not isinstance(args, list) or (kind != "choice" and len(args) != 2) or not args:
        raise SweepError(f"{where}: {kind} takes {'a list of values' if kind == 'choice' else '[a, b]'}, not {args!r}")
    if kind == "loguniform" and not (args[0] > 0 and args[1] > 0):
        raise SweepError(f"{where}: loguniform needs bounds > 0, not {args!r}")
    return {"kind": kind, "args": list(args)}


def parse(d: dict, name: str = "sweep", path: Path | None = None) -> Sweep:
    """A Sweep from the parsed TOML table `d` (SweepError naming what is wrong)."""
    where = path.name if path else name
    unknown = set(d) - TOP_KEYS
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(TOP_KEYS))})")
    if "base" not in d:
        raise SweepError(f"{where}: no base scenario (base = \"nominal\", or a .toml path)")
    base = str(d["base"])
    if base.endswith(".toml") and path is not None and not Path(base).is_absolute():
        base = str((path.parent / base).resolve())
    master = d.get("master", "feedthrough")
    if master not in cosim.MASTERS:
        raise SweepError(f"{where}: master '{master}' is not one of {', '.join(cosim.MASTERS)}")
    variants = {str(k): _check_params(v, f"{where} [variants.{k}]") for k, v in d.get("variants", {}).items()}
    axes = []
    for key, spec in d.get("grid", {}).items():
        w = f"{where} [grid] {key}"
        if isinstance(spec, dict) and not (len(spec) == 1 and next(iter(spec)) in ("linspace", "logspace")):
            if not spec:
                raise SweepError(f"{w}: a choice axis needs at least one label")
            axes.append(Axis(key, list(spec), [_check_params(v, f"{w}.{lab}") for lab, v in spec.items()], choice=True))
        else:
            if not _address_ok(key):
                _check_params({key: None}, f"{where} [grid]")
            vals = _axis_values(spec, w)
            axes.append(Axis(key, vals, [{key: v} for v in vals]))
    mc = d.get("montecarlo")
    runs, seed, params = 0, 0, {}
    if mc is not None:
        bad = set(mc) - {"runs", "seed", "parameters"}
        if bad:
            raise SweepError(f"{where} [montecarlo]: unknown key(s) {', '.join(sorted(bad))} (runs, seed, parameters)")
        runs, seed = mc.get("runs"), mc.get("seed")
        if not (isinstance(runs, int) and runs >= 1) or not isinstance(seed, int):
            raise SweepError(f"{where} [montecarlo]: runs (>= 1) and seed (an integer) are required, not {runs!r}, {seed!r}")
        params = {a: _distribution(s, f"{where} [montecarlo.parameters] {a}")
                  for a, s in _check_params(mc.get("parameters", {}), f"{where} [montecarlo.parameters]").items()}
        if not params:
            raise SweepError(f"{where} [montecarlo]: no parameters to sample")
    plot = dict(d.get("plot", {}))
    bad = set(plot) - PLOT_KEYS
    if bad:
        raise SweepError(f"{where} [plot]: unknown key(s) {', '.join(sorted(bad))} (known: {', '.join(sorted(PLOT_KEYS))})")
    names = {a.name for a in axes}
    for k in ("x", "y"):
        if k in plot and plot[k] not in names:
            raise SweepError(f"{where} [plot] {k} = '{plot[k]}' is not a grid axis ({', '.join(names) or 'none'})")
    return Sweep(name=str(d.get("name", name)), description=str(d.get("description", "")), base=base, path=path,
                 master=master, set=_check_params(d.get("set", {}), f"{where} [set]"), variants=variants or {"default": {}},
                 axes=axes, mc_runs=runs, mc_seed=seed, mc_parameters=params, plot=plot)


def load(name_or_path) -> Sweep:
    d, p = scenario.read_toml(name_or_path, SWEEP_DIR, "sweep", available(), SweepError)
    return parse(d, p.stem, p)


# ------------------------------------------------------------------------------ expansion


def sample(sw: Sweep, i: int) -> dict:
    """Monte-Carlo sample i: the parameters drawn from default_rng([seed, i]) in the order listed."""
    rng = np.random.default_rng([sw.mc_seed, i])
    out = {}
    for addr, dist in sw.mc_parameters.items():
        kind, a = dist["kind"], dist["args"]
        if kind == "uniform":
            v = float(rng.uniform(a[0], a[1]))
        elif kind == "loguniform":
            v = float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        elif kind == "normal":
            v = float(rng.normal(a[0], a[1]))
        elif kind == "integers":
            v = int(rng.integers(a[0], a[1], endpoint=True))
        else:
            v = a[int(rng.integers(len(a)))]
        out[addr] = v
    return out


def expand(sw: Sweep) -> list[Run]:
    """Every run: variants x grid points (the first axis slowest) x Monte-Carlo samples."""
    points = [({}, {})]
    for ax in sw.axes:
        points = [({**lab, ax.name: label}, {**s, **aset}) for lab, s in points
                  for label, aset in zip(ax.labels, ax.sets, strict=True)]
    samples = [(None, {})] if sw.mc_runs == 0 else [(i, sample(sw, i)) for i in range(sw.mc_runs)]
    runs = []
    for variant, vparams in sw.variants.items():
        for labels, pset in points:
            for i, mc in samples:
                params = {"master": sw.master, **sw.set, **vparams, **pset, **mc}
                runs.append(Run(len(runs), variant, dict(labels), i, params))
    return runs


# ------------------------------------------------------------------------------ one run's scenario


def _ref(v):
    return isinstance(v, str) and v.startswith("=")


def _index(text) -> int:
    return int(text.rstrip("]"))


def _get(sc, urdf, addr):
    """The current value of `addr` in the scenario being built (for "=ADDRESS" references)."""
    if addr in ("t_end", "dt"):
        return getattr(sc, addr)
    if addr == "lag.time_constant":
        return 0.0 if sc.lag is None else sc.lag.time_constant
    head, _, rest = addr.partition(".")
    if head in ("plant", "controller"):
        d = getattr(sc, head)
        if rest not in d:
            raise SweepError(f"reference to '{addr}', which neither the base scenario nor the sweep sets")
        return d[rest]
    if head == "urdf":
        base, _, idx = rest.partition("[")
        return urdf[base] if not idx else urdf[base][_index(idx) - 1]
    raise SweepError(f"a reference can name t_end, dt, lag.time_constant, plant.*, controller.* or urdf.*, not '{addr}'")


def _set(sc, urdf, addr, v):
    if addr in ("t_end", "dt"):
        if not (isinstance(v, int | float) and not isinstance(v, bool) and v > 0):
            raise SweepError(f"{addr} must be a number > 0, not {v!r}")
        setattr(sc, addr, float(v))
    elif addr in ("master", "scenario"):
        pass  # taken before
    elif addr == "metrics.from":
        sc.metrics.start = float(v)
    elif addr == "lag.time_constant":
        if not (isinstance(v, int | float) and v >= 0):
            raise SweepError(f"lag.time_constant must be a number >= 0 (0: no lag), not {v!r}")
        if v == 0:
            sc.lag = None
        elif sc.lag is None:
            sc.lag = scenario.Lag(float(v), list(DEFAULT_LAG_CHANNELS))
        else:
            sc.lag.time_constant = float(v)
    elif addr in ("lag.channels", "lag.where"):
        if sc.lag is None:
            raise SweepError(f"{addr}: the scenario has no [lag] (set lag.time_constant first)")
        setattr(sc.lag, addr[4:], list(v) if addr == "lag.channels" else v)
    elif addr == "wrench.scale":
        for w in sc.wrenches:
            w.force, w.moment = [v * x for x in w.force], [v * x for x in w.moment]
    elif addr.startswith("wrench["):
        k, _, fld = addr[len("wrench["):].partition("].")
        k = int(k)
        if k > len(sc.wrenches):
            raise SweepError(f"{addr}: the scenario has {len(sc.wrenches)} wrench windows")
        w = sc.wrenches[k - 1]
        base, _, j = fld.partition("[")
        if base == "scale":
            w.force, w.moment = [v * x for x in w.force], [v * x for x in w.moment]
        elif j:
            getattr(w, base)[_index(j) - 1] = float(v)
        else:
            setattr(w, base, v if base == "target" else float(v))
    elif addr == "attitude.bandwidth":
        if not (isinstance(v, int | float) and v > 0):
            raise SweepError(f"attitude.bandwidth must be a number > 0 (rad/s), not {v!r}")
        sc.controller.update({f"LambdaBar2[{k}]": 1.0 for k in (1, 2, 3)})
        sc.controller.update({"kR": float(v) ** 2, "kOmega": 2.0 * float(v)})
    else:
        head, _, rest = addr.partition(".")
        if head in ("plant", "controller"):
            getattr(sc, head)[rest] = v
        else:  # urdf
            base, _, idx = rest.partition("[")
            if base in URDF_SCALARS:
                urdf[base] = float(v)
            elif idx:
                urdf[base][_index(idx) - 1] = float(v)
            else:
                urdf[base] = [float(v)] * 3


_SCENARIOS: dict[str, scenario.Scenario] = {}


def _base(name) -> scenario.Scenario:
    if name not in _SCENARIOS:
        _SCENARIOS[name] = scenario.load(name)
    return copy.deepcopy(_SCENARIOS[name])


def build(sw: Sweep, params: dict):
    """(scenario, urdf kwargs or None, master, resolved parameters) of one run's parameters."""
    sc = _base(params.get("scenario", sw.base))
    urdf = {**URDF_SCALARS, **{k: [d] * 3 for k, d in URDF_VECTORS.items()}}
    master = params.get("master", sw.master)
    if master not in cosim.MASTERS:
        raise SweepError(f"master '{master}' is not one of {', '.join(cosim.MASTERS)}")
    order = sorted(params, key=lambda a: a != "attitude.bandwidth")  # derived first: explicit controller.* win
    for addr in order:
        if not _ref(params[addr]):
            _set(sc, urdf, addr, params[addr])
    resolved = dict(params)
    pending = {a: params[a][1:] for a in order if _ref(params[a])}
    while pending:
        ready = [a for a, target in pending.items() if target not in pending]
        if not ready:
            raise SweepError(f"circular references: {', '.join(f'{a} = ={t}' for a, t in pending.items())}")
        for addr in ready:
            resolved[addr] = _get(sc, urdf, pending.pop(addr))
            _set(sc, urdf, addr, resolved[addr])
    if not any(a.startswith("urdf.") for a in params):
        urdf = None
    return sc, urdf, master, resolved


def _canonical(x):
    if dataclasses.is_dataclass(x):
        return _canonical({f.name: getattr(x, f.name) for f in dataclasses.fields(x)})
    if isinstance(x, dict):
        return {str(k): _canonical(v) for k, v in sorted(x.items())}
    if isinstance(x, list | tuple):
        return [_canonical(v) for v in x]
    if isinstance(x, int | float) and not isinstance(x, bool):
        return repr(float(x))  # 400 and 400.0 are the same run
    if isinstance(x, Path):
        return None
    return x


def run_id(sc, urdf, master) -> str:
    """The hash of everything that determines a run (not the scenario's name, description, file)."""
    s = dataclasses.replace(sc, name="", description="", path=None)
    text = json.dumps({"v": HASH_VERSION, "scenario": _canonical(s), "urdf": _canonical(urdf), "master": master},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass
class Task:
    """What a worker needs for one run."""

    run_id: str
    scenario: scenario.Scenario
    urdf: dict | None
    master: str
    fmu_dir: str
    engine: str = "auto"


def tasks(sw: Sweep, runs: list[Run], fmu_dir, engine="auto") -> tuple[list[Task], list[dict]]:
    """(a Task per run, the resolved parameters per run); the FMU parameter names checked."""
    out, resolved = [], []
    seen_names = {"plant": set(), "controller": set()}
    for r in runs:
        try:
            sc, urdf, master, params = build(sw, r.params)
        except SweepError as e:
            raise SweepError(f"{sw.name}: run {r.index} ({r.variant}, {r.point}, sample {r.sample}): {e}") from None
        seen_names["plant"] |= set(sc.plant)
        seen_names["controller"] |= set(sc.controller)
        out.append(Task(run_id(sc, urdf, master), sc, urdf, master, str(Path(fmu_dir).resolve()), engine))
        resolved.append(params)
    variables = {c: interface.model_variables(Path(fmu_dir) / f"{m}.fmu") for c, m in
                 (("plant", interface.PLANT), ("controller", interface.CONTROLLER))}
    for c, names in seen_names.items():
        for n in sorted(names):
            v = variables[c].get(n)
            if v is None or v.causality != "parameter":
                raise SweepError(f"{sw.name}: {c}.{n} is not a parameter of {Path(fmu_dir) / (interface.COMPONENTS[c] + '.fmu')}")
    return out, resolved


# ------------------------------------------------------------------------------ on the worker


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


def run_task(task: Task, fmus: dict | None = None) -> dict:
    """One run on a worker: the perturbed URDF and the SSP written to a temporary folder, the
    co-simulation (native master or FMPy), the summary. `fmus`: the client's snapshot
    (fmu_snapshot; None: the FMUs of task.fmu_dir as they are). Simulation errors become the
    row's `error` (a deterministic failure, kept); anything else raises (the run is lost, and
    retried by a re-run)."""
    t0, c0 = time.perf_counter(), _cpu()
    server_c0 = native.shared_server_cpu_s()
    out = {"run_id": task.run_id, "worker": f"{os.uname().nodename}:{os.getpid()}", "error": None, "summary": None,
           "engine": None, "fmu_digest": None}
    tmp = native.scratch_dir("amfmu-sweep-")
    try:
        sc = copy.deepcopy(task.scenario)
        out["engine"] = engine = engine_available(task.engine)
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
                                 server=native.shared_server(), columns="summary")
            else:
                res = cosim.run(sc, fmu_dir=fmu_dir, master=task.master, ssp_path=path)
            s = summary_of(res, sc)
            s["ssp"] = None  # a temporary one
            out["summary"] = s
        except (HarnessError, ValueError) as e:
            out["error"] = f"{type(e).__name__}: {e}"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out["task_wall_s"] = time.perf_counter() - t0
    # this process, its finished children and this process's native server: the cost without contention
    out["task_cpu_s"] = _cpu() - c0 + native.shared_server_cpu_s() - server_c0
    return out


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def noop(x):
    return x


# ------------------------------------------------------------------------------ rows and parquet


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dicts joined with ".", lists of scalars as key[k] (from 1), lists of records as
    JSON text."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list | tuple):
            if all(v_ is None or isinstance(v_, bool | int | float | str) for v_ in v):
                out.update({f"{key}[{i}]": x for i, x in enumerate(v, start=1)})
            else:
                out[key] = json.dumps(v)
        else:
            out[key] = v
    return out


def _part_row(result: dict) -> dict:
    row = {k: result.get(k) for k in ("run_id", "engine", "worker", "task_wall_s", "task_cpu_s", "fmu_digest", "error")}
    s = result["summary"]
    if s is not None:
        row["checks_passed"] = all(c["passed"] for c in s["checks"]) if s["checks"] else None
        row.update(flatten(s))
    return row


def _column(values):
    import pyarrow as pa

    if all(v is None for v in values):
        return pa.array(values, type=pa.float64())
    if all(v is None or isinstance(v, bool) for v in values):
        return pa.array(values, type=pa.bool_())
    if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in values):
        ints = all(v is None or isinstance(v, int) for v in values)
        return pa.array([None if v is None else (v if ints else float(v)) for v in values],
                        type=pa.int64() if ints else pa.float64())
    return pa.array([None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values], type=pa.string())


def table(rows: list[dict]):
    """A pyarrow Table of `rows` (dicts; the union of their keys, in first-seen order, missing as null)."""
    import pyarrow as pa

    keys = list(dict.fromkeys(k for r in rows for k in r))
    return pa.table({k: _column([r.get(k) for r in rows]) for k in keys})


def _write_parquet(tbl, path: Path):
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(tbl, tmp)
    os.replace(tmp, path)  # atomic: a part is there whole or not at all


PART = ".json"  # a part's suffix; PARTS_OLD: what earlier versions wrote (read, never written)
PARTS_OLD = (".parquet",)


def _part_path(parts: Path, run_id: str) -> Path | None:
    """The part of `run_id` in `parts` (None: not finished)."""
    for suffix in (PART, *PARTS_OLD):
        p = parts / f"{run_id}{suffix}"
        if p.is_file():
            return p
    return None


def finished(parts: Path) -> set[str]:
    """The run ids with a part in `parts`."""
    return {p.stem for suffix in (PART, *PARTS_OLD) for p in parts.glob(f"*{suffix}")}


def write_part(parts: Path, result: dict) -> Path:
    """One finished run's row as a JSON object (`parts/<run_id>.json`; floats in their
    shortest round-trip form, NaN as NaN), written whole or not at all. JSON, not Parquet:
    the client writes one per result while the workers run (a Parquet file of one row costs
    ~7 ms of the client's CPU, a JSON one ~0.2 ms); merge() makes the Parquet file."""
    p = parts / f"{result['run_id']}{PART}"
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_part_row(result)))
    os.replace(tmp, p)  # atomic: a part is there whole or not at all
    return p


def read_part(path: Path) -> dict:
    """A part's row (JSON, or the Parquet of earlier versions)."""
    path = Path(path)
    if path.suffix == PART:
        return json.loads(path.read_text())
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()[0]


def _part_digest(parts: Path, run_id: str):
    p = _part_path(parts, run_id)
    try:
        return None if p is None else read_part(p).get("fmu_digest")
    except (OSError, KeyError, ValueError):
        return None


def merge(sw: Sweep, runs: list[Run], ts: list[Task], resolved: list[dict], out: Path) -> tuple[Path, int]:
    """results.parquet from the parts of the runs of this expansion (labels and parameters from
    the expansion): (path, rows)."""
    parts = out / "parts"
    rows, cache = [], {}
    for r, t, params in zip(runs, ts, resolved, strict=True):
        if t.run_id not in cache:
            p = _part_path(parts, t.run_id)
            cache[t.run_id] = None if p is None else read_part(p)
        part = cache[t.run_id]
        if part is None:
            continue
        row = {"run_id": t.run_id, "sweep": sw.name, "index": r.index, "variant": r.variant, "sample": r.sample}
        row.update({f"axis.{k}": v for k, v in r.point.items()})
        row.update({f"param.{k}": v for k, v in params.items()})
        row.update({k: v for k, v in part.items() if k != "run_id"})
        rows.append(row)
    path = out / "results.parquet"
    first = ["run_id", "sweep", "index", "variant", "sample"]
    axes = [f"axis.{a.name}" for a in sw.axes]
    params = list(dict.fromkeys(k for r in rows for k in r if k.startswith("param.")))
    rows = [{k: r.get(k) for k in first + axes + params} | r for r in rows]
    if rows:
        _write_parquet(table(rows), path)
    return path, len(rows)


def read_results(path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


# ------------------------------------------------------------------------------ the client


@dataclass
class Outcome:
    sweep: str
    runs: int  # in the expansion
    unique: int  # distinct run ids
    skipped: int  # finished before
    computed: int  # finished now
    failed: int  # lost to the infrastructure (no part; a re-run retries them)
    errors: int  # runs whose simulation raised (rows with `error`)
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

    def report(self) -> str:
        rate = self.simulated_s / self.wall_s if self.wall_s > 0 else float("nan")
        per = (self.wall_s * self.workers - self.task_wall_s) / self.computed if self.computed else float("nan")
        lines = [f"{self.sweep}: {self.runs} runs ({self.unique} distinct), {self.skipped} finished before, "
                 f"{self.computed} computed now, {self.failed} lost (re-run to retry), {self.errors} with errors"
                 + (" [interrupted]" if self.interrupted else "")]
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
    computed = failed = errors = 0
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
                    except Exception as e:  # noqa: BLE001  (lost to the cluster: no part, retried by a re-run)
                        failed += 1
                        if not quiet:
                            print(f"  a run was lost: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
                        continue
                    finally:
                        fut.release()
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
                if pending:  # what is left of an interrupted call
                    client.cancel(list(pending.values()))
    except KeyboardInterrupt:
        interrupted = True
        if not quiet:
            print(f"\n{sw.name}: interrupted; {computed} runs finished now are kept (re-run to continue)", flush=True)
    finally:
        if own and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - t0
    path, nrows = merge(sw, runs, ts, resolved, out)
    meta = {"sweep": sw.name, "description": sw.description, "file": str(sw.path) if sw.path else None,
            "runs": len(runs), "rows": nrows, "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "last": {"computed": computed, "skipped": skipped, "failed": failed, "errors": errors, "wall_s": wall,
                     "simulated_s": sim_s, "workers": n_workers, "engines": engines}}
    (out / "sweep.json").write_text(json.dumps(meta, indent=2))
    figures = []
    if plots and nrows:
        from . import sweep_plots

        figures = sweep_plots.figures(sw, read_results(path), out)
    return Outcome(sw.name, len(runs), len(unique), skipped, computed, failed, errors, wall, sim_s, task_s, loop_s, cpu_s,
                   n_workers, engines, path if nrows else None, nrows, out, figures, interrupted)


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


# ------------------------------------------------------------------------------ command line


def add_parser(sub):
    """`amfmu sweep`: registered by cli.main with the other subcommands."""
    s = sub.add_parser("sweep", help="run a parameter sweep (sweeps/<name>.toml) on dask.distributed; results/sweeps/<name>/",
                       description=__doc__.splitlines()[0])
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
            from . import sweep_plots

            for f in sweep_plots.figures(sw, read_results(path), out):
                print(f"  {f}")
        return 0
    o = run(sw, out, scheduler=args.scheduler, workers=args.workers, engine=args.engine, fmu_dir=fmu_dir, limit=args.limit,
            fresh=args.fresh, plots=not args.no_plots, rerun_stale=args.rerun_stale)
    print(o.report())
    for f in o.figures:
        print(f"  {f}")
    return 130 if o.interrupted else (1 if o.failed else 0)
