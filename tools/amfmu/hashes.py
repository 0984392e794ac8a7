"""Recorded trajectory hashes: the SHA-256 of every shipped scenario's time series (the native
master's rows, all cosim.COLUMNS, little-endian float64) under each master protocol, kept in
tests/fixtures/trajectory_hashes.json so that a change meant to keep behaviour (a refactoring,
a new option that is off by default) is shown to keep every trajectory to the last bit, and a
change of the law shows up as a new record, committed with the reason.

    amfmu hashes            # compare with the record (exit 1 on a difference)
    amfmu hashes --write    # write the record anew (after a change of the law)

tests/test_trajectory_hashes.py checks the record; the hash covers the FMUs' arithmetic on
this platform (x86_64 Linux, glibc's libm), so the record is per platform."""
import hashlib
import json
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import native, scenario, ssp
from .interface import FMU_DIR, ROOT

RECORD = ROOT / "tests" / "fixtures" / "trajectory_hashes.json"
MASTERS = ("feedthrough", "gs", "jacobi")


def digest(data: np.ndarray) -> str:
    """SHA-256 of the rows as little-endian float64, row-major, with their shape."""
    a = np.ascontiguousarray(data, dtype="<f8")
    h = hashlib.sha256(f"{a.shape[0]}x{a.shape[1]}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def platform_key() -> str:
    return f"{platform.machine()}-{platform.system().lower()}"


def compute(names=None, masters=MASTERS, fmu_dir=FMU_DIR, ssp_dir=None) -> dict:
    """{scenario: {master: digest}} for the shipped scenarios (default all), full horizon."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="amfmu-hashes-") as tmp:
        d = Path(ssp_dir) if ssp_dir else Path(tmp)
        for name in names or scenario.available():
            sc = scenario.load(name)
            path = ssp.scenario_ssp(sc, fmu_dir, d)[0]
            out[name] = {m: digest(native.run(sc, master=m, ssp_path=path, time_fmus=False).data) for m in masters}
    return out


def read_record() -> dict:
    return json.loads(RECORD.read_text()) if RECORD.is_file() else {}


def differences(record: dict, now: dict) -> list[str]:
    """What differs between a platform's record and `now` (scenarios and masters of `now`)."""
    out = []
    for name, per in now.items():
        for m, h in per.items():
            want = record.get(name, {}).get(m)
            if want != h:
                out.append(f"{name} / {m}: recorded {want}, now {h}")
    return out


def add_parser(sub) -> None:
    p = sub.add_parser("hashes", help="the shipped scenarios' trajectories against their recorded hashes")
    p.add_argument("--write", action="store_true", help="record the current hashes (after a deliberate change)")


def cmd(args) -> int:
    now = compute(fmu_dir=args.fmu_dir)
    key = platform_key()
    rec = read_record()
    if args.write:
        rec[key] = now
        RECORD.parent.mkdir(parents=True, exist_ok=True)
        RECORD.write_text(json.dumps(rec, indent=2, sort_keys=True) + "\n")
        print(f"recorded {sum(len(v) for v in now.values())} trajectory hashes for {key} in {RECORD}")
        return 0
    diff = differences(rec.get(key, {}), now)
    for line in diff:
        print(line, file=sys.stderr)
    print(f"{sum(len(v) for v in now.values()) - len(diff)} of {sum(len(v) for v in now.values())} trajectories "
          f"as recorded ({key})")
    return 1 if diff else 0
