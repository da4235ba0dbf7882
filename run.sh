#!/usr/bin/env bash
# StewartPneumatic quick start.
#   ./run.sh demo   set up (Python venv; system packages gcc, cmake, valgrind + libc6-dbg, mingw-w64,
#                   wine64, dpkg-dev and a deb-src line for SUNDIALS' and musl's source packages, clang, if missing),
#                   build dist/StewartPneumatic.fmu
#                   and run the default scenario: results/default_scenario.csv and .png
#   ./run.sh test   set up, build, and run the whole test suite
set -euo pipefail
cd "$(dirname "$0")"
VENV=.venv

DEB_SRC_LIST=/etc/apt/sources.list.d/stewartpneumatic-deb-src.sources

setup_system() {
  local missing=() update=0
  command -v gcc >/dev/null || missing+=(gcc)
  [ -x /usr/bin/cmake ] || command -v cmake >/dev/null || missing+=(cmake)
  command -v valgrind >/dev/null || missing+=(valgrind)
  # valgrind needs glibc's debug symbols (an unstripped ld.so) or it refuses to start
  dpkg -s libc6-dbg >/dev/null 2>&1 || missing+=(libc6-dbg)
  command -v clang >/dev/null || missing+=(clang)   # libFuzzer + ASan/UBSan harness, tests/fuzz
  command -v nm >/dev/null || missing+=(binutils)
  # dpkg-source unpacks Debian's SUNDIALS source package (tools/build_sundials.py)
  command -v dpkg-source >/dev/null || missing+=(dpkg-dev)
  command -v xz >/dev/null || missing+=(xz-utils)
  # the system SUNDIALS is not linked (the FMU carries its own build, tools/build_sundials.py);
  # it is installed so that the sources/ test can show that no system SUNDIALS header took part
  [ -f /usr/include/cvode/cvode.h ] || missing+=(libsundials-dev)
  # win64: MinGW-w64 cross compiler and Wine (tests the DLL headless)
  command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
  [ -x /usr/lib/wine/wine64 ] || command -v wine64 >/dev/null || missing+=(wine64)
  # SUNDIALS' source comes from Debian's source package: apt-get source needs a deb-src line
  # for the release the machine runs
  if ! grep -rqs '^Types: *deb-src\|^deb-src ' /etc/apt/sources.list /etc/apt/sources.list.d/; then
    if [ "$(id -u)" = 0 ]; then
      local suite
      suite=$(. /etc/os-release && echo "${VERSION_CODENAME:-bookworm}")
      printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
        "$suite" > "$DEB_SRC_LIST"
      update=1
    else
      echo "run.sh: warning: no deb-src line; tools/build_sundials.py and tools/build_libm.py need one unless their cache holds the sources" >&2
    fi
  fi
  if [ ${#missing[@]} -gt 0 ] || [ $update = 1 ]; then
    if [ "$(id -u)" = 0 ]; then
      apt-get update -qq
      [ ${#missing[@]} -eq 0 ] || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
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
  test) shift || true; "$VENV/bin/python" -m pytest -q --durations=15 "$@" ;;
  *) echo "usage: ./run.sh [demo|test]" >&2; exit 2 ;;
esac
