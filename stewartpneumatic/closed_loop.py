"""The default scenario's closed loop as a library: the reference trajectory (heave + roll about
pose0), the inverse kinematics and leg rates (docs/model.md s. 1-3), the per-leg discrete PID with
leg-rate feed-forward and back-calculation anti-windup, and the loop that drives the FMU with it.

examples/default_scenario.py (the README's scenario, its CSV and plot), examples/lqr_tracking.py
and stewartpneumatic.sweep (robustness studies) all use this one implementation; the design and
the gains are explained in examples/default_scenario.py's docstring and in class Gains.
"""
import math
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .plant import FMU_PATH, CSPlant, Plant, fmu_error_text

ROOT = Path(__file__).resolve().parents[1]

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


def step_reference(amplitude=(0.0, 0.0, 0.01, 0.0, 0.0, 0.0), t_step=0.1):
    """A step reference for run_closed_loop: pose0 + amplitude (x, y, z [m], alpha, beta, gamma
    [rad]) from t_step on, zero rate (the feed-forward is idle; the PID alone responds)."""
    amp = np.asarray(amplitude, dtype=float)

    def reference(t, pose0):
        q = np.array(pose0, dtype=float)
        if t >= t_step:
            q = q + amp
        return q, np.zeros(6)
    return reference


@dataclass
class ClosedLoopRun:
    """What run_closed_loop returns.  rec: structured array, row k = sample t_k = k Ts (only the
    samples reached when the run ended early), columns csv_columns() + the extra outputs; status:
    'ok', or how the run ended early ('init_error': the FMU refused to initialise, e.g. an
    invalid parameter; 'discard', 'error', 'fatal': the FMU's status of a failing call;
    'terminated': the FMU requested termination; 'exception': anything else), reason: the exception and the FMU's last error messages."""
    rec: np.ndarray
    messages: list
    u_max: float
    params: dict
    status: str = "ok"
    reason: str = ""
    end_time: float = 0.0
    extra_columns: list = field(default_factory=list)

    @property
    def ended_early(self):
        return self.status != "ok"


_FMI_STATUS = {1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
_PAR_NAMES = (["r_A", "r_B", "theta_A", "theta_B", "u_max", "d_min", "d_max"]
              + [f"pose0.{n}" for n in POSE_NAMES])


def _failure(exc, plant):
    status = getattr(exc, "status", None)
    if isinstance(exc, RuntimeError) and str(exc).startswith("initialisation failed"):
        kind = "init_error"   # e.g. an invalid parameter: the FMU refuses to initialise
    else:
        kind = _FMI_STATUS.get(status, "terminated" if "termination" in str(exc) else "exception")
    extra = ""
    if kind == "discard" and isinstance(plant, CSPlant):
        try:   # a Co-Simulation FMU says whether the discard ends the simulation (FMI 2.0 4.2.3)
            if plant.fmu.getBooleanStatus(3):        # fmi2Terminated
                kind = "terminated"
                extra = f" (fmi2Terminated; last successful time {plant.fmu.getRealStatus(2):.6g} s)"
        except Exception:
            pass
    return kind, f"{type(exc).__name__}: {exc}{extra}" + (fmu_error_text(plant.messages) if plant else "")


def _reference_table(reference, pose0, a, b, n):
    """q_ref, q_ref_dot, d_ref and d_ref_dot at t_k = k Ts, k < n (computed sample by sample as the loop
    would; they do not depend on the plant).  Cached per process for the last few (reference,
    pose0, geometry, n): the runs of a study that vary neither reuse them, bit for bit."""
    key = (reference, pose0.tobytes(), a.tobytes(), b.tobytes(), n)
    hit = _REF_CACHE.get(key)
    if hit is None:
        t_grid = np.arange(n) * TS
        Q = np.empty((n, 6))
        Qd = np.empty((n, 6))
        D = np.empty((n, N_LEGS))
        Dd = np.empty((n, N_LEGS))
        for k in range(n):
            q_ref, q_ref_dot = reference(t_grid[k], pose0)
            Q[k], Qd[k] = q_ref, q_ref_dot
            D[k] = ik(a, b, q_ref)[0]
            Dd[k] = leg_rates(a, b, q_ref, q_ref_dot)
        hit = (Q, Qd, D, Dd)
        for arr in hit:
            arr.setflags(write=False)
        if len(_REF_CACHE) >= 4:
            _REF_CACHE.pop(next(iter(_REF_CACHE)))
        _REF_CACHE[key] = hit
    return hit


_REF_CACHE = {}


def run_closed_loop(duration=5.0, gains=None, fmu_path=FMU_PATH, rtol=RTOL, interface="cs", *,
                    start_values=None, reference=None, extra_outputs=(), bool_outputs=(),
                    instance_name="default_scenario", stop_on_failure=True, controller_fmu=None):
    """Run the closed loop (one controller sample per Ts, the voltage held on [t_k, t_k+1)).

    start_values: FMU parameters set before initialisation (a plant variant); reference:
    callable (t, pose0) -> (q_ref, q_ref_dot), default reference_pose; extra_outputs /
    bool_outputs: further FMU outputs recorded as columns (booleans as 0/1).  With
    stop_on_failure (default) a failing FMU call or an FMU that requests termination ends the run
    and is returned as status/reason with the samples reached; otherwise it raises.

    controller_fmu: drive dist/StewartController.fmu (the same algorithm in C, with `gains`) in
    place of LegPID, stepped like a co-simulation master does (stewartpneumatic.system): both FMUs
    step from the values at t_k, so u_k is the controller's output of sample k-1 (one sample of
    computation delay; row k then holds that u_k)."""
    gains = gains or Gains()
    reference = reference or reference_pose
    cls = {"cs": CSPlant, "me": Plant}[interface]
    fmu_path = fmu_path if Path(fmu_path).is_dir() else ensure_fmu(fmu_path)
    out_names = ([f"pose.{n}" for n in POSE_NAMES] + [f"leg[{i}].d" for i in range(1, N_LEGS + 1)]
                 + [f"leg[{i}].F" for i in range(1, N_LEGS + 1)])
    extra_outputs, bool_outputs = list(extra_outputs), list(bool_outputs)
    cols = csv_columns() + extra_outputs + bool_outputs
    n = int(round(duration / TS)) + 1
    data = np.full((n, len(cols)), np.nan)
    plant, ctl, par, k_done = None, None, {}, 0
    status, reason = "ok", ""
    try:
        plant = cls(fmu_path, start_values=start_values, rtol=rtol, instance_name=instance_name)
        if controller_fmu is not None:
            from dataclasses import asdict
            from .system import ControllerFMU
            ctl = ControllerFMU(controller_fmu, params=asdict(gains))
        par = dict(zip(_PAR_NAMES, (float(v) for v in plant.get(_PAR_NAMES))))
        u_max = par["u_max"]
        a, b = geometry(par)
        pose0 = np.array([par[f"pose0.{n}"] for n in POSE_NAMES])
        names = out_names + extra_outputs
        u_names = [f"u[{i}]" for i in range(1, N_LEGS + 1)]
        t_grid = np.arange(n) * TS
        Q_ref, Q_ref_dot, D_ref, D_ref_dot = _reference_table(reference, pose0, a, b, n)
        y = plant.get(names)
        pid = LegPID(gains, u_max, TS, y[6:12])
        for k in range(n):
            tk = t_grid[k]
            if k > 0:
                plant.advance(tk)
                y = plant.get(names)
                if ctl is not None:
                    ctl.advance(tk)  # sample k-1, from the inputs set at t_k-1
            if ctl is None:
                u = pid.update(D_ref[k], D_ref_dot[k], y[6:12])
            else:
                u = ctl.u()
                ctl.set_inputs(Q_ref[k], Q_ref_dot[k], y[6:12])
            row = [[tk], Q_ref[k], y[:6], D_ref[k], y[6:12], u, y[12:18], y[18:]]
            if bool_outputs:
                row.append(plant.get_bool(bool_outputs).astype(float))
            data[k] = np.concatenate(row)
            k_done = k + 1
            if k < n - 1:
                plant.set(dict(zip(u_names, u)))  # held on [t_k, t_k+1), CVODE restarted
    except Exception as exc:
        if not stop_on_failure:
            raise
        status, reason = _failure(exc, plant)
        u_max = par.get("u_max", float("nan"))
    finally:
        messages = (list(plant.messages) if plant else []) + (list(ctl.messages) if ctl is not None else [])
        if plant:
            plant.close()
        if ctl is not None:
            ctl.close()
    rec = np.rec.fromarrays(data[:k_done].T, dtype=[(c, np.float64) for c in cols])
    end_time = float(rec["time"][-1]) if k_done else 0.0
    return ClosedLoopRun(rec, messages, u_max, par, status, reason, end_time,
                         extra_outputs + bool_outputs)


def simulate_closed_loop(duration=5.0, gains=None, fmu_path=FMU_PATH, rtol=RTOL, interface="cs",
                         controller_fmu=None):
    """Run the closed loop; returns (structured array with csv_columns(), FMU messages, u_max).
    Row k holds the sample at t_k = k Ts: reference, measured outputs, and the voltage u_k that
    the controller computed from them and held on [t_k, t_k+1).  A failure raises.
    controller_fmu: the controller FMU in place of LegPID (see run_closed_loop)."""
    r = run_closed_loop(duration, gains, fmu_path, rtol, interface, stop_on_failure=False,
                        controller_fmu=controller_fmu)
    return r.rec, r.messages, r.u_max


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
