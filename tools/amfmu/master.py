"""The FMPy master's protocol, piece by piece as tools/master/src/master.rs has it (the native
master runs the same calls in the same order with the same values): the components
(_Component: the reads, writes and sources of one SSD component), the connections checked
(_validate), what the series reads (_logged), the layout of a run (_layout), its state and
calls (_Run), each protocol's phases (PROTOCOLS: feedthrough, gs, jacobi), the loop (_loop)
and one run of an SSD's components (run_components, cosim.run_ssp's work)."""

import math
import time
from dataclasses import dataclass

import numpy as np

from . import interface, reference, timeseries
from .fmu import Fmu, HarnessError
from .timeseries import COLUMNS, EXTRA_READS, INPUT, Result, source, vec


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
        self.in_buf = np.zeros(0)
        self.deps: dict[str, set | None] = {}  # output -> the inputs it depends on (None: all)

    def inputs(self) -> np.ndarray:
        """Its input values from the sources' latest outputs (in_buf)."""
        v = self.in_buf
        for src, di, si in self.sources:
            v[di] = src.out.values[si]
        if self.linear is not None:
            f, o = self.linear
            v *= f
            v += o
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


def _layout(system, comps, into, logged_in) -> _Layout:
    """The components' blocks, sources and transformations; the groups;
    the row layout (master.rs's `layout`)."""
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
                self.first_flag.setdefault(self.joints[j], timeseries._row_time(t))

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


def _step_nft(r: _Run, k):
    """The non-feedthrough components step from t, then their outputs are read (with the
    input-dependent ones), as both conforming protocols do after the inputs are set."""
    for c in r.nft:
        r.step(c, k)
    for c in r.nft:
        c.out.get()
    r.read_dep()


def _gs_step(r: _Run, k):
    for c in r.nft_in:
        c.inp.set(c.in_buf)
    _step_nft(r, k)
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
    _step_nft(r, k)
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
            stop = ft_bad or err > timeseries.EE_DIVERGED_M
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


def run_components(system, comps, scenario, ssp_name, progress, t_end, master, clock="kh") -> Result:
    """One run of the SSD `system` whose components (_Component) are instantiated in `comps`
    (in initialization mode): the layout, the initial exchange, the loop under `master`, the Result."""
    dt, t0 = system.step, system.start_time
    t_end = system.stop_time if t_end is None else t_end
    plant, ctl = comps["plant"], comps["controller"]
    into = _validate(system, comps)
    lay = _layout(system, comps, into, _logged(comps))
    n = int(round((t_end - t0) / dt))
    # one point and step more than the rows: the last row of a gs master steps the controller
    times, steps = timeseries.communication_points(clock, t0, dt, n + 1)
    r = _Run(comps, lay, times, steps, dt)
    # the controller's actuator limits (in initialization mode)
    lim_names = {k: ctl.fmu.array(f"limits.{k}") for k in ("torque", "tau")}
    lim = ctl.fmu.reals(["limits.thrustMin", "limits.thrustMax"] + lim_names["torque"] + lim_names["tau"]).get()
    nt = len(lim_names["torque"])
    limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:2 + nt]],
              "tau": [float(x) for x in lim[2 + nt:]]}
    data = np.full((n + 1, len(COLUMNS)), np.nan)
    # the end-effector error is the plant's ee.position against the reference, computed here
    # independently of the controller (reference.py): the paper's (28) with the SSD's
    # reference.*, or the trajectory component's run alone
    try:
        kind, ref_params = reference.source(system, lambda role: comps[role].fmu.md)
    except KeyError as e:
        raise HarnessError(str(e).strip('"')) from None
    traj_fmu = comps["trajectory"].fmu.path if "trajectory" in comps else None
    x_ed = reference.for_source(kind, ref_params, times[:n + 1], traj_fmu)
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
                  lag_where=None if scenario.lag is None else "plant")
