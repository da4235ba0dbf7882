#!/usr/bin/env python3
"""LQR tracking: a controller designed on the FMU's linearisation, closed around the nonlinear FMU.

    .venv/bin/python examples/lqr_tracking.py [--duration 5] [--out-dir results] [--no-plot] [--no-pid]
        [--variants state lqg lqg+ff] [--interface cs|me] [weights, noise: see --help]

Design (stewartpneumatic.linearize, friction='slip': the sliding regime, friction = b v;
docs/state_space.md):

* plant: the 30-state linearisation at the static equilibrium at pose0, valve inputs u[1..6],
  discretised exactly for the zero-order hold at Ts = 1 ms;
* integral action on the six leg-length errors, z_{k+1} = z_k + Ts (d_k - d_ref,k);
* discrete LQR on [x; z] (36 states) with Bryson weights (class Weights): leg-length error
  0.1 mm, integral of the error 1e-6 m s, valve voltage 1 V; nothing else weighted;
* feed-forward from the linear model: the reference state and input of a leg-length trajectory
  d_ref(t),  x_ref = x0 + N_s (d_ref - d0) + X_1 d_ref_dot + X_2 d_ref_ddot,
  u_ref = U_1 d_ref_dot + U_2 d_ref_ddot, with A N_s = 0 (static map), A X_k + B U_k = X_(k-1)
  (X_0 = N_s; the d-rows of X_k are 0), so that x_ref_dot = A x_ref + B u_ref up to X_2 d_ref_dddot.
  U_1 = 11.3 V s/m is the PID's Kff = 1/Kq, computed instead of tuned;
* control law  u = sat(u_ref - K_x (x - x_ref) - K_z z, u_max), integration frozen while a valve
  saturates.

Three variants of the feedback (--variants, default all three):

* 'state': the loop reads all 30 FMU states every sample -- an IDEALISED FULL-STATE MEASUREMENT
  (piston positions and velocities and the rod deflection are not measured on a real rig);
* 'lqg': the same gain on the estimate of a steady-state Kalman filter (LQG) that measures only
  the six leg lengths leg[i].d and the six differential pressures p_p - p_n (outputs
  leg[i].p_p, leg[i].p_n), with six random-walk piston disturbance forces added to the model so
  that friction does not bias the estimate (class Noise);
* 'lqg+ff': 'lqg' plus cancellation of the estimated disturbance force f (mostly friction): the
  pressure reference is shifted by -f / A_pn.

Closed loop: the SAME scenario as examples/default_scenario.py -- reference trajectory (heave 30 mm
+ roll 3 deg at 0.5 Hz, 0.5 s fade-in) and inverse kinematics reused from it, 1 kHz sample and
hold, u_max = 10 V, the FMU with its default exact stick-slip friction (frictionModel 2, which the
design does not know about) as a Co-Simulation slave with 1 ms fmi2DoStep (or --interface me),
5 s.  The per-leg PID of the default scenario is run on the same plant for the comparison.

Writes <out-dir>/lqr_tracking.csv (the 'state' LQR run in the default scenario's columns, plus
the pose and valve voltages of the other runs as lqg.*, lqg+ff.*, pid.*) and lqr_tracking.png,
and prints the comparison table.
"""
import argparse
import sys
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "examples"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import default_scenario as ds  # noqa: E402
from stewartpneumatic import CSPlant, Plant, linearize  # noqa: E402

FMU_PATH = ds.FMU_PATH
DEFAULT_OUT_DIR = ds.DEFAULT_OUT_DIR
TS = ds.TS
N_LEGS = ds.N_LEGS
I_D = np.arange(3, 30, 5)                 # indices of leg[i].d in the state vector
I_ND = np.setdiff1d(np.arange(30), I_D)


@dataclass
class Weights:
    """Bryson's rule: each weight is 1 / (acceptable value)^2.  Units m, m s, V.

    Why these: the leg error that is acceptable for a 30 mm motion is 0.1 mm; the integral weight
    (1e-6 m s, i.e. 0.1 mm held for 10 ms) makes the integrators the dominant slow dynamics at
    ~15 Hz, which is what removes the friction-induced lag at the velocity reversals; 1 V of
    valve voltage is 10 % of the range.  The closed loop of the linear design then has its poles
    below 100 Hz between 8.5 and 15.7 Hz with damping >= 0.40 and leaves the 230 Hz piston
    modes alone.
    Measured on the nonlinear FMU (3 s run, RMS z error after the fade-in): these weights
    0.069 mm (valve peak 3.4 V); leg_error_m 2e-4 with integral_ms 2e-6: 0.105 mm (2.9 V);
    integral_ms 1e-5: 0.25 mm (2.1 V); integral_ms 3e-7: 0.035 mm (4.4 V).  The PID: 0.68 mm."""
    leg_error_m: float = 1e-4
    integral_ms: float = 1e-6
    valve_V: float = 1.0


@dataclass
class Design:
    K: np.ndarray             # 6 x 36 gain on [x - x_ref; z]
    Ns: np.ndarray            # 30 x 6 static map (per unit leg length)
    X: list                   # [X_1, X_2]: reference state per unit leg rate, acceleration
    U: list                   # [U_1, U_2]: reference input per unit leg rate, acceleration
    x0: np.ndarray
    d0: np.ndarray
    state_names: list
    poles_hz: np.ndarray      # closed-loop poles of the linear design, continuous equivalents [1/s]
    lin: object


def feedforward(lin, order=2):
    """Static map N_s and the rate/acceleration maps (X_k, U_k), k = 1..order (module doc)."""
    A, B = lin.A, lin.B[:, :6]
    Ns = np.zeros((30, N_LEGS))
    Ns[I_D] = np.eye(N_LEGS)
    Ns[I_ND] = np.linalg.lstsq(A[:, I_ND], -A[:, I_D], rcond=None)[0]
    M = np.hstack([A[:, I_ND], B])
    X, U, prev = [], [], Ns
    for _ in range(order):
        sol = np.linalg.solve(M, prev)
        Xk = np.zeros((30, N_LEGS))
        Xk[I_ND] = sol[:24]
        X.append(Xk)
        U.append(sol[24:])
        prev = Xk
    return Ns, X, U


def design(lin=None, weights=None, ts=TS, ff_order=2):
    """Discrete LQR with integral action on the 'slip' linearisation (module doc)."""
    from scipy.linalg import solve_discrete_are

    lin = lin if lin is not None else linearize(friction="slip")
    w = weights or Weights()
    Ad, Bd = lin.discretize(ts)
    Bd = Bd[:, :6]
    Cd = np.zeros((N_LEGS, 30))
    Cd[np.arange(N_LEGS), I_D] = 1.0
    Aa = np.block([[Ad, np.zeros((30, N_LEGS))], [ts * Cd, np.eye(N_LEGS)]])
    Ba = np.vstack([Bd, np.zeros((N_LEGS, N_LEGS))])
    q = np.zeros(36)
    q[I_D] = 1.0 / w.leg_error_m ** 2
    q[30:] = 1.0 / w.integral_ms ** 2
    Q = np.diag(q)
    R = np.eye(N_LEGS) / w.valve_V ** 2
    P = solve_discrete_are(Aa, Ba, Q, R)
    K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
    zc = np.linalg.eigvals(Aa - Ba @ K)
    poles = np.log(zc.astype(complex)) / ts
    Ns, X, U = feedforward(lin, ff_order)
    return Design(K=K, Ns=Ns, X=X, U=U, x0=lin.x0.copy(), d0=lin.x0[I_D].copy(),
                  state_names=list(lin.state_names), poles_hz=poles, lin=lin)


@dataclass
class Noise:
    """Kalman filter covariances (standard deviations per 1 ms sample; the simulation itself is
    noise-free, so these are tuning knobs with a physical reading).  Process: piston disturbance
    force random walk sigma_force [N] (friction jumps by 2 F_c0 = 40 N within a few ms at a
    reversal), pressure sigma_pressure [Pa] (valve flow error), piston and leg velocities
    sigma_velocity [m/s] (unmodelled forces).  Measurement: leg length sigma_d [m] (a 1 um
    encoder), differential pressure sigma_p [Pa] (a pressure transducer).  Measured (3 s,
    'lqg+ff'): sigma_force 1 N -> RMS z 0.034 mm, 5 N -> 0.025 mm, 20 N -> chattering valves
    (RMS 3.4 V); sigma_d 1e-5 m -> 0.032 mm and saturation."""
    sigma_force: float = 5.0
    sigma_pressure: float = 100.0
    sigma_velocity: float = 1e-4
    sigma_d: float = 1e-6
    sigma_p: float = 50.0


@dataclass
class Kalman:
    Ad: np.ndarray            # 36 x 36: [x (30); f (6)], f = piston disturbance forces [N]
    Bd: np.ndarray            # 36 x 6
    Cm: np.ndarray            # 12 x 36: [d (6); p_d (6)]
    L: np.ndarray             # 36 x 12 steady-state filter gain (current-estimator form)
    y0: np.ndarray            # measurements at the operating point
    poles: np.ndarray         # eigenvalues of (I - L Cm) Ad


def kalman_design(lin, ts=TS, noise=None):
    """Steady-state discrete Kalman filter on the 'slip' linearisation augmented with six
    piston disturbance forces (M_p x_pos_ddot += f_i, df/dt = 0 + noise), measuring the leg
    lengths and the differential pressures."""
    from scipy.linalg import solve_discrete_are
    from stewartpneumatic.linear import zoh

    nz = noise or Noise()
    E = np.zeros((30, N_LEGS))
    E[2::5] = np.eye(N_LEGS) / lin.parameters["M_p"]
    Aa = np.block([[lin.A, E], [np.zeros((N_LEGS, 36))]])
    Ba = np.vstack([lin.B[:, :6], np.zeros((N_LEGS, N_LEGS))])
    Ad, Bd = zoh(Aa, Ba, ts)
    Cm = np.zeros((12, 36))
    Cm[np.arange(6), I_D] = 1.0
    Cm[6 + np.arange(6), np.arange(0, 30, 5)] = 1.0
    q = np.zeros(36)
    q[30:] = nz.sigma_force ** 2
    q[0:30:5] = nz.sigma_pressure ** 2
    q[2:30:5] = q[4:30:5] = nz.sigma_velocity ** 2
    Rn = np.diag([nz.sigma_d ** 2] * 6 + [nz.sigma_p ** 2] * 6)
    P = solve_discrete_are(Ad.T, Cm.T, np.diag(q), Rn)
    L = P @ Cm.T @ np.linalg.inv(Cm @ P @ Cm.T + Rn)
    y0 = np.concatenate([lin.x0[I_D], lin.x0[0::5]])
    return Kalman(Ad=Ad, Bd=Bd, Cm=Cm, L=L, y0=y0, poles=np.linalg.eigvals(Ad - L @ Cm @ Ad))


def leg_reference(t, pose0, a, b, h=1e-4):
    """d_ref, d_ref_dot (analytic, from the default scenario's IK and Jacobian) and
    d_ref_ddot (central difference of d_ref_dot, step h) on the grid t."""
    n = len(t)
    D, D1, D2 = (np.empty((n, N_LEGS)) for _ in range(3))

    def rate(tt):
        q, qd = ds.reference_pose(tt, pose0)
        return ds.leg_rates(a, b, q, qd)

    for k, tk in enumerate(t):
        q, qd = ds.reference_pose(tk, pose0)
        D[k] = ds.ik(a, b, q)[0]
        D1[k] = ds.leg_rates(a, b, q, qd)
        D2[k] = (rate(tk + h) - rate(tk - h)) / (2 * h)
    return D, D1, D2


VARIANTS = ("state", "lqg", "lqg+ff")


def simulate_closed_loop(dsg, duration=5.0, fmu_path=FMU_PATH, rtol=ds.RTOL, interface="cs",
                         variant="state", kalman=None):
    """The LQR loop on the nonlinear FMU (default parameters: stick-slip friction).  variant:
    'state' (reads the 30 states), 'lqg' (Kalman estimate from d and p_d), 'lqg+ff' (and the
    estimated disturbance force cancelled).  Returns (structured array with ds.csv_columns(),
    FMU messages, u_max)."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    if variant != "state" and kalman is None:
        kalman = kalman_design(dsg.lin)
    cls = {"cs": CSPlant, "me": Plant}[interface]
    plant = cls(ds.ensure_fmu(fmu_path), rtol=rtol, instance_name="lqr_tracking")
    try:
        par = {v.name: float(v.start) for v in plant.md.modelVariables
               if v.causality == "parameter" and v.start is not None}
        u_max, A_pn = par["u_max"], par["A_pn"]
        a, b = ds.geometry(par)
        pose0 = np.array([par[f"pose0.{n}"] for n in ds.POSE_NAMES])
        n = int(round(duration / TS)) + 1
        t = np.arange(n) * TS
        D, D1, D2 = leg_reference(t, pose0, a, b)
        derivs = [D1, D2][:len(dsg.X)]
        Xr = dsg.x0[None, :] + (D - dsg.d0) @ dsg.Ns.T + sum(Dk @ Xk.T for Dk, Xk in zip(derivs, dsg.X))
        Ur = sum(Dk @ Uk.T for Dk, Uk in zip(derivs, dsg.U))
        Kx, Kz = dsg.K[:, :30], dsg.K[:, 30:]
        out_names = ([f"pose.{k}" for k in ds.POSE_NAMES] + [f"leg[{i}].d" for i in range(1, 7)]
                     + [f"leg[{i}].F" for i in range(1, 7)])
        meas_names = ([f"leg[{i}].d" for i in range(1, 7)] + [f"leg[{i}].p_p" for i in range(1, 7)]
                      + [f"leg[{i}].p_n" for i in range(1, 7)])
        u_names = [f"u[{i}]" for i in range(1, 7)]
        cols = ds.csv_columns()
        data = np.empty((n, len(cols)))
        z = np.zeros(N_LEGS)
        xh = np.zeros(36)                              # Kalman estimate (deviations; f)
        u = np.zeros(N_LEGS)
        for k in range(n):
            if k > 0:
                plant.advance(t[k])
            y = plant.get(out_names)
            if variant == "state":
                e = plant.get(dsg.state_names) - Xr[k]          # idealised full-state measurement
                d_meas = y[6:12]
            else:
                m = plant.get(meas_names)
                ym = np.concatenate([m[:6], m[6:12] - m[12:18]]) - kalman.y0
                xp = kalman.Ad @ xh + kalman.Bd @ u if k > 0 else xh
                xh = xp + kalman.L @ (ym - kalman.Cm @ xp)      # predict, correct
                xr = Xr[k] - dsg.x0
                if variant == "lqg+ff":                          # cancel the disturbance force
                    xr = xr.copy()
                    xr[0::5] -= xh[30:] / A_pn
                e = xh[:30] - xr
                d_meas = m[:6]
            v = Ur[k] - Kx @ e - Kz @ z
            u = np.clip(v, -u_max, u_max)
            if np.all(u == v):                        # conditional integration (anti-windup)
                z += TS * (d_meas - D[k])
            q_ref, _ = ds.reference_pose(t[k], pose0)
            data[k] = np.concatenate([[t[k]], q_ref, y[:6], D[k], y[6:12], u, y[12:18]])
            if k < n - 1:
                plant.set(dict(zip(u_names, u)))      # held on [t_k, t_k+1)
        messages = list(plant.messages)
    finally:
        plant.close()
    rec = np.rec.fromarrays(data.T, dtype=[(c, np.float64) for c in cols])
    return rec, messages, u_max


def effort(rec, t_from=ds.T_FADE):
    """RMS valve voltage over all legs for t >= t_from [V]."""
    m = rec["time"] >= t_from - 1e-12
    U = np.stack([rec[f"u[{i}]"] for i in range(1, 7)])[:, m]
    return float(np.sqrt(np.mean(U ** 2)))


METRIC_ROWS = [("rms_z_mm", "z error RMS [mm]"), ("peak_z_mm", "z error peak [mm]"),
               ("rms_roll_deg", "roll error RMS [deg]"), ("peak_roll_deg", "roll error peak [deg]"),
               ("rms_leg_mm", "leg error RMS [mm]"), ("peak_leg_mm", "leg error peak [mm]"),
               ("peak_xy_mm", "x/y peak [mm]"), ("peak_yaw_pitch_deg", "yaw/pitch peak [deg]"),
               ("peak_u_V", "valve peak [V]"), ("rms_u_V", "valve RMS [V]"),
               ("saturated_fraction", "saturated samples [-]")]


def comparison_table(results):
    """results: {name: metrics} in column order."""
    names = list(results)
    lines = [f"{'':<24}" + "".join(f" {n:>10}" for n in names)]
    for k, label in METRIC_ROWS:
        lines.append(f"{label:<24}" + "".join(f" {results[n][k]:>10.4f}" for n in names))
    return "\n".join(lines)


CSV_EXTRA = [f"pose.{n}" for n in ds.POSE_NAMES] + [f"u[{i}]" for i in range(1, 7)]


def write_csv(recs, path):
    """recs: {name: record}; the first in the default scenario's columns, the others' pose and
    valve voltages prefixed '<name>.'."""
    names = list(recs)
    first = recs[names[0]]
    cols = list(first.dtype.names)
    data = [first[c] for c in cols]
    for n in names[1:]:
        cols += [f"{n}.{c}" for c in CSV_EXTRA]
        data += [recs[n][c] for c in CSV_EXTRA]
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, np.column_stack(data), delimiter=",", header=",".join(cols), comments="", fmt="%.12g")


STYLE = {"state": ("C0", "-", 1.2, "LQR, full state"), "lqg": ("C2", "-", 1.0, "LQG (d, p_d measured)"),
         "lqg+ff": ("C4", "-", 1.0, "LQG + friction cancellation"), "pid": ("C3", "-", 0.8, "PID (default scenario)")}


def plot_results(recs, metrics_, u_max, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = next(iter(recs.values()))
    t = ref["time"]
    fig, ax = plt.subplots(5, 1, figsize=(9, 13), sharex=True)
    ax[0].plot(t, ref["ref.z"] * 1e3, "k--", lw=1, label="reference")
    for n, r in recs.items():
        c, ls, lw, label = STYLE[n]
        ax[0].plot(t, r["pose.z"] * 1e3, color=c, ls=ls, lw=lw, label=label)
        ax[1].plot(t, (r["pose.z"] - ref["ref.z"]) * 1e3, color=c, lw=lw,
                   label=f"{label} (RMS {metrics_[n]['rms_z_mm']:.3f} mm)")
        ax[2].plot(t, np.degrees(r["pose.gamma"] - ref["ref.gamma"]), color=c, lw=lw,
                   label=f"{label} (RMS {metrics_[n]['rms_roll_deg']:.4f} deg)")
        if n != "pid":
            ax[3].plot(t, (r["pose.z"] - ref["ref.z"]) * 1e3, color=c, lw=lw, label=label)
    ax[0].set_ylabel("z [mm]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set_title("Heave + roll tracking on the nonlinear FMU (stick-slip): LQR/LQG on the "
                    "linearisation vs per-leg PID", fontsize=10)
    ax[1].set_ylabel("z error [mm]")
    ax[2].set_ylabel("roll error [deg]")
    ax[3].set_ylabel("z error [mm]\n(LQR/LQG only)")
    for a_ in ax[1:4]:
        a_.axvline(ds.T_FADE, color="0.6", lw=0.8, ls=":")
        a_.legend(loc="upper right", fontsize=8)
    first = next(iter(recs))
    for i in range(1, 7):
        ax[4].step(t, recs[first][f"u[{i}]"], where="post", lw=0.8, color=f"C{i - 1}",
                   label=f"u[1..6] {STYLE[first][3]}" if i == 1 else None)
        if "pid" in recs:
            ax[4].step(t, recs["pid"][f"u[{i}]"], where="post", lw=0.5, ls=":", color=f"C{i - 1}",
                       label="PID (dotted)" if i == 1 else None)
    lim = max(np.max(np.abs(recs[first][f"u[{i}]"])) for i in range(1, 7))
    ax[4].set_ylim(-1.3 * lim, 1.3 * lim)
    ax[4].set_ylabel("valve voltage [V]")
    ax[4].set_xlabel("time [s]")
    ax[4].legend(loc="upper right", fontsize=8)
    for a_ in ax:
        a_.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(duration=5.0, out_dir=DEFAULT_OUT_DIR, plot=True, *, weights=None, noise=None,
        variants=VARIANTS, compare_pid=True, fmu_path=FMU_PATH, rtol=ds.RTOL, interface="cs"):
    """Design, run the LQR/LQG loops (and the PID baseline) and write the CSV/PNG.  Returns a
    dict: 'lqr' (metrics of the first variant, 'state' by default, as default_scenario.metrics
    plus 'rms_u_V'), 'pid' (the same for the PID or None), 'variants' ({name: metrics}),
    'design', 'kalman', 'weights', 'noise', 'results' ({name: recorded array}), 'lqr_result',
    'pid_result', 'csv', 'png', 'wall_time_s' (per run), 'warnings'."""
    out_dir = Path(out_dir)
    variants = list(variants)
    lin = linearize(friction="slip", fmu_path=fmu_path)
    dsg = design(lin, weights)
    kal = kalman_design(lin, noise=noise) if any(v != "state" for v in variants) else None
    t_from = min(ds.T_FADE, duration)
    recs, mets, walls, warnings = {}, {}, {}, []
    for v in variants:
        t0 = _time.perf_counter()
        rec, messages, u_max = simulate_closed_loop(dsg, duration, fmu_path, rtol, interface, v, kal)
        walls[v] = _time.perf_counter() - t0
        recs[v] = rec
        mets[v] = dict(ds.metrics(rec, u_max, t_from=t_from), rms_u_V=effort(rec, t_from))
        warnings += [f"{v}: {m[2]}" for m in messages if m[0] != 0]
    if compare_pid:
        t0 = _time.perf_counter()
        rec, _, u_max = ds.simulate_closed_loop(duration, None, fmu_path, rtol, interface)
        walls["pid"] = _time.perf_counter() - t0
        recs["pid"] = rec
        mets["pid"] = dict(ds.metrics(rec, u_max, t_from=t_from), rms_u_V=effort(rec, t_from))
    csv_path = out_dir / "lqr_tracking.csv"
    write_csv(recs, csv_path)
    png = None
    if plot:
        png = out_dir / "lqr_tracking.png"
        plot_results(recs, mets, u_max, png)
    first = variants[0]
    return dict(lqr=mets[first], pid=mets.get("pid"), variants={v: mets[v] for v in variants},
                design=dsg, kalman=kal, weights=asdict(weights or Weights()),
                noise=asdict(noise or Noise()), results=recs, lqr_result=recs[first],
                pid_result=recs.get("pid"), csv=str(csv_path), png=str(png) if png else None,
                wall_time_s=walls, duration_s=float(duration), interface=interface, warnings=warnings)


def summary(res):
    slow = res["design"].poles_hz
    slow = slow[np.abs(slow) < 2 * np.pi * 100]
    lines = [f"LQR/LQG tracking: {res['duration_s']:g} s, the default scenario's trajectory, 1 kHz, "
             f"plant = nonlinear FMU with stick-slip friction ({res['interface'].upper()}); "
             f"design on the 'slip' linearisation",
             f"  LQR weights {res['weights']}; closed-loop design poles below 100 Hz: "
             f"{np.min(np.abs(slow)) / (2 * np.pi):.2f} .. {np.max(np.abs(slow)) / (2 * np.pi):.2f} Hz, "
             f"damping >= {np.min(-slow.real / np.abs(slow)):.2f}"]
    if res["kalman"] is not None:
        ez = np.abs(res["kalman"].poles)
        lines.append(f"  Kalman filter (measures d, p_d) noise {res['noise']}; estimator poles |z| <= {ez.max():.3f}")
    cols = dict(res["variants"])
    if res["pid"] is not None:
        cols["pid"] = res["pid"]
    lines += ["  columns: state = LQR on the 30 FMU states (idealised), lqg = Kalman estimate from d and "
              "p_d, lqg+ff = lqg with the estimated friction cancelled, pid = default scenario",
              "  errors evaluated for t >= 0.5 s (after the fade-in):",
              comparison_table(cols),
              "  wall time per run: " + ", ".join(f"{k} {v:.2f} s" for k, v in res["wall_time_s"].items())
              + f"; wrote {res['csv']}" + (f" and {res['png']}" if res["png"] else "")]
    lines += [f"  FMU warning: {w}" for w in res["warnings"]]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time [s] (default 5)")
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--no-pid", action="store_true", help="skip the PID baseline run")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                    help="feedback variants to run (default all): state, lqg, lqg+ff")
    ap.add_argument("--fmu", type=Path, default=FMU_PATH)
    ap.add_argument("--interface", choices=("cs", "me"), default="cs")
    for f, v in asdict(Weights()).items():
        ap.add_argument(f"--{f.replace('_', '-')}", dest=f, type=float, default=v,
                        help=f"LQR (Bryson): acceptable {f} (default {v:g}, see class Weights)")
    for f, v in asdict(Noise()).items():
        ap.add_argument(f"--{f.replace('_', '-')}", dest=f, type=float, default=v,
                        help=f"Kalman: {f} (default {v:g}, see class Noise)")
    a = ap.parse_args(argv)
    w = Weights(**{f: getattr(a, f) for f in asdict(Weights())})
    nz = Noise(**{f: getattr(a, f) for f in asdict(Noise())})
    res = run(a.duration, a.out_dir, not a.no_plot, weights=w, noise=nz, variants=a.variants,
              compare_pid=not a.no_pid, fmu_path=a.fmu, interface=a.interface)
    print(summary(res))
    return res


if __name__ == "__main__":
    main()
