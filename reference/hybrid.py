"""Discrete state of the hybrid model: stick-slip friction modes, end-stop contact flags and
joint-stop contact flags, their event indicators (with the domain indicator z_dom, s. 7.3 and 11)
and the event iteration (docs/model.md sections 6, 6.1 and 7).

The discrete state is a ``Modes`` object (one entry per leg):

* ``mode``: ``STUCK`` (0), ``SLIP_POS`` (+1, slip+), ``SLIP_NEG`` (-1, slip-) for
  ``frictionModel = 2``; for ``frictionModel = 1`` (smooth friction, no friction modes) every
  entry is ``SMOOTH`` (2).  For slip modes the value is the direction ``dir``.
* ``lower``, ``upper``: the contact flags of s. 7.2.
* ``joint_A``, ``joint_B``: the contact flags of the base and platform joints' stops (s. 6.1,
  7.4 step 3); all False by default, and always with ``jointModel = 1``.

The friction and end-stop parts depend only on the per-leg states (p_p, x_pos, x_pos_dot, d,
d_dot), never on forward kinematics.  The joint parts need the pose: with ``jointModel = 2`` the
joint indicators and step 3 of the event iteration solve the forward kinematics from the leg
lengths (warm-started from ``pose_guess``; an accepted guess is returned as it is, so the same
guess gives the same pose, bit for bit), with ``jointModel = 1`` they do not.  Where the leg
lengths cannot be assembled into a pose (forward kinematics fails: outside the model's domain,
s. 11, where no derivative can be evaluated either) the joint indicators are 1 and the event
iteration keeps the joint flags, so that the friction and end-stop parts work on any per-leg
state, as before.
"""
from dataclasses import dataclass

import numpy as np

from . import legs
from .kinematics import STOPS, FKError, _fk_terms, joint_cosine_gradients, joint_model
from .params import N_LEGS, N_STATES

STUCK, SLIP_POS, SLIP_NEG, SMOOTH = 0, 1, -1, 2
I_DOM = 3 * N_LEGS                           # index of z_dom (0-based)
I_JOINT = I_DOM + 1                          # first joint indicator: 19 + 2 (i-1) + 0 (A) / 1 (B)
N_INDICATORS = 3 * N_LEGS + 1 + 2 * N_LEGS   # s. 7.3: three per leg, z_dom, two per leg (joints)
EVENT_KINDS = ("stick", "breakaway", "reversal", "contact_lower_on", "contact_lower_off",
               "contact_upper_on", "contact_upper_off",
               "joint_A_on", "joint_A_off", "joint_B_on", "joint_B_off")
MAX_SWEEPS = 10                              # s. 7.4: "at most 10 sweeps"


def friction_model(params):
    fm = int(params.get("frictionModel", 2))
    if fm not in (1, 2):
        raise ValueError(f"frictionModel must be 1 (smooth) or 2 (stick-slip), got {fm}")
    return fm


@dataclass
class Modes:
    """Discrete state: ``mode`` (int array (6,)), ``lower``, ``upper`` (bool arrays (6,)), and
    the joint contact flags ``joint_A`` (base joints), ``joint_B`` (platform joints) (bool arrays
    (6,), default all False: ``Modes(mode, lower, upper)`` is out of contact at every joint).
    Two Modes are equal when all five arrays are."""
    mode: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    joint_A: np.ndarray = None
    joint_B: np.ndarray = None

    def __post_init__(self):
        self.mode = np.array(self.mode, dtype=int).reshape(N_LEGS)
        self.lower = np.array(self.lower, dtype=bool).reshape(N_LEGS)
        self.upper = np.array(self.upper, dtype=bool).reshape(N_LEGS)
        self.joint_A = (np.zeros(N_LEGS, dtype=bool) if self.joint_A is None
                        else np.array(self.joint_A, dtype=bool).reshape(N_LEGS))
        self.joint_B = (np.zeros(N_LEGS, dtype=bool) if self.joint_B is None
                        else np.array(self.joint_B, dtype=bool).reshape(N_LEGS))
        if not np.all(np.isin(self.mode, (STUCK, SLIP_POS, SLIP_NEG, SMOOTH))):
            raise ValueError(f"invalid friction mode(s) {self.mode}")

    def copy(self):
        return Modes(self.mode.copy(), self.lower.copy(), self.upper.copy(), self.joint_A.copy(),
                     self.joint_B.copy())

    def __eq__(self, other):
        return (isinstance(other, Modes) and np.array_equal(self.mode, other.mode)
                and np.array_equal(self.lower, other.lower)
                and np.array_equal(self.upper, other.upper)
                and np.array_equal(self.joint_A, other.joint_A)
                and np.array_equal(self.joint_B, other.joint_B))

    @property
    def stuck(self):
        return self.mode == STUCK

    @property
    def any_joint_contact(self):
        return bool(self.joint_A.any() or self.joint_B.any())

    def __repr__(self):
        name = {STUCK: "stuck", SLIP_POS: "slip+", SLIP_NEG: "slip-", SMOOTH: "smooth"}
        joints = ("" if not self.any_joint_contact else
                  ", joint_A=" + str(self.joint_A.astype(int).tolist())
                  + ", joint_B=" + str(self.joint_B.astype(int).tolist()))
        return ("Modes(mode=[" + ", ".join(name[int(m)] for m in self.mode) + "], lower="
                + str(self.lower.astype(int).tolist()) + ", upper="
                + str(self.upper.astype(int).tolist()) + joints + ")")


def _legs(x):
    x = np.asarray(x, dtype=float)
    if x.shape != (N_STATES,):
        raise ValueError(f"state vector must have shape ({N_STATES},), got {x.shape}")
    return x.reshape(N_LEGS, 5)


def _check_modes(params, modes):
    fm = friction_model(params)
    if not isinstance(modes, Modes):
        raise TypeError(f"modes must be a reference.Modes, got {type(modes).__name__}")
    if fm == 2 and np.any(modes.mode == SMOOTH):
        raise ValueError("frictionModel = 2 needs stuck/slip+/slip- modes, got 'smooth'")
    return fm


def _decide(params, F_app):
    """s. 7.1 transition rule at zero velocity: stuck if |F_app| < F_s0, else slip sgn(F_app)."""
    F_app = np.asarray(F_app, dtype=float)
    return np.where(np.abs(F_app) < params["F_s0"], STUCK,
                    np.where(F_app > 0.0, SLIP_POS, SLIP_NEG))


def _lower_on(x_pos, v):
    return (x_pos < 0.0) | ((x_pos == 0.0) & (v < 0.0))


def _lower_off(x_pos, v):
    return (x_pos > 0.0) | ((x_pos == 0.0) & (v > 0.0))


def _upper_on(x_pos, v, L):
    return (x_pos > L) | ((x_pos == L) & (v > 0.0))


def _upper_off(x_pos, v, L):
    return (x_pos < L) | ((x_pos == L) & (v < 0.0))


def contact_flags_from_position(params, x):
    """(lower, upper) as s. 7.4 step 1 sets them from scratch (flags initially clear)."""
    X = _legs(x)
    L = legs.stroke(params)
    return _lower_on(X[:, 1], X[:, 2]), _upper_on(X[:, 1], X[:, 2], L)


def _pose0(params):
    return np.array([params["pose0.x"], params["pose0.y"], params["pose0.z"],
                     params["pose0.alpha"], params["pose0.beta"], params["pose0.gamma"]])


def joint_state(params, x, pose_guess=None, rates=True):
    """Joint kinematics of the per-leg state x (s. 6.1), through forward kinematics from the leg
    lengths (warm-started from ``pose_guess``, default fk's neutral guess):
    dict with pose q, q_dot = J_q^-1 d_dot, c_A, c_B (the cosines s.n_A, s.n_B) and, with
    ``rates``, c_A_dot, c_B_dot = (dc/dq) . q_dot (complex-step gradients,
    kinematics.joint_cosine_gradients)."""
    X = _legs(x)
    q, terms = _fk_terms(params, X[:, 3], pose_guess, check_singular=False)
    Jq = terms[5]
    if not rates:              # joint_cosines(q), from the IK forward kinematics did at q
        s = terms[1]
        return {"q": q, "c_A": s[:, 2], "c_B": s @ terms[3][:, 2]}
    q_dot = np.linalg.solve(Jq, X[:, 4])
    cA, cB, gA, gB = joint_cosine_gradients(params, q)
    return {"q": q, "q_dot": q_dot, "c_A": cA, "c_B": cB, "c_A_dot": gA @ q_dot, "c_B_dot": gB @ q_dot}


def joint_limits_cos(params):
    """(cos(theta_A_max), cos(theta_B_max)): the indicators' thresholds (s. 7.3)."""
    return np.cos(params["theta_A_max"]), np.cos(params["theta_B_max"])


def _joint_on(c, c_dot, c_max):
    """s. 7.4 step 3: set when c < cos(theta_max), or equal with c_dot < 0 (the angle growing)."""
    return (c < c_max) | ((c == c_max) & (c_dot < 0.0))


def _joint_off(c, c_dot, c_max):
    """s. 7.4 step 3: cleared when c > cos(theta_max), or equal with c_dot > 0."""
    return (c > c_max) | ((c == c_max) & (c_dot > 0.0))


def joint_flags_from_pose(params, x, pose_guess=None):
    """(joint_A, joint_B) as step 3 of s. 7.4 sets them from scratch (flags initially clear), from
    the pose and twist of x; all False for jointModel = 1 (no forward kinematics then)."""
    if joint_model(params) != STOPS:
        return np.zeros(N_LEGS, dtype=bool), np.zeros(N_LEGS, dtype=bool)
    js = joint_state(params, x, pose_guess)
    cmA, cmB = joint_limits_cos(params)
    return _joint_on(js["c_A"], js["c_A_dot"], cmA), _joint_on(js["c_B"], js["c_B_dot"], cmB)


def initial_modes(params, x0, pose_guess=None):
    """Discrete state at the initial state x0 (s. 7.4, last paragraph).

    Contact flags as step 1 of s. 7.4 sets them (none inside the stroke).  frictionModel 2: a
    piston at rest (x_pos_dot = 0) gets decide(F_app) -- at the equilibrium of initial_state
    F_app = 0 to rounding, so every piston starts stuck; a moving piston (a user-supplied x0)
    slips in the direction of its velocity.  frictionModel 1: every mode is SMOOTH.

    Joint flags (jointModel 2): step 3 of s. 7.4 from scratch at the pose of x0 -- a joint starts
    in contact when it is beyond its limit (c_J < cos(theta_J_max); at rest a tie stays out of
    contact).  Forward kinematics is warm-started from ``pose_guess``, by default pose0, which
    it returns unchanged for x0 = initial_state (its leg lengths are IK(pose0)), so that the
    flags are those initial_state's equilibrium used."""
    X = _legs(x0)
    lower, upper = contact_flags_from_position(params, x0)
    if joint_model(params) == STOPS:
        jA, jB = joint_flags_from_pose(params, x0, _pose0(params) if pose_guess is None else pose_guess)
    else:
        jA = jB = None
    if friction_model(params) == 1:
        return Modes(np.full(N_LEGS, SMOOTH), lower, upper, jA, jB)
    p_d, x_pos, v, d, d_dot = X.T
    F_app = legs.applied_force(params, p_d, x_pos, d, d_dot, lower, upper)
    mode = np.where(v == 0.0, _decide(params, F_app), np.where(v > 0.0, SLIP_POS, SLIP_NEG))
    return Modes(mode, lower, upper, jA, jB)


def applied_forces(params, x, modes):
    """F_app of every leg (s. 7.1) with the contact flags of ``modes``."""
    X = _legs(x)
    return legs.applied_force(params, X[:, 0], X[:, 1], X[:, 3], X[:, 4], modes.lower, modes.upper)


def domain_limits(params):
    """(p_floor, d_lo, d_hi) of s. 7.3 / 11: p_floor = 1 % of p_atm, d_lo = d_min - 5 % of the
    stroke, d_hi = d_max + 5 % of the stroke."""
    L = legs.stroke(params)
    return 0.01 * params["p_atm"], params["d_min"] - 0.05 * L, params["d_max"] + 0.05 * L


def _chamber_pressures(params, X, pressures):
    """(p_p, p_n) per leg: ``pressures`` when the chambers are states (the two-chamber model,
    s. 8.5), else from the p_d column with the fixed mean p_m (s. 8)."""
    return legs.chamber_pressures(params, X[:, 0]) if pressures is None else pressures


def domain_terms(params, x, pressures=None):
    """The three per-leg terms of z_dom (s. 7.3), shape (6, 3): (min(p_p, p_n) - p_floor)/p_atm,
    (d - d_lo)/stroke, (d_hi - d)/stroke.  ``pressures``: see _chamber_pressures."""
    X = _legs(x)
    L = legs.stroke(params)
    p_floor, d_lo, d_hi = domain_limits(params)
    pp, pn = _chamber_pressures(params, X, pressures)
    d = X[:, 3]
    return np.stack([(np.minimum(pp, pn) - p_floor) / params["p_atm"],
                     (d - d_lo) / L, (d_hi - d) / L], axis=1)


def domain_indicator(params, x, pressures=None):
    """z_dom (s. 7.3): the distance to the end of the model's domain; > 0 inside."""
    return float(np.min(domain_terms(params, x, pressures)))


def domain_reason(params, x, t=None, pressures=None):
    """The message of s. 11 for the term of z_dom that is smallest at x: the leg, the quantity,
    its value, and what the user can change.  ``pressures``: see _chamber_pressures (the
    two-chamber model's chambers empty under a load, not under a fixed mean, s. 8.5)."""
    X = _legs(x)
    z = domain_terms(params, x, pressures)
    i, k = np.unravel_index(int(np.argmin(z)), z.shape)
    p_floor, d_lo, d_hi = domain_limits(params)
    at = "" if t is None else f"t = {t:.9g} s: "
    if k == 0:
        pp, pn = _chamber_pressures(params, X, pressures)
        pp, pn = pp[i], pn[i]
        name, val = ("p_p", pp) if pp <= pn else ("p_n", pn)
        why = ("the load on the leg is beyond what its chambers can carry with a fixed mean "
               "pressure (docs/model.md 8.4); reduce the load, or raise p_m, p_s or A_pn"
               if pressures is None else
               "the chamber emptied: the load on the leg is beyond what its chambers can carry, "
               "or valveModel 1's ideal flow source drained it (docs/model.md 8.5); reduce the "
               "load or the valve command, or raise p_m, p_s or A_pn")
        return (f"{at}leg {i + 1}: chamber pressure {name} = {val:.6g} Pa reached p_floor = "
                f"{p_floor:.6g} Pa (1 % of p_atm; p_d = {X[i, 0]:.6g} Pa): {why}")
    edge = "lower" if k == 1 else "upper"
    return (f"{at}leg {i + 1}: leg length d = {X[i, 3]:.6g} m reached the {edge} edge of its range "
            f"[d_lo, d_hi] = [{d_lo:.6g}, {d_hi:.6g}] m (docs/model.md 11): reduce the load or "
            "the commanded motion, or change d_min, d_max")


def joint_indicators(params, x, modes, pose_guess=None):
    """The 12 joint indicators of s. 7.3 (index 19 + 2 (i-1) + 0 base joint, + 1 platform joint,
    here 2 (i-1) + 0/1): c_J - cos(theta_J_max) out of contact, cos(theta_J_max) - c_J in
    contact; all 1 for jointModel = 1 (no forward kinematics then)."""
    g = np.ones(2 * N_LEGS)
    if joint_model(params) != STOPS:
        return g
    try:
        js = joint_state(params, x, pose_guess, rates=False)
    except FKError:                    # no pose (see the module docstring): no joint event
        return g
    cmA, cmB = joint_limits_cos(params)
    g[0::2] = np.where(modes.joint_A, cmA - js["c_A"], js["c_A"] - cmA)
    g[1::2] = np.where(modes.joint_B, cmB - js["c_B"], js["c_B"] - cmB)
    return g


def event_indicators(params, x, u=None, F_ext=None, M_ext=None, modes=None, pressures=None,
                     pose_guess=None):
    """The 31 event indicators of s. 7.3: index 3 (i-1) + k (k = 0 friction, 1 lower stop,
    2 upper stop), then z_dom at index 18, then the joints at 19 + 2 (i-1) + 0 (base joint A of
    leg i) and + 1 (platform joint B).  Each is positive while the current mode holds (z_dom:
    inside the domain).  (u, F_ext, M_ext are accepted for the FMI-like signature; the
    indicators depend on the states only.)  ``pressures``: the chamber pressures of z_dom, see
    _chamber_pressures.  ``pose_guess``: the warm start of the joint indicators' forward
    kinematics (jointModel 2 only; see joint_indicators).  Indices 0..18 are those of the
    earlier 19 indicators bit for bit."""
    if modes is None:
        raise ValueError("event_indicators needs the discrete state (modes)")
    fm = _check_modes(params, modes)
    X = _legs(x)
    x_pos, v = X[:, 1], X[:, 2]
    L = legs.stroke(params)
    g = np.empty((N_LEGS, 3))
    if fm == 1:
        g[:, 0] = 1.0
    else:
        F_app = applied_forces(params, x, modes)
        g[:, 0] = np.where(modes.mode == STUCK, params["F_s0"] - np.abs(F_app), modes.mode * v)
    g[:, 1] = np.where(modes.lower, -x_pos, x_pos)
    g[:, 2] = np.where(modes.upper, x_pos - L, L - x_pos)
    return np.r_[g.reshape(-1), domain_indicator(params, x, pressures),
                 joint_indicators(params, x, modes, pose_guess)]


def _handle_event(params, x, modes, pose_guess=None):
    """s. 7.4.  Returns (x_new, modes_new, changed_states, transitions); transitions is the
    list of (leg (1-based), kind) in the order they happened.  Step 3 (jointModel 2) uses the
    pose (forward kinematics warm-started from ``pose_guess``) and twist of x; the iteration
    changes no d, d_dot, so they are computed once."""
    fm = _check_modes(params, modes)
    jm = joint_model(params)
    if jm == STOPS:
        try:
            js = joint_state(params, x, pose_guess)
            cmA, cmB = joint_limits_cos(params)
        except (FKError, np.linalg.LinAlgError):  # no pose or twist (module docstring): keep
            jm = None                             # the joint flags
    x = np.array(x, dtype=float)
    X = _legs(x)                       # a view: writes go to x
    m = modes.copy()
    L = legs.stroke(params)
    Fs0 = params["F_s0"]
    transitions = []
    reset = False                      # "x_pos_dot was set" (s. 7.4 step 4)
    for _sweep in range(MAX_SWEEPS):
        changed = False
        for i in range(N_LEGS):
            xp, v = X[i, 1], X[i, 2]
            # 1. contact flags
            if not m.lower[i] and _lower_on(xp, v):
                m.lower[i] = True
                transitions.append((i + 1, "contact_lower_on"))
                changed = True
            elif m.lower[i] and _lower_off(xp, v):
                m.lower[i] = False
                transitions.append((i + 1, "contact_lower_off"))
                changed = True
            if not m.upper[i] and _upper_on(xp, v, L):
                m.upper[i] = True
                transitions.append((i + 1, "contact_upper_on"))
                changed = True
            elif m.upper[i] and _upper_off(xp, v, L):
                m.upper[i] = False
                transitions.append((i + 1, "contact_upper_off"))
                changed = True
            # 2. friction (frictionModel 2)
            if fm == 2:
                F_app = float(legs.applied_force(params, X[i, 0], xp, X[i, 3], X[i, 4],
                                                 m.lower[i], m.upper[i]))
                if m.mode[i] == STUCK:
                    if abs(F_app) >= Fs0:                                   # breakaway
                        m.mode[i] = SLIP_POS if F_app > 0.0 else SLIP_NEG
                        transitions.append((i + 1, "breakaway"))
                        changed = True
                else:
                    direction = int(m.mode[i])
                    if direction * v <= 0.0:                               # velocity reached zero
                        reset = True
                        if v != 0.0:
                            X[i, 2] = 0.0
                            changed = True
                        new = int(_decide(params, F_app))
                        if new != direction:
                            m.mode[i] = new
                            transitions.append((i + 1, "stick" if new == STUCK else "reversal"))
                            changed = True
            # 3. joints (jointModel 2): from the pose and twist at the event, which the
            # iteration does not change; no state, no applied force depends on a joint flag
            if jm == STOPS:
                for flags, c, c_dot, c_max, name in (
                        (m.joint_A, js["c_A"][i], js["c_A_dot"][i], cmA, "joint_A"),
                        (m.joint_B, js["c_B"][i], js["c_B_dot"][i], cmB, "joint_B")):
                    if not flags[i] and _joint_on(c, c_dot, c_max):
                        flags[i] = True
                        transitions.append((i + 1, name + "_on"))
                        changed = True
                    elif flags[i] and _joint_off(c, c_dot, c_max):
                        flags[i] = False
                        transitions.append((i + 1, name + "_off"))
                        changed = True
        if not changed:
            break
    return x, m, reset, transitions


def handle_event(params, x, u=None, F_ext=None, M_ext=None, modes=None, pose_guess=None):
    """Event iteration of s. 7.4 (fmi2NewDiscreteStates): sweeps over the legs until nothing
    changes (at most 10).  Returns (x_new, modes_new, changed_states).  ``pose_guess``: the warm
    start of step 3's forward kinematics (jointModel 2).

    ``changed_states`` is s. 7.4 step 4 read literally: True whenever the rule
    "slip and dir x_pos_dot <= 0 -> x_pos_dot := 0" fired, even when x_pos_dot already was
    exactly 0 (so it is True after every breakaway, whose second sweep sees the new slip mode at
    zero velocity).  ``not np.array_equal(x_new, x)`` tells whether a value actually changed."""
    if modes is None:
        raise ValueError("handle_event needs the discrete state (modes)")
    x_new, m, reset, _ = _handle_event(params, x, modes, pose_guess)
    return x_new, m, reset
