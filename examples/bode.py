#!/usr/bin/env python3
"""Bode and pole-zero plot of one leg channel of the linearised platform: u[1] -> leg[1].d.

    .venv/bin/python examples/bode.py [--out-dir results] [--friction slip|stuck|smooth]

The linear model is stewartpneumatic.linearize() at the static equilibrium at pose0 (default
friction='slip': the sliding regime, docs/state_space.md).  For comparison the plot also shows
the same channel of the paper's integrated model, eq. 70 (with its coupling made consistent,
+M*^-1 M_p x4; stewartpneumatic.paper_models.eq70), and the decoupled per-leg eq. 61
(u -> x_pos, k_rod = c_rod = 0: the valve integrator and the piston alone on its air spring).

Writes <out-dir>/bode.png (magnitude, phase, pole-zero map) and prints the poles and zeros of
the channel (coinciding pole-zero pairs -- modes this one channel does not excite or see --
removed) and the low-frequency gain (the integrator: leg speed per volt).
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from stewartpneumatic import linearize  # noqa: E402
from stewartpneumatic import paper_models as pm  # noqa: E402

DEFAULT_OUT_DIR = ROOT / "results"
INPUT, OUTPUT = "u[1]", "leg[1].d"


def _freqresp(A, B, C, w):
    n = A.shape[0]
    return np.array([(C @ np.linalg.solve(1j * wk * np.eye(n) - A, B)).item() for wk in w])


def cancel(poles, zeros, rtol=1e-6):
    """Remove coinciding pole-zero pairs (modes this channel does not excite or see: the
    SISO channel of a MIMO model is far from minimal).  Returns (poles, zeros) left."""
    p, z = list(poles), list(zeros)
    scale = max(1.0, float(np.max(np.abs(poles)))) if len(poles) else 1.0
    for zk in list(z):
        if not p:
            break
        d = [abs(zk - pk) for pk in p]
        j = int(np.argmin(d))
        if d[j] <= rtol * max(abs(zk), 1e-6 * scale):
            p.pop(j)
            z.remove(zk)
    return np.array(p), np.array(z)


def analyse(friction="slip"):
    lin = linearize(friction=friction)
    w = np.logspace(-1, 4.3, 700)                       # rad/s: 0.016 Hz .. 3 kHz
    H = lin.freqresp(w, [INPUT], [OUTPUT])[:, 0, 0]
    sub = lin.subsystem([INPUT], [OUTPUT])
    poles = np.linalg.eigvals(sub.A)
    zeros = lin.zeros(INPUT, OUTPUT)
    poles_min, zeros_min = cancel(poles, zeros)
    X = lin.x0.reshape(6, 5)
    A70, B70, C70, _ = pm.eq70(lin.parameters, X[:, 0], X[:, 1], lin.pose0)
    H70 = _freqresp(A70, B70[:, :1], C70[:1], w)
    A3, B3, C3, co = pm.eq61(lin.parameters, X[0, 0], X[0, 1])
    H61 = _freqresp(A3, B3, C3, w)
    kq = abs(H[0]) * w[0]                               # |H| ~ Kq / w at low frequency
    return dict(lin=lin, w=w, H=H, H70=H70, H61=H61, poles=poles, zeros=zeros, poles_min=poles_min,
                zeros_min=zeros_min, kq=kq, coeffs=co)


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = res["w"] / (2 * np.pi)
    fig = plt.figure(figsize=(12, 8))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.6, 1])
    am = fig.add_subplot(gs[0, 0])
    ap = fig.add_subplot(gs[1, 0], sharex=am)
    az = fig.add_subplot(gs[:, 1])
    fr = res["lin"].friction
    curves = [(res["H"], f"linearisation of the FMU (friction='{fr}')", "C0", "-", 1.6),
              (res["H70"], "paper eq. 70 (coupling F_p = M_p x_pos_ddot)", "C3", "--", 1.0),
              (res["H61"], "paper eq. 61, u -> x_pos (rod decoupled)", "C2", ":", 1.2)]
    for H, label, c, ls, lw in curves:
        if not np.any(np.abs(H) > 0):
            am.plot([], [], color=c, ls=ls, label=label + ": identically 0")
            continue
        am.loglog(f, np.abs(H), color=c, ls=ls, lw=lw, label=label)
        ap.semilogx(f, np.degrees(np.unwrap(np.angle(H))), color=c, ls=ls, lw=lw)
    am.set_ylabel(f"|{OUTPUT} / {INPUT}| [m/V]")
    am.set_title(f"{INPUT} -> {OUTPUT} at the equilibrium at pose0")
    am.legend(loc="lower left", fontsize=8)
    ap.set_ylabel("phase [deg]")
    ap.set_xlabel("frequency [Hz]")
    for a in (am, ap):
        a.grid(True, which="both", alpha=0.3)
    p, z = res["poles_min"], res["zeros_min"]
    az.plot(p.real, p.imag, "x", color="C0", ms=8, label=f"poles ({len(p)})")
    az.plot(z.real, z.imag, "o", mfc="none", color="C1", ms=7, label=f"zeros ({len(z)})")
    az.set_xscale("symlog", linthresh=1.0)
    az.set_yscale("symlog", linthresh=1.0)
    az.axhline(0, color="0.5", lw=0.6)
    az.axvline(0, color="0.5", lw=0.6)
    az.set_xlabel("Re [1/s] (symlog)")
    az.set_ylabel("Im [1/s] (symlog)")
    az.set_title(f"pole-zero map of {INPUT} -> {OUTPUT}\n(linearisation; cancelling pairs removed)")
    az.legend(loc="center left", fontsize=8)
    az.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(z):
    z = sorted(z, key=lambda c: (abs(c), c.imag))
    out = []
    for c in z:
        if c.imag < -1e-9 * max(1.0, abs(c)):
            continue
        out.append(f"{c.real:.4g}" if abs(c.imag) <= 1e-9 * max(1.0, abs(c)) else f"{c.real:.4g}±{c.imag:.4g}j")
    return ", ".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    ap.add_argument("--friction", choices=("slip", "stuck", "smooth"), default="slip")
    a = ap.parse_args(argv)
    res = analyse(a.friction)
    png = a.out_dir / "bode.png"
    plot(res, png)
    print(f"{INPUT} -> {OUTPUT}, friction='{a.friction}'")
    print(f"  low-frequency gain |H| w = {res['kq']:.4g} (m/s)/V (the valve integrator)")
    print(f"  {len(res['poles'])} poles, {len(res['zeros'])} finite zeros; after removing "
          f"{len(res['poles']) - len(res['poles_min'])} cancelling pole-zero pairs:")
    print(f"  poles [1/s]: {_fmt(res['poles_min'])}")
    print(f"  zeros [1/s]: {_fmt(res['zeros_min'])}")
    if not np.any(np.abs(res["H"]) > 0):
        print("  the channel is identically zero: a stuck piston does not move whatever the valve does")
    print(f"wrote {png}")
    return res


if __name__ == "__main__":
    main()
