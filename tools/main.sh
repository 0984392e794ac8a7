#!/usr/bin/env bash
# The main job: set up, build both FMUs into target/fmu/, run the paper's scenarios
# (results/<scenario>/: timeseries.csv, summary.json, Figs 3-6) and print one table.
# Exits non-zero when a check of `nominal` or `disturbances` fails.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source tools/setup.sh
cargo run --release -q -p fmu-packager
PYTHONPATH="$ROOT/tools" python -m amfmu run all "$@"
