"""Scenario files (TOML): horizon, step, external wrenches, actuator lag, plant and
controller parameters, the time windows of the metrics and the pass/fail criteria of the
paper's claims."""

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .fmu import HarnessError

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


@dataclass
class Wrench:
    target: str  # "base" or "ee"
    t_start: float
    t_stop: float
    force: list
    moment: list


@dataclass
class Lag:
    time_constant: float
    channels: list


Window = tuple[float, float]


@dataclass
class Metrics:
    """The time windows of the summary's metrics (the scenario's `[metrics]` table), s.

    - `from` (`start`, default 2.0, after the start-up transient): the EE position error
      (max, RMS) and orientation error are taken over [from, t_end] outside every `exclude`
      window; the CoM and attitude errors over [from, t_end];
    - `exclude` (default none): the disturbance windows, closed intervals [a, b], left out of
      those errors and of `saturated_fraction_after_1s_outside_windows`;
    - `peak_heli_push`, `peak_ee_wrench` (default none: the metric is null): the windows of
      `ee_position_peak_heli_push_m` and `ee_position_peak_ee_wrench_m`.
    """

    start: float = 2.0
    exclude: list[Window] = field(default_factory=list)
    peak_heli_push: Window | None = None
    peak_ee_wrench: Window | None = None

    @classmethod
    def from_table(cls, d: dict, where: str = "[metrics]") -> "Metrics":
        unknown = set(d) - {"from", "exclude", "peak_heli_push", "peak_ee_wrench"}
        if unknown:
            raise HarnessError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} "
                               "(known: from, exclude, peak_heli_push, peak_ee_wrench)")

        def number(x):
            return isinstance(x, int | float) and not isinstance(x, bool)

        def window(w, key):
            if not (isinstance(w, list | tuple) and len(w) == 2 and all(map(number, w)) and w[0] <= w[1]):
                raise HarnessError(f"{where}: {key} must be a window [start, stop] (s, start <= stop), not {w!r}")
            return float(w[0]), float(w[1])

        start = d.get("from", cls.start)
        if not number(start):
            raise HarnessError(f"{where}: from must be a number (s), not {start!r}")
        exclude = d.get("exclude", [])
        if not isinstance(exclude, list):
            raise HarnessError(f"{where}: exclude must be a list of windows [start, stop], not {exclude!r}")
        peaks = {k: window(d[k], k) if k in d else None for k in ("peak_heli_push", "peak_ee_wrench")}
        return cls(start=float(start), exclude=[window(w, "exclude") for w in exclude], **peaks)


@dataclass
class Scenario:
    name: str
    description: str
    t_end: float
    dt: float
    wrenches: list = field(default_factory=list)
    lag: Lag | None = None
    plant: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    metrics: Metrics = field(default_factory=Metrics)
    report_only: bool = False
    path: Path | None = None


# the paper's cases first, then the robustified one, then anything else alphabetically
ORDER = ["nominal", "disturbances", "disturbed", "disturbed-robust"]


def available():
    names = {p.stem for p in SCENARIO_DIR.glob("*.toml")}
    return [n for n in ORDER if n in names] + sorted(names - set(ORDER))


def load(name_or_path) -> Scenario:
    p = Path(name_or_path)
    if not p.suffix:
        p = SCENARIO_DIR / f"{name_or_path}.toml"
    if not p.is_file():
        raise HarnessError(f"unknown scenario '{name_or_path}' (available: {', '.join(available())}, or a path to a .toml file)")
    d = tomllib.loads(p.read_text())
    try:
        wrenches = [Wrench(**w) for w in d.get("wrench", [])]
        for w in wrenches:
            if w.target not in ("base", "ee"):
                raise HarnessError(f"{p.name}: wrench target must be 'base' or 'ee', not '{w.target}'")
        lag = Lag(**d["lag"]) if "lag" in d else None
        metrics = Metrics.from_table(d.get("metrics", {}), f"{p.name} [metrics]")
        return Scenario(name=d["name"], description=d.get("description", ""), t_end=float(d["t_end"]), dt=float(d["dt"]),
                        wrenches=wrenches, lag=lag, plant=d.get("plant", {}), controller=d.get("controller", {}),
                        checks=d.get("checks", {}), metrics=metrics, report_only=bool(d.get("report_only", False)), path=p)
    except (KeyError, TypeError) as e:
        raise HarnessError(f"{p.name}: malformed scenario ({e})") from None
