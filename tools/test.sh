#!/usr/bin/env bash
# Runs every test: formatting and lints (rustfmt, clippy, ruff), the Rust workspace (unit,
# property, Pinocchio and FMI integration tests) and the Python suite under tests/. Sets
# itself up first (tools/setup.sh), with the win64 cross toolchain and wine (AMFMU_WIN64=1 unless
# set otherwise: every FMU is built for linux64 and win64, and the win64 binaries run under wine).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export AMFMU_WIN64="${AMFMU_WIN64:-1}"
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
