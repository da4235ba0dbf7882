#!/usr/bin/env python3
"""Write the default scenario's valve voltages for `bench_dostep ... replay`: one row of u[1..6]
per 1 ms step, as examples/default_scenario.py's controller applies them in its closed loop
through Co-Simulation (the same sequence tests/test_win64.py replays).

    .venv/bin/python bench/replay_inputs.py [--duration 5] [--out build/default_scenario_u.txt]
    SP_REPLAY_FILE=build/default_scenario_u.txt build/release/bench_dostep 5000 auto replay
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--out", default=str(ROOT / "build" / "default_scenario_u.txt"))
    a = ap.parse_args()
    from default_scenario import simulate_closed_loop
    rec, _, _ = simulate_closed_loop(a.duration, interface="cs")
    n = int(round(a.duration / 1e-3))
    U = np.column_stack([rec[f"u[{i}]"] for i in range(1, 7)])[:n]
    np.savetxt(a.out, U, fmt="%.17g")
    print(f"wrote {a.out}: {len(U)} steps")


if __name__ == "__main__":
    main()
