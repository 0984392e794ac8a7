"""Scenario files (TOML): horizon, step, external wrenches, actuator lag, plant and
controller parameters, and the pass/fail criteria of the paper's claims."""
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
        return Scenario(name=d["name"], description=d.get("description", ""), t_end=float(d["t_end"]), dt=float(d["dt"]),
                        wrenches=wrenches, lag=lag, plant=d.get("plant", {}), controller=d.get("controller", {}),
                        checks=d.get("checks", {}), report_only=bool(d.get("report_only", False)), path=p)
    except (KeyError, TypeError) as e:
        raise HarnessError(f"{p.name}: malformed scenario ({e})") from None
