#!/usr/bin/env bash
# The main job: set up, build the FMUs into target/fmu/, write every scenario as an SSP 1.0
# system (target/ssp/<scenario>.ssp, validated), run the paper's scenarios from those files
# (results/<scenario>/: timeseries.csv, summary.json, Figs 3-6) and print one table; then the
# scenarios under every kind of master and in libcosim, ecos, FMPy-SSP (results/masters.json).
# Exits non-zero when a check of `nominal` or `disturbances` fails.
set -euo pipefail
# the total time at the end, also when something fails (on stderr)
# shellcheck disable=SC2317  # run by the EXIT trap
total_time() { echo "== tools/main.sh: $SECONDS s in all ($((SECONDS / 60)) min $((SECONDS % 60)) s), exit $1 ==" >&2; }
trap 'total_time $?' EXIT
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source tools/setup.sh
cargo run --release -q -p fmu-packager
status=0
# every scenario as a standard SSP system that any engine runs
amfmu ssp all || status=$?
amfmu run all "$@" || status=$?
# the same SSP files in every kind of master and in libcosim, ecos, FMPy-SSP: results/masters.json
echo
echo "== every master =="
amfmu masters || status=$?
exit $status
