"""Shared fixtures: FMUs are built by the project's packager (cargo), once per session.

The harness is the installed package `amfmu` (tools/setup.sh installs it into the venv); this
folder's helpers (conftest, fmi2raw) are on the path by pyproject.toml's pytest settings."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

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
