#!/usr/bin/env python3
"""The physical valve at its limits (docs/model.md 8): a saturating step and a bang-bang command.

Case 1, saturating step: all six valves at +u_max for 1 s (the platform heaves up until every
piston sits on its upper end stop), then -u_max for 1 s (down to the lower stops).
Case 2, bang-bang: valve 1 alone switching between +u_max and -u_max every 50 ms (10 Hz).

Plotted: the chamber pressures p_p, p_n of leg 1 with the supply and atmosphere lines, the six
piston positions in their stroke, and the supply mass flow (the air consumption). With the paper's
ideal flow source (valveModel = 1) the same step drives a chamber pressure through zero within
about 0.22 s (the simulation would stop there, docs/model.md 11); the physical valve holds the
pressures between p_atm and p_s for any command and any duration.

    python examples/valve_saturation.py [--out-dir results] [--no-plot]
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stewartpneumatic import CSPlant  # noqa: E402
from stewartpneumatic.plant import FMU_PATH  # noqa: E402

DT = 1e-3
LEGS = range(1, 7)
OUTPUTS = (["leg[1].p_p", "leg[1].p_n", "mdot_supply", "pose.z"] +
           [f"leg[{i}].x_pos" for i in LEGS])


def command(case, t, u_max):
    u = np.zeros(6)
    if case == "step":
        u[:] = u_max if t < 1.0 else -u_max
    else:  # bang-bang on valve 1
        u[0] = u_max if int(t / 0.05) % 2 == 0 else -u_max
    return u


def run_case(case, duration=2.0, fmu_path=FMU_PATH):
    n = int(round(duration / DT)) + 1
    rec = {k: np.empty(n) for k in ["time"] + OUTPUTS}
    with CSPlant(fmu_path) as p:
        par = {v.name: float(v.start) for v in p.md.modelVariables if v.causality == "parameter"}
        for k in range(n):
            t = k * DT
            if k > 0:
                p.advance(t)
            rec["time"][k] = t
            for name, v in zip(OUTPUTS, p.get(OUTPUTS)):
                rec[name][k] = v
            p.set({f"u[{i}]": ui for i, ui in zip(LEGS, command(case, t, par["u_max"]))})
    return rec, par


def plot(results, par, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 2, figsize=(12, 9), sharex="col")
    stroke = par["d_max"] - par["d_min"]
    for col, (case, rec) in enumerate(results.items()):
        t = rec["time"]
        a = ax[0, col]
        a.plot(t, rec["leg[1].p_p"] / 1e5, label="leg 1 p_p")
        a.plot(t, rec["leg[1].p_n"] / 1e5, label="leg 1 p_n")
        a.axhline(par["p_s"] / 1e5, color="k", ls="--", lw=0.8, label="supply p_s")
        a.axhline(par["p_atm"] / 1e5, color="k", ls=":", lw=0.8, label="atmosphere p_atm")
        a.set_ylabel("pressure [bar]")
        a.set_title({"step": "saturating step: all valves +u_max, then -u_max",
                     "bang": "bang-bang: valve 1 at +-u_max, 10 Hz"}[case])
        a.legend(loc="right", fontsize=8)
        a = ax[1, col]
        for i in LEGS:
            a.plot(t, rec[f"leg[{i}].x_pos"] * 1e3, label=f"leg {i}")
        a.axhline(0, color="k", lw=0.8)
        a.axhline(stroke * 1e3, color="k", lw=0.8)
        a.set_ylabel("piston x_pos [mm]")
        a.legend(loc="right", fontsize=7, ncol=2)
        a = ax[2, col]
        a.plot(t, rec["mdot_supply"] * 1e3)
        a.set_ylabel("supply flow mdot_supply [g/s]")
        a.set_xlabel("time [s]")
        a.axhline(0, color="k", lw=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def summary(results, par):
    lines = []
    for case, rec in results.items():
        P = np.concatenate([rec["leg[1].p_p"], rec["leg[1].p_n"]])
        air = np.trapz(rec["mdot_supply"], rec["time"]) if hasattr(np, "trapz") else \
            np.trapezoid(rec["mdot_supply"], rec["time"])
        lines.append(f"{case:5s}: leg 1 pressures {P.min() / 1e5:.4f} .. {P.max() / 1e5:.4f} bar "
                     f"(p_atm {par['p_atm'] / 1e5:g}, p_s {par['p_s'] / 1e5:g}); air drawn {air * 1e3:.2f} g "
                     f"in {rec['time'][-1]:g} s; z {rec['pose.z'].min():.4f} .. {rec['pose.z'].max():.4f} m")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out-dir", type=Path, default=ROOT / "results")
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args(argv)
    results, par = {}, None
    for case in ("step", "bang"):
        results[case], par = run_case(case, a.duration)
    print(summary(results, par))
    if not a.no_plot:
        a.out_dir.mkdir(parents=True, exist_ok=True)
        path = a.out_dir / "valve_saturation.png"
        plot(results, par, path)
        print(f"wrote {path}")
    return results, par


if __name__ == "__main__":
    main()
