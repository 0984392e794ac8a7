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


class FirstOrderLag:
    """T ẏ = u − y per channel, exact over each step for the held command; the plant gets
    the mean of y over the step (what a zero-order-hold plant input can represent)."""

    def __init__(self, time_constant, dt, n):
        self.a = math.exp(-dt / time_constant)
        self.beta = time_constant / dt * (1.0 - self.a)
        self.y = None
        self.n = n

    def __call__(self, u):
        if self.y is None:
            self.y = np.array(u, dtype=float)  # start at the first command (trimmed actuators)
        mean = u + (self.y - u) * self.beta
        self.y = u + (self.y - u) * self.a
        return mean


class Result:
    def __init__(self, scenario, data, diverged, reason, wall, time_in_fmus, plant_warnings):
        self.scenario = scenario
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
        lag_idx = [COMMANDS.index(c) for c in scenario.lag.channels] if scenario.lag else []
        lag = FirstOrderLag(scenario.lag.time_constant, scenario.dt, len(lag_idx)) if scenario.lag else None
        n = int(round(t_end / scenario.dt))
        data = np.full((n + 1, len(COLUMNS)), np.nan)
        ns = len(STATE)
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
            cmd = c[:11].copy()
            applied = cmd.copy()
            if lag:
                applied[lag_idx] = lag(cmd[lag_idx])
            w = np.zeros(12)
            for d in scenario.wrenches:
                if d.t_start <= t < d.t_stop:
                    o = 0 if d.target == "base" else 6
                    w[o:o + 3] += d.force
                    w[o + 3:o + 6] += d.moment
            row = data[k]
            com, ee = s[ns:ns + 3], s[ns + 3:ns + 6]
            e = 11
            raw, ee_err, ee_ang, com_err, e_r, cond = c[e:e + 11], c[e + 11:e + 14], c[e + 14], c[e + 15:e + 18], c[e + 18:e + 21], c[e + 21]
            ee_ref, com_ref = c[e + 22:e + 25], c[e + 25:e + 28]
            row[:] = np.concatenate([[t], ee, ee_ref, ee_err, [ee_ang], com, com_ref, com_err, e_r, cmd, applied[:4], raw, [cond],
                                     s[18:25], w[0:3], w[6:9]])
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
        return Result(scenario, data[:k_done + 1], diverged, reason, wall, plant.time_in_fmu + ctl.time_in_fmu, plant.warnings())
    finally:
        plant.close()
        if ctl is not None:
            ctl.close()
