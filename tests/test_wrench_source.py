"""WrenchSource through FMPy's public API: the FMU validates, and simulate_fmu with two
windows set by name gives piecewise-constant outputs, right at the window edges."""
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import build_fmu

OUTPUTS = [f"{p}.{q}[{k}]" for p in ("base", "ee") for q in ("force", "moment") for k in (1, 2, 3)]

# Two overlapping windows, edges on the 10 ms output grid. From the start time 0.3 s, FMPy's
# points start + n dt fall just below 0.45, 0.67, 0.9 and 2.24 (e.g. 0.44999999999999996):
# the FMU's edge tolerance counts them as on the edges.
T0, DT = 0.3, 0.01
WINDOWS = {
    1: dict(target=1, start=0.45, stop=0.9, force=(1.0, -2.0, 30.0), moment=(0.0, 0.0, 4.0)),
    2: dict(target=2, start=0.67, stop=2.24, force=(-5.0, 0.0, 0.125), moment=(0.0, 0.5, 0.0)),
}


@pytest.fixture(scope="module")
def wrench_fmu():
    return build_fmu("WrenchSource")


def start_values(windows):
    values = {}
    for k, w in windows.items():
        values[f"window{k}.target"] = w["target"]
        values[f"window{k}.start"] = w["start"]
        values[f"window{k}.stop"] = w["stop"]
        for i in range(3):
            values[f"window{k}.force[{i + 1}]"] = w["force"][i]
            values[f"window{k}.moment[{i + 1}]"] = w["moment"][i]
    return values


def test_wrench_source_validates(wrench_fmu):
    assert validate_fmu(str(wrench_fmu)) == []


def test_simulate_gives_the_piecewise_constant_windows(wrench_fmu):
    r = simulate_fmu(str(wrench_fmu), start_time=T0, stop_time=3.0, output_interval=DT,
                     start_values=start_values(WINDOWS), output=OUTPUTS + ["active"])
    # output point n is at (30 + n) / 100 s exactly; FMPy's times are off by rounding
    g = np.rint(r["time"] / DT).astype(int)
    assert np.array_equal(g, np.arange(30, 301))
    assert r["time"][g == 45][0] < 0.45  # the case the tolerance is for
    expected = {name: np.zeros(len(g)) for name in OUTPUTS}
    active = np.zeros(len(g), dtype=int)
    for w in WINDOWS.values():
        on = (round(w["start"] / DT) <= g) & (g < round(w["stop"] / DT))
        active += on
        target = "base" if w["target"] == 1 else "ee"
        for i in range(3):
            expected[f"{target}.force[{i + 1}]"] += np.where(on, w["force"][i], 0.0)
            expected[f"{target}.moment[{i + 1}]"] += np.where(on, w["moment"][i], 0.0)
    for name in OUTPUTS:
        assert np.array_equal(r[name], expected[name]), name
    assert np.array_equal(r["active"], active)
    # the edges, spelled out: 0.45 base on, 0.67 both, 0.9 base off, 2.24 ee off
    at = {n: i for i, n in enumerate(g)}
    assert r["active"][at[30]] == 0 and r["base.force[3]"][at[44]] == 0.0 and r["base.force[3]"][at[45]] == 30.0
    assert r["active"][at[66]] == 1 and r["active"][at[67]] == 2 and r["active"][at[89]] == 2 and r["active"][at[90]] == 1
    assert r["ee.force[1]"][at[223]] == -5.0 and r["ee.force[1]"][at[224]] == 0.0 and r["active"][at[224]] == 0


def test_a_window_stopping_before_it_starts_fails_initialization(wrench_fmu):
    bad = {3: dict(target=1, start=2.0, stop=1.0, force=(1.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0))}
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        simulate_fmu(str(wrench_fmu), stop_time=1.0, output_interval=0.1, start_values=start_values(bad))
