"""The co-simulation master: the controller and the plant connected by variable name, the
calls ordered as one of three kinds of master does it (MASTERS), external wrenches and the
actuator lag injected between them."""
import math
import re
import time
from pathlib import Path

import numpy as np

from . import reference
from .fmu import Fmu, HarnessError
from .scenario import Scenario

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"
PLANT = "AerialManipulatorPlant"
CONTROLLER = "AerialManipulatorController"


def vec(name, n):
    return [f"{name}[{k}]" for k in range(1, n + 1)]


R = [f"base.R[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
# the connection: plant outputs -> controller inputs (same names)
STATE = vec("base.position", 3) + R + vec("base.velocity", 3) + vec("base.omega", 3) + vec("q", 7) + vec("qd", 7)
COMMANDS = ["thrust"] + vec("torque", 3) + vec("tau", 7)
WRENCH = vec("base.force", 3) + vec("base.moment", 3) + vec("ee.force", 3) + vec("ee.moment", 3)
PLANT_EXTRA = vec("com.position", 3) + vec("ee.position", 3)
CTL_EXTRA = (["raw.thrust"] + vec("raw.torque", 3) + vec("raw.tau", 7) + vec("err.ee.position", 3) + ["err.ee.angle"]
             + vec("err.com", 3) + vec("err.R", 3) + ["J3.cond"] + vec("ref.ee.position", 3) + vec("ref.com.position", 3))

# columns of the time series (CSV)
COLUMNS = (["t"] + vec("ee", 3) + vec("ee_ref", 3) + vec("ee_err", 3) + ["ee_angle_err"] + vec("com", 3) + vec("com_ref", 3)
           + vec("com_err", 3) + vec("eR", 3) + ["thrust_cmd"] + vec("torque_cmd", 3) + vec("tau_cmd", 7)
           + ["thrust_applied"] + vec("torque_applied", 3) + ["thrust_raw"] + vec("torque_raw", 3) + vec("tau_raw", 7)
           + ["j3_cond"] + vec("q", 7) + vec("base_force", 3) + vec("ee_force", 3))
COL = {c: i for i, c in enumerate(COLUMNS)}


def span(names, first, n=1):
    """The slice of `n` consecutive entries of `names` starting at `first`."""
    i = names.index(first)
    return slice(i, i + n)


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


class Result:
    def __init__(self, scenario, data, diverged, reason, wall, time_in_fmus, plant_warnings, limits):
        self.scenario = scenario
        self.limits = limits
        self.data = data
        self.diverged = diverged
        self.reason = reason
        self.wall_time = wall
        self.time_in_fmus = time_in_fmus
        self.plant_warnings = plant_warnings

    def col(self, name):
        return self.data[:, COL[name]]

    def joint_limit_violations(self):
        """(joint, first time) from the plant's warnings (one per violation episode)."""
        first = {}
        for m in self.plant_warnings:
            g = re.search(r"\(q\[(\d)\]\).*at t = ([0-9.]+) s", m)
            if g:
                first.setdefault(int(g.group(1)), float(g.group(2)))
        return [{"joint": f"q[{j}]", "first_time_s": t} for j, t in sorted(first.items())]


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
    plant = Fmu(fmu_dir / f"{PLANT}.fmu", "plant", scenario.plant, initialize=False, strict=strict)
    ctl = None
    try:
        ctl = Fmu(fmu_dir / f"{CONTROLLER}.fmu", "controller", scenario.controller, initialize=False, strict=strict)
        state_out = plant.reals(STATE + PLANT_EXTRA)
        ctl_in = ctl.reals(STATE)
        ctl_out = ctl.reals(COMMANDS + CTL_EXTRA + ["sampling.lawTime"])
        plant_in = plant.reals(COMMANDS + WRENCH)
        # the actuator limits the controller saturates to (its limits.* parameters)
        lim = ctl.reals(["limits.thrustMin", "limits.thrustMax"] + vec("limits.torque", 3) + vec("limits.tau", 7)).get()
        limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:5]], "tau": [float(x) for x in lim[5:12]]}
        lag_idx = [COMMANDS.index(c) for c in scenario.lag.channels] if scenario.lag else []
        lag = FirstOrderLag(scenario.lag.time_constant, scenario.dt) if scenario.lag else None
        n = int(round(t_end / scenario.dt))
        data = np.full((n + 1, len(COLUMNS)), np.nan)
        # the end-effector error is the plant's ee.position against the paper's reference
        # (28), computed here independently of the controller (reference.py)
        ref_params = reference.parameters(ctl.path, {k: v for k, v in scenario.controller.items() if k.startswith("reference.")})
        x_ed = reference.x_ed(np.arange(n + 1) * scenario.dt, ref_params)
        ns = len(STATE)
        # where each logged signal sits in what is read from the plant and the controller
        s_names, c_names = STATE + PLANT_EXTRA, COMMANDS + CTL_EXTRA
        s_com, s_ee, s_q = span(s_names, "com.position[1]", 3), span(s_names, "ee.position[1]", 3), span(s_names, "q[1]", 7)
        c_raw = span(c_names, "raw.thrust", 11)
        c_ee_ang, c_com_err = c_names.index("err.ee.angle"), span(c_names, "err.com[1]", 3)
        c_e_r, c_cond = span(c_names, "err.R[1]", 3), c_names.index("J3.cond")
        c_com_ref = span(c_names, "ref.com.position[1]", 3)
        c_law_time = len(c_names)
        nc = len(COMMANDS)
        # initial exchange in initialization mode: plant state -> controller -> commands (each
        # block reads into a buffer of its own, which only its next get overwrites)
        s = state_out.get()
        ctl_in.set(s[:ns])
        c = ctl_out.get()
        plant.exit_initialization()
        ctl.exit_initialization()
        diverged, reason = False, ""
        law_time_offset = 0.0
        t0 = time.perf_counter()
        k_done = 0

        def wrench(t):
            w = np.zeros(len(WRENCH))
            for d in scenario.wrenches:
                if d.t_start <= t < d.t_stop:
                    o = 0 if d.target == "base" else 6
                    w[o:o + 3] += d.force
                    w[o + 3:o + 6] += d.moment
            return w

        try:
            for k in range(n + 1):
                t = k * scenario.dt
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
                    ctl.do_step(t, scenario.dt)
                    c = ctl_out.get()
                # jacobi: s and c were both read after the last step (or in initialization)
                cmd = c[:nc].copy()
                applied = cmd.copy()
                if lag:
                    applied[lag_idx] = lag(cmd[lag_idx])
                w = wrench(t)
                ee = s[s_ee]
                ee_err = ee - x_ed[k]
                law_time_offset = max(law_time_offset, abs(c[c_law_time] - t))
                data[k] = np.concatenate([[t], ee, x_ed[k], ee_err, [c[c_ee_ang]], s[s_com], c[c_com_ref], c[c_com_err], c[c_e_r],
                                          cmd, applied[:4], c[c_raw], [c[c_cond]], s[s_q], w[0:3], w[6:9]])
                k_done = k
                if not np.all(np.isfinite(c)) or np.linalg.norm(ee_err) > 2.0:
                    diverged, reason = True, f"end-effector error {np.linalg.norm(ee_err):.3g} m at t = {t:.3f} s"
                    break
                if last:
                    break
                plant_in.set(np.concatenate([applied, w]))
                if master == "feedthrough":
                    ctl.do_step(t, scenario.dt)
                    plant.do_step(t, scenario.dt)
                elif master == "gs":
                    plant.do_step(t, scenario.dt)
                    s = state_out.get()
                    ctl_in.set(s[:ns])
                else:
                    ctl_in.set(s[:ns])
                    ctl.do_step(t, scenario.dt)
                    plant.do_step(t, scenario.dt)
                    s = state_out.get()
                    c = ctl_out.get()
                if master != "feedthrough" and not np.all(np.isfinite(s)):
                    diverged, reason = True, f"non-finite plant state at t = {t + scenario.dt:.3f} s"
                    break
                if progress is not None:
                    progress(k + 1, n)
        except HarnessError as err:
            diverged, reason = True, str(err)
        wall = time.perf_counter() - t0
        # how the controller read the master: predicting (Jacobi) or not, and the evidence
        try:
            order = float(ctl.reals(["sampling.orderCoefficient"]).get()[0])
            predicting = bool(ctl.slave.getBoolean([ctl.vr("flag.predicting")])[0])
        except Exception:  # an instance in the error state
            order, predicting = None, None
        res = Result(scenario, data[:k_done + 1], diverged, reason, wall, plant.time_in_fmu + ctl.time_in_fmu, plant.warnings(), limits)
        res.master = master
        res.law_time_offset = law_time_offset
        res.controller_order = {"predicting": predicting, "order_coefficient": order}
        return res
    finally:
        plant.close()
        if ctl is not None:
            ctl.close()
