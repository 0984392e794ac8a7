#!/usr/bin/env bash
# Runs every test: formatting and lints (rustfmt, clippy, ruff), the Rust workspace (unit,
# property, Pinocchio and FMI integration tests) and the Python suite under tests/. Sets
# itself up first (tools/setup.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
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
if compgen -G "tests/test_*.py" > /dev/null; then
  echo "== pytest =="
  python -m pytest -q tests
fi
