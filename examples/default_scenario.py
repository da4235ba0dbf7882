#!/usr/bin/env python3
"""Default scenario: closed-loop heave + roll tracking of the Stewart platform FMU from fmpy.

    .venv/bin/python examples/default_scenario.py [--duration 5] [--out-dir results] [--no-plot]

Reference trajectory about pose0 (0.5 Hz, faded in smoothly over the first 0.5 s so that the
platform starts at rest):

    z(t)     = z0     + s(t) * 30 mm  * sin(2 pi 0.5 t)
    gamma(t) = gamma0 + s(t) * 3 deg  * sin(2 pi 0.5 t)          (roll, R = Rz Ry Rx(gamma))
    s(t)     = quintic smoothstep 0 -> 1 on [0, 0.5 s] (zero slope and curvature at both ends)

The reference leg lengths d_ref(t) come from the inverse kinematics of docs/model.md s. 1-2
(implemented below, geometry read from the FMU's modelDescription), their rates from the
Jacobian of s. 3.  Each leg has its own discrete controller, sampled at 1 kHz, sample-and-hold:

    e     = d_ref - d                                  d = FMU output leg[i].d
    u_pid = Kp e  +  I  -  Kd * D_f[d]                   derivative on the measurement, filtered:
                                                         D_f = s / (1 + Tf s), backward Euler
    u_ff  = (Kff + Kd) * d_ref_dot                       feed-forward of the reference leg rate:
                                                         Kff = 1/Kq inverts the integrator, the
                                                         Kd part keeps the rate feedback from
                                                         braking the commanded motion
    u     = sat(u_pid + u_ff, u_max)
    I    += Ts * (Ki e + (u - (u_pid + u_ff)) / Tt)      back-calculation anti-windup

(d_ref_dot is analytic, so the D-on-measurement + Kd d_ref_dot pair is kick-free; gains and
their justification: class Gains.)

The plant is the FMU (default: exact stick-slip friction with state events) as a Co-Simulation
slave: one fmi2DoStep of 1 ms per controller sample, the FMU's embedded CVODE (BDF, cs.rtol =
cs.atol = 1e-6) locating the stick-slip events inside each step (stewartpneumatic.CSPlant).
--interface me drives the Model Exchange interface instead, with fmpy's CVODE
(stewartpneumatic.Plant: re-initialised at every sample, an exact zero-order hold, and at every
state event).

Writes <out-dir>/default_scenario.csv and .png and prints RMS/peak tracking errors of z [mm] and
roll [deg] (evaluated after the fade-in), the peak valve voltage and the wall time.
"""
import argparse
import math
import subprocess
import sys
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from stewartpneumatic import CSPlant, Plant  # noqa: E402

FMU_PATH = ROOT / "dist" / "StewartPneumatic.fmu"
DEFAULT_OUT_DIR = ROOT / "results"

TS = 1e-3                   # controller sample time [s] (1 kHz)
F_REF = 0.5                 # reference frequency [Hz]
Z_AMP = 0.03                # heave amplitude [m]
ROLL_AMP = math.radians(3)  # roll amplitude [rad]
T_FADE = 0.5                # fade-in time [s]; the metrics are evaluated for t >= T_FADE
RTOL = 1e-6                 # CVODE relative tolerance

POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")
N_LEGS = 6


@dataclass
class Gains:
    """Per-leg controller, the same for all six legs.  Units: Kp V/m, Ki V/(m s), Kd and Kff
    V s/m, Tf and Tt s.

    Why these values (linearisation of the plant about pose0, then checked on the nonlinear FMU):
    each leg is an integrator of Kq ~ 0.089 (m/s)/V (1/Kq = 11.2 V s/m = Kff) and, with the
    friction's Coulomb part sliding, the platform modes are lightly damped: sway+tilt 1.56 Hz
    (zeta 0.03), yaw 2.6 Hz (0.05), heave 4.3 Hz (0.08), tilt 4.5 Hz (0.08).  Position feedback
    alone cannot add damping to an integrator + air spring: Kp destabilises the 1.56 Hz sway mode
    once Kq*Kp exceeds ~2 zeta w (1 + Kq*Kd) (Kp ~ 10 V/m without rate feedback).  The rate
    feedback Kd stiffens the air spring by the factor (1 + Kq*Kd) ~ 4.6, which is what cuts the
    friction-induced lag at each velocity reversal (Coulomb 20 N / air-spring stiffness ~ 2-4 mm
    without it).  Margins measured on the nonlinear FMU: the loop goes unstable at Kd ~ 80
    (Tf = 1 ms) and at Kp ~ 160 (Kp = 80 already shows slow sway growth), so Kd = 40, Kp = 20 give
    a factor ~2 in Kd and ~4-8 in Kp.  Ki is small (PI zero at Ki/Kp = 1 rad/s): the plant
    integrates already; more Ki (100-400) only adds lag and error.  Tf = 1 ms (160 Hz, = Ts)
    filters the derivative without phase loss at the ~9 Hz stiffened modes.  Tt: anti-windup."""
    Kp: float = 20.0
    Ki: float = 20.0
    Kd: float = 40.0
    Tf: float = 0.001
    Kff: float = 11.2
    Tt: float = 0.1


# --------------------------------------------------------------------------- kinematics (model.md s. 1-3)
def geometry(par):
    """Base joints a[6,3] (base frame) and platform joints b[6,3] (platform frame), eqs. 2-8."""
    lam = np.empty(N_LEGS)
    phi = np.empty(N_LEGS)
    for k in range(N_LEGS):
        i = k + 1
        if i % 2 == 1:
            lam[k] = i * math.pi / 3 - par["theta_A"] / 2
            phi[k] = i * math.pi / 3 - par["theta_B"] / 2
        else:
            lam[k] = lam[k - 1] + par["theta_A"]
            phi[k] = phi[k - 1] + par["theta_B"]
    a = par["r_A"] * np.stack([np.cos(lam), np.sin(lam), np.zeros(N_LEGS)], axis=1)
    b = par["r_B"] * np.stack([np.cos(phi), np.sin(phi), np.zeros(N_LEGS)], axis=1)
    return a, b


def rotation(alpha, beta, gamma):
    """R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 15), platform -> base."""
    ca, sa, cb, sb, cg, sg = (math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta),
                              math.cos(gamma), math.sin(gamma))
    Rz = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cg, -sg], [0.0, sg, cg]])
    return Rz @ Ry @ Rx


def ik(a, b, pose):
    """Leg lengths d[6], unit vectors s[6,3] and R b_i [6,3] for pose (x, y, z, alpha, beta, gamma):
    D_i = p + R b_i - a_i, d_i = |D_i|, s_i = D_i / d_i (eqs. 10-13)."""
    R = rotation(pose[3], pose[4], pose[5])
    Rb = b @ R.T
    D = np.asarray(pose[:3]) + Rb - a
    d = np.linalg.norm(D, axis=1)
    return d, D / d[:, None], Rb


def leg_rates(a, b, pose, pose_dot):
    """d_dot = J diag(I, T_w) q_dot (model.md s. 3)."""
    _, s, Rb = ik(a, b, pose)
    al, be = pose[3], pose[4]
    Tw = np.array([[0.0, -math.sin(al), math.cos(al) * math.cos(be)],
                   [0.0, math.cos(al), math.sin(al) * math.cos(be)],
                   [1.0, 0.0, -math.sin(be)]])
    v = np.asarray(pose_dot[:3])
    w = Tw @ np.asarray(pose_dot[3:])
    return s @ v + np.einsum("ij,ij->i", np.cross(Rb, s), np.broadcast_to(w, (N_LEGS, 3)))


# --------------------------------------------------------------------------- reference trajectory
def fade(t):
    """Quintic smoothstep on [0, T_FADE] and its time derivative."""
    if t >= T_FADE:
        return 1.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0
    x = t / T_FADE
    return x ** 3 * (10 - 15 * x + 6 * x * x), 30 * x * x * (1 - x) ** 2 / T_FADE


def reference_pose(t, pose0):
    """Reference pose q_ref(t) and its rate q_ref_dot(t)."""
    s, ds = fade(t)
    w = 2 * math.pi * F_REF
    sn, cs = math.sin(w * t), math.cos(w * t)
    q = np.array(pose0, dtype=float)
    qd = np.zeros(6)
    q[2] += Z_AMP * s * sn
    qd[2] = Z_AMP * (ds * sn + s * w * cs)
    q[5] += ROLL_AMP * s * sn
    qd[5] = ROLL_AMP * (ds * sn + s * w * cs)
    return q, qd


# --------------------------------------------------------------------------- the controller
class LegPID:
    """Six independent discrete PID(+feed-forward) controllers, vectorised over the legs."""

    def __init__(self, gains: Gains, u_max: float, ts: float, y0):
        self.g, self.u_max, self.ts = gains, u_max, ts
        self.i_term = np.zeros(N_LEGS)
        self.d_term = np.zeros(N_LEGS)
        self.y_prev = np.array(y0, dtype=float)   # no derivative kick at t = 0

    def update(self, r, r_dot, y):
        g, ts = self.g, self.ts
        e = r - y
        # derivative on the measurement, Kd s / (1 + Tf s) discretised by backward Euler
        self.d_term = (g.Tf * self.d_term - g.Kd * (y - self.y_prev)) / (g.Tf + ts)
        self.y_prev = y.copy()
        v = g.Kp * e + self.i_term + self.d_term + (g.Kff + g.Kd) * r_dot
        u = np.clip(v, -self.u_max, self.u_max)
        # integral with back-calculation anti-windup (updated after the output is computed)
        self.i_term += ts * (g.Ki * e + (u - v) / g.Tt)
        return u


# --------------------------------------------------------------------------- FMU plumbing
def ensure_fmu(fmu_path=FMU_PATH):
    fmu_path = Path(fmu_path)
    if not fmu_path.exists():
        if fmu_path.resolve() != FMU_PATH.resolve():
            raise FileNotFoundError(fmu_path)
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True)
    return fmu_path


def csv_columns():
    cols = ["time"]
    cols += [f"ref.{n}" for n in POSE_NAMES]
    cols += [f"pose.{n}" for n in POSE_NAMES]
    cols += [f"d_ref[{i}]" for i in range(1, N_LEGS + 1)]
    cols += [f"leg[{i}].d" for i in range(1, N_LEGS + 1)]
    cols += [f"u[{i}]" for i in range(1, N_LEGS + 1)]
    cols += [f"leg[{i}].F" for i in range(1, N_LEGS + 1)]
    return cols


def simulate_closed_loop(duration=5.0, gains=None, fmu_path=FMU_PATH, rtol=RTOL, interface="cs",
                         controller_fmu=None):
    """Run the closed loop; returns (structured array with csv_columns(), FMU messages, u_max).
    Row k holds the sample at t_k = k Ts: reference, measured outputs, and the voltage u_k that
    the controller computed from them and held on [t_k, t_k+1).

    controller_fmu: drive dist/StewartController.fmu (the same algorithm in C, with `gains`) in
    place of LegPID, stepped like a co-simulation master does (stewartpneumatic.system): both FMUs
    step from the values at t_k, so u_k is the controller's output of sample k-1 (one sample of
    computation delay; row k then holds that u_k)."""
    gains = gains or Gains()
    cls = {"cs": CSPlant, "me": Plant}[interface]
    plant = cls(ensure_fmu(fmu_path), rtol=rtol, instance_name="default_scenario")
    ctl = None
    try:
        if controller_fmu is not None:
            from stewartpneumatic.system import ControllerFMU
            ctl = ControllerFMU(controller_fmu, params=asdict(gains))
        par = {v.name: float(v.start) for v in plant.md.modelVariables
               if v.causality == "parameter" and v.start is not None}
        u_max = par["u_max"]
        a, b = geometry(par)
        pose0 = np.array([par[f"pose0.{n}"] for n in POSE_NAMES])
        out_names = ([f"pose.{n}" for n in POSE_NAMES] + [f"leg[{i}].d" for i in range(1, N_LEGS + 1)]
                     + [f"leg[{i}].F" for i in range(1, N_LEGS + 1)])
        u_names = [f"u[{i}]" for i in range(1, N_LEGS + 1)]
        n = int(round(duration / TS)) + 1
        t_grid = np.arange(n) * TS
        cols = csv_columns()
        data = np.empty((n, len(cols)))
        y = plant.get(out_names)
        pid = LegPID(gains, u_max, TS, y[6:12])
        for k in range(n):
            tk = t_grid[k]
            if k > 0:
                plant.advance(tk)
                y = plant.get(out_names)
                if ctl is not None:
                    ctl.advance(tk)  # sample k-1, from the inputs set at t_k-1
            q_ref, q_ref_dot = reference_pose(tk, pose0)
            d_ref = ik(a, b, q_ref)[0]
            d_ref_dot = leg_rates(a, b, q_ref, q_ref_dot)
            if ctl is None:
                u = pid.update(d_ref, d_ref_dot, y[6:12])
            else:
                u = ctl.u()
                ctl.set_inputs(q_ref, q_ref_dot, y[6:12])
            data[k] = np.concatenate([[tk], q_ref, y[:6], d_ref, y[6:12], u, y[12:18]])
            if k < n - 1:
                plant.set(dict(zip(u_names, u)))  # held on [t_k, t_k+1), CVODE restarted
        messages = list(plant.messages) + (list(ctl.messages) if ctl is not None else [])

    finally:
        plant.close()
        if ctl is not None:
            ctl.close()
    rec = np.rec.fromarrays(data.T, dtype=[(c, np.float64) for c in cols])
    return rec, messages, u_max


def metrics(rec, u_max, t_from=T_FADE):
    m = rec["time"] >= t_from - 1e-12
    ez = (rec["pose.z"] - rec["ref.z"])[m] * 1e3
    eg = np.degrees(rec["pose.gamma"] - rec["ref.gamma"])[m]
    ed = np.stack([rec[f"leg[{i}].d"] - rec[f"d_ref[{i}]"] for i in range(1, 7)])[:, m] * 1e3
    U = np.stack([rec[f"u[{i}]"] for i in range(1, 7)])
    off = {n: np.max(np.abs(rec[f"pose.{n}"] - rec[f"ref.{n}"])[m]) for n in ("x", "y", "alpha", "beta")}
    return {
        "rms_z_mm": float(np.sqrt(np.mean(ez ** 2))),
        "peak_z_mm": float(np.max(np.abs(ez))),
        "rms_roll_deg": float(np.sqrt(np.mean(eg ** 2))),
        "peak_roll_deg": float(np.max(np.abs(eg))),
        "rms_leg_mm": float(np.sqrt(np.mean(ed ** 2))),
        "peak_leg_mm": float(np.max(np.abs(ed))),
        "peak_xy_mm": float(max(off["x"], off["y"]) * 1e3),
        "peak_yaw_pitch_deg": float(np.degrees(max(off["alpha"], off["beta"]))),
        "peak_u_V": float(np.max(np.abs(U))),
        "u_max_V": float(u_max),
        "saturated_fraction": float(np.mean(np.abs(U) >= u_max * (1 - 1e-12))),
        "eval_from_s": float(t_from),
    }


def write_csv(rec, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, np.column_stack([rec[c] for c in rec.dtype.names]), delimiter=",",
               header=",".join(rec.dtype.names), comments="", fmt="%.12g")


def plot_results(rec, u_max, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec["time"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax[0].plot(t, rec["ref.z"] * 1e3, "k--", lw=1, label="reference")
    ax[0].plot(t, rec["pose.z"] * 1e3, "C0", lw=1.2, label="measured")
    ax[0].set_ylabel("z [mm]")
    ax[0].legend(loc="upper right")
    ax[0].set_title("Heave + roll tracking, per-leg PID + feed-forward at 1 kHz (FMU, fmpy CVODE)")
    ax[1].plot(t, np.degrees(rec["ref.gamma"]), "k--", lw=1, label="reference")
    ax[1].plot(t, np.degrees(rec["pose.gamma"]), "C1", lw=1.2, label="measured")
    ax[1].set_ylabel("roll gamma [deg]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, (rec["pose.z"] - rec["ref.z"]) * 1e3, "C0", lw=1, label="z error [mm]")
    ax[2].plot(t, np.degrees(rec["pose.gamma"] - rec["ref.gamma"]) * 10, "C1", lw=1,
               label="roll error [0.1 deg]")
    ax[2].axvline(T_FADE, color="0.6", lw=0.8, ls=":")
    ax[2].set_ylabel("tracking error")
    ax[2].legend(loc="upper right")
    for i in range(1, 7):
        ax[3].step(t, rec[f"u[{i}]"], where="post", lw=0.8, label=f"u[{i}]")
    ax[3].axhline(u_max, color="0.5", lw=0.8, ls="--")
    ax[3].axhline(-u_max, color="0.5", lw=0.8, ls="--")
    ax[3].set_ylabel("valve voltage [V]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="upper right", ncol=6, fontsize=8)
    for a_ in ax:
        a_.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(duration=5.0, out_dir=DEFAULT_OUT_DIR, plot=True, *, gains=None, fmu_path=FMU_PATH,
        rtol=RTOL, verbose=False, interface="cs"):
    """Run the default scenario; write <out_dir>/default_scenario.csv (and .png if plot).
    Returns a dict of metrics (errors after the fade-in, t >= 0.5 s) plus 'wall_time_s',
    'csv', 'png', 'gains', 'warnings' (messages the FMU logged) and 'result' (the recorded
    structured array, row k = sample t_k = k * 1 ms, columns as in the CSV)."""
    out_dir = Path(out_dir)
    t0 = _time.perf_counter()
    rec, messages, u_max = simulate_closed_loop(duration, gains, fmu_path, rtol, interface)
    wall = _time.perf_counter() - t0
    res = metrics(rec, u_max, t_from=min(T_FADE, duration))
    res["wall_time_s"] = wall
    res["duration_s"] = float(duration)
    res["interface"] = interface
    csv_path = out_dir / "default_scenario.csv"
    write_csv(rec, csv_path)
    res["csv"] = str(csv_path)
    res["png"] = None
    if plot:
        png = out_dir / "default_scenario.png"
        plot_results(rec, u_max, png)
        res["png"] = str(png)
    res["gains"] = asdict(gains or Gains())
    res["warnings"] = [m[2] for m in messages if m[0] != 0]
    res["messages"] = messages
    res["result"] = rec
    return res


def summary(res):
    lines = [
        f"default scenario: {res['duration_s']:g} s, heave 30 mm + roll 3 deg at {F_REF:g} Hz, "
        f"per-leg PID+FF at {1 / TS:g} Hz, "
        + {"cs": "Co-Simulation (the FMU's embedded CVODE, 1 ms fmi2DoStep)",
           "me": "Model Exchange (fmpy's CVODE)"}[res["interface"]],
        f"  z    error (t >= {res['eval_from_s']:g} s): RMS {res['rms_z_mm']:.3f} mm, "
        f"peak {res['peak_z_mm']:.3f} mm",
        f"  roll error (t >= {res['eval_from_s']:g} s): RMS {res['rms_roll_deg']:.4f} deg, "
        f"peak {res['peak_roll_deg']:.4f} deg",
        f"  leg  error: RMS {res['rms_leg_mm']:.3f} mm, peak {res['peak_leg_mm']:.3f} mm; "
        f"off-axis peaks: x/y {res['peak_xy_mm']:.3f} mm, yaw/pitch {res['peak_yaw_pitch_deg']:.4f} deg",
        f"  peak valve voltage {res['peak_u_V']:.2f} V (u_max {res['u_max_V']:g} V, "
        f"saturated {100 * res['saturated_fraction']:.1f} % of samples)",
        f"  wall time {res['wall_time_s']:.2f} s",
        f"  wrote {res['csv']}" + (f" and {res['png']}" if res["png"] else ""),
    ]
    for w in res["warnings"]:
        lines.append(f"  FMU warning: {w}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--fmu", type=Path, default=FMU_PATH)
    ap.add_argument("--interface", choices=("cs", "me"), default="cs",
                    help="cs: Co-Simulation, 1 ms fmi2DoStep (default); me: Model Exchange with fmpy's CVODE")
    for f, v in asdict(Gains()).items():
        ap.add_argument(f"--{f}", type=float, default=v, help=f"controller parameter {f} (default {v:g}, see class Gains)")
    a = ap.parse_args(argv)
    gains = Gains(**{f: getattr(a, f) for f in asdict(Gains())})
    res = run(a.duration, a.out_dir, not a.no_plot, gains=gains, fmu_path=a.fmu, interface=a.interface)
    print(summary(res))
    return res


if __name__ == "__main__":
    main()
