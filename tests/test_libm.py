"""The deterministic math library (issue 10): musl 1.2.3's libm, built by tools/build_libm.py and
linked statically into every binary of the FMU ahead of the system's libm.

- The linux64 binary imports no function that glibc's libm.so.6 exports and does not need
  libm.so.6 at all; the win64 DLL imports no C math function from msvcrt.dll (nor uses
  libmingwex's, checked from the link map); only the fmi2* functions are exported, so musl's
  sin, cos, ... stay inside (no clash with, and no interposition by, the host's libm).
- Both binaries were linked from the same musl members (the link maps), the FMU ships musl's
  licence, and <SourceFiles> lists the same members (sources/ reproduces the binary).
- The library is accurate: the functions the model and SUNDIALS call, at fixed-seed points,
  against mpmath at 60 digits, within the error bounds musl's sources state (see ULP_BOUND).
"""
import math
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import build_libm  # noqa: E402

GLIBC_LIBM = Path("/lib/x86_64-linux-gnu/libm.so.6")


def glibc_math_names() -> set:
    """Every function name glibc's libm.so.6 exports: the list of what must not be imported."""
    if not GLIBC_LIBM.exists():
        pytest.skip(f"{GLIBC_LIBM} not found (not a Debian x86-64 system)")
    out = subprocess.run(["nm", "-D", "--defined-only", str(GLIBC_LIBM)], capture_output=True, text=True,
                         check=True).stdout
    names = {line.split()[-1].split("@")[0] for line in out.splitlines() if line.split()[1:2] in (["T"], ["W"], ["i"])}
    assert {"sin", "cos", "sincos", "acos", "exp", "tanh", "pow", "sqrt", "fmin"} <= names
    return names


def test_linux64_binary_imports_no_math_function(unzipped):
    so = unzipped / "binaries" / "linux64" / "StewartPneumatic.so"
    undef = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True, text=True,
                           check=True).stdout
    imported = {line.split()[-1].split("@")[0] for line in undef.splitlines() if line.strip()}
    math_imports = sorted(imported & glibc_math_names())
    print("linux64 imports:", " ".join(sorted(imported)))
    assert math_imports == [], math_imports
    needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    assert "libm.so" not in needed
    defined = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                             check=True).stdout
    exported = [line.split()[-1] for line in defined.splitlines() if line.split()[1:2] == ["T"]]
    assert "fmi2DoStep" in exported and [e for e in exported if not e.startswith("fmi2")] == []


def test_win64_dll_imports_no_math_function(unzipped):
    if not shutil.which("x86_64-w64-mingw32-objdump"):
        pytest.skip("x86_64-w64-mingw32-objdump not installed (Debian binutils-mingw-w64-x86-64)")
    dll = unzipped / "binaries" / "win64" / "StewartPneumatic.dll"
    assert dll.exists()
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                         check=True).stdout
    imports = set()
    for block in out.split("DLL Name:")[1:]:
        for line in block.splitlines()[2:]:
            p = line.split()
            if len(p) < 3:
                break
            imports.add(p[2])
    assert "malloc" in imports        # the parse found the import table
    math_imports = sorted(imports & glibc_math_names())
    assert math_imports == [], math_imports


def musl_members(map_file: Path) -> list:
    text = map_file.read_text(errors="replace")
    return sorted(set(re.findall(rf"{re.escape(build_libm.LIBRARY)}\(([^)]+)\)", text)))


def test_both_platforms_link_the_same_musl_members_and_the_fmu_carries_them(unzipped):
    lin_map = ROOT / "build" / "release" / "StewartPneumatic.map"
    win_map = ROOT / "build" / "win64" / "StewartPneumatic.map"
    if not lin_map.exists():
        pytest.skip("build/release/StewartPneumatic.map not found: build with build_fmu.py")
    lin = musl_members(lin_map)
    assert {"sincos.o", "acos.o", "exp.o", "tanh.o", "pow.o"} <= set(lin), lin
    if win_map.exists():
        assert musl_members(win_map) == lin
        win_text = win_map.read_text(errors="replace")
        # MinGW's own math (libmingwex: exp, pow, sin/cos in x87 code) took no part
        for fn in ("exp", "pow", "cossin", "sin", "cos", "tanh", "acos"):
            assert f"libmingwex_a-{fn}.o" not in win_text, fn
    print(f"musl members linked ({len(lin)}):", " ".join(lin))
    src = unzipped / "sources" / build_libm.PREPARED
    for m in lin:
        wrapper = src / "sp_hidden" / m.replace(".o", ".c")
        assert wrapper.exists(), wrapper
        assert (src / "src" / "math" / m.replace(".o", ".c")).exists()
    lic = unzipped / "documentation" / "licenses" / f"musl-{build_libm.VERSION}-COPYRIGHT.txt"
    assert lic.exists() and "MIT" in lic.read_text()


# Accuracy bounds in ulps of the exact result, from musl 1.2.3's own sources: exp and pow (ARM
# optimized-routines) "ULP error: 0.511" and "0.52"; sin, cos, sincos, acos, expm1 (FreeBSD msun /
# fdlibm kernels) "error < 1 ulp"; tanh computes through expm1 and one division, so 1 ulp + 1 ulp
# (the quotient's rounding plus the propagated error of expm1) is its bound here.
ULP_BOUND = {"sin": 1.0, "cos": 1.0, "sincos_s": 1.0, "sincos_c": 1.0, "acos": 1.0, "exp": 0.52,
             "expm1": 1.0, "tanh": 2.0, "pow": 0.52}

HARNESS = r"""
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include <math.h>
void sincos(double, double *, double *);
static double rd(void) { uint64_t u; if (scanf("%lx", (unsigned long *)&u) != 1) return NAN;
                         double x; memcpy(&x, &u, 8); return x; }
static void wr(double x) { uint64_t u; memcpy(&u, &x, 8); printf("%016lx\n", (unsigned long)u); }
int main(void) {
    char fn[16]; int n;
    while (scanf("%15s %d", fn, &n) == 2) {
        for (int i = 0; i < n; i++) {
            double x = rd(), s, c;
            if (!strcmp(fn, "sin")) wr(sin(x));
            else if (!strcmp(fn, "cos")) wr(cos(x));
            else if (!strcmp(fn, "sincos_s")) { sincos(x, &s, &c); wr(s); }
            else if (!strcmp(fn, "sincos_c")) { sincos(x, &s, &c); wr(c); }
            else if (!strcmp(fn, "acos")) wr(acos(x));
            else if (!strcmp(fn, "exp")) wr(exp(x));
            else if (!strcmp(fn, "expm1")) wr(expm1(x));
            else if (!strcmp(fn, "tanh")) wr(tanh(x));
            else if (!strcmp(fn, "pow")) { double y = rd(); wr(pow(x, y)); }
        }
    }
    return 0;
}
"""


def _hex(x):
    return struct.pack("<d", float(x))[::-1].hex()     # the bits as "%016lx" prints them


def test_musl_functions_are_accurate_against_mpmath(tmp_path):
    mpmath = pytest.importorskip("mpmath")
    lib = build_libm.target_dir("linux64") / "lib" / build_libm.LIBRARY
    if not lib.exists():
        pytest.skip(f"{lib} not built (build_fmu.py builds it)")
    exe = tmp_path / "libm_harness"
    (tmp_path / "h.c").write_text(HARNESS)
    # the archive and nothing else: no -lm, so an unresolved math call fails the link
    subprocess.run(["gcc", "-O2", "-fno-builtin", "-std=gnu99", str(tmp_path / "h.c"), str(lib), "-o", str(exe)],
                   check=True)
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(exe)], capture_output=True, text=True).stdout
    assert not ({line.split()[-1].split("@")[0] for line in nm.splitlines() if line.strip()}
                & {"sin", "cos", "sincos", "acos", "exp", "expm1", "tanh", "pow"})
    rng = np.random.default_rng(20261216)
    n = 400
    trig = np.concatenate([rng.uniform(-4, 4, n // 2), rng.uniform(-1e3, 1e3, n // 4),
                           rng.uniform(-1e6, 1e6, n // 4)])          # incl. argument reduction
    cases = {"sin": trig, "cos": trig, "sincos_s": trig, "sincos_c": trig,
             "acos": rng.uniform(-1, 1, n), "exp": rng.uniform(-30, 30, n),
             "expm1": rng.uniform(-2, 2, n), "tanh": rng.uniform(-5, 5, n)}
    powx, powy = rng.uniform(0.05, 20, n), rng.uniform(-4, 4, n)
    lines = []
    for fn, xs in cases.items():
        lines.append(f"{fn} {len(xs)}")
        lines += [_hex(x) for x in xs]
    lines.append(f"pow {n}")
    for x, y in zip(powx, powy):
        lines += [_hex(x), _hex(y)]
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         check=True).stdout.split()
    vals = iter(struct.unpack("<d", bytes.fromhex(h)[::-1])[0] for h in out)
    mp = mpmath.mp
    mp.prec = 200
    exact_fn = {"sin": mpmath.sin, "cos": mpmath.cos, "sincos_s": mpmath.sin, "sincos_c": mpmath.cos,
                "acos": mpmath.acos, "exp": mpmath.exp, "expm1": mpmath.expm1, "tanh": mpmath.tanh}
    worst = {}

    def ulp_err(got, exact):
        return float(abs(mpmath.mpf(got) - exact) / mpmath.mpf(math.ulp(float(exact))))

    for fn, xs in cases.items():
        worst[fn] = max(ulp_err(next(vals), exact_fn[fn](mpmath.mpf(float(x)))) for x in xs)
    worst["pow"] = max(ulp_err(next(vals), mpmath.power(mpmath.mpf(float(x)), mpmath.mpf(float(y))))
                       for x, y in zip(powx, powy))
    print("musl libm max error in ulp:", {k: round(v, 3) for k, v in worst.items()})
    for fn, e in worst.items():
        assert e <= ULP_BOUND[fn], (fn, e)
