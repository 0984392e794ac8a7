"""Every Real and Integer parameter of every FMU has a physical range, and the FMUs enforce it.

The ranges are read from each FMU's modelDescription.xml (what an importer sees), not from
the Rust declarations. For every parameter:
- both `min` and `max` are declared, finite, min <= start <= max;
- one ulp (Integer: one) outside each bound, fmi2SetReal / fmi2SetInteger fail with
  fmi2Error and a message naming the variable, the value and the range;
- at each bound the set is accepted, and initialization plus one step either succeed with
  every Real output finite or fail with an error message (never a NaN with fmi2OK)."""
import math

import numpy as np
import pytest

from amfmu import interface
from fmi2raw import ERROR, OK, Fmu

MODELS = [*interface.COMPONENTS.values(), "FirstOrderLag"]


@pytest.fixture(scope="module", params=MODELS)
def fmu(request, fmu_dir, lag_fmu):
    path = lag_fmu if request.param == "FirstOrderLag" else fmu_dir / f"{request.param}.fmu"
    return Fmu(path)


def _parameters(fmu):
    out = []
    for name, v in fmu.vars.items():
        if v.get("causality") != "parameter":
            continue
        for kind in ("Real", "Integer"):
            e = v.find(kind)
            if e is not None:
                out.append((name, kind, e))
    return out


def _outside(kind, bound, direction):
    if kind == "Integer":
        return int(bound) + direction
    return float(np.nextafter(bound, direction * math.inf))


def test_every_parameter_declares_a_finite_range_around_its_start(fmu):
    params = _parameters(fmu)
    assert params
    missing = [n for n, _, e in params if e.get("min") is None or e.get("max") is None]
    assert not missing, f"{fmu.identifier}: parameters without min or max: {missing}"
    for name, _, e in params:
        lo, hi = float(e.get("min")), float(e.get("max"))
        start = float(e.get("start"))
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= start <= hi, (name, lo, start, hi)


def test_just_outside_each_bound_is_refused_naming_variable_value_and_range(fmu):
    refused = 0
    for name, kind, e in _parameters(fmu):
        lo, hi = float(e.get("min")), float(e.get("max"))
        for bound, direction in ((lo, -1), (hi, +1)):
            x = _outside(kind, bound, direction)
            if kind == "Integer" and not -2**31 <= x < 2**31:
                continue
            c = fmu.instantiate(f"{name}-{direction}")
            fmu.enter_init(c)
            setter = fmu.set_integer if kind == "Integer" else fmu.set_real
            assert setter(c, [name], [x]) == ERROR, (name, x)
            msg = fmu.messages(ERROR)[-1]
            assert f"for '{name}' is outside [" in msg, msg
            # the value as Rust writes it (shortest round trip), in plain or exponent form
            shown = msg.split("value ", 1)[1].split(" for ", 1)[0]
            assert float(shown) == x, (msg, x)
            shown_lo, shown_hi = msg.rsplit("[", 1)[1].rstrip("]").split(", ")
            assert (float(shown_lo), float(shown_hi)) == (lo, hi), msg
            fmu.lib.fmi2FreeInstance(c)
            refused += 1
    print(f"{fmu.identifier}: {refused} values just outside a bound refused")


def test_at_each_bound_a_step_is_finite_or_a_clear_error(fmu):
    reals = [n for n, v in fmu.vars.items() if v.find("Real") is not None]
    outcomes = {"ok": 0, "error": 0}
    for name, kind, e in _parameters(fmu):
        for bound in (e.get("min"), e.get("max")):
            x = int(float(bound)) if kind == "Integer" else float(bound)
            c = fmu.instantiate(f"{name}-at-bound")
            fmu.enter_init(c)
            setter = fmu.set_integer if kind == "Integer" else fmu.set_real
            assert setter(c, [name], [x]) == OK, (name, x, fmu.messages(ERROR)[-1:])
            before = len(fmu.messages())
            st = fmu.lib.fmi2ExitInitializationMode(c)
            if st == OK:
                st = fmu.lib.fmi2DoStep(c, 0.0, 1e-3, 1)
            if st == OK:
                st, values = fmu.get_real(c, reals)
                bad = [(n, v) for n, v in zip(reals, values, strict=True) if not math.isfinite(v)]
                assert st != OK or not bad, f"{name} = {x}: {bad[:3]} with fmi2OK"
            if st == OK:
                outcomes["ok"] += 1
            else:
                assert len(fmu.messages()) > before, f"{name} = {x}: status {st} without a message"
                outcomes["error"] += 1
            fmu.lib.fmi2FreeInstance(c)
    print(f"{fmu.identifier}: at the bounds {outcomes}")
