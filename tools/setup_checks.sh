# shellcheck shell=bash
# The set-up's version checks and Debian installs, as functions: sourced by tools/setup.sh, and
# run by tests/test_setup.py with fake tools on PATH. Each check prints one line on stderr when
# it fails (what was found, what is needed, the command that fixes it) and returns 1; nothing
# when it passes. Only the amfmu_apt_* functions and amfmu_repair run apt, and only as root.
#
# What is needed:
#  - Rust: the workspace's rust-version (Cargo.toml, [workspace.package]), for the host
#    toolchain (cargo, rustc on PATH) and for the win64 cross toolchain the packager picks
#    (amfmu_win64_pick: the same choice as tools/packager's Win64Toolchain::detect);
#  - Python >= 3.11 (tomllib; libcosimpy has no wheels for older ones);
#  - wine >= 8.0 (Debian 12's, what tests/wine was made and run with: its bcryptprimitives.dll
#    stand-in is for wine 8; older ones were never tried);
#  - Chromium >= 92: the replay's three.js bundle calls Array.prototype.at (Chromium 92) and
#    draws with WebGL 2 (tests/test_replay.py; run with Debian 12's 148).
AMFMU_PYTHON_MIN=3.11
AMFMU_WINE_MIN=8.0
AMFMU_CHROMIUM_MIN=92
AMFMU_WIN64_TARGET=x86_64-pc-windows-gnu
# Debian's Rust for the win64 builds, installed together (rust-web-src: std's sources, built
# for the target; of the same version as rustc-web)
AMFMU_RUST_DEBS=(rustc-web cargo-web rust-web-src)
# where rustc-web and cargo-web put rustc and cargo: the packager's fallback, /usr/bin (a plain
# variable, not read from the environment: the tests point it at their fakes after sourcing)
AMFMU_DEBIAN_BIN=/usr/bin
# where Debian's wine64 puts wine64 (not on PATH; tests/wine looks there too)
AMFMU_DEBIAN_WINE=/usr/lib/wine/wine64
# the Rust the workspace needs (amfmu_rust_version; tools/setup.sh sets it)
AMFMU_RUST_NEED="${AMFMU_RUST_NEED:-}"

# amfmu_version_of TEXT: the first dotted number in TEXT ("rustc 1.85.0 (4d91de4e4 2025-02-17)"
# gives 1.85.0, "wine-8.0 (Debian 8.0~repack-4)" 8.0); empty when there is none
amfmu_version_of() {
  printf '%s\n' "$1" | grep -oE '[0-9]+(\.[0-9]+)+' | head -n 1 || true
}

# amfmu_deb_upstream VERSION: the upstream part of a Debian version, as a dotted number
# ("1.85.0+dfsg3-1~deb12u3" gives 1.85.0, "1:8.0~repack-4" 8.0); empty for "(none)" or ""
amfmu_deb_upstream() {
  local v="$1"
  case "$v" in *:*) v="${v#*:}" ;; esac
  printf '%s\n' "$v" | grep -oE '^[0-9]+(\.[0-9]+)*' || true
}

# amfmu_version_ge A B: true when the dotted number A >= B (missing parts count as 0)
amfmu_version_ge() {
  local -a a b
  local i n x y
  IFS=. read -r -a a <<< "$1"
  IFS=. read -r -a b <<< "$2"
  n=${#a[@]}
  [ "${#b[@]}" -gt "$n" ] && n=${#b[@]}
  for ((i = 0; i < n; i++)); do
    x=$((10#${a[i]:-0}))
    y=$((10#${b[i]:-0}))
    [ "$x" -gt "$y" ] && return 0
    [ "$x" -lt "$y" ] && return 1
  done
  return 0
}

# amfmu_tool_version PROGRAM: the version PROGRAM --version reports; empty when it does not run
amfmu_tool_version() {
  local out
  out="$("$1" --version 2>/dev/null)" || out=""
  amfmu_version_of "${out%%$'\n'*}"
}

# amfmu_fail PROBLEM FIX: the one message of a failed check, "setup: PROBLEM: FIX" on stderr;
# PROBLEM is kept in AMFMU_PROBLEM (amfmu_repair says it when it repairs); returns 1
amfmu_fail() {
  AMFMU_PROBLEM="$1"
  echo "setup: $1: $2" >&2
  return 1
}

# amfmu_require WHAT FOUND NEED WHY FIX: the check itself: WHAT (a program, with what it is)
# reported version FOUND (empty: it did not run); WHY needs >= NEED; FIX is the command
amfmu_require() {
  local what="$1" found="$2" need="$3" why="$4" fix="$5"
  if [ -z "$found" ]; then
    amfmu_fail "$what reports no version (it does not run); $why needs >= $need" "$fix"
  elif ! amfmu_version_ge "$found" "$need"; then
    amfmu_fail "$what is $found; $why needs >= $need" "$fix"
  fi
}

# amfmu_rust_version ROOT: rust-version of [workspace.package] in ROOT/Cargo.toml
amfmu_rust_version() {
  awk '/^\[/ { s = ($0 == "[workspace.package]") }
       s && /^rust-version[ \t]*=/ { v = $0; sub(/^[^"]*"/, "", v); sub(/".*$/, "", v); print v; exit }' "$1/Cargo.toml"
}

# amfmu_check_python PYTHON [WHAT]: PYTHON (a command or path) is Python >= 3.11
amfmu_check_python() {
  local py="$1" what="${2:-}" found
  found="$("$py" -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null)" || found=""
  if [ -n "$what" ]; then
    # the venv's own Python (what: how to make it anew)
    amfmu_require "$py" "$found" "$AMFMU_PYTHON_MIN" "the harness" "$what"
  else
    amfmu_require "$py (Python)" "$found" "$AMFMU_PYTHON_MIN" "the harness (tomllib; libcosimpy has no older wheels)" \
      "set PYTHON to a newer one (PYTHON=python3.11 bash tools/test.sh; Debian 12: apt-get install python3 python3-venv)"
  fi
}

# the command that brings rustup's Rust up to date (a pinned older default included)
AMFMU_RUSTUP_FIX="rustup toolchain install stable && rustup default stable"

# amfmu_check_host_rust NEED: the build's cargo and rustc (RUSTC and CARGO when set, else on PATH)
amfmu_check_host_rust() {
  local need="$1" rustc="${RUSTC:-rustc}" cargo="${CARGO:-cargo}" fix path tool
  if command -v rustup >/dev/null; then
    fix="$AMFMU_RUSTUP_FIX"
  else
    fix="install Rust >= $need (rustup: $AMFMU_RUSTUP_FIX; or, as root, Debian's rustc-web and cargo-web: apt-get update && apt-get install rustc-web cargo-web)"
  fi
  for tool in "$rustc" "$cargo"; do
    if ! path="$(command -v "$tool")"; then
      amfmu_fail "no $tool on PATH; the workspace needs Rust >= $need (rust-version in Cargo.toml)" "$fix"
      return 1
    fi
    amfmu_require "$path (the build's $(basename "$tool"))" "$(amfmu_tool_version "$path")" "$need" \
      "the workspace (rust-version in Cargo.toml)" "$fix" || return 1
  done
}

# amfmu_win64_pick: the Rust the packager builds the win64 binaries with (tools/packager,
# Win64Toolchain::detect): AMFMU_WIN64_RUSTC and AMFMU_WIN64_CARGO when set; else the build's
# own rustc (RUSTC, else on PATH; the real one in its sysroot, not a rustup proxy) and cargo
# when that sysroot has the x86_64-pc-windows-gnu std (rustup target add); else Debian's
# rustc-web and cargo-web in /usr/bin. Sets AMFMU_W64_RUSTC, AMFMU_W64_CARGO and AMFMU_W64_KIND
# (env, rustup or debian).
amfmu_win64_pick() {
  local rustc cargo sysroot
  AMFMU_W64_RUSTC="" AMFMU_W64_CARGO="" AMFMU_W64_KIND=""
  if [ -n "${AMFMU_WIN64_RUSTC:-}" ] || [ -n "${AMFMU_WIN64_CARGO:-}" ]; then
    if [ -z "${AMFMU_WIN64_RUSTC:-}" ] || [ -z "${AMFMU_WIN64_CARGO:-}" ]; then
      amfmu_fail "AMFMU_WIN64=1: only one of AMFMU_WIN64_CARGO and AMFMU_WIN64_RUSTC is set" "set both, or neither (the packager then picks the toolchain)"
      return 1
    fi
    AMFMU_W64_RUSTC="$AMFMU_WIN64_RUSTC" AMFMU_W64_CARGO="$AMFMU_WIN64_CARGO" AMFMU_W64_KIND=env
    return 0
  fi
  rustc="${RUSTC:-$(command -v rustc || true)}"
  cargo="${CARGO:-$(command -v cargo || true)}"
  if [ -n "$rustc" ] && [ -n "$cargo" ]; then
    sysroot="$("$rustc" --print sysroot 2>/dev/null)" || sysroot=""
    if [ -n "$sysroot" ] && [ -d "$sysroot/lib/rustlib/$AMFMU_WIN64_TARGET/lib" ]; then
      [ -f "$sysroot/bin/rustc" ] && rustc="$sysroot/bin/rustc"
      AMFMU_W64_RUSTC="$rustc" AMFMU_W64_CARGO="$cargo" AMFMU_W64_KIND=rustup
      return 0
    fi
  fi
  AMFMU_W64_RUSTC="$AMFMU_DEBIAN_BIN/rustc" AMFMU_W64_CARGO="$AMFMU_DEBIAN_BIN/cargo" AMFMU_W64_KIND=debian
}

# amfmu_win64_found: the packager would find the picked toolchain (amfmu_win64_pick first) and
# build win64 without being asked: MinGW's gcc and strip on PATH, the rustc there, and for
# Debian's its cargo and std sources too
amfmu_win64_found() {
  local sysroot
  command -v x86_64-w64-mingw32-gcc >/dev/null && command -v x86_64-w64-mingw32-strip >/dev/null || return 1
  [ -f "$AMFMU_W64_RUSTC" ] || command -v "$AMFMU_W64_RUSTC" >/dev/null || return 1
  [ "$AMFMU_W64_KIND" = debian ] || return 0
  sysroot="$("$AMFMU_W64_RUSTC" --print sysroot 2>/dev/null)" || return 1
  [ -f "$AMFMU_W64_CARGO" ] && [ -f "$sysroot/lib/rustlib/src/rust/library/std/Cargo.toml" ]
}

# amfmu_check_win64_rust: the picked win64 Rust (amfmu_win64_pick first) is >= AMFMU_RUST_NEED,
# cargo and rustc both; Debian's: with the std sources of rustc's own version (rust-web-src)
amfmu_check_win64_rust() {
  local need="$AMFMU_RUST_NEED" fix what tool found sysroot src v
  local why="the workspace (rust-version in Cargo.toml)" alt="; or AMFMU_WIN64=0: linux64 only"
  case "$AMFMU_W64_KIND" in
    env) fix="point AMFMU_WIN64_RUSTC and AMFMU_WIN64_CARGO at Rust >= $need (or unset both: the packager then uses rustup's or Debian's)$alt" ;;
    rustup) fix="$AMFMU_RUSTUP_FIX && rustup target add $AMFMU_WIN64_TARGET$alt" ;;
    *) fix="as root: apt-get update && apt-get install --no-install-recommends ${AMFMU_RUST_DEBS[*]}$alt" ;;
  esac
  for tool in "$AMFMU_W64_RUSTC" "$AMFMU_W64_CARGO"; do
    what="$tool (the win64 cross toolchain's $(basename "$tool")"
    [ "$AMFMU_W64_KIND" = debian ] && what="$what, Debian's $(basename "$tool")-web"
    found="$(amfmu_tool_version "$tool")"
    amfmu_require "$what)" "$found" "$need" "$why" "$fix" || return 1
  done
  [ "$AMFMU_W64_KIND" = debian ] || return 0
  # std from its sources (-Zbuild-std): rust-web-src, of rustc-web's version
  found="$(amfmu_tool_version "$AMFMU_W64_RUSTC")"
  sysroot="$("$AMFMU_W64_RUSTC" --print sysroot 2>/dev/null)" || sysroot=""
  if [ ! -f "$sysroot/lib/rustlib/src/rust/library/std/Cargo.toml" ]; then
    amfmu_fail "$AMFMU_W64_RUSTC has no std sources ($sysroot/lib/rustlib/src/rust: Debian's rust-web-src); the win64 build compiles std from them" "$fix"
    return 1
  fi
  src="$(readlink -f "$sysroot/lib/rustlib/src/rust")"
  v="${src##*/}"
  case "$v" in
    rustc-*)
      v="${v#rustc-}"
      if [ "$v" != "$found" ]; then
        amfmu_fail "the std sources in $src are $v, $AMFMU_W64_RUSTC is $found; the win64 build needs them of one version" "$fix"
        return 1
      fi
      ;;
  esac
}

# amfmu_find_wine: the wine tests/wine runs (wine64 on PATH, /usr/lib/wine/wine64, wine)
amfmu_find_wine() {
  local c
  for c in "$(command -v wine64 || true)" "$AMFMU_DEBIAN_WINE" "$(command -v wine || true)"; do
    if [ -n "$c" ] && [ -f "$c" ]; then
      echo "$c"
      return 0
    fi
  done
  return 1
}

# amfmu_check_wine: that wine is >= 8.0
amfmu_check_wine() {
  local wine fix="as root: apt-get update && apt-get install --no-install-recommends wine64; or AMFMU_WIN64=0: linux64 only, no wine tests"
  if ! wine="$(amfmu_find_wine)"; then
    amfmu_fail "AMFMU_WIN64=1: no wine (wine64 on PATH, /usr/lib/wine/wine64 or wine) for tests/wine; it needs wine >= $AMFMU_WINE_MIN" "$fix"
    return 1
  fi
  amfmu_require "$wine (wine)" "$(amfmu_tool_version "$wine")" "$AMFMU_WINE_MIN" "tests/wine" "$fix"
}

# amfmu_find_chromium: the Chromium the harness runs (tools/amfmu/browser.py: CHROMIUM, else
# the first of chromium, chromium-browser, google-chrome-stable, google-chrome on PATH)
amfmu_find_chromium() {
  local c
  if [ -n "${CHROMIUM:-}" ]; then
    command -v "$CHROMIUM" || { [ -f "$CHROMIUM" ] && echo "$CHROMIUM"; }
    return
  fi
  for c in chromium chromium-browser google-chrome-stable google-chrome; do
    command -v "$c" && return 0
  done
  return 1
}

# amfmu_check_chromium: that Chromium is >= 92
amfmu_check_chromium() {
  local chromium fix="as root: apt-get update && apt-get install chromium (or set CHROMIUM to a newer Chrome/Chromium)"
  if ! chromium="$(amfmu_find_chromium)"; then
    amfmu_fail "no Chromium (${CHROMIUM:+CHROMIUM=$CHROMIUM, }chromium, chromium-browser, google-chrome-stable, google-chrome) for the replay's browser test; it needs Chromium >= $AMFMU_CHROMIUM_MIN" "$fix"
    return 1
  fi
  amfmu_require "$chromium (Chromium)" "$(amfmu_tool_version "$chromium")" "$AMFMU_CHROMIUM_MIN" \
    "the replay's browser test (tests/test_replay.py)" "$fix"
}

# amfmu_is_root: running as root with apt-get (then the set-up installs Debian's packages)
amfmu_is_root() {
  [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null
}

# amfmu_deb_installed PACKAGE: dpkg has PACKAGE installed
amfmu_deb_installed() {
  dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

# amfmu_deb_min PACKAGE: the oldest version of Debian's PACKAGE that will do (empty: any)
amfmu_deb_min() {
  case "$1" in
    rustc-web | cargo-web | rust-web-src) echo "$AMFMU_RUST_NEED" ;;
    wine64) echo "$AMFMU_WINE_MIN" ;;
    chromium) echo "$AMFMU_CHROMIUM_MIN" ;;
  esac
}

# amfmu_apt_refresh: apt-get update, once per set-up, before the first install (stale lists
# install stale versions: rustc-web 1.85 from bookworm instead of bookworm-security's)
amfmu_apt_refresh() {
  [ -n "${AMFMU_APT_REFRESHED:-}" ] && return 0
  AMFMU_APT_REFRESHED=1
  echo "setup: refreshing Debian's package lists (apt-get update)" >&2
  apt-get update -qq >/dev/null 2>&1 || echo "setup: apt-get update failed; going on with the package lists as they are" >&2
}

# amfmu_apt_candidates_ok PACKAGE...: what apt would install of each PACKAGE is recent enough
# (amfmu_deb_min), checked before a download of hundreds of MB
amfmu_apt_candidates_ok() {
  local p need cand all="$*"
  for p in "$@"; do
    need="$(amfmu_deb_min "$p")"
    [ -n "$need" ] || continue
    cand="$(apt-cache policy "$p" 2>/dev/null | awk '$1 == "Candidate:" { print $2; exit }')"
    if [ -z "$cand" ] || [ "$cand" = "(none)" ]; then
      amfmu_fail "Debian's package lists have no $p (apt-cache policy $p, after apt-get update); this needs $p >= $need" \
        "add Debian 12 (bookworm, bookworm-security) to apt's sources, then apt-get update${AMFMU_W64_HINT:-}"
      return 1
    fi
    if ! amfmu_version_ge "$(amfmu_deb_upstream "$cand")" "$need"; then
      amfmu_fail "Debian's $p is $cand in the package lists, even after apt-get update; this needs $p >= $need" \
        "add Debian 12's security updates (bookworm-security) to apt's sources, then apt-get update && apt-get install $all${AMFMU_W64_HINT:-}"
      return 1
    fi
  done
}

# amfmu_apt_install WHAT [--with-recommends] PACKAGE...: as root, installs (or upgrades)
# Debian's PACKAGEs for WHAT: the lists refreshed first (once), the candidates' versions checked
# (amfmu_deb_min), and nothing removed
amfmu_apt_install() {
  local what="$1" removes
  local -a opts=(--no-install-recommends)
  shift
  if [ "${1:-}" = --with-recommends ]; then
    opts=()
    shift
  fi
  amfmu_apt_refresh
  amfmu_apt_candidates_ok "$@" || return 1
  removes="$(apt-get install -s "${opts[@]}" "$@" 2>/dev/null | awk '/^Remv /{ printf " %s", $2 }')"
  if [ -n "$removes" ]; then
    amfmu_fail "installing $* would remove$removes (rustc-web, for one, conflicts with Debian's rustc); not done: the set-up removes nothing" \
      "install them yourself (apt-get install ${opts[*]} $*)${AMFMU_W64_HINT:-}"
    return 1
  fi
  echo "setup: installing Debian's $* ($what)" >&2
  if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${opts[@]}" "$@" >/dev/null 2>&1; then
    amfmu_fail "could not install $* ($what)" "apt-get install ${opts[*]} $* (as root)${AMFMU_W64_HINT:-}"
    return 1
  fi
}

# amfmu_repair CHECK [WHAT [--with-recommends] PACKAGE...]: runs CHECK (an amfmu_check_*
# function); when it fails and PACKAGEs are given, as root, installs or upgrades Debian's
# PACKAGEs (amfmu_apt_install, for WHAT) and runs CHECK again. One message when it still fails
# (the fix in it), an "installing" line when it repairs, nothing when it passes.
amfmu_repair() {
  local check="$1"
  shift
  AMFMU_PROBLEM=""
  "$check" 2>/dev/null && return 0
  if [ "$#" -gt 1 ] && amfmu_is_root; then
    echo "setup: $AMFMU_PROBLEM" >&2
    amfmu_apt_install "$@" || return 1
  fi
  "$check"
}
