#!/usr/bin/env bash
# Sets up Mitsuba 3 for tools/mitsuba/render.py and tests/mitsuba.rs, idempotently:
#   a Python venv (default: <cargo target dir>/mitsuba-venv, where tests/mitsuba.rs looks for it;
#   PRTRACER_MITSUBA_VENV overrides) with `pip install mitsuba numpy`, and, when run as root on
#   Debian/Ubuntu without a libLLVM >= 19, `apt-get install libllvm19` for the llvm_ad_rgb variant
#   (without it render.py falls back to the slower scalar_rgb).
# Exits non-zero when Mitsuba cannot be imported at the end (no network, no python3 venv, ...);
# the tests then skip and say why.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
target=${CARGO_TARGET_DIR:-$repo/target}
case $target in /*) ;; *) target=$repo/$target ;; esac
VENV=${PRTRACER_MITSUBA_VENV:-$target/mitsuba-venv}
# The version the conventions in README.md were checked against (MITSUBA_VERSION= for the newest).
MITSUBA_VERSION=${MITSUBA_VERSION-3.9.1}

have_llvm19() {
  ls /usr/lib/*/libLLVM*.so* /usr/lib/llvm-*/lib/libLLVM*.so* 2>/dev/null |
    grep -Eq 'libLLVM[-.]?(19|[2-9][0-9])|llvm-(19|[2-9][0-9])/'
}

if ! command -v python3 >/dev/null; then
  echo "setup.sh: no python3" >&2
  exit 1
fi
if [ ! -x "$VENV/bin/python" ]; then
  if ! python3 -m venv "$VENV" 2>/dev/null; then
    rm -rf "$VENV"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
      python3 -m venv "$VENV"
    else
      echo "setup.sh: python3 -m venv failed (Debian: apt-get install python3-venv)" >&2
      exit 1
    fi
  fi
fi
pkg=mitsuba${MITSUBA_VERSION:+==$MITSUBA_VERSION}
if ! "$VENV/bin/python" -c "import mitsuba, numpy" 2>/dev/null; then
  "$VENV/bin/pip" install -q --disable-pip-version-check "$pkg" numpy
fi
if ! have_llvm19; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null; } ||
      echo "setup.sh: could not install libllvm19; Mitsuba will use the scalar_rgb variant" >&2
  else
    echo "setup.sh: no libLLVM >= 19 (Debian: apt-get install libllvm19); Mitsuba will use scalar_rgb" >&2
  fi
fi
"$VENV/bin/python" -c "import mitsuba as mi; print('mitsuba', mi.__version__, 'in', '$VENV')"
