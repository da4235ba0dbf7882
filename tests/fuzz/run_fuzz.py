#!/usr/bin/env python3
"""Build the libFuzzer harness (tests/fuzz/fuzz_fmi.c, clang with ASan + UBSan) and run a
campaign on a copy of the seed corpus; exit 1 on any crash, sanitizer report, leak, timeout or
harness invariant violation, and print a summary line:

    FUZZ SUMMARY executions=N seconds=S exec_per_s=R cov=C ft=F corpus=K result=clean|FAILED

Short fixed-seed campaign (what CI runs, tests/test_fuzz.py):
    .venv/bin/python tests/fuzz/run_fuzz.py --runs 400 --seed 1
Long campaign (docs/validation.md; --jobs 2 runs two fuzzer processes on one shared corpus):
    .venv/bin/python tests/fuzz/run_fuzz.py --runs 1000000 --seed 13 --max-len 512 --jobs 2 --work build/fuzz/long
A crashing input is written to the work directory (crash-*, timeout-*, leak-*); reproduce it with
    build/fuzz/fuzz_fmi <file>        (FUZZ_TRACE=1 prints every fmi2DoStep and log message)
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
BUILD = ROOT / "build" / "fuzz"
BAD = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:", "ERROR: libFuzzer",
       "FUZZ INVARIANT VIOLATED", "SUMMARY: UndefinedBehaviorSanitizer", "==ERROR")


def fmi_headers():
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


def build(build_dir=BUILD):
    clang = shutil.which("clang")
    if not clang:
        sys.exit("run_fuzz.py: clang not found (Debian package clang; ./run.sh installs it)")
    cmake = "/usr/bin/cmake" if Path("/usr/bin/cmake").exists() else "cmake"
    subprocess.run([cmake, "-S", ROOT / "fmu_src", "-B", build_dir, "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
                    f"-DCMAKE_C_COMPILER={clang}", "-DSP_FUZZ=ON", "-DSP_BUILD_TESTS=OFF",
                    f"-DFMI_HEADERS_DIR={fmi_headers()}", f"-DPython3_EXECUTABLE={sys.executable}"],
                   check=True, capture_output=True)
    subprocess.run([cmake, "--build", build_dir, "--target", "fuzz_fmi"], check=True, capture_output=True)
    return build_dir / "fuzz_fmi"


def _job_result(log):
    """(executions, seconds, cov, ft, corpus, sanitizer reports, done, text) of one libFuzzer log."""
    text = log.read_text(errors="replace")
    m_done = re.search(r"Done (\d+) runs in (\d+) second", text)
    stats = re.findall(r"#(\d+)\s+\w+\s+cov: (\d+) ft: (\d+) corp: (\d+)", text)
    execs = int(m_done.group(1)) if m_done else (int(stats[-1][0]) if stats else 0)
    secs = int(m_done.group(2)) if m_done else 0
    cov, ft, corp = (int(stats[-1][1]), int(stats[-1][2]), int(stats[-1][3])) if stats else (0, 0, 0)
    return execs, secs, cov, ft, corp, [b for b in BAD if b in text], m_done is not None, text


def campaign(exe, work, runs, seed, timeout, max_len, max_total_time=0, jobs=1):
    """jobs > 1: that many fuzzer processes on one shared corpus (libFuzzer reloads it every
    second, so each job sees the others' finds), seeds seed, seed + 1, ..., the runs split
    between them; the summary adds up their executions and gives the largest coverage counters
    of a job (libFuzzer reports no union)."""
    work = Path(work)
    corpus = work / "corpus"
    if corpus.exists():
        shutil.rmtree(corpus)
    shutil.copytree(HERE / "corpus", corpus)  # the repository's seeds stay as they are
    for f in (HERE / "regressions").iterdir():  # the inputs of past findings seed it too
        shutil.copy(f, corpus / f.name)
    cmd = [str(exe), str(corpus), f"-timeout={timeout}",
           f"-max_len={max_len}", "-rss_limit_mb=2048", "-detect_leaks=1", "-print_final_stats=1",
           f"-artifact_prefix={work}/"]
    if max_total_time:
        cmd.append(f"-max_total_time={max_total_time}")
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    running = []
    for k in range(jobs):
        log = work / ("fuzz.log" if jobs == 1 else f"fuzz-{k}.log")
        n = runs // jobs + (1 if k < runs % jobs else 0)
        f = open(log, "w")
        running.append((subprocess.Popen(cmd + [f"-runs={n}", f"-seed={seed + k}"], stdout=f,
                                         stderr=subprocess.STDOUT, env=env), f, log))
    ok, execs, secs, cov, ft, corp, failed = True, 0, 0, 0, 0, 0, []
    for p, f, log in running:
        p.wait()
        f.close()
        e, s_, c, t, k, bad, done, text = _job_result(log)
        execs, secs, cov, ft, corp = execs + e, max(secs, s_), max(cov, c), max(ft, t), max(corp, k)
        if p.returncode != 0 or bad or not done:
            ok = False
            failed.append((log, p.returncode, bad, text))
    artifacts = sorted(str(a) for a in work.glob("*-*") if a.name.split("-")[0] in ("crash", "leak", "timeout", "oom"))
    ok = ok and not artifacts
    rate = execs / secs if secs else float("nan")
    print(f"FUZZ SUMMARY executions={execs} seconds={secs} exec_per_s={rate:.0f} cov={cov} ft={ft} "
          f"corpus={corp} result={'clean' if ok else 'FAILED'}" + (f" jobs={jobs}" if jobs > 1 else ""))
    if not ok:
        print(f"artifacts: {artifacts}")
        for log, rc, bad, text in failed:
            print(f"return code {rc}; reports: {bad}; log: {log}")
            print(text[-4000:])
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=int, default=2, help="libFuzzer -timeout per input, s")
    ap.add_argument("--max-len", type=int, default=1024)
    ap.add_argument("--max-total-time", type=int, default=0)
    ap.add_argument("--work", default=str(BUILD / "campaign"))
    ap.add_argument("--jobs", type=int, default=1, help="fuzzer processes on one shared corpus")
    a = ap.parse_args()
    exe = build()
    Path(a.work).mkdir(parents=True, exist_ok=True)
    sys.exit(0 if campaign(exe, a.work, a.runs, a.seed, a.timeout, a.max_len, a.max_total_time, a.jobs) else 1)


if __name__ == "__main__":
    main()
