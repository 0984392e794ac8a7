"""Every shipped scenario's time series under each master protocol equals, bit for bit, the
one recorded in tests/fixtures/trajectory_hashes.json (amfmu.hashes): a change that is meant to
keep behaviour keeps it, and a change of the law must come with a new record
(`amfmu hashes --write`), committed with its reason. The record is per platform; on one it
does not cover, the test is skipped with the command that records it."""
import pytest

from amfmu import hashes, interface
from conftest import build_fmu


def test_every_trajectory_is_as_recorded():
    record = hashes.read_record().get(hashes.platform_key())
    if not record:
        pytest.skip(f"no trajectories recorded for {hashes.platform_key()}: amfmu hashes --write")
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    now = hashes.compute()
    assert set(now) == set(record), "the shipped scenarios changed: amfmu hashes --write"
    assert hashes.differences(record, now) == []


def test_the_digest_sees_the_last_bit():
    import numpy as np

    a = np.linspace(0.0, 1.0, 12).reshape(4, 3)
    b = a.copy()
    b[2, 1] = np.nextafter(b[2, 1], 2.0)
    assert hashes.digest(a) == hashes.digest(a.copy())
    assert hashes.digest(a) != hashes.digest(b)
    assert hashes.digest(a) != hashes.digest(a.reshape(3, 4))  # the shape is part of it
