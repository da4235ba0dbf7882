"""The assembled plant: initial state, state derivatives and outputs (docs/model.md ss. 9-11)."""
import warnings

import numpy as np

from . import legs, valve
from .dynamics import generalized_external_force, gravity_vector, joint_space, leg_accelerations
from .kinematics import (ModelDomainError, _default_guess, _fk, fk, geometry, ik,
                         jacobian, jacobian_q, joint_angles)
from .hybrid import STUCK, _check_modes
from .params import N_LEGS, N_STATES, output_names

# column k of the (6, 5) per-leg view of the state vector
P_D, X_POS, X_POS_DOT, D, D_DOT = range(5)


def _pose0(params):
    return np.array([params["pose0.x"], params["pose0.y"], params["pose0.z"],
                     params["pose0.alpha"], params["pose0.beta"], params["pose0.gamma"]])


def _legs_view(x):
    x = np.asarray(x, dtype=float)
    if x.shape != (N_STATES,):
        raise ValueError(f"state vector must have shape ({N_STATES},), got {x.shape}")
    return x.reshape(N_LEGS, 5)


def initial_state(params, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), warn_mean=True):
    """Static equilibrium at pose0 with u = 0 (docs/model.md s. 10).

    Rod forces from the Lagrangian equilibrium J_q^T F + Q_ext - G = 0 (q_dot = q_ddot = 0), i.e.
    F = J_q^-T (G - Q_ext) (identical to F = -J^-T (W_grav + W_ext)).  Raises ValueError naming
    the leg when x_pos leaves [0, stroke] or a chamber pressure is not positive, or naming the
    parameter when a valve parameter fails the checks of s. 8; warns (RuntimeWarning) when a
    leg's p_d lies outside the physical valve's envelope |p_d| <= p_s - p_atm (s. 10 step 4).
    ``warn_mean=False`` drops the warning of s. 8.4 about p_m off the mean of p_s and p_atm
    (the two-chamber model, s. 8.5, does not give it)."""
    valve.check_params(params, warn_mean=warn_mean)
    q0 = _pose0(params)
    d, _, _ = ik(params, q0)
    Jq = jacobian_q(params, q0)
    G = gravity_vector(params, q0)
    Qe = generalized_external_force(params, q0, F_ext, M_ext)
    F = np.linalg.solve(Jq.T, G - Qe)
    L = legs.stroke(params)
    x_pos = d - params["d_min"] + F / params["k_rod"]
    p_d = F / params["A_pn"]
    pp, pn = legs.chamber_pressures(params, p_d)
    for i in range(N_LEGS):
        if not (0.0 <= x_pos[i] <= L):
            raise ValueError(f"pose0 unreachable for leg {i + 1}: piston position x_pos = "
                             f"{x_pos[i]:.6g} m outside [0, {L:.6g}] m (d = {d[i]:.6g} m, F = {F[i]:.6g} N)")
        if not (pp[i] > 0.0 and pn[i] > 0.0):
            raise ValueError(f"pose0 unreachable for leg {i + 1}: chamber pressures p_p = {pp[i]:.6g} Pa, "
                             f"p_n = {pn[i]:.6g} Pa must be positive (F = {F[i]:.6g} N)")
    if valve.valve_model(params) == valve.PHYSICAL:
        lim = params["p_s"] - params["p_atm"]
        for i in np.flatnonzero(np.abs(p_d) > lim):
            warnings.warn(f"leg {i + 1}: p_d = {p_d[i]:.6g} Pa at pose0 exceeds p_s - p_atm = "
                          f"{lim:.6g} Pa, the valve's envelope (docs/model.md 8.4): the closed valves "
                          "hold it, but no valve command can hold the leg elsewhere",
                          RuntimeWarning, stacklevel=2)
    X = np.zeros((N_LEGS, 5))
    X[:, P_D] = p_d
    X[:, X_POS] = x_pos
    X[:, D] = d
    return X.reshape(-1)


def _check_domain(params, X, pressures=None):
    """docs/model.md s. 11: refuse chamber pressures <= -p_atm, non-positive volumes and leg
    lengths out of range.  Pressures between -p_atm and p_floor are evaluated as the equations'
    continuous extension (s. 11; the orifice law of s. 8.1 then sees choked inflow): the domain
    event ends a simulation before such a state is accepted, but a solver's trial step may reach
    one.  ``pressures`` = (p_p, p_n) per leg when they are states (the two-chamber model, s. 8.5);
    by default they follow from the p_d column with the fixed mean p_m."""
    L = legs.stroke(params)
    pp, pn = legs.chamber_pressures(params, X[:, P_D]) if pressures is None else pressures
    vp, vn = legs.chamber_volumes(params, X[:, X_POS])
    dlo, dhi = params["d_min"] - 0.05 * L, params["d_max"] + 0.05 * L
    p_lo = -params["p_atm"]
    bad_p = ~((pp > p_lo) & (pn > p_lo))
    bad_v = ~((vp > 0.0) & (vn > 0.0))
    bad_d = ~((X[:, D] >= dlo) & (X[:, D] <= dhi))
    if not (bad_p.any() or bad_v.any() or bad_d.any()):
        return
    for i in range(N_LEGS):
        if bad_p[i]:
            raise ModelDomainError(f"leg {i + 1}: chamber pressure <= -p_atm = {p_lo:.6g} Pa "
                                   f"(p_p = {pp[i]:.6g} Pa, p_n = {pn[i]:.6g} Pa)")
        if bad_v[i]:
            raise ModelDomainError(f"leg {i + 1}: chamber volume not positive (v_p = {vp[i]:.6g} m3, "
                                   f"v_n = {vn[i]:.6g} m3)")
        if bad_d[i]:
            raise ModelDomainError(f"leg {i + 1}: leg length d = {X[i, D]:.6g} m outside "
                                   f"[{dlo:.6g}, {dhi:.6g}] m")


def _fk_guess(params, X, pose_guess):
    if pose_guess is not None:
        return np.asarray(pose_guess, dtype=float)
    a, bB = geometry(params)
    return _default_guess(a, bB, X[:, D])


def _piston_terms(params, X, modes):
    """Per-leg mechanical quantities (s. 6-7): (v, F, F_fr, x_pos_ddot, stuck); the chamber
    pressures enter only as the p_d column of X (A_pn p_d on the piston), so that both chamber
    models (s. 8, 8.5) share them.

    ``v`` is the piston velocity the equations use: the state x_pos_dot, except for a stuck
    piston (frictionModel 2), whose velocity is held at exactly 0 (s. 7.1) -- it then enters the
    rod force, the pressure rate and der(x_pos) as 0, so that a stuck piston's x_pos and
    x_pos_dot have exactly zero derivatives whatever rounding left in the state.

    modes None: the pre-hybrid behaviour -- smooth friction, end stops acting while x_pos < 0 or
    x_pos > stroke.  Otherwise the contact flags of ``modes`` switch the end stops (s. 7.2) and
    frictionModel selects the friction law (s. 7)."""
    p_d, x_pos, x_pos_dot, d, d_dot = X.T
    A, Mp = params["A_pn"], params["M_p"]
    if modes is None:
        stuck = np.zeros(N_LEGS, dtype=bool)
        v = x_pos_dot
        F = legs.rod_force(params, x_pos, v, d, d_dot)                       # s. 6
        F_fr = legs.friction(params, v)
        acc = legs.piston_acceleration(params, p_d, x_pos, v, F)             # s. 6 (eq. 55)
    else:
        fm = _check_modes(params, modes)
        stuck = (modes.mode == STUCK) if fm == 2 else np.zeros(N_LEGS, dtype=bool)
        v = np.where(stuck, 0.0, x_pos_dot)
        F = legs.rod_force(params, x_pos, v, d, d_dot)                       # s. 6
        F_pist = A * p_d - F + legs.end_stop_switched(params, x_pos, v, modes.lower, modes.upper)
        if fm == 1:
            F_fr = legs.friction(params, v)                                  # s. 7, smooth
        else:                                  # s. 7.1: stuck -> friction balances F_app
            F_fr = np.where(stuck, F_pist, legs.friction_slip(params, v, modes.mode))
        acc = np.where(stuck, 0.0, (F_pist - F_fr) / Mp)
    return v, F, F_fr, acc, stuck


def _rhs(params, x, u, F_ext, M_ext, pose_guess, modes=None):
    """(dx[30], pose[6], J_q[6,6] at pose)."""
    X = _legs_view(x)
    _check_domain(params, X)
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    dX, q, Jq = _mechanical_rhs(params, X, F_ext, M_ext, pose_guess, modes)
    dX[:, P_D] = legs.pressure_rate(params, X[:, P_D], X[:, X_POS], dX[:, X_POS], u)  # s. 8
    return dX.reshape(-1), q, Jq


def _mechanical_rhs(params, X, F_ext, M_ext, pose_guess, modes):
    """(dX[6, 5], pose[6], J_q[6,6] at pose) of the per-leg view X (p_d in column P_D): the
    derivatives of x_pos, x_pos_dot, d, d_dot (s. 5-7); column P_D of dX is left for the chamber
    model to fill (s. 8 or 8.5).  dX[:, X_POS] is the piston velocity the equations use (0 for
    a stuck piston), which is also the one the chamber model must use."""
    d, d_dot = X[:, D], X[:, D_DOT]
    v, F, _, acc, _ = _piston_terms(params, X, modes)
    q, Jq = _fk(params, d, _fk_guess(params, X, pose_guess), check_singular=False)  # s. 4 (eq. 16)
    d_ddot, js = leg_accelerations(params, q, d_dot, F, F_ext, M_ext, Jq)    # s. 5 (eqs. 44-47);
    # (joint_space checks the conditioning of J_q)
    dX = np.empty_like(X)
    dX[:, X_POS] = v
    dX[:, X_POS_DOT] = acc
    dX[:, D] = d_dot
    dX[:, D_DOT] = d_ddot
    return dX, q, js["J_q"]


def derivatives_and_pose(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), pose_guess=None,
                         modes=None):
    """(dx[30], pose[6]); pose is the forward-kinematics pose (for warm starts)."""
    dx, q, _ = _rhs(params, x, u, F_ext, M_ext, pose_guess, modes)
    return dx, q


def derivatives(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), modes=None,
                pose_guess=None):
    """State derivatives dx[30] for state x[30], valve voltages u[6] and the external wrench at p
    (base frame), in the discrete state ``modes`` (a reference.Modes; see reference.hybrid).

    ``modes=None`` keeps the pre-hybrid model: smooth friction whatever frictionModel says, end
    stops acting while x_pos < 0 / x_pos > stroke.  ``pose_guess`` (optional) warm-starts forward
    kinematics.  Raises ModelDomainError (a ValueError) outside the model's domain (s. 11)."""
    return derivatives_and_pose(params, x, u, F_ext, M_ext, pose_guess, modes)[0]


def outputs(params, x, modes=None, pose_guess=None, u=None):
    """Dict of every modelDescription output (names and order exactly as in the XML).

    ``u`` (valve voltages, default all 0) enters only the valve's mass flows ``leg[i].mdot_p``,
    ``leg[i].mdot_n`` and ``mdot_supply`` (s. 8.2); with u = 0 they are 0.

    With ``modes``: rod force and friction of the hybrid model, ``leg[i].stuck`` = 1.0 for a
    stuck piston, else 0.0.  With ``modes=None`` (smooth friction, see ``derivatives``) no
    piston is ever stuck: ``leg[i].stuck`` = 0.0.  ``leg[i].F_fr`` is the friction force on the
    piston, positive opposing positive x_pos_dot (M_p x_pos_ddot = ... - F_fr ...); for a stuck
    piston the static friction that balances the applied force, F_fr = F_app."""
    X = _legs_view(x)
    _check_domain(params, X)
    u = np.zeros(N_LEGS) if u is None else np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    return _outputs(params, X, modes, pose_guess, legs.chamber_pressures(params, X[:, P_D]),
                    legs.mass_flows(params, X[:, P_D], u))


def _outputs(params, X, modes, pose_guess, pressures, flows, extra=None):
    """outputs() of the per-leg view X (p_d in column P_D; domain already checked) with the
    chamber pressures (p_p, p_n) and the valve's flows (mdot_p, mdot_n, mdot_s) per leg given by
    the chamber model (s. 8 or 8.5); ``extra``: more outputs (name -> value), listed after the
    modelDescription's."""
    p_d, x_pos, x_pos_dot, d, d_dot = X.T
    _, F, F_fr, _, stuck = _piston_terms(params, X, modes)
    q = fk(params, d, _fk_guess(params, X, pose_guess))
    J = jacobian(params, q)
    twist = np.linalg.solve(J, d_dot)                       # t = J^-1 d_dot (s. 4)
    pp, pn = pressures
    thA, thB = joint_angles(params, q)
    mdot_p, mdot_n, mdot_s = flows
    out = {}
    for k, n in enumerate(("x", "y", "z", "alpha", "beta", "gamma")):
        out[f"pose.{n}"] = float(q[k])
    for k in range(3):
        out[f"vel[{k + 1}]"] = float(twist[k])
        out[f"omega[{k + 1}]"] = float(twist[3 + k])
    for i in range(N_LEGS):
        pre = f"leg[{i + 1}]."
        out[pre + "d"] = float(d[i])
        out[pre + "F"] = float(F[i])
        out[pre + "p_p"] = float(pp[i])
        out[pre + "p_n"] = float(pn[i])
        out[pre + "theta_A"] = float(thA[i])
        out[pre + "theta_B"] = float(thB[i])
        out[pre + "stuck"] = 1.0 if stuck[i] else 0.0
        out[pre + "F_fr"] = float(F_fr[i])
        out[pre + "mdot_p"] = float(mdot_p[i])
        out[pre + "mdot_n"] = float(mdot_n[i])
    out["mdot_supply"] = float(np.sum(mdot_s))
    out.update(extra or {})
    names = output_names()
    missing = set(names) - set(out)
    if missing:
        raise RuntimeError(f"modelDescription outputs the reference does not compute: {sorted(missing)}")
    # outputs the reference computes beyond the XML (an older XML without stuck / F_fr) follow
    res = {n: out[n] for n in names}
    res.update({n: v for n, v in out.items() if n not in res})
    return res


def ode_jacobian(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), pose_guess=None,
                 modes=None):
    """Approximate Jacobian d(dx)/dx for the implicit integrator's Newton iteration.

    Exact for the leg/pneumatic rows; for the d_ddot rows it keeps the stiff rod coupling
    M*^-1 (k_rod, c_rod) and neglects the (non-stiff) dependence of M*, C*, G*, Q_ext* on d and
    d_dot.  It only affects Newton convergence, not the converged solution or its error control
    (tests/test_reference_selfcheck.py compares it with a finite-difference Jacobian).

    With ``modes``: for a stuck piston the rows of x_pos and x_pos_dot are exactly zero (their
    derivatives are identically 0) and so are their *columns* -- for x_pos_dot exactly, for
    x_pos by choice (the pressure rate and the rod force do depend on x_pos, but a stuck x_pos
    does not move, so Newton loses nothing).  With zero row and column, the LU of the Newton
    matrix cannot mix rounding into those components and the stuck states stay bit-identical
    over a step."""
    X = _legs_view(x)
    p_d, x_pos, x_pos_dot, d, d_dot = X.T
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    q, Jq = _fk(params, d, _fk_guess(params, X, pose_guess), check_singular=False)
    js = joint_space(params, q, d_dot, F_ext, M_ext, Jq)
    Minv = np.linalg.inv(js["M_star"])
    k, c, A, Mp = params["k_rod"], params["c_rod"], params["A_pn"], params["M_p"]
    if modes is None:
        stuck = np.zeros(N_LEGS, dtype=bool)
        v = x_pos_dot
        dfr = legs.friction_slope(params, v)
        dsx, dsv = legs.end_stop_slopes(params, x_pos, v)
    else:
        fm = _check_modes(params, modes)
        stuck = (modes.mode == STUCK) if fm == 2 else np.zeros(N_LEGS, dtype=bool)
        v = np.where(stuck, 0.0, x_pos_dot)
        dfr = legs.friction_slope(params, v) if fm == 1 else np.full(N_LEGS, params["b"])
        dsx, dsv = legs.end_stop_switched_slopes(params, x_pos, v, modes.lower, modes.upper)
    a_pd, a_x, a_xd = legs.pressure_rate_slopes(params, p_d, x_pos, v, u)
    mv = np.where(stuck, 0.0, 1.0)               # d v / d x_pos_dot
    mx = mv                                      # x_pos column kept only for moving pistons
    Jac = np.zeros((N_LEGS, 5, N_LEGS, 5))          # Jac[i, k, j, l] = d dx[5i+k] / d x[5j+l]
    I = np.arange(N_LEGS)
    Jac[I, P_D, I, P_D] = a_pd
    Jac[I, P_D, I, X_POS] = a_x * mx
    Jac[I, P_D, I, X_POS_DOT] = a_xd * mv
    Jac[I, X_POS, I, X_POS_DOT] = mv
    Jac[I, X_POS_DOT, I, P_D] = A / Mp * mv
    Jac[I, X_POS_DOT, I, X_POS] = (-k + dsx) / Mp * mv
    Jac[I, X_POS_DOT, I, X_POS_DOT] = (-dfr - c + dsv) / Mp * mv
    Jac[I, X_POS_DOT, I, D] = k / Mp * mv
    Jac[I, X_POS_DOT, I, D_DOT] = c / Mp * mv
    Jac[I, D, I, D_DOT] = 1.0
    Jac[:, D_DOT, :, X_POS] = Minv * k * mx
    Jac[:, D_DOT, :, X_POS_DOT] = Minv * c * mv
    Jac[:, D_DOT, :, D] = -Minv * k
    Jac[:, D_DOT, :, D_DOT] = -Minv * c
    Jac = Jac.reshape(N_STATES, N_STATES)
    return Jac, q, js["J_q"]
