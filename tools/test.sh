#!/usr/bin/env bash
# Runs every test: formatting and lints (rustfmt, clippy, ruff), the Rust workspace (unit,
# property, Pinocchio and FMI integration tests) and the Python suite under tests/. Sets
# itself up first (tools/setup.sh), with the win64 cross toolchain and wine (AMFMU_WIN64=1 unless
# set otherwise: every FMU is built for linux64 and win64, and the win64 binaries run under wine).
set -euo pipefail
# the total time at the end, also when something fails (on stderr: the last line on stdout stays
# the test runner's)
total_time() { echo "== tools/test.sh: $SECONDS s in all ($((SECONDS / 60)) min $((SECONDS % 60)) s), exit $1 ==" >&2; }
trap 'total_time $?' EXIT
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export AMFMU_WIN64="${AMFMU_WIN64:-1}"
# the tests' own tools too (Chromium): the set-up stops when they cannot be had
AMFMU_SETUP_TESTS=1
source tools/setup.sh
echo "== cargo fmt --check, cargo clippy -D warnings =="
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release -q -- -D warnings
echo "== cargo test (release) =="
cargo test --workspace --release
echo "== benchmarks, each run once as a test =="
cargo test --workspace --release --benches
echo "== ruff =="
ruff check tools tests
if [ "$AMFMU_WIN64" = 1 ]; then
  echo "== win64: every FMU with linux64 + win64 binaries, the closed loop under wine =="
  python -m pytest -q -s tests/wine  # -s: the FMU sizes and the largest linux64/win64 difference
fi
if compgen -G "tests/test_*.py" > /dev/null; then
  echo "== pytest =="
  python -m pytest -q tests --ignore=tests/wine
fi
