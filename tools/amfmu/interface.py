"""The interface of the two FMUs, read from their modelDescriptions, never written out here.

The plant's outputs and the controller's inputs carry the same names (the measured state), and
the controller's outputs the plant's input names (the commands): `connections` derives the
closed loop from that, for the co-simulation master (cosim.py) and the SSP writer (ssp.py)
alike. `array` gives the elements of a structured variable (`q[1]`..`q[7]`, `base.R[1,1]`..)
by its base name, so that callers name vectors, not their elements."""

import re
from collections.abc import Iterable, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"
PLANT = "AerialManipulatorPlant"
CONTROLLER = "AerialManipulatorController"
COMPONENTS = {"plant": PLANT, "controller": CONTROLLER}

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+(?:,\d+)*)\]$")


def model_variables(fmu_path) -> dict:
    """name -> fmpy ScalarVariable of an FMU, in modelDescription order."""
    from fmpy import read_model_description

    return {v.name: v for v in read_model_description(str(fmu_path)).modelVariables}


def connections(plant_vars: Mapping, controller_vars: Mapping) -> list[tuple[str, str, str]]:
    """(start component, end component, variable name) for every Real output of one side that
    is a Real input of the other under the same name, in modelDescription order: first plant ->
    controller (the state), then controller -> plant (the commands)."""
    out = []
    sides = {"plant": plant_vars, "controller": controller_vars}
    for a, b in (("plant", "controller"), ("controller", "plant")):
        va, vb = sides[a], sides[b]
        for name, v in va.items():
            w = vb.get(name)
            if v.causality == "output" and v.type == "Real" and w is not None and w.causality == "input" and w.type == "Real":
                out.append((a, b, name))
    return out


def connected(conns: Iterable[tuple[str, str, str]], start: str) -> list[str]:
    """The names of the connections that start at component `start`, in their order."""
    return [name for a, _, name in conns if a == start]


def index(name: str) -> tuple[int, ...] | None:
    """The index of an array element (`q[3]` -> (3,), `base.R[2,1]` -> (2, 1)); None for a scalar."""
    m = _ELEMENT.match(name)
    return tuple(int(i) for i in m.group("index").split(",")) if m else None


def array(names: Iterable[str], base: str) -> list[str]:
    """The elements `base[...]` among `names`, ordered by their index (row-major for
    matrices); KeyError when there is none."""
    found = []
    for n in names:
        m = _ELEMENT.match(n)
        if m and m.group("base") == base:
            found.append((index(n), n))
    if not found:
        raise KeyError(f"no variable {base}[...]")
    return [n for _, n in sorted(found)]
