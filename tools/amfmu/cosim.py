"""The co-simulation master: runs a scenario's SSP system (ssp.py) with FMPy, the calls
ordered as one of three kinds of master does it (MASTERS), and logs the time series.

Everything comes from the SSD (ssp.read_system): the components and their FMUs (from the
archive's resources/), their parameter bindings, the connections and the experiment (stop
time, step). The master is generic over components and connections; what it needs to know
about a component it reads from the modelDescription: a component is *feedthrough* when one of
its connected outputs depends on one of its connected inputs (ModelStructure; the controller),
else its connected outputs are its state at the communication point (the plant, the wrench
source). The harness adds only what the scenario says the SSP does not hold: the actuator lag
when `[lag] where = "harness"` (FirstOrderLag on the plant's lagged inputs), and the
reference x_ed (reference.py) against which the end-effector error is taken.

The time series logs what SOURCES says for each of its COLUMNS: outputs of a component as the
master transfers them at t (its outputs that depend on its inputs, such as the plant's
applied.*, under the inputs of the step from t), inputs of a component as set for the step
from t, the time, x_ed and the error."""

import math
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import interface, reference, ssp
from .fmu import Fmu, HarnessError
from .scenario import Scenario, with_lag

ROOT = interface.ROOT
FMU_DIR = interface.FMU_DIR
PLANT = interface.PLANT
CONTROLLER = interface.CONTROLLER
EE_DIVERGED_M = 2.0  # an end-effector error above this (m) stops the run as diverged


def vec(name, n):
    return [f"{name}[{k}]" for k in range(1, n + 1)]


# columns of the time series (CSV)
COLUMNS = (["t"] + vec("ee", 3) + vec("ee_ref", 3) + vec("ee_err", 3) + ["ee_angle_err"] + vec("com", 3) + vec("com_ref", 3)
           + vec("com_err", 3) + vec("eR", 3) + ["thrust_cmd"] + vec("torque_cmd", 3) + vec("tau_cmd", 7)
           + ["thrust_applied"] + vec("torque_applied", 3) + ["thrust_raw"] + vec("torque_raw", 3) + vec("tau_raw", 7)
           + ["j3_cond"] + vec("q", 7) + vec("base_force", 3) + vec("ee_force", 3)
           # the base pose (base.R row-major, body -> world) and the external moments: what the
           # 3D replay (replay.py) needs beyond the above
           + vec("base_p", 3) + vec("base_R", 9) + vec("base_moment", 3) + vec("ee_moment", 3))
COL = {c: i for i, c in enumerate(COLUMNS)}

INPUT = ".input"  # source "<component>.input": that component's inputs as set for the step from t
# what each column (or vector of columns, `name[k]`) holds: (source, variable), element k of a
# vector column being element k of the variable. Sources: an output of an SSD component ("plant",
# "controller": as the master transfers it at t; an output of a non-feedthrough component that
# depends on its inputs, such as the plant's applied.*, under the inputs of the step from t:
# read at once by the feedthrough master, after the step by the conforming ones, which may not
# read after a set; so a lagged applied.* is the lag at t under feedthrough, at t + h under gs
# and jacobi, and for the last row those masters step the plant once more, unrecorded); the
# inputs of a component as set for the step from t ("plant.input": the wrenches the plant got);
# the time ("t"); the harness's own reference x_ed ("x_ed", reference.py) and the plant's
# ee.position against it ("ee_err").
SOURCES = {
    "t": ("t", "t"),
    "ee": ("plant", "ee.position"),
    "ee_ref": ("x_ed", "x_ed"),
    "ee_err": ("ee_err", "ee_err"),
    "ee_angle_err": ("controller", "err.ee.angle"),
    "com": ("plant", "com.position"),
    "com_ref": ("controller", "ref.com.position"),
    "com_err": ("controller", "err.com"),
    "eR": ("controller", "err.R"),
    "thrust_cmd": ("controller", "thrust"),
    "torque_cmd": ("controller", "torque"),
    "tau_cmd": ("controller", "tau"),
    "thrust_applied": ("plant", "applied.thrust"),
    "torque_applied": ("plant", "applied.torque"),
    "thrust_raw": ("controller", "raw.thrust"),
    "torque_raw": ("controller", "raw.torque"),
    "tau_raw": ("controller", "raw.tau"),
    "j3_cond": ("controller", "J3.cond"),
    "q": ("plant", "q"),
    "base_force": ("plant" + INPUT, "base.force"),
    "ee_force": ("plant" + INPUT, "ee.force"),
    "base_p": ("plant", "base.position"),
    "base_R": ("plant", "base.R"),
    "base_moment": ("plant" + INPUT, "base.moment"),
    "ee_moment": ("plant" + INPUT, "ee.moment"),
}
# what else the master reads from a component with its outputs
EXTRA_READS = {"controller": ["sampling.lawTime"]}


# vector columns of matrix variables: column k of `name[k]` is element ((k-1) // n + 1, (k-1) % n + 1)
MATRIX_COLUMNS = {"base_R": 3}


def source(column: str) -> tuple[str, str]:
    """(source, variable name) of a CSV column (SOURCES, MATRIX_COLUMNS)."""
    base, sep, rest = column.partition("[")
    src, var = SOURCES[base]
    if base in MATRIX_COLUMNS and sep:
        n, k = MATRIX_COLUMNS[base], int(rest.rstrip("]")) - 1
        return src, f"{var}[{k // n + 1},{k % n + 1}]"
    return src, var + sep + rest


class FirstOrderLag:
    """T ẏ = u − y per channel, exact over each step for the held command; the plant gets
    the mean of y over the step (what a zero-order-hold plant input can represent). The
    harness's lag (`[lag] where = "harness"`), kept for comparison with the plant's own."""

    def __init__(self, time_constant, dt):
        self.a = math.exp(-dt / time_constant)
        self.beta = time_constant / dt * (1.0 - self.a)
        self.y = None

    def __call__(self, u):
        if self.y is None:
            self.y = np.array(u, dtype=float)  # start at the first command (trimmed actuators)
        mean = u + (self.y - u) * self.beta
        self.y = u + (self.y - u) * self.a
        return mean


def _row_time(t: float) -> float:
    """A communication point as the time series writes it (12 significant digits): k h
    without its floating-point noise."""
    return float(f"{t:.12g}")


@dataclass
class Result:
    """One co-simulation run: the time series (`data`, one row per communication point, the
    columns of COLUMNS) and what the summary reports about it."""

    scenario: Scenario
    data: np.ndarray
    diverged: bool
    reason: str  # why the run stopped early ("" when it ran to the end)
    wall_time: float  # s, the co-simulation loop
    time_in_fmus: float  # s of wall_time inside FMI calls
    plant_warnings: list[str]  # the plant's fmi2Warning log messages
    limits: dict  # the controller's limits.*: {"thrust": (min, max), "torque": [3], "tau": [7]}
    # joint ("q[k]") -> the first communication point at which the plant's jointLimit[k] was true
    joint_limits: dict[str, float] = field(default_factory=dict)
    master: str = "feedthrough"
    law_time_offset: float = 0.0  # max |sampling.lawTime - t| over the rows, s
    # how the controller read the master: {"predicting": bool, "order_coefficient": float}
    # (None values when the controller ended in an error state)
    controller_order: dict | None = None
    ssp: str | None = None  # the SSP archive run (None: a temporary one)
    lag_where: str | None = None  # who applied the scenario's [lag]: "plant", "harness" (None: no lag)

    def col(self, name):
        return self.data[:, COL[name]]

    def joint_limit_violations(self) -> list[dict]:
        """[{"joint": "q[k]", "first_time_s": t}] for every joint the plant flagged outside its
        limits (jointLimit[k]), in joint order."""
        items = sorted(self.joint_limits.items(), key=lambda kv: interface.index(kv[0]))
        return [{"joint": j, "first_time_s": t} for j, t in items]


MASTERS = ("feedthrough", "gs", "jacobi")
MASTER_HELP = {
    "feedthrough": "each component's outputs read after the inputs they depend on are set (ModelStructure: plant and "
                   "wrench source, then the controller), then every FMU steps",
    "gs": "FMI 2.0 §4.2.4-conforming Gauss-Seidel: the controller steps and is read first, then the others get its "
          "outputs, step and are read",
    "jacobi": "every FMU steps, then all connections are exchanged (libcosim, ecos, PyFMI, FMPy-SSP)",
}


class _Component:
    """One SSD component in the master: its FMU, what is read from it and set into it, and
    where its inputs come from."""

    def __init__(self, name: str, fmu: Fmu):
        self.name, self.fmu = name, fmu
        self.feedthrough = False
        self.out_names: list[str] = []  # connected outputs, then the logged and extra reads
        self.dep_names: list[str] = []  # logged outputs that depend on the inputs (non-feedthrough only)
        self.in_names: list[str] = []  # connected inputs
        self.out = self.dep = self.inp = None
        self.sources = []  # (source _Component, input indices, its output indices)
        self.linear = None  # (factor, offset) per input, when a connection into it transforms
        self.lag = None  # (FirstOrderLag, input indices): the harness's lag
        self.in_buf = np.zeros(0)
        self.deps: dict[str, set | None] = {}  # output -> the inputs it depends on (None: all)

    def inputs(self) -> np.ndarray:
        """Its input values from the sources' latest outputs (in_buf); the harness's lag, if
        any, advances one step."""
        v = self.in_buf
        for src, di, si in self.sources:
            v[di] = src.out.values[si]
        if self.linear is not None:
            f, o = self.linear
            v *= f
            v += o
        if self.lag is not None:
            lag, idx = self.lag
            v[idx] = lag(v[idx])
        return v


def _output_dependencies(fmu: Fmu) -> dict[str, set | None]:
    """output name -> the names of the inputs it depends on (None: all, the FMI 2.0 default)."""
    return {u.variable.name: None if u.dependencies is None else {d.name for d in u.dependencies} for u in fmu.md.outputs}


def _topological(comps: list[_Component]) -> list[_Component]:
    """The feedthrough components ordered so that each comes after the feedthrough components
    that feed it; HarnessError for an algebraic loop."""
    ft = [c for c in comps if c.feedthrough]
    after = {c.name: {src.name for src, _, _ in c.sources if src.feedthrough} for c in ft}
    order = []
    while after:
        ready = [c for c in ft if c.name in after and not (after[c.name] - {o.name for o in order})]
        if not ready:
            raise HarnessError(f"algebraic loop between the feedthrough components {', '.join(sorted(after))}")
        for c in ready:
            order.append(c)
            del after[c.name]
    return order


def run(scenario: Scenario, fmu_dir=FMU_DIR, progress=None, t_end=None, master="feedthrough", strict=False, lag=None,
        ssp_path=None, clock="kh") -> Result:
    """One co-simulation of `scenario`: its SSP system (`ssp_path`, or one written from the
    scenario to a temporary folder with the FMUs of `fmu_dir`), run by the master `master`
    (MASTERS); the initial exchange is done in initialization mode, as masters do. `lag`:
    who applies the scenario's [lag] ("plant", "harness"; None: as the scenario says).
    `strict`: any non-OK status stops the run (PyFMI's behaviour). `clock`: how the master
    keeps time (CLOCKS; the harness's own is "kh", the others reproduce an engine's)."""
    if master not in MASTERS:
        raise HarnessError(f"unknown master '{master}' (one of {', '.join(MASTERS)})")
    sc = with_lag(scenario, lag)
    if ssp_path is not None:
        return run_ssp(ssp_path, sc, progress=progress, t_end=t_end, master=master, strict=strict, keep=True, clock=clock)
    d = Path(tempfile.mkdtemp(prefix="amfmu-run-"))
    try:
        path = ssp.write_scenario(sc, d / f"{sc.name}.ssp", fmu_dir)
        return run_ssp(path, sc, progress=progress, t_end=t_end, master=master, strict=strict, keep=False, clock=clock)
    finally:
        shutil.rmtree(d, ignore_errors=True)


CLOCKS = {
    "kh": "communication points t0 + k h, steps h (the harness, FMPy)",
    "ns": "integer nanoseconds: t_k = k h_ns / 1e9, steps t_(k+1) - t_k (libcosim)",
    "sum": "a running sum: t_(k+1) = t_k + h, steps h (ecos)",
}


def communication_points(clock: str, t0: float, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The n + 1 communication points and the n step sizes of a fixed-step master that keeps
    time as `clock` does (CLOCKS): the masters agree on a trajectory to the last bit only when
    they agree on these."""
    if clock == "kh":
        t = t0 + np.arange(n + 1) * dt
        return t, np.full(n, dt)
    if clock == "ns":
        h_ns, t0_ns = round(dt * 1e9), round(t0 * 1e9)
        t = np.array([(t0_ns + k * h_ns) / 1e9 for k in range(n + 1)])
        return t, np.diff(t)
    if clock == "sum":
        t = np.empty(n + 1)
        t[0] = t0
        for k in range(n):
            t[k + 1] = t[k] + dt
        return t, np.full(n, dt)
    raise HarnessError(f"unknown clock '{clock}' (one of {', '.join(CLOCKS)})")


def read_run_system(path: Path, scenario: Scenario):
    """The SSD of the SSP archive `path`, checked for a run of `scenario` (a plant and a
    controller; no harness lag on a plant that lags already), and the harness's lag (None
    unless the scenario has `[lag] where = "harness"`)."""
    system = ssp.read_system(path)
    for role in ("plant", "controller"):
        if role not in system.components:
            raise HarnessError(f"{path.name}: no component '{role}' (components: {', '.join(system.components)})")
    harness_lag = scenario.lag if scenario.lag is not None and scenario.lag.where == "harness" else None
    if harness_lag is not None:
        lagged = {k: v for k, v in system.parameters.get("plant", {}).items() if k.startswith(ssp.LAG_PREFIX) and v}
        if lagged:
            raise HarnessError(f"{path.name}: the plant lags already ({lagged}): a harness lag would act twice")
    return system, harness_lag


def run_ssp(path, scenario: Scenario, progress=None, t_end=None, master="feedthrough", strict=False, keep=True,
            clock="kh") -> Result:
    """Runs the SSP archive `path` (the system of `scenario`, which gives the metric windows,
    checks and, with `[lag] where = "harness"`, the harness's lag). `keep`: the archive stays
    (Result.ssp names it)."""
    if master not in MASTERS:
        raise HarnessError(f"unknown master '{master}' (one of {', '.join(MASTERS)})")
    path = Path(path)
    system, harness_lag = read_run_system(path, scenario)
    unpacked = Path(tempfile.mkdtemp(prefix="amfmu-ssp-"))
    comps: dict[str, _Component] = {}
    try:
        with zipfile.ZipFile(path) as z:
            fmu_paths = {}
            for c, src in system.components.items():
                try:
                    fmu_paths[c] = Path(z.extract(src, unpacked))
                except KeyError:
                    raise HarnessError(f"{path.name}: component '{c}': no {src} in the archive") from None
        for c, p in fmu_paths.items():
            comps[c] = _Component(c, Fmu(p, c, system.parameters.get(c), initialize=False, strict=strict))
        return _run(system, comps, scenario, str(path) if keep else None, progress, t_end, master, harness_lag, clock)
    finally:
        for comp in comps.values():
            comp.fmu.close()
        shutil.rmtree(unpacked, ignore_errors=True)


# ------------------------------------------------------------------------------ the master's pieces
# named as tools/master/src/master.rs names them: validation and layout (`layout`), the run's
# state and its calls (`Run`: step, sample_joint_limits, read_dep, observe_dep_after,
# non_finite), one set of phases per protocol (the arms of `match master` in `run_into`), the
# loop (`run_into`)


def _validate(system, comps) -> dict[str, list]:
    """The connections checked against the modelDescriptions (a Real output into a Real input,
    one connection per input): component -> the connections into it; each component's
    connected inputs and outputs, its outputs' dependencies and whether it is feedthrough."""
    into: dict[str, list] = {c: [] for c in comps}
    for cn in system.connections:
        a, b = comps[cn.start].fmu, comps[cn.end].fmu
        va, vb = a.vars.get(cn.start_connector), b.vars.get(cn.end_connector)
        if va is None or va.causality != "output" or va.type != "Real":
            raise HarnessError(f"connection {cn.start}.{cn.start_connector}: not a Real output of {a.path.name}")
        if vb is None or vb.causality != "input" or vb.type != "Real":
            raise HarnessError(f"connection {cn.end}.{cn.end_connector}: not a Real input of {b.path.name}")
        if any(x.end_connector == cn.end_connector for x in into[cn.end]):
            raise HarnessError(f"{cn.end}.{cn.end_connector} is the end of two connections")
        into[cn.end].append(cn)
    for c in comps.values():
        c.in_names = [cn.end_connector for cn in into[c.name]]
        starts = [cn.start_connector for cn in system.connections if cn.start == c.name]
        c.out_names = list(dict.fromkeys(starts))
        deps = _output_dependencies(c.fmu)
        ins = set(c.in_names)
        c.feedthrough = bool(ins) and any(deps.get(o, None) is None or deps[o] & ins for o in c.out_names)
        c.deps = deps
    return into


def _logged(comps) -> dict[str, list[str]]:
    """What the time series logs from each component (COLUMNS, SOURCES): its outputs added to
    what is read from it (out_names, or dep_names for the outputs of a non-feedthrough
    component that depend on its inputs), with EXTRA_READS; returns the logged inputs."""
    logged_in: dict[str, list[str]] = {c: [] for c in comps}
    for src, name in map(source, COLUMNS):
        if src.endswith(INPUT):
            comp = src[:-len(INPUT)]
            if comp not in comps:
                raise HarnessError(f"the time series logs inputs of '{comp}', which the system does not have")
            logged_in[comp].append(name)
        elif src in comps:
            c = comps[src]
            if name not in c.fmu.vars or c.fmu.vars[name].causality != "output":
                raise HarnessError(f"the time series logs '{name}', which is not an output of {c.fmu.path.name}")
            d = c.deps.get(name)
            if not c.feedthrough and (d is None or d):
                if name not in c.dep_names:
                    c.dep_names.append(name)
            elif name not in c.out_names:
                c.out_names.append(name)
    for c, names in EXTRA_READS.items():
        if c in comps:
            comps[c].out_names += [n for n in names if n not in comps[c].out_names]
    return logged_in


@dataclass
class _Layout:
    """What a run knows about the system before it starts (master.rs's Layout): the groups the
    protocols go through and the row buffer with the buffer index of every column."""

    ft: list  # the feedthrough components in dependency order
    nft: list  # the others
    nft_in: list  # those of them with inputs
    dep_comps: list  # those with logged outputs that depend on their inputs
    slices: dict  # part of the row buffer -> its slice
    buf: np.ndarray  # the row buffer: every part side by side
    gather: np.ndarray  # the buffer index of every column
    dep_pos: np.ndarray  # the buffer indices of the input-dependent outputs
    dep_cols: np.ndarray  # the columns of those
    dep_gather: np.ndarray


def _layout(system, comps, into, logged_in, harness_lag, dt) -> _Layout:
    """The components' blocks, sources, transformations and the harness's lag; the groups;
    the row layout (master.rs's `layout`)."""
    plant = comps["plant"]
    for c in comps.values():
        c.out = c.fmu.reals(c.out_names)
        c.dep = c.fmu.reals(c.dep_names) if c.dep_names else None
        c.inp = c.fmu.reals(c.in_names) if c.in_names else None
        c.in_buf = np.zeros(len(c.in_names))
        by_src: dict[str, tuple[list, list]] = {}
        for i, cn in enumerate(into[c.name]):
            di, si = by_src.setdefault(cn.start, ([], []))
            di.append(i)
            si.append(comps[cn.start].out_names.index(cn.start_connector))
        c.sources = [(comps[s], np.array(di), np.array(si)) for s, (di, si) in by_src.items()]
        if any(cn.factor != 1.0 or cn.offset != 0.0 for cn in into[c.name]):
            c.linear = (np.array([cn.factor for cn in into[c.name]]), np.array([cn.offset for cn in into[c.name]]))
    if harness_lag is not None:
        idx = []
        for ch in harness_lag.channels:
            if ch not in plant.in_names or into["plant"][plant.in_names.index(ch)].start != "controller":
                fed = [cn.end_connector for cn in into["plant"] if cn.start == "controller"]
                raise HarnessError(f"lag channel '{ch}' is not a command (one of {', '.join(fed)})")
            idx.append(plant.in_names.index(ch))
        plant.lag = (FirstOrderLag(harness_lag.time_constant, dt), np.array(idx))
    ft = _topological(list(comps.values()))
    nft = [c for c in comps.values() if not c.feedthrough]
    nft_in = [c for c in nft if c.inp is not None]
    dep_comps = [c for c in nft if c.dep is not None]

    # the row layout: every part side by side in one buffer, and the buffer index of every column
    parts = {"t": ["t"], "x_ed": vec("x_ed", 3), "ee_err": vec("ee_err", 3)}
    for c in comps.values():
        parts[c.name] = c.out_names
        parts[c.name + ":dep"] = c.dep_names
        parts[c.name + INPUT] = c.in_names
    const = {}  # logged inputs that no connection feeds: their start values
    for cname, names in logged_in.items():
        c = comps[cname]
        for name in names:
            if name not in c.in_names:
                v = c.fmu.vars.get(name)
                if v is None or v.causality != "input":
                    raise HarnessError(f"the time series logs input '{name}', which {c.fmu.path.name} does not have")
                const[f"{cname}{INPUT}:{name}"] = float(v.start or 0.0)
    parts["const"] = list(const)
    slices, o = {}, 0
    for key, names in parts.items():
        slices[key], o = slice(o, o + len(names)), o + len(names)
    buf = np.zeros(o)
    buf[slices["const"]] = list(const.values())

    def position(src, name):
        if src in comps:
            c = comps[src]
            if name in c.dep_names:
                return slices[src + ":dep"].start + c.dep_names.index(name)
            return slices[src].start + c.out_names.index(name)
        if src.endswith(INPUT):
            c = comps[src[:-len(INPUT)]]
            if name in c.in_names:
                return slices[src].start + c.in_names.index(name)
            return slices["const"].start + parts["const"].index(f"{src}:{name}")
        return slices[src].start + parts[src].index(name)

    gather = np.array([position(*source(col)) for col in COLUMNS])
    dep_pos = np.concatenate([np.arange(slices[c.name + ":dep"].start, slices[c.name + ":dep"].stop) for c in dep_comps]
                             or [np.zeros(0, dtype=int)])
    dep_cols = np.flatnonzero(np.isin(gather, dep_pos))
    return _Layout(ft, nft, nft_in, dep_comps, slices, buf, gather, dep_pos, dep_cols, gather[dep_cols])


def _non_finite(group):
    """The first component of `group` with a non-finite output (a sum is NaN or inf then:
    one reduction per component; outputs are far from overflowing a sum)."""
    for c in group:
        if not math.isfinite(c.out.values.sum()):
            return c
    return None


class _Run:
    """A run's state and the calls the protocols make (master.rs's Run): the components, the
    layout, the clock, the plant's joint-limit flags."""

    def __init__(self, comps, lay: _Layout, times, steps, dt):
        self.comps, self.lay = comps, lay
        self.ft, self.nft, self.nft_in, self.dep_comps = lay.ft, lay.nft, lay.nft_in, lay.dep_comps
        self.times, self.steps, self.dt = times, steps, dt
        self.plant = comps["plant"]
        joint_flags = self.plant.fmu.array("jointLimit")
        self.limits_out = self.plant.fmu.booleans(joint_flags)
        self.joints = ["q" + name[len("jointLimit"):] for name in joint_flags]
        self.first_flag: dict[str, float] = {}
        self.last_flags = bytes(self.limits_out.values.nbytes)

    def sample_joint_limits(self, t):
        """The plant's jointLimit[k] at communication point t: the first time each is true
        (looked at only when a flag changed)."""
        try:
            flags = self.limits_out.get()
        except HarnessError:  # an instance in the error state
            return
        b = flags.tobytes()
        if b != self.last_flags:
            self.last_flags = b
            for j in np.flatnonzero(flags):
                self.first_flag.setdefault(self.joints[j], _row_time(t))

    def step(self, c, k):
        try:
            c.fmu.do_step(self.times[k], self.steps[k])
        finally:
            if c is self.plant:
                self.sample_joint_limits(self.times[k + 1])

    def read_dep(self):
        buf, slices = self.lay.buf, self.lay.slices
        for c in self.dep_comps:
            c.dep.get()
            buf[slices[c.name + ":dep"]] = c.dep.values

    def observe_dep_after(self, k):
        """The last row under a conforming master: the input-dependent outputs need a step
        under the row's inputs; one more step of those components, not recorded otherwise."""
        buf, slices = self.lay.buf, self.lay.slices
        for c in self.dep_comps:
            sl = slices[c.name + ":dep"]
            try:
                if c.inp is None or not np.all(np.isfinite(c.in_buf)):
                    raise HarnessError("non-finite inputs")
                c.inp.set(c.in_buf)
                c.fmu.do_step(self.times[k], self.dt)
                buf[sl] = c.dep.get()
            except HarnessError:
                buf[sl] = np.nan

    def initial_exchange(self, t0):
        """In initialization mode: the non-feedthrough components' outputs, then the
        feedthrough components in dependency order (inputs set, outputs read)."""
        for c in self.nft:
            c.out.get()
        for c in self.ft:
            if c.inp is not None:
                c.inp.set(c.inputs())
            c.out.get()
        for c in self.comps.values():
            c.fmu.exit_initialization()
        self.sample_joint_limits(t0)


# each protocol in three phases of the communication step from t_k (master.rs's `match master`
# arms): `outputs` (every component's outputs at t as this master transfers them; a reason
# when some are non-finite), `inputs` (the inputs for the step from t: the harness's lag
# advances here, once per step), `step` (after the row is logged: the steps and the exchange)


def _inputs(r: _Run, k):
    for c in r.nft_in:
        c.inputs()


def _feedthrough_outputs(r: _Run, k) -> str:
    for c in r.nft:
        c.out.get()
    bad = _non_finite(r.nft)
    if bad is not None:
        return f"non-finite {bad.name} outputs at t = {r.times[k]:.3f} s"
    for c in r.ft:
        if c.inp is not None:
            c.inp.set(c.inputs())
        c.out.get()
    return ""


def _feedthrough_step(r: _Run, k):
    for c in r.ft:
        r.step(c, k)
    for c in r.nft:
        r.step(c, k)


def _gs_outputs(r: _Run, k) -> str:
    # the feedthrough components' inputs hold the values since the last step (or initialization)
    for c in r.ft:
        r.step(c, k)
        c.out.get()
    return ""


def _gs_step(r: _Run, k):
    for c in r.nft_in:
        c.inp.set(c.in_buf)
    for c in r.nft:
        r.step(c, k)
    for c in r.nft:
        c.out.get()
    r.read_dep()
    for c in r.ft:
        if c.inp is not None:
            c.inp.set(c.inputs())


def _jacobi_outputs(r: _Run, k) -> str:
    return ""  # the outputs read after the last step


def _jacobi_inputs(r: _Run, k):
    _inputs(r, k)
    for c in r.ft:
        if c.inp is not None:
            c.inputs()


def _jacobi_step(r: _Run, k):
    for c in r.nft_in:
        c.inp.set(c.in_buf)
    for c in r.ft:
        if c.inp is not None:
            c.inp.set(c.in_buf)
    for c in r.ft:
        r.step(c, k)
    for c in r.nft:
        r.step(c, k)
    for c in r.nft:
        c.out.get()
    r.read_dep()
    for c in r.ft:
        c.out.get()


@dataclass(frozen=True)
class _Protocol:
    outputs: object
    inputs: object
    step: object
    conforming: bool  # FMI 2.0 §4.2.4: no output read after an input set before the step


PROTOCOLS = {
    "feedthrough": _Protocol(_feedthrough_outputs, _inputs, _feedthrough_step, conforming=False),
    "gs": _Protocol(_gs_outputs, _inputs, _gs_step, conforming=True),
    "jacobi": _Protocol(_jacobi_outputs, _jacobi_inputs, _jacobi_step, conforming=True),
}


def _loop(r: _Run, proto: _Protocol, x_ed, data, n, s_ee, c_law_time, progress):
    """The communication steps under `proto` (master.rs's loop in `run_into`), the rows into
    `data`: (diverged, reason, max |sampling.lawTime - t|, the last row written)."""
    lay, plant, ctl = r.lay, r.plant, r.comps["controller"]
    buf, slices, gather = lay.buf, lay.slices, lay.gather
    b_xed, b_err = slices["x_ed"], slices["ee_err"]
    fills = [(c, slices[c.name], slices[c.name + INPUT]) for c in r.comps.values()]
    feedthrough = not proto.conforming
    diverged, reason = False, ""
    law_time_offset = 0.0
    k_done = -1
    try:
        for k in range(n + 1):
            t = r.times[k]
            last = k == n
            reason = proto.outputs(r, k)
            if reason:
                diverged = True
                break
            proto.inputs(r, k)
            for c, sl_out, sl_in in fills:
                buf[sl_out] = c.out.values
                buf[sl_in] = c.in_buf
            ft_bad = _non_finite(r.ft) is not None
            if feedthrough and not ft_bad:
                # the inputs are the outputs read so far, all finite (the others checked above)
                for c in r.nft_in:
                    c.inp.set(c.in_buf)
                r.read_dep()
            else:
                buf[lay.dep_pos] = np.nan  # known after the step (conforming masters)
            ee_err = plant.out.values[s_ee] - x_ed[k]
            law_time_offset = max(law_time_offset, abs(ctl.out.values[c_law_time] - t))
            buf[0] = t
            buf[b_xed] = x_ed[k]
            buf[b_err] = ee_err
            np.take(buf, gather, out=data[k])
            k_done = k
            err = np.linalg.norm(ee_err)
            stop = ft_bad or err > EE_DIVERGED_M
            if stop:
                diverged, reason = True, f"end-effector error {err:.3g} m at t = {t:.3f} s"
            if stop or last:
                if proto.conforming and r.dep_comps:
                    r.observe_dep_after(k)
                    data[k, lay.dep_cols] = buf[lay.dep_gather]
                break
            proto.step(r, k)
            if proto.conforming:
                data[k, lay.dep_cols] = buf[lay.dep_gather]
                bad = _non_finite(r.nft)
                if bad is not None:
                    diverged, reason = True, f"non-finite {bad.name} outputs at t = {t + r.dt:.3f} s"
                    break
            if progress is not None:
                progress(k + 1, n)
    except HarnessError as e:
        diverged, reason = True, str(e)
    return diverged, reason, law_time_offset, k_done


def _run(system, comps, scenario, ssp_name, progress, t_end, master, harness_lag, clock="kh") -> Result:
    dt, t0 = system.step, system.start_time
    t_end = system.stop_time if t_end is None else t_end
    plant, ctl = comps["plant"], comps["controller"]
    into = _validate(system, comps)
    lay = _layout(system, comps, into, _logged(comps), harness_lag, dt)
    n = int(round((t_end - t0) / dt))
    # one point and step more than the rows: the last row of a gs master steps the controller
    times, steps = communication_points(clock, t0, dt, n + 1)
    r = _Run(comps, lay, times, steps, dt)
    # the controller's actuator limits (in initialization mode)
    lim_names = {k: ctl.fmu.array(f"limits.{k}") for k in ("torque", "tau")}
    lim = ctl.fmu.reals(["limits.thrustMin", "limits.thrustMax"] + lim_names["torque"] + lim_names["tau"]).get()
    nt = len(lim_names["torque"])
    limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:2 + nt]],
              "tau": [float(x) for x in lim[2 + nt:]]}
    data = np.full((n + 1, len(COLUMNS)), np.nan)
    # the end-effector error is the plant's ee.position against the paper's reference (28),
    # computed here independently of the controller (reference.py), with the SSD's reference.*
    ref_params = reference.parameters(ctl.fmu.path, {k: v for k, v in system.parameters.get("controller", {}).items()
                                                     if k.startswith("reference.")})
    x_ed = reference.x_ed(times[:n + 1], ref_params)
    s_ee = np.array([plant.out_names.index(x) for x in interface.array(plant.out_names, "ee.position")])
    c_law_time = ctl.out_names.index("sampling.lawTime")
    r.initial_exchange(t0)
    wall0 = time.perf_counter()
    diverged, reason, law_time_offset, k_done = _loop(r, PROTOCOLS[master], x_ed, data, n, s_ee, c_law_time, progress)
    wall = time.perf_counter() - wall0
    # how the controller read the master: predicting (Jacobi) or not, and the evidence
    try:
        order = float(ctl.fmu.reals(["sampling.orderCoefficient"]).get()[0])
        predicting = bool(ctl.fmu.booleans(["flag.predicting"]).get()[0])
    except HarnessError:  # an instance in the error state
        order, predicting = None, None
    return Result(scenario=scenario, data=data[:k_done + 1], diverged=diverged, reason=reason, wall_time=wall,
                  time_in_fmus=sum(c.fmu.time_in_fmu for c in comps.values()), plant_warnings=plant.fmu.warnings(),
                  limits=limits, joint_limits=r.first_flag, master=master, law_time_offset=law_time_offset,
                  controller_order={"predicting": predicting, "order_coefficient": order}, ssp=ssp_name,
                  lag_where=None if scenario.lag is None else scenario.lag.where)
