#!/usr/bin/env bash
# The project's own set-up, idempotent, sourced by tools/main.sh and tools/test.sh:
#  - the versions the build and the tests need, checked first and after every install
#    (tools/setup_checks.sh: one message naming the version found, the one needed and the
#    command that fixes it): Python >= 3.11, and the host Rust (cargo, rustc) >= the workspace's
#    rust-version (Cargo.toml, [workspace.package]);
#  - a project-local Python venv (.venv) with the pinned requirements.txt and the harness
#    installed into it (package amfmu, pyproject.toml);
#  - libclang for bindgen (fmi-sys, fmi) from the PyPI `libclang` wheel in that venv, with
#    gcc's builtin headers, written to .cargo/config.toml so that plain `cargo` works too;
#  - Debian's libtbb12 for ecospy and chromium (>= 92) for the replay's browser test (apt-get
#    when run as root, else the command to run);
#  - with AMFMU_WIN64=1 (tools/test.sh sets it), the win64 cross toolchain and wine from Debian
#    packages (as root): rustc-web, cargo-web, rust-web-src (std built from source for
#    x86_64-pc-windows-gnu), gcc-mingw-w64-x86-64 (linker), wine64 (>= 8.0, the tests). The
#    packager then puts binaries/win64 next to binaries/linux64 in every FMU; without it,
#    linux64 only (and win64 too when the toolchain is there: then it is checked as well).
#    The Rust the packager will use (tools/packager: AMFMU_WIN64_RUSTC, else a rustup Rust with
#    the target's std, else Debian's /usr/bin/rustc) must be >= the rust-version.
# As root, apt-get update runs once before the first Debian install, and a Debian package found
# too old is upgraded (then checked again); else the set-up stops with the command to run.
# Needs only a Rust toolchain and Python 3 (>= 3.11: tomllib, libcosimpy) on the machine.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=tools/setup_checks.sh
source "$ROOT/tools/setup_checks.sh"
PY="${PYTHON:-python3}"
amfmu_check_python "$PY" || exit 1
AMFMU_RUST_NEED="$(amfmu_rust_version "$ROOT")"
if [ -z "$AMFMU_RUST_NEED" ]; then
  echo "setup: $ROOT/Cargo.toml declares no rust-version in [workspace.package]" >&2
  exit 1
fi
amfmu_check_host_rust "$AMFMU_RUST_NEED" || exit 1
VENV="$ROOT/.venv"
STAMP="$VENV/.requirements.sha256"
want="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV" >&2
  "$PY" -m venv "$VENV"
fi
amfmu_check_python "$VENV/bin/python" "make it anew: rm -rf $VENV, then rerun (with PYTHON >= $AMFMU_PYTHON_MIN)" || exit 1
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
# ecos (ecospy) loads libtbb.so.12: Debian's libtbb12 (without it ecos will not load; the rest runs)
if ! "$VENV/bin/python" -c 'import ctypes; ctypes.CDLL("libtbb.so.12")' 2>/dev/null; then
  if amfmu_is_root; then
    amfmu_apt_install "libtbb.so.12, for ecos" libtbb12 || echo "setup: without libtbb12, ecos will not load" >&2
  else
    echo "setup: libtbb12 is missing, ecos will not load: sudo apt-get install libtbb12" >&2
  fi
fi
# win64 (AMFMU_WIN64=1): the cross toolchain and wine, Debian packages only, installed when
# missing (about 40 s and 700 MB, after apt-get update), then checked: the Rust the packager
# will use >= the rust-version (too old: upgraded as root, else the command), wine >= 8.0.
# Neither AMFMU_WIN64 nor AMFMU_PLATFORMS set: the packager builds win64 when it finds a
# toolchain, so a toolchain that is there is checked the same way.
# a C++ compiler: the fuzz crate's libFuzzer is compiled from its C++ sources (libfuzzer-sys)
if ! command -v c++ >/dev/null 2>&1; then
  if amfmu_is_root; then
    amfmu_apt_install "a C++ compiler, for libFuzzer (the fuzz crate)" g++ || exit 1
  else
    echo "setup: no C++ compiler (c++), which the fuzz crate's libFuzzer needs: sudo apt-get install g++" >&2
    exit 1
  fi
fi
win64_mode=auto
case "${AMFMU_PLATFORMS:-}" in
  *win64*) win64_mode=check ;;
  ?*) win64_mode=off ;;
  *)
    case "${AMFMU_WIN64:-}" in
      1) win64_mode=install ;;
      0) win64_mode=off ;;
    esac
    ;;
esac
# the way out that every win64 message ends with
AMFMU_W64_HINT="; or AMFMU_WIN64=0: linux64 only"
if [ "$win64_mode" = install ]; then
  win64_missing=()
  for win64_pkg in "${AMFMU_RUST_DEBS[@]}" gcc-mingw-w64-x86-64 wine64; do
    amfmu_deb_installed "$win64_pkg" || win64_missing+=("$win64_pkg")
  done
  if [ "${#win64_missing[@]}" -gt 0 ]; then
    if amfmu_is_root; then
      amfmu_apt_install "AMFMU_WIN64=1: the win64 cross toolchain and wine" "${win64_missing[@]}" || exit 1
    else
      echo "setup: AMFMU_WIN64=1 needs ${win64_missing[*]}: sudo apt-get update && sudo apt-get install --no-install-recommends ${win64_missing[*]}$AMFMU_W64_HINT" >&2
      exit 1
    fi
  fi
  unset win64_missing win64_pkg
fi
# auto: only a toolchain the packager would find
if [ "$win64_mode" = auto ] && ! { amfmu_win64_pick 2>/dev/null && amfmu_win64_found; }; then
  win64_mode=off
fi
if [ "$win64_mode" != off ]; then
  amfmu_win64_pick || exit 1
  if [ "$AMFMU_W64_KIND" = debian ]; then
    amfmu_repair amfmu_check_win64_rust "the win64 cross toolchain" "${AMFMU_RUST_DEBS[@]}" || exit 1
  else
    amfmu_repair amfmu_check_win64_rust || exit 1
  fi
  if [ "$win64_mode" = install ]; then
    for win64_tool in x86_64-w64-mingw32-gcc x86_64-w64-mingw32-strip; do
      if ! command -v "$win64_tool" >/dev/null; then
        echo "setup: AMFMU_WIN64=1: no $win64_tool on PATH (the win64 linker): apt-get install --no-install-recommends gcc-mingw-w64-x86-64 (as root)$AMFMU_W64_HINT" >&2
        exit 1
      fi
    done
    amfmu_repair amfmu_check_wine "AMFMU_WIN64=1: wine, for tests/wine" wine64 || exit 1
    unset win64_tool
  fi
fi
unset win64_mode AMFMU_W64_HINT
# the replay's browser test (tests/test_replay.py) drives Chromium headless (Debian's; CHROMIUM
# to use another): installed when missing, upgraded when too old (as root); when it cannot be,
# tools/test.sh (AMFMU_SETUP_TESTS=1) stops here, tools/main.sh goes on without it
if ! amfmu_repair amfmu_check_chromium "the replay's browser test" --with-recommends chromium; then
  if [ "${AMFMU_SETUP_TESTS:-}" = 1 ]; then
    exit 1
  fi
  echo "setup: going on without it (only tests/test_replay.py needs it)" >&2
fi
# the set-up's functions and settings are not needed any further
for amfmu_fn in $(compgen -A function amfmu_); do
  unset -f "$amfmu_fn"
done
unset amfmu_fn AMFMU_PYTHON_MIN AMFMU_WINE_MIN AMFMU_CHROMIUM_MIN AMFMU_WIN64_TARGET AMFMU_RUST_DEBS \
  AMFMU_DEBIAN_BIN AMFMU_DEBIAN_WINE AMFMU_RUST_NEED AMFMU_RUSTUP_FIX AMFMU_W64_RUSTC AMFMU_W64_CARGO \
  AMFMU_W64_KIND AMFMU_PROBLEM AMFMU_APT_REFRESHED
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
