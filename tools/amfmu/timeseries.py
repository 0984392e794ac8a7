"""The time series of a run and what describes it: its COLUMNS and where each comes from
(SOURCES: a component's output or input, the time, the reference, the error), the Result of a
run, and how a master keeps time (CLOCKS, communication_points).
Shared by both masters (cosim.py, native.py) and the metrics; cosim re-exports every name."""

from dataclasses import dataclass, field

import numpy as np

from . import interface
from .fmu import HarnessError
from .scenario import Scenario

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
    lag_where: str | None = None  # "plant" when the scenario has a [lag] (the plant's own lag.*), else None

    def col(self, name):
        return self.data[:, COL[name]]

    def joint_limit_violations(self) -> list[dict]:
        """[{"joint": "q[k]", "first_time_s": t}] for every joint the plant flagged outside its
        limits (jointLimit[k]), in joint order."""
        items = sorted(self.joint_limits.items(), key=lambda kv: interface.index(kv[0]))
        return [{"joint": j, "first_time_s": t} for j, t in items]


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
