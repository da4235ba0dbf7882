#!/usr/bin/env python3
"""How much of a plain fmpy Co-Simulation run is the model:
    .venv/bin/python bench/bench_fmpy.py [--duration 10] [--repeat 3]
1. the closed loop of examples/default_scenario.py runs once and its valve voltages (one per
   1 ms sample) are kept (as in bench/bench_scenario.py);
2. fmpy.simulate_fmu replays them through Co-Simulation (1 ms communication steps and output,
   the inputs held: fmpy's input table with a doubled time point at each change), once with
   dist/StewartPneumatic.fmu at each cs.method, and once with a trivial one-state FMU built here
   (bench/trivial_fmu/trivial.c: x' = u - x, one Euler step per fmi2DoStep, nothing else) through
   the same call with the same input table and 10 outputs: its wall time is fmpy's own cost of
   the run (input interpolation, 10000 fmi2SetReal/fmi2DoStep/fmi2GetReal calls through ctypes,
   result recording).
Reported: wall time of each run (min and median of --repeat runs, including unzipping and
instantiation), and the model's share = 1 - trivial / StewartPneumatic.
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "examples", ROOT / "tests", ROOT / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from bench_scenario import closed_loop_voltages  # noqa: E402
from harness import INPUT_NAMES, held_input_signal  # noqa: E402

TRIVIAL_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Trivial" guid="{trivial-bench}" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Trivial" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs><InitialUnknowns><Unknown index="1"/></InitialUnknowns></ModelStructure>
</fmiModelDescription>
"""
OUT = ["pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma"] + [f"leg[{i}].d" for i in range(1, 5)]


def build_trivial(out_dir: Path) -> Path:
    import fmpy
    inc = Path(fmpy.__file__).parent / "c-code"
    so = out_dir / "Trivial.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", f"-I{inc}", "-o", str(so),
                    str(ROOT / "bench" / "trivial_fmu" / "trivial.c")], check=True)
    fmu = out_dir / "Trivial.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", TRIVIAL_MD)
        z.write(so, "binaries/linux64/Trivial.so")
    return fmu


def timed(fn, repeat):
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return min(walls), statistics.median(walls)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fmu", type=Path, default=ROOT / "dist" / "StewartPneumatic.fmu")
    a = ap.parse_args(argv)
    from fmpy import simulate_fmu

    t, U, _, _ = closed_loop_voltages(a.duration)
    inputs = np.zeros((len(t), 12))
    inputs[:, :6] = U
    sig = held_input_signal(t, inputs)
    # the trivial FMU gets a table of the same shape: one input column per row of the original
    tsig = np.zeros(len(sig), dtype=[("time", np.float64), ("u", np.float64)])
    tsig["time"], tsig["u"] = sig["time"], sig["u[1]"]
    kw = dict(fmi_type="CoSimulation", stop_time=float(t[-1]), output_interval=float(t[1] - t[0]),
              record_events=False)
    rows = []
    with tempfile.TemporaryDirectory(prefix="sp_trivial_") as d:
        trivial = build_trivial(Path(d))
        rows.append(("trivial one-state FMU (fmpy's own cost)",
                     timed(lambda: simulate_fmu(str(trivial), input=tsig, output=["x"] * len(OUT), **kw), a.repeat)))
        for name, m in (("auto", 1), ("explicit", 2), ("implicit", 3), ("bdf", 4)):
            rows.append((f"StewartPneumatic, cs.method = {name}",
                         timed(lambda: simulate_fmu(str(a.fmu), input=sig, output=OUT,
                                                    start_values={"cs.method": m}, **kw), a.repeat)))
    base = rows[0][1][1]
    print(f"fmpy.simulate_fmu, Co-Simulation, {a.duration:g} s of the default scenario's valve voltages, "
          f"1 ms steps and output, {a.repeat} runs each")
    print(f"{'run':44s} {'min [s]':>8s} {'median [s]':>11s} {'model share':>12s}")
    for name, (mn, med) in rows:
        share = "" if name.startswith("trivial") else f"{100 * (1 - base / med):11.0f}%"
        print(f"{name:44s} {mn:8.3f} {med:11.3f} {share:>12s}")


if __name__ == "__main__":
    main()
