"""A payload from a scenario's `[[payload]]` events: the wrench source outputs it, the plant
holds it, the controller is not told, in the harness and in the native master, under every
master protocol.

The expectation is static equilibrium (independent of the law): once the loop has settled,
the thrust carries the payload's weight too, so the mean applied thrust over a window exceeds
the nominal run's by m g (the base stays level within a few degrees: cos tilt > 0.999)."""
import dataclasses

import numpy as np
import pytest

from amfmu import cosim, interface, native, scenario
from amfmu.fmu import HarnessError

MASS = 2.0


def _with_payload(sc, events):
    return dataclasses.replace(sc, t_end=10.0, payloads=[scenario.Payload(**e) for e in events])


@pytest.mark.parametrize("master", cosim.MASTERS)
@pytest.mark.parametrize("runner", ["harness", "native"])
def test_the_thrust_carries_a_payload_picked_and_released(fmu_dir, runner, master):
    runner_fn = cosim.run if runner == "harness" else native.run

    def run(sc, fmu_dir):
        return runner_fn(sc, fmu_dir=fmu_dir, master=master)

    g = float(interface.model_variables(fmu_dir / f"{interface.COMPONENTS['plant']}.fmu")["g"].start)
    base = dataclasses.replace(scenario.load("nominal"), t_end=10.0)
    picked = _with_payload(base, [{"time": 3.0, "mass": MASS, "com": [0.05, 0.0, 0.02]}])
    released = _with_payload(base, [{"time": 3.0, "mass": MASS, "com": [0.05, 0.0, 0.02]}, {"time": 6.0, "mass": 0.0}])
    runs = {k: run(sc, fmu_dir=fmu_dir) for k, sc in [("nominal", base), ("picked", picked), ("released", released)]}
    t = runs["nominal"].col("t")

    def mean_thrust(k, a, b):
        w = (t >= a) & (t < b)
        return runs[k].col("thrust_applied")[w].mean()

    extra = mean_thrust("picked", 8.0, 10.0) - mean_thrust("nominal", 8.0, 10.0)
    print(f"{runner} / {master}: extra thrust with {MASS} kg: {extra:.3f} N (m g = {MASS * g:.3f} N)")
    assert extra == pytest.approx(MASS * g, rel=0.02)
    # before the pick all three are the nominal run; after the release the payload's share is gone
    before = t < 3.0
    for k in ("picked", "released"):
        assert np.array_equal(runs[k].data[before], runs["nominal"].data[before])
    assert abs(mean_thrust("released", 8.0, 10.0) - mean_thrust("nominal", 8.0, 10.0)) < 0.02 * MASS * g
    assert not any(r.diverged for r in runs.values())


def test_bad_payload_events_are_clear_errors(fmu_dir, tmp_path):
    base = dataclasses.replace(scenario.load("nominal"), t_end=0.1)
    far = _with_payload(base, [{"time": 0.0, "mass": 1.0, "com": [0.4, 0.4, 0.0]}])
    with pytest.raises(HarnessError, match=r"payload1.com is 0.5657 m from the end-effector point, more than 0.5 m"):
        cosim.run(far, fmu_dir=fmu_dir)
    heavy = _with_payload(base, [{"time": 0.0, "mass": 12.0}])
    with pytest.raises(HarnessError, match=r"value 12 for 'payload1.mass' is outside \[0, 10\]"):
        cosim.run(heavy, fmu_dir=fmu_dir)
    toml = tmp_path / "p.toml"
    toml.write_text('name = "p"\nt_end = 1.0\ndt = 0.001\n'
                    '[[payload]]\ntime = 2.0\nmass = 1.0\n[[payload]]\ntime = 1.0\nmass = 0.0\n')
    with pytest.raises(HarnessError, match=r"\[\[payload\]\] events must be in time order"):
        scenario.load(toml)
