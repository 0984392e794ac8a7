"""Convergence in the communication step: a result that holds at one step only is not a result.

The three scenarios the law is shown on (nominal, disturbances: the paper's law; disturbed-robust:
the robustified law, its lag inversion at the step) over their whole 20 s horizon at 0.25, 0.5,
1 and 2 ms (feedthrough, the native master: about 8 s in all): one outcome per scenario (no
divergence at any step) and the metrics at 0.25 and 0.5 ms within 10 % of each other. The
expectation is the limit itself: as the step goes to zero the sampled loop tends to the
continuous one, so two fine steps must agree (and an error that is the sampling's own must
vanish at first order); it does not come from the code under test. The same grid as a table:
the sweep `step-convergence` (docs/step-convergence.md)."""
import dataclasses

import pytest

from amfmu import interface, metrics, native, scenario
from conftest import build_fmu

STEPS = (0.00025, 0.0005, 0.001, 0.002)
NAMES = ("nominal", "disturbances", "disturbed-robust")
KEYS = ("ee_position_error_max_m", "ee_position_error_rms_m", "ee_position_peak_heli_push_m",
        "ee_position_peak_ee_wrench_m", "ee_orientation_error_max_rad", "com_error_max_m")
# nominal's steady-state errors are the zero-order hold's own error: the law tracks exactly in
# continuous time (23), so these tend to 0 with the step (first order: they halve with it)
# instead of to a limit that two fine steps share; they get a convergence check of their own
SAMPLING_ERRORS = {"nominal": ("ee_position_error_rms_m", "ee_position_peak_heli_push_m",
                               "ee_position_peak_ee_wrench_m", "ee_orientation_error_max_rad")}


def at_step(sc: scenario.Scenario, dt: float) -> scenario.Scenario:
    ctl = dict(sc.controller)
    if "robust.sampleTime" in ctl:
        ctl["robust.sampleTime"] = dt  # the lag inversion assumes the communication step
    return dataclasses.replace(sc, dt=dt, controller=ctl)


@pytest.fixture(scope="module")
def runs():
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    out = {}
    for name in NAMES:
        sc = scenario.load(name)
        for dt in STEPS:
            out[name, dt] = metrics.summary(native.run(at_step(sc, dt), time_fmus=False))
    return out


@pytest.mark.parametrize("name", NAMES)
def test_one_outcome_at_every_step(runs, name):
    outcomes = {dt: runs[name, dt]["divergence"] for dt in STEPS}
    assert not any(runs[name, dt]["diverged"] for dt in STEPS), outcomes


@pytest.mark.parametrize("name", NAMES)
def test_metrics_at_a_quarter_and_a_half_millisecond_agree(runs, name):
    fine, half = runs[name, 0.00025], runs[name, 0.0005]
    checked = [k for k in KEYS if fine[k] is not None and k not in SAMPLING_ERRORS.get(name, ())]
    assert "ee_position_error_max_m" in checked
    for k in checked:
        assert half[k] == pytest.approx(fine[k], rel=0.10), (k, fine[k], half[k])


@pytest.mark.parametrize("key", SAMPLING_ERRORS["nominal"])
def test_nominal_sampling_errors_converge_with_the_step(runs, key):
    # e(h) = e0 + c h + O(h^2): the successive differences e(2h) - e(h) halve (at most 0.6 of
    # the previous one), and none of them grows
    e = [runs["nominal", dt][key] for dt in STEPS]
    d = [b - a for a, b in zip(e[:-1], e[1:], strict=True)]
    assert all(x > 0 for x in d), (key, e)
    assert all(d[i] <= 0.6 * d[i + 1] for i in range(len(d) - 1)), (key, e)
