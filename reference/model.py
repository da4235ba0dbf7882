"""The assembled plant: initial state, state derivatives, outputs and the mechanical energy
(docs/model.md ss. 6.1, 9-11)."""
import warnings

import numpy as np

from . import legs, valve
from .dynamics import (_checked_inverse, _leg_accelerations_batch, _mass_and_partials, _stop_core,
                       _stop_core_batch, generalized_external_force, gravity_vector,
                       joint_stop_force, joint_stop_potential, leg_accelerations)
from .kinematics import (STOPS, ModelDomainError, _default_guess, _fk_terms, _fk_terms_batch,
                         _jac_from, fk, geometry, ik, jacobian, jacobian_q, joint_cosines,
                         joint_model, rotation)
from .hybrid import STUCK, _check_modes, joint_limits_cos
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


def check_joint_params(params):
    """The checks of s. 6.1 at fmi2ExitInitializationMode (ValueError naming the parameter):
    k_joint >= 0, c_joint >= 0, 0 < theta_A_max, theta_B_max < pi, whatever jointModel (the
    table of s. 6.1: the limits' range holds for both joint models, the stops' parameters are
    checked always)."""
    for name in ("k_joint", "c_joint"):
        if name in params and not params[name] >= 0.0:
            raise ValueError(f"{name} = {params[name]!r} must be >= 0")
    for name in ("theta_A_max", "theta_B_max"):
        if not 0.0 < params[name] < np.pi:
            raise ValueError(f"{name} = {params[name]!r} rad must lie in (0, pi)")


def _joint_contacts(params, q, modes):
    """(contact_A, contact_B) of the joint stops acting at pose q, or None when none acts:
    jointModel 1, no flag set, or ``modes`` None (the pre-hybrid model, which keeps the model
    of earlier versions: no joint stops; they act through the contact flags of a Modes only)."""
    if joint_model(params) != STOPS or modes is None:
        return None
    A, B = modes.joint_A, modes.joint_B
    if not (A.any() or B.any()):
        return None
    return A, B


def initial_joint_contacts(params, q0=None):
    """(contact_A, contact_B) at pose0 (or q0) at rest: the joints beyond their limits,
    c_J < cos(theta_J_max) (s. 7.4, last paragraph; all False for jointModel 1)."""
    q0 = _pose0(params) if q0 is None else np.asarray(q0, dtype=float)
    if joint_model(params) != STOPS:
        return np.zeros(N_LEGS, dtype=bool), np.zeros(N_LEGS, dtype=bool)
    cA, cB = joint_cosines(params, q0)
    cmA, cmB = joint_limits_cos(params)
    return cA < cmA, cB < cmB


def initial_state(params, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), warn_mean=True):
    """Static equilibrium at pose0 with u = 0 (docs/model.md s. 10).

    Rod forces from the Lagrangian equilibrium J_q^T F + Q_ext + Q_stop - G = 0 (q_dot = q_ddot
    = 0), i.e. F = J_q^-T (G - Q_ext - Q_stop) (F = -J^-T (W_grav + W_ext + W_stop)), with
    Q_stop the joint stops' generalised force at rest at pose0 (dynamics.joint_stop_force with
    q_dot = 0 and the joints beyond their limits in contact, s. 10 step 2; absent, not a zero
    term, when no joint is: the result is then the earlier one bit for bit).  Raises ValueError naming
    the leg when x_pos leaves [0, stroke] or a chamber pressure is not positive, or naming the
    parameter when a valve parameter fails the checks of s. 8; warns (RuntimeWarning) when a
    leg's p_d lies outside the physical valve's envelope |p_d| <= p_s - p_atm (s. 10 step 4).
    ``warn_mean=False`` drops the warning of s. 8.4 about p_m off the mean of p_s and p_atm
    (the two-chamber model, s. 8.5, does not give it)."""
    valve.check_params(params, warn_mean=warn_mean)
    check_joint_params(params)
    q0 = _pose0(params)
    d, _, _ = ik(params, q0)
    Jq = jacobian_q(params, q0)
    G = gravity_vector(params, q0)
    Qe = generalized_external_force(params, q0, F_ext, M_ext)
    cA, cB = initial_joint_contacts(params, q0)
    if cA.any() or cB.any():
        Qs = joint_stop_force(params, q0, np.zeros(6), cA, cB)["Q"]       # at rest: tau = k e
        F = np.linalg.solve(Jq.T, G - Qe - Qs)
    else:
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
    dlo, dhi = params["d_min"] - 0.05 * L, params["d_max"] + 0.05 * L
    p_lo = -params["p_atm"]
    # quick test on the extremes over the legs (each quantity is monotonic in its state, and
    # rounding keeps it so); only a state that fails it (or has a NaN) takes the full test below
    lo, hi = X.min(axis=0).tolist(), X.max(axis=0).tolist()
    if pressures is None:
        p_m = params["p_m"]
        p_ok = p_m + 0.5 * lo[P_D] > p_lo and p_m - 0.5 * hi[P_D] > p_lo
    else:
        p_ok = pressures[0].min() > p_lo and pressures[1].min() > p_lo      # (NaN fails)
    A, V0p, V0n = params["A_pn"], params["V_0p"], params["V_0n"]
    if (p_ok and V0p + A * lo[X_POS] > 0.0 and V0p + A * hi[X_POS] > 0.0
            and V0n + A * (L - lo[X_POS]) > 0.0 and V0n + A * (L - hi[X_POS]) > 0.0
            and lo[D] >= dlo and hi[D] <= dhi):
        return
    pp, pn = legs.chamber_pressures(params, X[:, P_D]) if pressures is None else pressures
    vp, vn = legs.chamber_volumes(params, X[:, X_POS])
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
    frictionModel selects the friction law (s. 7).  X may also be a stack X[k, 6, 5] of views."""
    p_d, x_pos, x_pos_dot, d, d_dot = (X[..., j] for j in range(5))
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
        any_stuck = bool(np.count_nonzero(stuck))
        v = np.where(stuck, 0.0, x_pos_dot) if any_stuck else x_pos_dot.copy()
        F = legs.rod_force(params, x_pos, v, d, d_dot)                       # s. 6
        F_pist = A * p_d - F
        if np.count_nonzero(modes.lower) or np.count_nonzero(modes.upper):  # (no flag: 0 N)
            F_pist = F_pist + legs.end_stop_switched(params, x_pos, v, modes.lower, modes.upper)
        if fm == 1:
            F_fr = legs.friction(params, v)                                  # s. 7, smooth
        else:                                  # s. 7.1: stuck -> friction balances F_app
            F_fr = np.where(stuck, F_pist, legs.friction_slip(params, v, modes.mode))
        acc = (F_pist - F_fr) / Mp
        if any_stuck:
            acc = np.where(stuck, 0.0, acc)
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
    q, terms = _fk_terms(params, d, _fk_guess(params, X, pose_guess), check_singular=False)  # s. 4
    Jq = terms[5]                                                            # (eq. 16)
    contacts = _joint_contacts(params, q, modes)                             # s. 6.1
    if contacts is None:
        Q_stop = None
    else:                   # joint_stop_force's Q from the IK that forward kinematics just did
        a, bB = geometry(params)
        Q_stop = (lambda q_dot: _stop_core(params, a, bB, q, terms[1], q_dot, *contacts)[5])
    d_ddot, js = leg_accelerations(params, q, d_dot, F, F_ext, M_ext, Jq, Q_stop)  # s. 5 (eqs.
    # 44-47; joint_space checks the conditioning of J_q), + J_q^-T Q_stop in contact
    dX = np.empty_like(X)
    dX[:, X_POS] = v
    dX[:, X_POS_DOT] = acc
    dX[:, D] = d_dot
    dX[:, D_DOT] = d_ddot
    return dX, q, js["J_q"]


def _mechanical_rhs_batch(params, Xs, F_ext, M_ext, modes, stages):
    """_mechanical_rhs for a stack of per-leg views Xs[k, 6, 5] with their _pose_stages results:
    dX[k, 6, 5] (column P_D left to the chamber model), each member bit for bit what
    _mechanical_rhs gives for it (the same operations, on stacked arrays)."""
    v, F, _, acc, _ = _piston_terms(params, Xs, modes)
    Q = np.array([st[0] for st in stages])
    Jq = np.array([st[1][5] for st in stages])
    Jq_inv = np.array([st[2] for st in stages])
    contacts = _joint_contacts(params, None, modes)                          # s. 6.1
    if contacts is None:
        Q_stop = None
    else:
        a, bB = geometry(params)
        S = np.array([st[1][1] for st in stages])
        R = np.array([st[1][3] for st in stages])

        def Q_stop(q_dot):
            return _stop_core_batch(params, a, bB, Q, S, q_dot, *contacts, R=R)[5]
    d_ddot, _ = _leg_accelerations_batch(params, Q, Xs[:, :, D_DOT], F, F_ext, M_ext, Jq, Jq_inv,
                                         Q_stop)
    dX = np.empty_like(Xs)
    dX[:, :, X_POS] = v
    dX[:, :, X_POS_DOT] = acc
    dX[:, :, D] = Xs[:, :, D_DOT]
    dX[:, :, D_DOT] = d_ddot
    return dX


def _rhs_batch(params, Y, u, F_ext, M_ext, warm, modes=None, chamber=None):
    """The right-hand side at k states Y[k, n] (the implicit integrator's collocation points),
    each row bit for bit what _rhs gives for it, with the warm starts of forward kinematics
    exactly those of k calls in turn -- pose_guess = warm.guess(y), _rhs, then
    warm.remember(y, pose, J_q) -- and the dynamics of all rows as one stack
    (_mechanical_rhs_batch).  ``warm`` (simulation's warm-start cache) also gives the guesses of
    several rows at once as far as none depends on a pose remembered for a row before it
    (warm.plan); for those the domain check, forward kinematics and J_q's inverse are done side
    by side (_pose_stages).  A row outside the model's domain (ModelDomainError) is NaN, and the
    last such error's message is returned: (dx[k, n], message or None).  ``chamber``: the
    chamber model's (views, rates) pair (two_chamber); default the fixed-mean chambers of s. 8."""
    views, rates = (_views_pd, _rates_pd) if chamber is None else chamber
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    out = np.full(Y.shape, np.nan)
    rows, stages, Xn, Xm, err = [], [], [], [], None
    i, k = 0, Y.shape[0]
    while i < k:
        guesses = warm.plan(Y[i:])
        done = _pose_stages(params, Y[i:i + len(guesses)], guesses, views)
        for j, r in enumerate(done):             # in order; a failure ends the run (the next
            if isinstance(r, str):               # rows' guesses are planned again without it)
                err = r
                break
            Xi, X5, st = r
            warm.remember(Y[i + j], st[0], st[1][5])
            rows.append(i + j)
            stages.append(st)
            Xn.append(Xi)
            Xm.append(X5)
        i += len(done)
    if rows:
        Xm = np.array(Xm)
        dX5 = _mechanical_rhs_batch(params, Xm, F_ext, M_ext, modes, stages)
        out[rows] = rates(params, np.array(Xn), Xm, dX5, u).reshape(len(rows), -1)
    return out, err


def _pose_stages(params, Y, guesses, views):
    """For the rows of Y in order, as _rhs would meet them: the domain check (``views``), forward
    kinematics from guesses[i] and the check of J_q (dynamics._checked_inverse) -- a list of
    (view, default-layout view, (pose, IK terms, J_q^-1)), ending with the message of the first
    row that raises ModelDomainError, if one does (the rows after it are not done)."""
    done, Xs = [], []
    for y in Y:
        try:
            Xs.append(views(params, y))
        except ModelDomainError as e:
            fail = str(e)
            break
    else:
        fail = None
    if Xs:
        fks = _fk_terms_batch(params, np.array([X5[:, D] for _, X5 in Xs]), guesses[:len(Xs)])
        n_ok = next((b for b, r in enumerate(fks) if isinstance(r, ModelDomainError)), len(fks))
        if n_ok < len(fks):
            fail = str(fks[n_ok])
        if n_ok:
            Jq = np.array([fks[b][1][5] for b in range(n_ok)])
            Jq_inv = _checked_inverse_batch(Jq)
            for b in range(n_ok):
                if isinstance(Jq_inv[b], str):
                    fail = Jq_inv[b].format(q=fks[b][0])
                    break
                done.append((Xs[b][0], Xs[b][1], (fks[b][0], fks[b][1], Jq_inv[b])))
    if fail is not None:
        done.append(fail)
    return done


def _checked_inverse_batch(Jq):
    """dynamics._checked_inverse for a stack J_q[m]: the inverses (the same numbers), or for a
    member that fails the check the (unformatted) message of its FKError."""
    msg = "singular Jacobian J_q at pose {q}"
    try:
        inv = np.linalg.inv(Jq)
    except np.linalg.LinAlgError:              # some member singular: each on its own
        out = []
        for J in Jq:
            try:
                out.append(np.linalg.inv(J))
            except np.linalg.LinAlgError:
                out.append(msg)
                continue
            if not (np.abs(J).sum(0).max() * np.abs(out[-1]).sum(0).max()) <= 1e12:
                out[-1] = msg
        return out
    cond = np.abs(Jq).sum(axis=1).max(axis=1) * np.abs(inv).sum(axis=1).max(axis=1)
    return [inv[b] if cond[b] <= 1e12 else msg for b in range(len(Jq))]


def _views_pd(params, x):
    X = _legs_view(x)
    _check_domain(params, X)
    return X, X


def _rates_pd(params, Xn, X5, dX5, u):
    dX5[:, :, P_D] = legs.pressure_rate(params, X5[:, :, P_D], X5[:, :, X_POS], dX5[:, :, X_POS], u)
    return dX5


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
    stops acting while x_pos < 0 / x_pos > stroke, no joint stops (the model of earlier
    versions, whatever jointModel says).  With ``modes`` the joint stops act while their flags
    (modes.joint_A, modes.joint_B) are set (s. 6.1): J_q^-T Q_stop joins the joint-space
    dynamics (dynamics.joint_stop_force); with no flag set (and always for jointModel 1) the
    derivatives are the earlier ones bit for bit.  ``pose_guess`` (optional) warm-starts forward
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
    piston the static friction that balances the applied force, F_fr = F_app.

    ``leg[i].M_A``, ``leg[i].M_B``: the joint stops' moments tau_A, tau_B (s. 6.1), 0 out of
    contact (flags of ``modes``; always 0 with ``modes=None``, as in ``derivatives``)."""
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
    q, terms = _fk_terms(params, d, _fk_guess(params, X, pose_guess))   # (fk, with its IK at q:)
    _, s, Rb, R, _, Jq = terms
    J = _jac_from(s, Rb)                                    # jacobian(params, q)
    twist = np.linalg.solve(J, d_dot)                       # t = J^-1 d_dot (s. 4)
    pp, pn = pressures
    thA = np.arccos(np.clip(s[:, 2], -1.0, 1.0))            # joint_angles(params, q)
    thB = np.arccos(np.clip(s @ R[:, 2], -1.0, 1.0))
    contacts = _joint_contacts(params, q, modes)                            # s. 6.1
    if contacts is None:
        tau_A = tau_B = np.zeros(N_LEGS)
    else:                                                   # joint_stop_force(params, q, ...)
        a, bB = geometry(params)
        tau = _stop_core(params, a, bB, q, s, np.linalg.solve(Jq, d_dot), *contacts)[4]
        tau_A, tau_B = tau[0], tau[1]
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
        out[pre + "M_A"] = float(tau_A[i])
        out[pre + "M_B"] = float(tau_B[i])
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
    over a step.

    Joint stops in contact (s. 6.1): the d_ddot rows get -M*^-1 (k_joint, c_joint) sum g g^T,
    g = d theta_J/d d of each joint whose moment is not clamped to 0 (the stops' stiffness in leg
    space, without the curvature term tau d^2 theta/dd^2)."""
    X = _legs_view(x)
    p_d, x_pos, x_pos_dot, d, d_dot = X.T
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    q, terms = _fk_terms(params, d, _fk_guess(params, X, pose_guess), check_singular=False)
    Jq = terms[5]
    # M* = J_q^-T M J_q^-1 exactly as joint_space forms it (only M* and q_dot are needed here)
    Jq_inv = _checked_inverse(Jq, q)
    q_dot = Jq_inv @ d_dot
    M = _mass_and_partials(params, q)[0]
    Minv = np.linalg.inv(Jq_inv.T @ M @ Jq_inv)
    K_js = C_js = None                  # the joint stops' stiffness and damping in d (s. 6.1)
    contacts = _joint_contacts(params, q, modes)
    if contacts is not None:
        a, bB = geometry(params)
        _, gs, _, _, taus, _ = _stop_core(params, a, bB, q, terms[1], q_dot, *contacts)
        K_js, C_js = np.zeros((N_LEGS, N_LEGS)), np.zeros((N_LEGS, N_LEGS))
        for tau, g in ((taus[0], gs[0]), (taus[1], gs[1])):
            gd = g @ Jq_inv                             # d theta/d d (rows: joints)
            on = tau > 0.0                              # the clamp: no slope where tau = 0
            K_js += params["k_joint"] * gd[on].T @ gd[on]   # Gauss-Newton part of d(-Q*)/dd
            C_js += params["c_joint"] * gd[on].T @ gd[on]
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
    if K_js is not None:
        Jac[:, D_DOT, :, D] -= Minv @ K_js
        Jac[:, D_DOT, :, D_DOT] -= Minv @ C_js
    Jac = Jac.reshape(N_STATES, N_STATES)
    return Jac, q, Jq


# ----------------------------------------------------------------- energy (tests of s. 6.1)
def _energy_parts(params, X, modes, pose_guess):
    """Stored mechanical energy of the per-leg view X (see ``energy``), as a dict of parts."""
    p_d, x_pos, x_pos_dot, d, d_dot = X.T
    q = fk(params, d, _fk_guess(params, X, pose_guess))
    twist = np.linalg.solve(jacobian(params, q), d_dot)          # t = J^-1 d_dot (s. 4)
    v, w = twist[:3], twist[3:]
    R = rotation(q[3], q[4], q[5])
    r_c = R @ np.array([params["c_B[1]"], params["c_B[2]"], params["c_B[3]"]])
    v_cg = v + np.cross(w, r_c)
    I_c = R @ np.diag([params["I_xx"], params["I_yy"], params["I_zz"]]) @ R.T
    m = params["m"]
    _, _, _, _, stuck = _piston_terms(params, X, modes)
    vp = np.where(stuck, 0.0, x_pos_dot)                         # a stuck piston is at rest (7.1)
    L = legs.stroke(params)
    if modes is None:
        lower, upper = x_pos < 0.0, x_pos > L
    else:
        lower, upper = modes.lower, modes.upper
    over_lo = np.where(lower & (x_pos < 0.0), -x_pos, 0.0)
    over_hi = np.where(upper & (x_pos > L), x_pos - L, 0.0)
    contacts = _joint_contacts(params, q, modes)
    parts = {
        "platform_kinetic": 0.5 * m * float(v_cg @ v_cg) + 0.5 * float(w @ I_c @ w),
        "gravity": m * params["g"] * float(q[2] + r_c[2]),
        "piston_kinetic": 0.5 * params["M_p"] * float(np.sum(vp ** 2)),
        "rod": 0.5 * params["k_rod"] * float(np.sum((params["d_min"] + x_pos - d) ** 2)),
        "end_stops": 0.5 * params["k_stop"] * float(np.sum(over_lo ** 2 + over_hi ** 2)),
        "joint_stops": 0.0 if contacts is None else joint_stop_potential(params, q, *contacts),
    }
    return parts, q


def energy(params, x, modes=None, pose_guess=None):
    """Mechanical energy of the state x of the default plant (J), a dict of its parts and their
    sum ``total``:

    * ``platform_kinetic``: 1/2 m |v_cg|^2 + 1/2 omega . I_c omega, v_cg = v + omega x r_c,
      I_c = R diag(I_xx, I_yy, I_zz) R^T, the twist from t = J^-1 d_dot (s. 4, 5; written
      independently of dynamics.mass_matrix);
    * ``gravity``: m g z_cg, z_cg = z + (R c_B)_z;
    * ``piston_kinetic``: sum 1/2 M_p x_pos_dot^2 (0 for a stuck piston);
    * ``rod``: sum 1/2 k_rod (d_min + x_pos - d)^2;
    * ``end_stops``: 1/2 k_stop overlap^2 for a piston beyond its stroke whose contact flag is
      set (``modes=None``: by position);
    * ``joint_stops``: sum 1/2 k_joint e_J^2 over the joints in contact with e_J > 0 (jointModel
      2, flags of ``modes``; 0 for ``modes=None``, which has no joint stops).

    The default plant's chambers (fixed mean pressure, s. 8) have no stored energy that the
    equations conserve, so none is included; reference.two_chamber.energy adds the gas energy
    of its closed adiabatic chambers.  With u = 0, no friction, c_rod = c_stop = c_joint = 0
    and no external wrench the two-chamber plant conserves that total (s. 6.1, 8.5)."""
    X = _legs_view(x)
    _check_domain(params, X)
    parts, _ = _energy_parts(params, X, modes, pose_guess)
    parts["total"] = float(sum(parts.values()))
    return parts
