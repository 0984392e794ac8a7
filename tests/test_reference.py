"""reference.py: the NumPy x_ed(t) of eq (28) against the controller FMU's own reference
output `ref.ee.position[k]` (the controller simulated alone with FMPy, default inputs)."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from amfmu import reference
from conftest import build_fmu

REF = [f"ref.ee.position[{k}]" for k in (1, 2, 3)]


@pytest.fixture(scope="module")
def controller_fmu():
    return build_fmu("AerialManipulatorController")


def fmu_reference(fmu, start_values=None):
    r = simulate_fmu(str(fmu), start_time=0.0, stop_time=20.0, step_size=0.05, output_interval=0.05,
                     output=REF, start_values=start_values or {})
    return r["time"], np.column_stack([r[n] for n in REF])


def test_the_defaults_are_the_papers(controller_fmu):
    p = reference.parameters(controller_fmu)
    assert [p[n] for n in reference.NAMES] == [0.6, 0.0, 1.3, 0.5, 0.5, 0.045, 0.1, 3.0]
    # x_c(0) = [0.6, 0, 1.3] + 0.5 [0, -1, 0], x_a(0) = 0.1 [0, 1, 1] (scenario.md)
    np.testing.assert_allclose(reference.x_ed(0.0, p), [0.6, -0.4, 1.4], rtol=0, atol=1e-15)
    t = np.array([0.0, 1.0, 7.5])
    x = reference.x_ed(t, p)
    assert x.shape == (3, 3)
    np.testing.assert_array_equal(x[2], reference.x_ed(7.5, p))


def test_x_ed_matches_the_controller_fmu(controller_fmu):
    t, x_fmu = fmu_reference(controller_fmu)
    assert t[0] == 0.0 and t[-1] == pytest.approx(20.0) and len(t) >= 400
    err = np.abs(reference.x_ed(t, reference.parameters(controller_fmu)) - x_fmu).max()
    assert err <= 1e-12, err


def test_x_ed_follows_overridden_parameters(controller_fmu):
    overrides = {"reference.center[1]": 0.4, "reference.center[3]": 1.5, "reference.basicAmplitude": 0.3,
                 "reference.basicFrequency": 0.7, "reference.drift": 0.02, "reference.agileAmplitude": 0.05,
                 "reference.agileFrequency": 2.0}
    t, x_fmu = fmu_reference(controller_fmu, overrides)
    p = reference.parameters(controller_fmu, overrides)
    assert np.abs(reference.x_ed(t, p) - x_fmu).max() <= 1e-12
    # and the override matters
    assert np.abs(reference.x_ed(t, reference.parameters(controller_fmu)) - x_fmu).max() > 0.1


def test_unknown_parameter_is_refused(controller_fmu):
    with pytest.raises(KeyError, match="reference.nope"):
        reference.parameters(controller_fmu, {"reference.nope": 1.0})
