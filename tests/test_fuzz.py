"""The short fuzz campaign of CI (issue 13): tests/fuzz/fuzz_fmi.c built with clang's libFuzzer,
ASan and UBSan, run from the seed corpus with a fixed seed; fails on any crash, sanitizer report,
leak, timeout (-timeout=2 per input) or harness invariant (fmi2OK with a non-finite value, an
unescaped '%' in a log message, an own FMU state refused). The long campaign and its figures:
docs/validation.md."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNS = 400  # ~1-3 min on the 2-core machine, depending on its load


@pytest.mark.skipif(shutil.which("clang") is None and os.environ.get("CI") != "true",
                    reason="clang not installed (./run.sh installs it; in CI its absence fails)")
def test_short_fuzz_campaign_is_clean(tmp_path):
    p = subprocess.run([sys.executable, str(ROOT / "tests" / "fuzz" / "run_fuzz.py"), "--runs", str(RUNS),
                        "--seed", "1", "--work", str(tmp_path)], capture_output=True, text=True, timeout=1200)
    summary = [line for line in p.stdout.splitlines() if line.startswith("FUZZ SUMMARY")]
    assert p.returncode == 0 and summary and "result=clean" in summary[0], p.stdout[-5000:] + p.stderr[-2000:]
    execs = int(summary[0].split("executions=")[1].split()[0])
    assert execs >= RUNS, summary[0]


def test_seed_corpus_is_what_make_seeds_writes(tmp_path):
    """The corpus in the repository is reproducible from tests/fuzz/make_seeds.py."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_seeds", ROOT / "tests" / "fuzz" / "make_seeds.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.OUT = tmp_path
    mod.main()
    ours = {f.name: f.read_bytes() for f in (ROOT / "tests" / "fuzz" / "corpus").iterdir()}
    fresh = {f.name: f.read_bytes() for f in tmp_path.iterdir()}
    assert ours == fresh


@pytest.mark.skipif(shutil.which("clang") is None and os.environ.get("CI") != "true",
                    reason="clang not installed (./run.sh installs it; in CI its absence fails)")
def test_regression_inputs_run_clean_and_quickly():
    """Each input of a past finding (tests/fuzz/regressions/) runs once through the sanitized
    harness: no report, and well within the campaign's 2 s per input. ten_huge_steps: ten
    fmi2DoStep calls with h = 1e308, each working until the FMU's budget (~130 ms here), took
    2.1 s under load before the harness passed on one huge step per input (measured after: 0.16 s)."""
    import time
    sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
    import run_fuzz
    exe = run_fuzz.build()
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    inputs = sorted((ROOT / "tests" / "fuzz" / "regressions").iterdir())
    assert inputs
    for f in inputs:
        t0 = time.perf_counter()
        r = subprocess.run([str(exe), str(f)], capture_output=True, text=True, timeout=60, env=env)
        wall = time.perf_counter() - t0
        assert r.returncode == 0 and not any(b in r.stderr for b in run_fuzz.BAD), (f.name, r.stderr[-3000:])
        assert wall < 1.0, (f.name, wall)  # 2 s is the campaign's timeout; 1 s leaves room for load
