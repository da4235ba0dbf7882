#!/usr/bin/env python3
"""Wall time of the default scenario: the FMU (Co-Simulation and Model Exchange) vs the Python
reference (Radau).

    .venv/bin/python bench/bench_scenario.py [--duration 5] [--rtol 1e-6] [--no-reference]

The reference model cannot easily run the closed loop, so all run the same OPEN-loop replay:

1. the closed loop of examples/default_scenario.py runs once (FMU as a Co-Simulation slave, 1 ms
   fmi2DoStep) and its valve voltages u_k (one per 1 ms sample, held on [t_k, t_k+1)) are kept;
2. (a) fmpy.simulate_fmu replays them through Co-Simulation (the FMU's own integrator, cs.method, docs/model.md 13; tolerance
   rtol passed by fmi2SetupExperiment), output_interval = 1e-3;
   (b) stewartpneumatic.simulate_held replays them through Model Exchange with fmpy's CVODE
   (inputs held exactly, CVODE restarted at each sample and state event);
   (c) reference.simulate replays them on the same grid (rows held piecewise constant, the
   hybrid stick-slip model with its own event loop over scipy's Radau, atol = rtol * nominal).

Reported: wall time of each replay (including unzipping and instantiation: what a user's call
costs), the real-time factor, and the max |pose.z|, |pose.gamma| differences from the first
replay (and between that replay and the closed loop it replays, a self-check: same FMU, same
interface, same held inputs, so it should be 0).
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "examples", ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import default_scenario as ds  # noqa: E402
from harness import INPUT_NAMES, held_input_signal  # noqa: E402  (shared with the tests)

def closed_loop_voltages(duration):
    """Run the closed loop; returns (t_grid, U[n, 6], recorded closed-loop result, metrics)."""
    with tempfile.TemporaryDirectory(prefix="sp_bench_") as d:
        res = ds.run(duration=duration, out_dir=d, plot=False)
    rec = res["result"]
    U = np.column_stack([rec[f"u[{i}]"] for i in range(1, 7)])
    return rec["time"].copy(), U, rec, res


def replay_fmpy(fmu_path, t, inputs, rtol):
    from fmpy import simulate_fmu
    sig = held_input_signal(t, inputs)
    t0 = time.perf_counter()
    r = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=float(t[-1]),
                     output_interval=float(t[1] - t[0]),
                     relative_tolerance=rtol, input=sig, output=["pose.z", "pose.gamma"],
                     record_events=False)
    wall = time.perf_counter() - t0
    if len(r) != len(t) or np.max(np.abs(r["time"] - t)) > 1e-9:
        raise RuntimeError(f"fmpy result grid does not match the input grid ({len(r)} vs {len(t)} rows)")
    return {"z": np.asarray(r["pose.z"]), "gamma": np.asarray(r["pose.gamma"]), "wall": wall}


def replay_own_loop(fmu_path, t, inputs, rtol):
    """Same replay through stewartpneumatic.simulate_held (CVODE re-initialised at every sample
    and at every state event), the driver the default scenario uses."""
    from stewartpneumatic import simulate_held

    t0 = time.perf_counter()
    r = simulate_held(t, inputs, ["pose.z", "pose.gamma"], rtol=rtol, fmu_path=fmu_path, logging_on=False)
    return {"z": r["pose.z"], "gamma": r["pose.gamma"], "wall": time.perf_counter() - t0}


def replay_reference(t, inputs, rtol, method):
    import reference
    params = reference.load_params()
    t0 = time.perf_counter()
    r = reference.simulate(params, t, inputs, rtol=rtol, method=method)
    wall = time.perf_counter() - t0
    return {"z": np.asarray(r["pose.z"]), "gamma": np.asarray(r["pose.gamma"]), "wall": wall}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    ap.add_argument("--rtol", type=float, default=ds.RTOL, help="relative tolerance of both solvers")
    ap.add_argument("--method", default="Radau", help="solve_ivp method of the reference (Radau)")
    ap.add_argument("--no-reference", action="store_true", help="skip the (slow) reference replay")
    ap.add_argument("--fmu", type=Path, default=ds.FMU_PATH)
    a = ap.parse_args(argv)

    fmu_path = ds.ensure_fmu(a.fmu)
    t, U, rec, res = closed_loop_voltages(a.duration)
    inputs = np.zeros((len(t), 12))
    inputs[:, :6] = U
    print(f"closed loop ({a.duration:g} s, {len(t) - 1} samples of 1 ms): wall {res['wall_time_s']:.2f} s, "
          f"RMS z error {res['rms_z_mm']:.3f} mm, peak |u| {res['peak_u_V']:.2f} V")

    rows = []
    fm = replay_fmpy(fmu_path, t, inputs, a.rtol)
    rows.append(("FMU, simulate_fmu, CS (default cs.method)", fm))
    own = replay_own_loop(fmu_path, t, inputs, a.rtol)
    rows.append(("FMU, ME, fmpy's CVODE (simulate_held)", own))
    ref_error = None
    if not a.no_reference:
        try:
            rows.append((f"reference.simulate ({a.method})", replay_reference(t, inputs, a.rtol, a.method)))
        except Exception as e:  # the reference package may be unfinished
            ref_error = f"{type(e).__name__}: {e}"

    print(f"\nopen-loop replay of the closed-loop valve voltages, {a.duration:g} s, rtol {a.rtol:g}")
    hdr = f"{'run':38s} {'wall [s]':>9s} {'x real time':>12s} {'max|dz| vs fmpy [m]':>20s} {'max|dgamma| [rad]':>18s}"
    print(hdr)
    print("-" * len(hdr))
    for name, r in rows:
        dz = np.max(np.abs(r["z"] - fm["z"]))
        dg = np.max(np.abs(r["gamma"] - fm["gamma"]))
        print(f"{name:38s} {r['wall']:9.2f} {r['wall'] / a.duration:12.2f} {dz:20.3e} {dg:18.3e}")
    dz_cl = np.max(np.abs(fm["z"] - rec["pose.z"]))
    print(f"\nself-check: max |pose.z(fmpy replay) - pose.z(closed loop)| = {dz_cl:.3e} m")
    if ref_error:
        print(f"reference replay not run: {ref_error}")
    elif not a.no_reference:
        ref = rows[-1][1]
        print(f"max |pose.z(FMU) - pose.z(reference)| = {np.max(np.abs(ref['z'] - fm['z'])):.3e} m; "
              f"reference / FMU wall time = {ref['wall'] / fm['wall']:.1f}")
    return rows


if __name__ == "__main__":
    main()
