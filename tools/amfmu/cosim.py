"""The co-simulation master: the controller and the plant connected by variable name, the
calls ordered as one of three kinds of master does it (MASTERS), external wrenches and the
actuator lag injected between them.

The connection comes from the two modelDescriptions (interface.connections): the plant's
outputs that are controller inputs (the state) and the controller's outputs that are plant
inputs (the commands); the plant's other Real inputs are the external wrenches. The time
series logs what SOURCES says for each of its COLUMNS."""

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import interface, reference
from .fmu import Fmu, HarnessError
from .scenario import Scenario

ROOT = interface.ROOT
FMU_DIR = interface.FMU_DIR
PLANT = interface.PLANT
CONTROLLER = interface.CONTROLLER


def vec(name, n):
    return [f"{name}[{k}]" for k in range(1, n + 1)]


# columns of the time series (CSV)
COLUMNS = (["t"] + vec("ee", 3) + vec("ee_ref", 3) + vec("ee_err", 3) + ["ee_angle_err"] + vec("com", 3) + vec("com_ref", 3)
           + vec("com_err", 3) + vec("eR", 3) + ["thrust_cmd"] + vec("torque_cmd", 3) + vec("tau_cmd", 7)
           + ["thrust_applied"] + vec("torque_applied", 3) + ["thrust_raw"] + vec("torque_raw", 3) + vec("tau_raw", 7)
           + ["j3_cond"] + vec("q", 7) + vec("base_force", 3) + vec("ee_force", 3))
COL = {c: i for i, c in enumerate(COLUMNS)}

# what each column (or vector of columns, `name[k]`) holds: (source, variable), element k of a
# vector column being element k of the variable. Sources: a variable of the plant or of the
# controller; the commands as the controller sent them ("cmd") and as the plant got them after
# the lag ("applied"); the wrench inputs of the plant ("wrench"); the time ("t"); the
# harness's own reference x_ed ("x_ed", reference.py) and the plant's ee.position against it
# ("ee_err").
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
    "thrust_cmd": ("cmd", "thrust"),
    "torque_cmd": ("cmd", "torque"),
    "tau_cmd": ("cmd", "tau"),
    "thrust_applied": ("applied", "thrust"),
    "torque_applied": ("applied", "torque"),
    "thrust_raw": ("controller", "raw.thrust"),
    "torque_raw": ("controller", "raw.torque"),
    "tau_raw": ("controller", "raw.tau"),
    "j3_cond": ("controller", "J3.cond"),
    "q": ("plant", "q"),
    "base_force": ("wrench", "base.force"),
    "ee_force": ("wrench", "ee.force"),
}


def source(column: str) -> tuple[str, str]:
    """(source, variable name) of a CSV column (SOURCES)."""
    base, sep, rest = column.partition("[")
    src, var = SOURCES[base]
    return src, var + sep + rest


def _layout(parts: dict[str, list[str]]) -> tuple[np.ndarray, dict[str, slice], np.ndarray]:
    """How one row of the time series is put together: the values of every source side by side
    in one buffer (`parts`: source -> the names of its values, in their order), the slice of
    each source in it, and the buffer index of every column of COLUMNS (SOURCES)."""
    slices, o = {}, 0
    for k, names in parts.items():
        slices[k], o = slice(o, o + len(names)), o + len(names)
    try:
        gather = np.array([slices[src].start + parts[src].index(name) for src, name in map(source, COLUMNS)])
    except ValueError as e:
        raise HarnessError(f"a column of the time series has no source: {e}") from None
    return np.zeros(o), slices, gather


class FirstOrderLag:
    """T ẏ = u − y per channel, exact over each step for the held command; the plant gets
    the mean of y over the step (what a zero-order-hold plant input can represent)."""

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

    def col(self, name):
        return self.data[:, COL[name]]

    def joint_limit_violations(self) -> list[dict]:
        """[{"joint": "q[k]", "first_time_s": t}] for every joint the plant flagged outside its
        limits (jointLimit[k]), in joint order."""
        items = sorted(self.joint_limits.items(), key=lambda kv: interface.index(kv[0]))
        return [{"joint": j, "first_time_s": t} for j, t in items]


MASTERS = ("feedthrough", "gs", "jacobi")
MASTER_HELP = {
    "feedthrough": "set the controller's inputs and read its outputs at once, then step both (ModelStructure order)",
    "gs": "FMI 2.0 §4.2.4-conforming Gauss-Seidel, controller first: step it, read it, set and step the plant, read it",
    "jacobi": "every FMU steps, then values are exchanged (libcosim, ecos, PyFMI, FMPy-SSP)",
}


def run(scenario: Scenario, fmu_dir=FMU_DIR, progress=None, t_end=None, master="feedthrough", strict=False) -> Result:
    """One co-simulation of `scenario`. `master` orders the calls (MASTERS); the initial
    exchange is done in initialization mode, as masters do. `strict`: any non-OK status
    stops the run (PyFMI's behaviour)."""
    if master not in MASTERS:
        raise HarnessError(f"unknown master '{master}' (one of {', '.join(MASTERS)})")
    fmu_dir = Path(fmu_dir)
    t_end = scenario.t_end if t_end is None else t_end
    dt = scenario.dt
    plant = Fmu(fmu_dir / f"{PLANT}.fmu", "plant", scenario.plant, initialize=False, strict=strict)
    ctl = None
    try:
        ctl = Fmu(fmu_dir / f"{CONTROLLER}.fmu", "controller", scenario.controller, initialize=False, strict=strict)
        conns = interface.connections(plant.vars, ctl.vars)
        state, commands = interface.connected(conns, "plant"), interface.connected(conns, "controller")
        if not state or not commands:
            raise HarnessError(f"{PLANT}.fmu and {CONTROLLER}.fmu share no outputs and inputs by name")
        # the plant's other Real inputs: the external wrenches
        wrench_in = [n for n, v in plant.vars.items() if v.causality == "input" and v.type == "Real" and n not in commands]
        # what is read from each FMU: the connection first, then what the time series logs
        logged = [source(c) for c in COLUMNS]
        s_names = state + [n for src, n in logged if src == "plant" and n not in state]
        c_names = commands + [n for src, n in logged if src == "controller" and n not in commands]
        c_law_time = len(c_names)
        state_out = plant.reals(s_names)
        ctl_in = ctl.reals(state)
        ctl_out = ctl.reals(c_names + ["sampling.lawTime"])
        plant_in = plant.reals(commands + wrench_in)
        joint_flags = plant.array("jointLimit")
        limits_out = plant.booleans(joint_flags)
        joints = ["q" + name[len("jointLimit"):] for name in joint_flags]
        # the actuator limits the controller saturates to (its limits.* parameters)
        lim_names = {k: ctl.array(f"limits.{k}") for k in ("torque", "tau")}
        lim = ctl.reals(["limits.thrustMin", "limits.thrustMax"] + lim_names["torque"] + lim_names["tau"]).get()
        nt = len(lim_names["torque"])
        limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:2 + nt]],
                  "tau": [float(x) for x in lim[2 + nt:]]}
        lag_idx = []
        if scenario.lag:
            for ch in scenario.lag.channels:
                if ch not in commands:
                    raise HarnessError(f"lag channel '{ch}' is not a command (one of {', '.join(commands)})")
                lag_idx.append(commands.index(ch))
        lag = FirstOrderLag(scenario.lag.time_constant, dt) if scenario.lag else None
        # each wrench of the scenario as (force indices, moment indices) into the wrench inputs
        w_pos = {n: i for i, n in enumerate(wrench_in)}
        try:
            wrenches = [(d, [w_pos[n] for n in interface.array(wrench_in, f"{d.target}.force")],
                         [w_pos[n] for n in interface.array(wrench_in, f"{d.target}.moment")]) for d in scenario.wrenches]
        except KeyError as e:
            raise HarnessError(f"{PLANT}.fmu: {e.args[0]} among its wrench inputs") from None
        n = int(round(t_end / dt))
        data = np.full((n + 1, len(COLUMNS)), np.nan)
        # the end-effector error is the plant's ee.position against the paper's reference
        # (28), computed here independently of the controller (reference.py)
        ref_params = reference.parameters(ctl.path, {k: v for k, v in scenario.controller.items() if k.startswith("reference.")})
        x_ed = reference.x_ed(np.arange(n + 1) * dt, ref_params)
        ns, nc = len(state), len(commands)
        s_ee = [s_names.index(n) for n in interface.array(s_names, "ee.position")]
        buf, sl, gather = _layout({"t": ["t"], "plant": s_names, "controller": c_names + ["sampling.lawTime"],
                                   "x_ed": vec("x_ed", len(s_ee)), "ee_err": vec("ee_err", len(s_ee)), "cmd": commands,
                                   "applied": commands, "wrench": wrench_in})
        b_plant, b_ctl, b_xed, b_err = sl["plant"], sl["controller"], sl["x_ed"], sl["ee_err"]
        b_cmd, b_app, b_w = sl["cmd"], sl["applied"], sl["wrench"]
        first_flag: dict[str, float] = {}
        last_flags = bytes(limits_out.values.nbytes)

        def sample_joint_limits(t):
            """The plant's jointLimit[k] at communication point t: the first time each is true
            (looked at only when a flag changed)."""
            nonlocal last_flags
            try:
                flags = limits_out.get()
            except HarnessError:  # an instance in the error state
                return
            b = flags.tobytes()
            if b != last_flags:
                last_flags = b
                for j in np.flatnonzero(flags):
                    first_flag.setdefault(joints[j], _row_time(t))

        def step_plant(k):
            try:
                plant.do_step(k * dt, dt)
            finally:
                sample_joint_limits((k + 1) * dt)

        # initial exchange in initialization mode: plant state -> controller -> commands (each
        # block reads into a buffer of its own, which only its next get overwrites)
        s = state_out.get()
        ctl_in.set(s[:ns])
        c = ctl_out.get()
        plant.exit_initialization()
        ctl.exit_initialization()
        sample_joint_limits(0.0)
        diverged, reason = False, ""
        law_time_offset = 0.0
        t0 = time.perf_counter()
        k_done = 0

        def wrench(t):
            w = np.zeros(len(wrench_in))
            for d, fi, mi in wrenches:
                if d.t_start <= t < d.t_stop:
                    w[fi] += d.force
                    w[mi] += d.moment
            return w

        try:
            for k in range(n + 1):
                t = k * dt
                last = k == n
                # the plant's state at t (s) and the controller's outputs for [t, t + h] (c)
                if master == "feedthrough":
                    s = state_out.get()
                    if not np.all(np.isfinite(s)):
                        diverged, reason = True, f"non-finite plant state at t = {t:.3f} s"
                        break
                    ctl_in.set(s[:ns])
                    c = ctl_out.get()
                elif master == "gs":
                    # the controller's inputs hold s since the last step (or initialization)
                    ctl.do_step(t, dt)
                    c = ctl_out.get()
                # jacobi: s and c were both read after the last step (or in initialization)
                cmd = c[:nc].copy()
                applied = cmd.copy()
                if lag:
                    applied[lag_idx] = lag(cmd[lag_idx])
                w = wrench(t)
                ee_err = s[s_ee] - x_ed[k]
                law_time_offset = max(law_time_offset, abs(c[c_law_time] - t))
                buf[0] = t
                buf[b_plant] = s
                buf[b_ctl] = c
                buf[b_xed] = x_ed[k]
                buf[b_err] = ee_err
                buf[b_cmd] = cmd
                buf[b_app] = applied
                buf[b_w] = w
                np.take(buf, gather, out=data[k])
                k_done = k
                if not np.all(np.isfinite(c)) or np.linalg.norm(ee_err) > 2.0:
                    diverged, reason = True, f"end-effector error {np.linalg.norm(ee_err):.3g} m at t = {t:.3f} s"
                    break
                if last:
                    break
                plant_in.set(np.concatenate([applied, w]))
                if master == "feedthrough":
                    ctl.do_step(t, dt)
                    step_plant(k)
                elif master == "gs":
                    step_plant(k)
                    s = state_out.get()
                    ctl_in.set(s[:ns])
                else:
                    ctl_in.set(s[:ns])
                    ctl.do_step(t, dt)
                    step_plant(k)
                    s = state_out.get()
                    c = ctl_out.get()
                if master != "feedthrough" and not np.all(np.isfinite(s)):
                    diverged, reason = True, f"non-finite plant state at t = {t + dt:.3f} s"
                    break
                if progress is not None:
                    progress(k + 1, n)
        except HarnessError as err:
            diverged, reason = True, str(err)
        wall = time.perf_counter() - t0
        # how the controller read the master: predicting (Jacobi) or not, and the evidence
        try:
            order = float(ctl.reals(["sampling.orderCoefficient"]).get()[0])
            predicting = bool(ctl.booleans(["flag.predicting"]).get()[0])
        except HarnessError:  # an instance in the error state
            order, predicting = None, None
        return Result(scenario=scenario, data=data[:k_done + 1], diverged=diverged, reason=reason, wall_time=wall,
                      time_in_fmus=plant.time_in_fmu + ctl.time_in_fmu, plant_warnings=plant.warnings(), limits=limits,
                      joint_limits=first_flag, master=master, law_time_offset=law_time_offset,
                      controller_order={"predicting": predicting, "order_coefficient": order})
    finally:
        plant.close()
        if ctl is not None:
            ctl.close()
