"""The two-chamber model (docs/model.md 8.5, ``StewartPneumaticTwoChamber.fmu``): both chamber
pressures are states instead of p_d, 36 states, per leg in the order

    p_p, p_n, x_pos, x_pos_dot, d, d_dot          (state index 6 (i - 1) + k)

Eqs. 53-54 are integrated for each chamber as printed (adiabatic, gas at T_s) with the mass flows
of the selected valveModel (s. 8, 8.2) at the chamber's own pressure; p_d = p_p - p_n enters the
piston and the applied force as in the default model.  Everything else -- kinematics, platform
dynamics, rod, friction, stick-slip and end-stop events, the event indicators (z_dom with the
states p_p, p_n), the domain (s. 11) -- is the default reference's code, called on the per-leg
view with p_d = p_p - p_n (``to_pd``); only the chamber rates are this module's.

The functions have the signatures of the default model's (reference.model, reference.hybrid,
reference.simulation) for the 36-state vector.  Written from docs/model.md alone.
"""
import numpy as np

from . import hybrid, legs, model, simulation, valve
from .params import N_LEGS, state_nominals as _default_nominals

STATE_FIELDS = ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")
N_PER_LEG = len(STATE_FIELDS)
N_STATES = N_PER_LEG * N_LEGS
# column k of the (6, 6) per-leg view of the state vector
P_P, P_N, X_POS, X_POS_DOT, D, D_DOT = range(N_PER_LEG)


def _legs_view(x):
    x = np.asarray(x, dtype=float)
    if x.shape != (N_STATES,):
        raise ValueError(f"state vector must have shape ({N_STATES},), got {x.shape}")
    return x.reshape(N_LEGS, N_PER_LEG)


def _pd_view(X6):
    """The default model's per-leg view (6, 5) of the per-leg two-chamber view: p_d = p_p - p_n
    (s. 8.5), then x_pos, x_pos_dot, d, d_dot (copied exactly)."""
    X5 = np.empty((N_LEGS, 5))
    X5[:, model.P_D] = X6[:, P_P] - X6[:, P_N]
    X5[:, model.X_POS:] = X6[:, X_POS:]
    return X5


def to_pd(x):
    """The 30-vector of the default layout (s. 9) with p_d = p_p - p_n; the mechanical states are
    copied bit for bit."""
    return _pd_view(_legs_view(x)).reshape(-1)


def from_default_state(params, x30):
    """The 36-vector of a default-layout state x30: p_p = p_m + p_d/2, p_n = p_m - p_d/2 (the
    fixed-mean chambers of s. 8, as initialisation maps them, s. 8.5), the rest copied."""
    X5 = model._legs_view(x30)
    pp, pn = legs.chamber_pressures(params, X5[:, model.P_D])
    X6 = np.empty((N_LEGS, N_PER_LEG))
    X6[:, P_P], X6[:, P_N] = pp, pn
    X6[:, X_POS:] = X5[:, model.X_POS:]
    return X6.reshape(-1)


def chamber_pressures(x):
    """(p_p, p_n) per leg: the states."""
    X6 = _legs_view(x)
    return X6[:, P_P].copy(), X6[:, P_N].copy()


def state_names():
    return [f"leg[{i}].{f}" for i in range(1, N_LEGS + 1) for f in STATE_FIELDS]


def state_nominals(md_path=None):
    """Nominal of each of the 36 states: p_p and p_n get the nominal of the default model's p_d
    (modelDescription), the mechanical states theirs."""
    nom = np.asarray(_default_nominals(md_path)).reshape(N_LEGS, 5)
    out = np.empty((N_LEGS, N_PER_LEG))
    out[:, P_P] = out[:, P_N] = nom[:, model.P_D]
    out[:, X_POS:] = nom[:, model.X_POS:]
    return out.reshape(-1).tolist()


# ----------------------------------------------------------------- the chambers (eqs. 53-54)
def chamber_flows(params, p_p, p_n, u):
    """(mdot_p, mdot_n, mdot_s) per leg: the valve's mass flows (s. 8.2; valveModel 1: k_v V,
    -k_v V, k_v |V|) at the chambers' own pressures, for the valve voltages u (saturated)."""
    return valve.flows(params, p_p, p_n, legs.valve_command(params, u))


def chamber_rates(params, p_p, p_n, x_pos, v, u):
    """(der(p_p), der(p_n)) of s. 8.5, eqs. 53-54 as printed:

        p_p_dot = gamma1 / v_p (R_g T_s mdot_p - p_p A_pn v)
        p_n_dot = gamma1 / v_n (R_g T_s mdot_n + p_n A_pn v)

    with v the piston velocity the equations use (0 for a stuck piston, s. 7.1)."""
    g1, A, c = params["gamma1"], params["A_pn"], params["R_g"] * params["T_s"]
    vp, vn = legs.chamber_volumes(params, x_pos)
    mdot_p, mdot_n, _ = chamber_flows(params, p_p, p_n, u)
    return (g1 / vp * (c * mdot_p - p_p * A * v),                    # eq. 53
            g1 / vn * (c * mdot_n + p_n * A * v))                    # eq. 54


def _views(params, x):
    """(X6, X5, (p_p, p_n)) with the domain of s. 11 checked (ModelDomainError outside)."""
    X6 = _legs_view(x)
    X5 = _pd_view(X6)
    pressures = (X6[:, P_P], X6[:, P_N])
    model._check_domain(params, X5, pressures)
    return X6, X5, pressures


# ----------------------------------------------------------------- the model (s. 8.5, 9-11)
def initial_state(params, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0)):
    """The default model's static equilibrium at pose0 (s. 10, same checks) with the chambers at
    p_p0 = p_m + p_d0/2, p_n0 = p_m - p_d0/2 (s. 8.5); without the warning of s. 8.4 about p_m
    off the mean of p_s and p_atm, which does not apply here (s. 8.5)."""
    return from_default_state(params, model.initial_state(params, F_ext, M_ext, warn_mean=False))


def _rhs(params, x, u, F_ext, M_ext, pose_guess, modes=None):
    """(dx[36], pose[6], J_q[6,6] at pose)."""
    X6, X5, (pp, pn) = _views(params, x)
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    dX5, q, Jq = model._mechanical_rhs(params, X5, F_ext, M_ext, pose_guess, modes)
    dX = np.empty_like(X6)
    dX[:, P_P], dX[:, P_N] = chamber_rates(params, pp, pn, X6[:, X_POS], dX5[:, model.X_POS], u)
    dX[:, X_POS:] = dX5[:, model.X_POS:]
    return dX.reshape(-1), q, Jq


def _batch_views(params, x):
    """(per-leg view, default-layout view with p_d = p_p - p_n) of x, domain checked (s. 11)."""
    X6, X5, _ = _views(params, x)
    return X6, X5


def _batch_rates(params, X6, X5, dX5, u):
    """_rhs's assembly for a stack X6[k, 6, 6]: the chamber rates (eqs. 53-54) and the default
    model's mechanical derivatives dX5[k, 6, 5]."""
    dX = np.empty_like(X6)
    dX[:, :, P_P], dX[:, :, P_N] = chamber_rates(params, X6[:, :, P_P], X6[:, :, P_N], X6[:, :, X_POS],
                                                 dX5[:, :, model.X_POS], u)
    dX[:, :, X_POS:] = dX5[:, :, model.X_POS:]
    return dX


def _rhs_batch(params, Y, u, F_ext, M_ext, warm, modes=None):
    """_rhs at the states Y[k, 36], each row bit for bit (model._rhs_batch with this model's
    chambers)."""
    return model._rhs_batch(params, Y, u, F_ext, M_ext, warm, modes, (_batch_views, _batch_rates))


def derivatives_and_pose(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), pose_guess=None,
                         modes=None):
    """(dx[36], pose[6]); pose is the forward-kinematics pose (for warm starts)."""
    dx, q, _ = _rhs(params, x, u, F_ext, M_ext, pose_guess, modes)
    return dx, q


def derivatives(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), modes=None,
                pose_guess=None):
    """State derivatives dx[36] for state x[36]; otherwise as reference.model.derivatives
    (``modes=None``: smooth friction, end stops by position; ModelDomainError outside s. 11)."""
    return derivatives_and_pose(params, x, u, F_ext, M_ext, pose_guess, modes)[0]


def outputs(params, x, modes=None, pose_guess=None, u=None):
    """As reference.model.outputs (every modelDescription output, XML order), with the chamber
    pressures the states, the valve flows at those pressures, and ``leg[i].p_d`` = p_p - p_n
    (an output of the two-chamber FMU) after them."""
    X6, X5, (pp, pn) = _views(params, x)
    u = np.zeros(N_LEGS) if u is None else np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    extra = {f"leg[{i + 1}].p_d": float(X5[i, model.P_D]) for i in range(N_LEGS)}
    return model._outputs(params, X5, modes, pose_guess, (pp, pn), chamber_flows(params, pp, pn, u),
                          extra)


def ode_jacobian(params, x, u, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), pose_guess=None,
                 modes=None):
    """Approximate Jacobian d(dx)/dx for the implicit integrator's Newton iteration (only its
    convergence depends on it): the mechanical rows are reference.model.ode_jacobian's, whose
    p_d column becomes +column p_p and -column p_n (p_d = p_p - p_n); the chamber rows are the
    exact partials of eqs. 53-54 (one-sided at the orifice law's kinks).  Stuck pistons: zero
    x_pos and x_pos_dot columns, as in the default model."""
    X6 = _legs_view(x)
    J5, q, Jq = model.ode_jacobian(params, to_pd(x), u, F_ext, M_ext, pose_guess=pose_guess,
                                   modes=modes)
    J5 = J5.reshape(N_LEGS, 5, N_LEGS, 5)
    Jac = np.zeros((N_LEGS, N_PER_LEG, N_LEGS, N_PER_LEG))
    Jac[:, X_POS:, :, X_POS:] = J5[:, model.X_POS:, :, model.X_POS:]
    Jac[:, X_POS:, :, P_P] = J5[:, model.X_POS:, :, model.P_D]
    Jac[:, X_POS:, :, P_N] = -J5[:, model.X_POS:, :, model.P_D]
    # chamber rows
    pp, pn, x_pos, x_pos_dot = X6[:, P_P], X6[:, P_N], X6[:, X_POS], X6[:, X_POS_DOT]
    u = np.broadcast_to(np.asarray(u, dtype=float), (N_LEGS,))
    if modes is None:
        stuck = np.zeros(N_LEGS, dtype=bool)
    else:
        fm = hybrid._check_modes(params, modes)
        stuck = (modes.mode == hybrid.STUCK) if fm == 2 else np.zeros(N_LEGS, dtype=bool)
    mv = np.where(stuck, 0.0, 1.0)
    v = np.where(stuck, 0.0, x_pos_dot)
    g1, A, c = params["gamma1"], params["A_pn"], params["R_g"] * params["T_s"]
    vp, vn = legs.chamber_volumes(params, x_pos)
    dpp, dpn = chamber_rates(params, pp, pn, x_pos, v, u)
    dmp, dmn = valve.flow_slopes(params, pp, pn, legs.valve_command(params, u))
    I = np.arange(N_LEGS)
    Jac[I, P_P, I, P_P] = g1 / vp * (c * dmp - A * v)
    Jac[I, P_P, I, X_POS] = -A / vp * dpp * mv            # d v_p / d x_pos = A
    Jac[I, P_P, I, X_POS_DOT] = -g1 / vp * pp * A * mv
    Jac[I, P_N, I, P_N] = g1 / vn * (c * dmn + A * v)
    Jac[I, P_N, I, X_POS] = A / vn * dpn * mv             # d v_n / d x_pos = -A
    Jac[I, P_N, I, X_POS_DOT] = g1 / vn * pn * A * mv
    return Jac.reshape(N_STATES, N_STATES), q, Jq


# ----------------------------------------------------------------- hybrid model (s. 7, 11)
def _merge(x, x30):
    """x with the mechanical states of the default-layout x30 (the event iteration changes
    x_pos_dot only; the chamber pressures are kept)."""
    X6 = _legs_view(x).copy()
    X6[:, X_POS:] = model._legs_view(x30)[:, model.X_POS:]
    return X6.reshape(-1)


def initial_modes(params, x0, pose_guess=None):
    """reference.hybrid.initial_modes at p_d = p_p - p_n (joint flags from the pose of x0)."""
    return hybrid.initial_modes(params, to_pd(x0), pose_guess)


def applied_forces(params, x, modes):
    """F_app of every leg (s. 7.1) with p_d = p_p - p_n."""
    return hybrid.applied_forces(params, to_pd(x), modes)


def domain_terms(params, x):
    """The per-leg terms of z_dom (s. 7.3), shape (6, 3), with the states p_p, p_n."""
    return hybrid.domain_terms(params, to_pd(x), chamber_pressures(x))


def domain_indicator(params, x):
    """z_dom (s. 7.3): min over the legs of (min(p_p, p_n) - p_floor)/p_atm and the leg-length
    margins; > 0 inside the domain."""
    return hybrid.domain_indicator(params, to_pd(x), chamber_pressures(x))


def domain_reason(params, x, t=None):
    """The message of s. 11 for the smallest term of z_dom (leg, quantity, value, what to change)."""
    return hybrid.domain_reason(params, to_pd(x), t, chamber_pressures(x))


def event_indicators(params, x, u=None, F_ext=None, M_ext=None, modes=None, pose_guess=None):
    """The 31 event indicators of s. 7.3 (three per leg, then z_dom with min(p_p, p_n), then
    two joint indicators per leg; ``pose_guess`` as in reference.hybrid.event_indicators)."""
    return hybrid.event_indicators(params, to_pd(x), u, F_ext, M_ext, modes,
                                   pressures=chamber_pressures(x), pose_guess=pose_guess)


def _handle_event(params, x, modes, pose_guess=None):
    """reference.hybrid._handle_event for the 36-vector: (x_new, modes_new, reset, transitions)."""
    x30, m, reset, transitions = hybrid._handle_event(params, to_pd(x), modes, pose_guess)
    return _merge(x, x30), m, reset, transitions


def handle_event(params, x, u=None, F_ext=None, M_ext=None, modes=None, pose_guess=None):
    """Event iteration of s. 7.4 (see reference.hybrid.handle_event): (x_new, modes_new,
    changed_states)."""
    if modes is None:
        raise ValueError("handle_event needs the discrete state (modes)")
    x_new, m, reset, _ = _handle_event(params, x, modes, pose_guess)
    return x_new, m, reset


def energy(params, x, modes=None, pose_guess=None):
    """Stored energy of the two-chamber state x (J): reference.model.energy's mechanical parts
    (platform kinetic, gravity, pistons, rods, end stops, joint stops) plus ``gas``, the
    internal energy of the twelve chambers, sum (p_p v_p + p_n v_n) / (gamma1 - 1), and their sum
    ``total``.  A closed adiabatic chamber (valve shut, eqs. 53-54 with zero flow) has
    d(p v)/(gamma1 - 1) = -p dv, the work it does on its piston, so with u = 0, no friction,
    c_rod = c_stop = c_joint = 0 and no external wrench ``total`` is a first integral."""
    X6, X5, (pp, pn) = _views(params, x)
    parts, _ = model._energy_parts(params, X5, modes, pose_guess)
    vp, vn = legs.chamber_volumes(params, X6[:, X_POS])
    parts["gas"] = float(np.sum(pp * vp + pn * vn) / (params["gamma1"] - 1.0))
    parts["total"] = float(sum(parts.values()))
    return parts


# ----------------------------------------------------------------- time integration
MODEL = simulation.ModelFunctions(
    n_states=N_STATES, d_index=slice(D, None, N_PER_LEG), nominals=state_nominals,
    initial_state=initial_state, rhs=_rhs, ode_jacobian=ode_jacobian, outputs=outputs,
    event_indicators=event_indicators, handle_event=_handle_event, initial_modes=initial_modes,
    domain_reason=domain_reason, rhs_batch=_rhs_batch)


def simulate(params, t_grid, inputs, rtol=1e-9, atol=None, method="Radau", x0=None, jac="approx",
             modes0=None):
    """reference.simulate for the two-chamber model: inputs (len(t_grid), 12) held on
    [t_k, t_k+1), Radau/BDF with event location, domain end (s. 11) with the reason.  'x' has
    shape (N, 36); the outputs include 'leg[i].p_d'.  atol defaults to rtol * state_nominals()."""
    return simulation.simulate(params, t_grid, inputs, rtol=rtol, atol=atol, method=method, x0=x0,
                               jac=jac, modes0=modes0, model=MODEL)
