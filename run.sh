#!/usr/bin/env bash
# StewartPneumatic quick start.
#   ./run.sh demo   set up (Python venv; system packages gcc, cmake, SUNDIALS, valgrind + libc6-dbg, clang if missing),
#                   build dist/StewartPneumatic.fmu
#                   and run the default scenario: results/default_scenario.csv and .png
#   ./run.sh test   set up, build, and run the whole test suite
set -euo pipefail
cd "$(dirname "$0")"
VENV=.venv

setup_system() {
  local missing=()
  command -v gcc >/dev/null || missing+=(gcc)
  [ -x /usr/bin/cmake ] || command -v cmake >/dev/null || missing+=(cmake)
  command -v valgrind >/dev/null || missing+=(valgrind)
  # valgrind needs glibc's debug symbols (an unstripped ld.so) or it refuses to start
  dpkg -s libc6-dbg >/dev/null 2>&1 || missing+=(libc6-dbg)
  command -v clang >/dev/null || missing+=(clang)   # libFuzzer + ASan/UBSan harness, tests/fuzz
  command -v nm >/dev/null || missing+=(binutils)
  [ -f /usr/include/cvode/cvode.h ] && [ -f /usr/lib/x86_64-linux-gnu/libsundials_cvode.a ] || missing+=(libsundials-dev)
  if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ]; then
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
    else
      echo "run.sh: please install: ${missing[*]}" >&2; exit 1
    fi
  fi
}

setup_python() {
  if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
  fi
  if ! cmp -s requirements.txt "$VENV/.requirements.installed"; then
    "$VENV/bin/python" -m pip install -q --upgrade pip
    "$VENV/bin/python" -m pip install -q -r requirements.txt
    cp requirements.txt "$VENV/.requirements.installed"
  fi
}

cmd="${1:-demo}"
setup_system
setup_python
"$VENV/bin/python" build_fmu.py
case "$cmd" in
  demo) "$VENV/bin/python" examples/default_scenario.py ;;
  test) shift || true; "$VENV/bin/python" -m pytest -q "$@" ;;
  *) echo "usage: ./run.sh [demo|test]" >&2; exit 2 ;;
esac
