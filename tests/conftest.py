"""Shared fixtures: FMUs are built by the project's packager (cargo), once per session."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

FMU_DIR = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "fmu"


def build_fmu(identifier: str) -> Path:
    subprocess.run(["cargo", "run", "--release", "-q", "-p", "fmu-packager", "--", identifier],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    path = FMU_DIR / f"{identifier}.fmu"
    assert path.is_file(), path
    return path


@pytest.fixture(scope="session")
def lag_fmu() -> Path:
    return build_fmu("FirstOrderLag")
