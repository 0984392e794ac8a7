#!/usr/bin/env python3
"""Writes resources/aerial_manipulator.urdf (or a perturbed robot): the command line of the
module amfmu.make_urdf (tools/amfmu/make_urdf.py, where its options are described), runnable
as `python tools/make_urdf.py ...` with or without the package installed."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/: the package amfmu

from amfmu.make_urdf import main  # noqa: E402  (after the path)

if __name__ == "__main__":
    main()
