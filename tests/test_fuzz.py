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
