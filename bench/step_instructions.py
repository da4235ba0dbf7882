#!/usr/bin/env python3
"""Instructions per 1 ms fmi2DoStep, the load-independent cost figure (issue 9), for each
scenario of bench_dostep, measured with callgrind:

    .venv/bin/python bench/step_instructions.py [--method auto] [--steps 400] [--build build/release]

For each scenario: valgrind --tool=callgrind on `bench_dostep 1 <method> <scenario>` and on
`bench_dostep 1+N ...`; the difference over N is the cost of one step with the initialisation
(instantiation, initial equilibrium, the first step's start) cancelled. `replay` needs
build/default_scenario_u.txt (bench/replay_inputs.py writes it).

Callgrind counts a `rep movsb` copy once per byte: the copy of the instance state that a failed
end-point evaluation would restore (about 10 kB per step) counts as about 10 k instructions
though it takes a few hundred cycles, which is most of the `rest` figure."""
import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ["moving", "rest", "smooth", "endstop", "replay"]


def instructions(exe: Path, steps: int, method: str, scenario: str, env: dict) -> int:
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={d}/cg.out",
                            str(exe), str(steps), method, scenario],
                           capture_output=True, text=True, env=env)
    if r.returncode != 0:
        sys.exit(f"bench_dostep {steps} {method} {scenario} failed:\n{r.stdout}\n{r.stderr}")
    m = re.search(r"Collected : (\d+)", r.stderr)
    return int(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--method", default="auto")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--build", default=str(ROOT / "build" / "release"))
    ap.add_argument("scenarios", nargs="*", default=SCENARIOS)
    a = ap.parse_args()
    exe = Path(a.build) / "bench_dostep"
    if not exe.exists():
        sys.exit(f"{exe} missing: cmake --build {a.build} (./run.sh test makes it)")
    env = dict(os.environ)
    env.setdefault("SP_REPLAY_FILE", str(ROOT / "build" / "default_scenario_u.txt"))
    print(f"instructions per 1 ms fmi2DoStep, cs.method = {a.method}, "
          f"(callgrind of {a.steps + 1} steps - of 1 step) / {a.steps}")
    for sc in a.scenarios:
        if sc == "replay" and not Path(env["SP_REPLAY_FILE"]).exists():
            print(f"{sc:8s}  skipped: {env['SP_REPLAY_FILE']} missing (bench/replay_inputs.py writes it)")
            continue
        i1 = instructions(exe, 1, a.method, sc, env)
        iN = instructions(exe, a.steps + 1, a.method, sc, env)
        print(f"{sc:8s}  {(iN - i1) / a.steps / 1e3:8.1f} k")
    return 0


if __name__ == "__main__":
    sys.exit(main())
