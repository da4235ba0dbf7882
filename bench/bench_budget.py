#!/usr/bin/env python3
"""Wall time of the Co-Simulation calls that run into the edge of the model's domain or out of
their work budget (issue 13), on dist/StewartPneumatic.fmu:

    .venv/bin/python bench/bench_budget.py [--repeat 20]

  held valve : valve 1 at -10 V with the paper valve (valveModel = 1), 10 ms steps; the step
               across t = 0.2078 s (chamber p of leg 1 empties), restored and repeated
  1e7 N      : F_ext[3] = 1e7 N, 1 ms steps from rest: the second (chamber p of leg 6 empties)
  soft stop  : k_stop = 1 N/m, valve 1 at +10 V (physical valve), 10 ms steps: the step in which
               leg 1 reaches the end of its length range (the collapse rule, docs/model.md 12)
  budget     : cs.h_max = 1e-7 s, one 1 s step (asks for 1e7 internal steps; the budget stops it)
  stiff stop : k_stop = 1e11 N/m, valves 1 and 2 at +-10 V, 1 ms steps: the step of leg 1's stop
               impact that needs more model evaluations than the budget's 20 000 (t = 0.268 s)
Prints the median and the largest wall time per call (perf_counter; the machine's load counts)."""
import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from harness import CSInstance, FMICallException  # noqa: E402

FMU = ROOT / "dist" / "StewartPneumatic.fmu"


def _init(a):
    ip = {"valveModel": 1} if "valveModel" in a.vr else None
    a.initialize(int_params=ip)


def timed_failure(a, h):
    t0 = time.perf_counter()
    try:
        a.fmu.doStep(currentCommunicationPoint=a.time, communicationStepSize=h)
        ok = True
    except FMICallException:
        ok = False
    return time.perf_counter() - t0, ok


def repeat_failing_step(a, h, repeat):
    """From the last state before the step of size h that fails (stepping while they succeed),
    that step again `repeat` times: its wall times and the last message."""
    while True:  # up to the last good point
        s = a.fmu.getFMUstate()
        t, ok = timed_failure(a, h)
        if not ok:
            break
        a.time += h
    times = []
    for _ in range(repeat):
        a.fmu.setFMUstate(s)
        times.append(timed_failure(a, h)[0])
    return times, a.texts()[-1]


def case_held_valve(repeat):
    a = CSInstance(FMU)
    _init(a)
    a.set_named({"u[1]": -10.0})
    return repeat_failing_step(a, 0.01, repeat)


def case_soft_stop(repeat):
    a = CSInstance(FMU)
    a.initialize(params={"k_stop": 1.0})
    a.set_named({"u[1]": 10.0})
    return repeat_failing_step(a, 0.01, repeat)


def case_force(repeat):
    a = CSInstance(FMU)
    _init(a)
    a.set_named({"F_ext[3]": 1e7})
    a.step(1e-3)  # the first millisecond is fine
    s = a.fmu.getFMUstate()
    times = []
    for _ in range(repeat):
        a.fmu.setFMUstate(s)
        times.append(timed_failure(a, 1e-3)[0])
    return times, a.texts()[-1]


def case_stiff_stop(repeat):
    a = CSInstance(FMU)
    a.initialize(params={"k_stop": 1e11}, inputs={"u[1]": 10.0, "u[2]": -10.0})
    return repeat_failing_step(a, 1e-3, repeat)


def case_budget(repeat):
    a = CSInstance(FMU)
    _init(a)
    a.set_named({"u[3]": 1.0, "cs.h_max": 1e-7})
    s = a.fmu.getFMUstate()
    times = []
    for _ in range(repeat):
        a.fmu.setFMUstate(s)
        times.append(timed_failure(a, 1.0)[0])
    return times, a.texts()[-1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=20)
    n = ap.parse_args().repeat
    for name, fn, reps in [("held valve", case_held_valve, n), ("1e7 N", case_force, n), ("soft stop", case_soft_stop, n),
                             ("stiff stop", case_stiff_stop, n), ("budget", case_budget, max(3, n // 5))]:
        times, msg = fn(reps)
        print(f"{name:11s}: median {1e3 * statistics.median(times):7.1f} ms, max {1e3 * max(times):7.1f} ms "
              f"({reps} calls) | {msg[:160]}")


if __name__ == "__main__":
    main()
