"""The co-simulation master: controller evaluated first at every communication point, then
the plant, connected by variable name; external wrenches and the actuator lag injected
between them."""
import math
import re
import time
from pathlib import Path

import numpy as np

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


def run(scenario: Scenario, fmu_dir=FMU_DIR, progress=None, t_end=None) -> Result:
    fmu_dir = Path(fmu_dir)
    t_end = scenario.t_end if t_end is None else t_end
    plant = Fmu(fmu_dir / f"{PLANT}.fmu", "plant", scenario.plant)
    ctl = None
    try:
        ctl = Fmu(fmu_dir / f"{CONTROLLER}.fmu", "controller", scenario.controller)
        state_out = plant.reals(STATE + PLANT_EXTRA)
        ctl_in = ctl.reals(STATE)
        ctl_out = ctl.reals(COMMANDS + CTL_EXTRA)
        plant_in = plant.reals(COMMANDS + WRENCH)
        # the actuator limits the controller saturates to (its limits.* parameters)
        lim = ctl.reals(["limits.thrustMin", "limits.thrustMax"] + vec("limits.torque", 3) + vec("limits.tau", 7)).get()
        limits = {"thrust": (float(lim[0]), float(lim[1])), "torque": [float(x) for x in lim[2:5]], "tau": [float(x) for x in lim[5:12]]}
        lag_idx = [COMMANDS.index(c) for c in scenario.lag.channels] if scenario.lag else []
        lag = FirstOrderLag(scenario.lag.time_constant, scenario.dt) if scenario.lag else None
        n = int(round(t_end / scenario.dt))
        data = np.full((n + 1, len(COLUMNS)), np.nan)
        ns = len(STATE)
        # where each logged signal sits in what is read from the plant and the controller
        s_names, c_names = STATE + PLANT_EXTRA, COMMANDS + CTL_EXTRA
        s_com, s_ee, s_q = span(s_names, "com.position[1]", 3), span(s_names, "ee.position[1]", 3), span(s_names, "q[1]", 7)
        c_raw, c_ee_err = span(c_names, "raw.thrust", 11), span(c_names, "err.ee.position[1]", 3)
        c_ee_ang, c_com_err = c_names.index("err.ee.angle"), span(c_names, "err.com[1]", 3)
        c_e_r, c_cond = span(c_names, "err.R[1]", 3), c_names.index("J3.cond")
        c_ee_ref, c_com_ref = span(c_names, "ref.ee.position[1]", 3), span(c_names, "ref.com.position[1]", 3)
        nc = len(COMMANDS)
        diverged, reason = False, ""
        t0 = time.perf_counter()
        k_done = 0
        for k in range(n + 1):
            t = k * scenario.dt
            s = state_out.get()
            if not np.all(np.isfinite(s)):
                diverged, reason = True, f"non-finite plant state at t = {t:.3f} s"
                break
            ctl_in.set(s[:ns])
            c = ctl_out.get()
            cmd = c[:nc].copy()
            applied = cmd.copy()
            if lag:
                applied[lag_idx] = lag(cmd[lag_idx])
            w = np.zeros(len(WRENCH))
            for d in scenario.wrenches:
                if d.t_start <= t < d.t_stop:
                    o = 0 if d.target == "base" else 6
                    w[o:o + 3] += d.force
                    w[o + 3:o + 6] += d.moment
            ee_err = c[c_ee_err]
            data[k] = np.concatenate([[t], s[s_ee], c[c_ee_ref], ee_err, [c[c_ee_ang]], s[s_com], c[c_com_ref], c[c_com_err], c[c_e_r],
                                      cmd, applied[:4], c[c_raw], [c[c_cond]], s[s_q], w[0:3], w[6:9]])
            k_done = k
            if not np.all(np.isfinite(c)) or np.linalg.norm(ee_err) > 2.0:
                diverged, reason = True, f"end-effector error {np.linalg.norm(ee_err):.3g} m at t = {t:.3f} s"
                break
            if k == n:
                break
            plant_in.set(np.concatenate([applied, w]))
            try:
                ctl.do_step(t, scenario.dt)
                plant.do_step(t, scenario.dt)
            except HarnessError as err:
                diverged, reason = True, str(err)
                break
            if progress is not None:
                progress(k + 1, n)
        wall = time.perf_counter() - t0
        return Result(scenario, data[:k_done + 1], diverged, reason, wall, plant.time_in_fmu + ctl.time_in_fmu, plant.warnings(), limits)
    finally:
        plant.close()
        if ctl is not None:
            ctl.close()
