#!/usr/bin/env bash
# The main job: set up, build both FMUs into target/fmu/, then run the paper's scenarios
# (figures and summaries under results/) when the harness is present.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source tools/setup.sh
cargo run --release -q -p fmu-packager
if [ -f tools/amfmu/__main__.py ]; then
  PYTHONPATH="$ROOT/tools" python -m amfmu run all "$@"
fi
