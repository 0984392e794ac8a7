#!/usr/bin/env bash
# The project's own set-up, idempotent, sourced by tools/main.sh and tools/test.sh:
#  - a project-local Python venv (.venv) with the pinned requirements.txt and the harness
#    installed into it (package amfmu, pyproject.toml);
#  - libclang for bindgen (fmi-sys, fmi) from the PyPI `libclang` wheel in that venv, with
#    gcc's builtin headers, written to .cargo/config.toml so that plain `cargo` works too;
#  - Debian's libtbb12 for ecospy (apt-get when run as root, else the command to run).
# Needs only a Rust toolchain and Python 3 (>= 3.11: tomllib, libcosimpy) on the machine.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-python3}"
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "setup: $PY is not Python >= 3.11 (the harness needs tomllib; libcosimpy has no older wheels): set PYTHON=python3.11" >&2
  exit 1
fi
VENV="$ROOT/.venv"
STAMP="$VENV/.requirements.sha256"
want="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV" >&2
  "$PY" -m venv "$VENV"
fi
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing pinned Python requirements" >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q --upgrade pip >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$ROOT/requirements.txt" >&2
  echo "$want" > "$STAMP"
fi
# the harness as the package amfmu, editable (tools/amfmu as it is): installed again only when
# pyproject.toml or the checkout's path changes (setuptools is pinned in requirements.txt)
PKG_STAMP="$VENV/.amfmu.sha256"
pkg_want="$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1) $ROOT"
if [ "$(cat "$PKG_STAMP" 2>/dev/null)" != "$pkg_want" ]; then
  echo "setup: installing the harness (package amfmu, editable)" >&2
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e "$ROOT" >&2
  echo "$pkg_want" > "$PKG_STAMP"
fi
# ecos (ecospy) loads libtbb.so.12: Debian's libtbb12, installed here when running as root
if ! "$VENV/bin/python" -c 'import ctypes; ctypes.CDLL("libtbb.so.12")' 2>/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing Debian libtbb12 (libtbb.so.12, for ecos)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null 2>&1 \
      || { apt-get update -qq >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null 2>&1; } \
      || echo "setup: could not install libtbb12; ecos will not load (sudo apt-get install libtbb12)" >&2
  else
    echo "setup: libtbb.so.12 is missing, ecos will not load: sudo apt-get install libtbb12" >&2
  fi
fi
CLANG_DIR="$("$VENV/bin/python" -c 'import clang, os; print(os.path.join(os.path.dirname(clang.__file__), "native"))')"
GCC_INC="$(gcc -print-file-name=include 2>/dev/null || true)"
mkdir -p "$ROOT/.cargo"
cat > "$ROOT/.cargo/config.toml" <<TOML
# Written by tools/setup.sh (not committed): libclang for bindgen from the project venv.
[env]
LIBCLANG_PATH = "$CLANG_DIR"
BINDGEN_EXTRA_CLANG_ARGS = "-I$GCC_INC"
TOML
export LIBCLANG_PATH="$CLANG_DIR"
export BINDGEN_EXTRA_CLANG_ARGS="-I$GCC_INC"
export PATH="$VENV/bin:$PATH"
