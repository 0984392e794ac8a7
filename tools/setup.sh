#!/usr/bin/env bash
# The project's own set-up, idempotent, sourced by tools/main.sh and tools/test.sh:
#  - a project-local Python venv (.venv) with the pinned requirements.txt and the harness
#    installed into it (package amfmu, pyproject.toml);
#  - libclang for bindgen (fmi-sys, fmi) from the PyPI `libclang` wheel in that venv, with
#    gcc's builtin headers, written to .cargo/config.toml so that plain `cargo` works too;
#  - Debian's libtbb12 for ecospy and chromium for the replay's browser test (apt-get when run
#    as root, else the command to run);
#  - with AMFMU_WIN64=1 (tools/test.sh sets it), the win64 cross toolchain and wine from Debian
#    packages (as root): rustc-web, cargo-web, rust-web-src (std built from source for
#    x86_64-pc-windows-gnu), gcc-mingw-w64-x86-64 (linker), wine64 (the tests). The packager then
#    puts binaries/win64 next to binaries/linux64 in every FMU; without it, linux64 only.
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
# amfmu_apt PACKAGE WHAT CONSEQUENCE: Debian's PACKAGE (for WHAT) installed when running as
# root (the package lists updated once when they lack it); else, or when that fails, the
# command to run and the CONSEQUENCE of going without
amfmu_apt() {
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing Debian $1 ($2)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$1" >/dev/null 2>&1 \
      || { apt-get update -qq >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$1" >/dev/null 2>&1; } \
      || echo "setup: could not install $1; $3 (sudo apt-get install $1)" >&2
  else
    echo "setup: $1 is missing, $3: sudo apt-get install $1" >&2
  fi
}
# ecos (ecospy) loads libtbb.so.12: Debian's libtbb12
if ! "$VENV/bin/python" -c 'import ctypes; ctypes.CDLL("libtbb.so.12")' 2>/dev/null; then
  amfmu_apt libtbb12 "libtbb.so.12, for ecos" "ecos will not load"
fi
# win64 (AMFMU_WIN64=1): the cross toolchain and wine, Debian packages only, installed when
# missing (about 40 s and 700 MB; apt-get update first only when the package lists lack them)
if [ "${AMFMU_WIN64:-}" = 1 ]; then
  WIN64_PKGS="rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64 wine64"
  win64_missing=""
  for win64_pkg in $WIN64_PKGS; do
    dpkg-query -W -f='${Status}' "$win64_pkg" 2>/dev/null | grep -q "install ok installed" || win64_missing="$win64_missing $win64_pkg"
  done
  if [ -n "$win64_missing" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      # the package lists first when they lack the packages (a fresh machine); then make sure
      # apt would remove nothing (rustc-web conflicts with Debian's rustc); stale lists (a
      # failed download) are updated once
      # shellcheck disable=SC2086
      apt-get install -s -qq --no-install-recommends $win64_missing >/dev/null 2>&1 || apt-get update -qq >/dev/null 2>&1 || true
      # shellcheck disable=SC2086
      win64_removes="$(apt-get install -s --no-install-recommends $win64_missing 2>/dev/null | awk '/^Remv /{printf " %s", $2}')"
      if [ -n "$win64_removes" ]; then
        echo "setup: AMFMU_WIN64=1: installing$win64_missing would remove$win64_removes; not done (install them yourself, or AMFMU_WIN64=0: linux64 only)" >&2
        exit 1
      fi
      echo "setup: installing the win64 cross toolchain (Debian:$win64_missing)" >&2
      # shellcheck disable=SC2086
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $win64_missing >/dev/null 2>&1 \
        || { apt-get update -qq >/dev/null 2>&1 \
             && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $win64_missing >/dev/null 2>&1; } \
        || { echo "setup: AMFMU_WIN64=1: could not install$win64_missing (apt-get install$win64_missing; AMFMU_WIN64=0: linux64 only)" >&2; exit 1; }
    else
      echo "setup: AMFMU_WIN64=1 needs$win64_missing: sudo apt-get install --no-install-recommends$win64_missing (or AMFMU_WIN64=0: linux64 only)" >&2
      exit 1
    fi
  fi
  unset WIN64_PKGS win64_missing win64_pkg win64_removes
fi
# the replay's browser test (tests/test_replay.py) drives Debian's chromium headless
if ! command -v chromium >/dev/null; then
  amfmu_apt chromium "the replay's browser test" "tests/test_replay.py will fail"
fi
unset -f amfmu_apt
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
