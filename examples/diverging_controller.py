#!/usr/bin/env python3
"""A diverging controller with a payload on both plant FMUs: where the default model ends and the
two-chamber model carries on (docs/model.md 8.4 and 8.5).

The controller is the default scenario's (examples/default_scenario.py: per-leg PID + leg-rate
feed-forward at 1 kHz, the heave + roll reference, stewartpneumatic.closed_loop) with the sign of
every gain flipped: positive feedback, the valves run into saturation and the platform is slammed
from stop to stop, with a payload on it (parameter m = the FMU's platform mass + payload). It is
the diverging case of the survival matrix (tests/survival.py, diverge:csplant:2:75 for 25 kg).
Both plants run as Co-Simulation slaves (stewartpneumatic.CSPlant, one 1 ms fmi2DoStep per
controller sample, the FMU's own integrator):

* dist/StewartPneumatic.fmu (the paper's model, mean chamber pressure held at p_m): a platform
  stopped at speed by the air cushion of a chamber compresses it far above p_s, and the fixed
  mean then pulls the other chamber down to p_floor (1 % of p_atm): the end of the model's domain
  (docs/model.md 8.4, 11). fmi2DoStep returns fmi2Discard, fmi2Terminated is true, the FMU logs
  the reason once; the run ends there (with 25 kg: at 0.896 s, leg 1's p_n);
* dist/StewartPneumaticTwoChamber.fmu (each chamber's pressure a state): the compressed chamber
  does not pull the other one down, the same loop carries on past the overload; the positive
  feedback then drives the legs to their joints' angle limits, where the joint stops (docs/model.md
  6.1) hold them: the platform is slammed from stop to stop for as long as the run lasts (with the
  stops off, jointModel = 1, it walked to the edge of its workspace and forward kinematics failed
  there, with 25 kg at 1.823 s).

    .venv/bin/python examples/diverging_controller.py [--duration 3] [--payload 25] [--out-dir results] [--no-plot]

Prints per plant how far the run got and how it ended (the FMU's logged message). Writes
<out-dir>/diverging_controller.png: one column per plant, from the top: the chamber pressures
p_p and p_n of the six legs (outputs of both FMUs; in the default one p_m +- p_d/2) with the
supply p_s and the atmosphere p_atm (the FMU's parameters), the pressure difference p_d, the
pistons' positions x_pos in their stroke, the joints' angles theta_A (solid) and theta_B (dashed)
with their limits theta_A_max, theta_B_max, the joint stops' moments M_A, M_B (0 out of contact),
the supply mass flow mdot_supply (the FMU's output: the sum over the legs of the flow drawn from
the supply, docs/model.md 8.2) and the valve commands; a dotted line marks where a run ended. <out-dir>/diverging_controller.npz holds the recorded
samples (keys "<plant>/<column>"), <out-dir>/diverging_controller.csv one line per plant (end
time, status, pressure range, the FMU's reason).
"""
import argparse
import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from stewartpneumatic.closed_loop import N_LEGS, Gains, run_closed_loop  # noqa: E402
from stewartpneumatic.plant import PLANTS, plant_fmu  # noqa: E402

DEFAULT_OUT_DIR = ROOT / "results"
LEGS = range(1, N_LEGS + 1)
PLANT_TITLES = {"default": "StewartPneumatic.fmu (mean pressure fixed at p_m)",
                "two": "StewartPneumaticTwoChamber.fmu (both chamber pressures states)"}
# recorded besides the loop's own columns: the chamber pressures, the pistons, the supply flow,
# and the velocities (the kinetic energy of the isentropic overshoot bound, docs/model.md 8.4)
# the joints: their angles and the stops' moments (docs/model.md 6.1)
OUTPUTS = ([f"leg[{i}].{q}" for q in ("p_p", "p_n", "p_d", "x_pos", "x_pos_dot", "theta_A", "theta_B", "M_A", "M_B")
            for i in LEGS]
           + ["mdot_supply", "vel[1]", "vel[2]", "vel[3]", "omega[1]", "omega[2]", "omega[3]"])
END_MARK = "fmi2Terminated is true"   # the FMU's message when a run ends (docs/model.md 11)


def flipped_gains(g=None):
    """The default gains with the sign of every gain flipped (the filter and anti-windup time
    constants kept): the diverging controller of tests/survival.py."""
    g = g or Gains()
    return Gains(Kp=-g.Kp, Ki=-g.Ki, Kd=-g.Kd, Kff=-g.Kff, Tf=g.Tf, Tt=g.Tt)


def parameters(fmu):
    """The FMU's parameters (start values of the modelDescription), by name."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu))
    return {v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.start is not None}


def run_plant(plant, duration=3.0, payload=25.0):
    """The diverging loop on one plant ("default" or "two"). Returns a dict: plant, fmu, par
    (parameters, m with the payload), rec (structured array, row k = t_k = k * 1 ms up to the
    last sample reached), status ('ok' or how it ended: closed_loop.ClosedLoopRun), end_time [s],
    ended_early, reason (the FMU's message that ended the run, '' if none), messages (everything
    it logged with status warning or worse)."""
    fmu = plant_fmu(plant)
    par = parameters(fmu)
    par["m"] = par["m"] + payload
    r = run_closed_loop(duration, flipped_gains(), fmu, start_values={"m": par["m"]},
                        extra_outputs=OUTPUTS, instance_name=f"diverging_{plant}")
    logged = [m[2] for m in r.messages if m[0] >= 1]
    ends = [m for m in logged if END_MARK in m]
    reason = ends[-1] if ends else (r.reason if r.ended_early else "")
    return {"plant": plant, "fmu": str(fmu), "par": par, "rec": r.rec, "status": r.status,
            "end_time": r.end_time, "ended_early": r.ended_early, "reason": reason,
            "messages": logged, "duration": float(duration), "payload": float(payload)}


def pressures(res):
    """All chamber pressures p_p, p_n of a run (12 x n) [Pa]."""
    return np.stack([res["rec"][f"leg[{i}].{c}"] for i in LEGS for c in ("p_p", "p_n")])


def plot_results(runs, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(7, len(runs), figsize=(6.5 * len(runs), 18), sharex=True, squeeze=False)
    for col, res in enumerate(runs.values()):
        rec, par, t = res["rec"], res["par"], res["rec"]["time"]
        a = ax[0, col]
        for i in LEGS:
            a.plot(t, rec[f"leg[{i}].p_p"] / 1e5, f"C{i - 1}", lw=0.9, label=f"leg {i} p_p")
            a.plot(t, rec[f"leg[{i}].p_n"] / 1e5, f"C{i - 1}--", lw=0.9, label=f"leg {i} p_n")
        a.axhline(par["p_s"] / 1e5, color="k", ls="-.", lw=0.8, label="p_s")
        a.axhline(par["p_atm"] / 1e5, color="k", ls=":", lw=0.8, label="p_atm")
        a.set_ylabel("chamber pressure [bar]")
        a.set_title(f"{PLANT_TITLES[res['plant']]}\nflipped PID, payload {res['payload']:g} kg: "
                    + (f"ends at {res['end_time']:.3f} s" if res["ended_early"] else
                       f"runs {res['duration']:g} s"), fontsize=10)
        a.legend(loc="upper left", fontsize=6, ncol=4)
        a = ax[1, col]
        for i in LEGS:
            a.plot(t, rec[f"leg[{i}].p_d"] / 1e5, f"C{i - 1}", lw=0.9, label=f"leg {i}")
        a.axhline(par["p_s"] / 1e5 - par["p_atm"] / 1e5, color="k", ls="-.", lw=0.8)
        a.axhline(par["p_atm"] / 1e5 - par["p_s"] / 1e5, color="k", ls="-.", lw=0.8, label="+-(p_s - p_atm)")
        a.set_ylabel("p_d = p_p - p_n [bar]")
        a.legend(loc="upper left", fontsize=6, ncol=4)
        a = ax[2, col]
        for i in LEGS:
            a.plot(t, rec[f"leg[{i}].x_pos"] * 1e3, f"C{i - 1}", lw=0.9, label=f"leg {i}")
        a.axhline(0, color="k", lw=0.8)
        a.axhline((par["d_max"] - par["d_min"]) * 1e3, color="k", lw=0.8)
        a.set_ylabel("piston x_pos [mm]")
        a.legend(loc="upper left", fontsize=6, ncol=6)
        a = ax[3, col]
        for i in LEGS:
            a.plot(t, np.degrees(rec[f"leg[{i}].theta_A"]), f"C{i - 1}", lw=0.9, label=f"leg {i} theta_A")
            a.plot(t, np.degrees(rec[f"leg[{i}].theta_B"]), f"C{i - 1}--", lw=0.9, label=f"leg {i} theta_B")
        a.axhline(np.degrees(par["theta_A_max"]), color="r", ls="-.", lw=1, label="theta_A_max")
        if par["theta_B_max"] != par["theta_A_max"]:
            a.axhline(np.degrees(par["theta_B_max"]), color="r", ls=":", lw=1, label="theta_B_max")
        a.set_ylabel("joint angle [deg]")
        a.legend(loc="upper left", fontsize=6, ncol=4)
        a = ax[4, col]
        for i in LEGS:
            a.plot(t, rec[f"leg[{i}].M_A"] / 1e3, f"C{i - 1}", lw=0.9, label=f"leg {i} M_A")
            a.plot(t, rec[f"leg[{i}].M_B"] / 1e3, f"C{i - 1}--", lw=0.9, label=f"leg {i} M_B")
        a.set_ylabel("joint-stop moment [kN m]")
        a.legend(loc="upper left", fontsize=6, ncol=4)
        a = ax[5, col]
        a.plot(t, rec["mdot_supply"] * 1e3, "C0", lw=0.9)
        a.axhline(0, color="k", lw=0.8)
        a.set_ylabel("supply flow mdot_supply [g/s]")
        a = ax[6, col]
        for i in LEGS:
            a.step(t, rec[f"u[{i}]"], f"C{i - 1}", where="post", lw=0.8, label=f"u[{i}]")
        a.set_ylabel("valve command [V]")
        a.set_xlabel("time [s]")
        a.legend(loc="upper left", fontsize=6, ncol=6)
        for a in ax[:, col]:
            a.grid(True, alpha=0.3)
            if res["ended_early"]:
                a.axvline(res["end_time"], color="r", ls=":", lw=1)
    for a in ax[-1]:
        a.set_xlim(0, max(r["duration"] for r in runs.values()))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_files(runs, out_dir):
    """<out_dir>/diverging_controller.npz (the samples) and .csv (one line per plant)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    npz = out_dir / "diverging_controller.npz"
    np.savez_compressed(npz, **{f"{p}/{c}": res["rec"][c] for p, res in runs.items()
                                for c in res["rec"].dtype.names})
    table = out_dir / "diverging_controller.csv"
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["plant", "payload_kg", "duration_s", "end_time_s", "status", "p_min_Pa", "p_max_Pa",
                    "air_kg", "reason"])
        for p, res in runs.items():
            P = pressures(res)
            air = np.trapezoid(res["rec"]["mdot_supply"], res["rec"]["time"])
            w.writerow([p, res["payload"], res["duration"], f"{res['end_time']:.6g}", res["status"],
                        f"{P.min():.6g}", f"{P.max():.6g}", f"{air:.6g}", res["reason"]])
    return npz, table


def run(duration=3.0, payload=25.0, out_dir=DEFAULT_OUT_DIR, plot=True, plants=PLANTS):
    """Run the diverging loop on each plant; write the NPZ, the CSV and (if plot) the PNG into
    out_dir. Returns a dict: 'runs' ({plant: run_plant(...)'s dict}), 'npz', 'csv', 'png' (the
    paths written; png None without plot)."""
    runs = {p: run_plant(p, duration, payload) for p in plants}
    npz, table = write_files(runs, out_dir)
    png = None
    if plot:
        png = Path(out_dir) / "diverging_controller.png"
        plot_results(runs, png)
    return {"runs": runs, "npz": npz, "csv": table, "png": png}


def summary(results):
    lines = []
    for p, res in results["runs"].items():
        P = pressures(res)
        head = f"{p:7s} ({Path(res['fmu']).name}, m = {res['par']['m']:g} kg): "
        if res["ended_early"]:
            head += f"ended at t = {res['end_time']:.3f} s of {res['duration']:g} s ({res['status']})"
        else:
            head += f"carried on to t = {res['end_time']:.3f} s (the whole {res['duration']:g} s)"
        lines.append(head + f"; chamber pressures {P.min() / 1e5:.2f} .. {P.max() / 1e5:.2f} bar")
        if res["reason"]:
            lines.append(f"         the FMU: {res['reason']}")
    for k in ("npz", "csv", "png"):
        if results[k] is not None:
            lines.append(f"wrote {results[k]}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time [s] (default 3)")
    ap.add_argument("--payload", type=float, default=25.0,
                    help="payload [kg], added to the FMU's platform mass m (default 25)")
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args(argv)
    results = run(a.duration, a.payload, a.out_dir, not a.no_plot)
    print(summary(results))
    return results


if __name__ == "__main__":
    main()
