"""The C physics' own unit tests (tests/c/test_physics.c), the FMI glue's directional
derivatives and FMU-state paths (tests/c/test_fmi_glue.c) and the ME/CS hot paths (the benchmark
harnesses: instantiate, initialise, evaluate or step, free), built with AddressSanitizer + UBSan,
and the release build under valgrind memcheck."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _passed_line(out):
    m = re.search(r"^(\d+) passed, (\d+) failed$", out, re.M)
    assert m, out
    return int(m.group(1)), int(m.group(2))


@pytest.fixture(scope="module")
def asan_build():
    build = ROOT / "build" / "asan"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--sanitize", "--build-dir", str(build)],
                   check=True, capture_output=True)
    return build


def _run(cmd, **env):
    e = dict(os.environ, **env)
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=e)


@pytest.mark.parametrize("prog,min_checks", [("test_physics", 4000), ("test_fmi_glue", 80)])
def test_c_unit_tests_clean_under_asan_ubsan(asan_build, prog, min_checks):
    r = _run([asan_build / prog], ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
             UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    assert r.returncode == 0, r.stdout + r.stderr
    passed, failed = _passed_line(r.stdout)
    assert failed == 0 and passed >= min_checks
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr


@pytest.mark.parametrize("prog,args,needle", [
    ("bench_derivatives", ["3000"], "ns per call (3000 calls"),     # ME glue
    # CS glue + every integrator (cs.method) with events and end stops; auto's switches and
    # the implicit method's carried Jacobian in the stiff case
    ("bench_dostep", ["300", "all", "moving,rest,endstop"], "us per step (300 steps"),
    ("bench_dostep", ["100", "auto,implicit", "stiff"], "us per step (100 steps"),
])
def test_fmi_glue_clean_under_asan_ubsan(asan_build, prog, args, needle):
    r = _run([asan_build / prog, *args], ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
             UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    assert r.returncode == 0, r.stdout + r.stderr
    assert needle in r.stdout
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("prog,args", [("test_physics", []), ("test_fmi_glue", []), ("bench_derivatives", ["500"]),
                                       ("bench_dostep", ["50", "all", "moving,rest"]),
                                       ("bench_dostep", ["30", "auto", "stiff"])])
def test_clean_under_valgrind(fmu_path, prog, args):
    exe = ROOT / "build" / "release" / prog
    r = _run(["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
              "-q", exe, *args])
    assert r.returncode == 0, r.stdout + r.stderr
