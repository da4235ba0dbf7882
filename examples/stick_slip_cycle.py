#!/usr/bin/env python3
"""Stick-slip cycle of one piston: friction force vs piston velocity.

    .venv/bin/python examples/stick_slip_cycle.py [--out-dir results] [--frictionModel 2]

Valve 1 is driven with a slow sine (1 V, 1 Hz) for 3 s, the other valves closed. With the exact
stick-slip model (frictionModel = 2, docs/model.md section 7) the piston sticks at each
reversal: its velocity is exactly 0 while the applied force builds up through the static band
|F_fr| < F_s0, it breaks away at F_s0 and slides on the Coulomb + viscous line
F_fr = F_c0 sgn(v) + b v. With --frictionModel 1 the smooth law is traced instead.

Writes <out-dir>/stick_slip_cycle.csv and .png and prints the events (stick, breakaway).
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from stewartpneumatic import simulate_held  # noqa: E402

DT = 1e-3


def run(out_dir=ROOT / "results", friction_model=2, duration=3.0, plot=True):
    t = np.round(np.arange(0.0, duration + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 1.0 * np.sin(2 * np.pi * 1.0 * t)
    names = ["leg[1].x_pos", "leg[1].x_pos_dot", "leg[1].F_fr", "leg[1].p_d", "leg[1].F", "pose.z"]
    r = simulate_held(t, U, names, start_values={"frictionModel": friction_model}, rtol=1e-8,
                      bool_outputs=["leg[1].stuck"])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = ["time", "u[1]"] + names + ["leg[1].stuck"]
    data = np.column_stack([t, U[:, 0]] + [r[n] for n in names] + [r["leg[1].stuck"].astype(float)])
    np.savetxt(out_dir / "stick_slip_cycle.csv", data, delimiter=",", header=",".join(cols), comments="")
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(12, 4.8))
        v, F, stuck = r["leg[1].x_pos_dot"] * 1e3, r["leg[1].F_fr"], r["leg[1].stuck"]
        ax[0].plot(v, F, "-", lw=0.8, color="0.6", label="trajectory")
        ax[0].plot(v[stuck], F[stuck], ".", ms=2, color="C3", label="stuck (v = 0)")
        ax[0].plot(v[~stuck], F[~stuck], ".", ms=2, color="C0", label="slipping")
        ax[0].set(xlabel="piston velocity x_pos_dot [mm/s]", ylabel="friction force F_fr [N]",
                  title=f"leg 1 friction vs velocity (frictionModel = {friction_model})")
        ax[0].grid(alpha=0.3)
        ax[0].legend(loc="lower right")
        ax[1].plot(t, F, label="F_fr [N]")
        ax[1].plot(t, v, label="x_pos_dot [mm/s]")
        ax[1].fill_between(t, F.min(), F.max(), where=stuck, color="C3", alpha=0.12, label="stuck")
        ax[1].set(xlabel="time [s]", title="valve 1: 1 V sine at 1 Hz")
        ax[1].grid(alpha=0.3)
        ax[1].legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        fig.savefig(out_dir / "stick_slip_cycle.png", dpi=110)
        plt.close(fig)
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out-dir", type=Path, default=ROOT / "results")
    ap.add_argument("--frictionModel", type=int, default=2, choices=(1, 2))
    a = ap.parse_args(argv)
    r = run(a.out_dir, a.frictionModel)
    leg1 = [e for e in r["events"] if "leg 1" in e]
    print(f"{r['n_events']} state events in 3 s ({len(leg1)} on leg 1):")
    for e in leg1:
        print("  " + e)
    print(f"wrote {a.out_dir / 'stick_slip_cycle.csv'} and .png")


if __name__ == "__main__":
    main()
