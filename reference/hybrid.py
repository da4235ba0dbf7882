"""Discrete state of the hybrid model: stick-slip friction modes and end-stop contact flags,
their event indicators (with the domain indicator z_dom, s. 7.3 and 11) and the event
iteration (docs/model.md sections 6 and 7).

The discrete state is a ``Modes`` object (one entry per leg):

* ``mode``: ``STUCK`` (0), ``SLIP_POS`` (+1, slip+), ``SLIP_NEG`` (-1, slip-) for
  ``frictionModel = 2``; for ``frictionModel = 1`` (smooth friction, no friction modes) every
  entry is ``SMOOTH`` (2).  For slip modes the value is the direction ``dir``.
* ``lower``, ``upper``: the contact flags of s. 7.2.

Everything here depends only on the per-leg states (p_d, x_pos, x_pos_dot, d, d_dot), never on
forward kinematics, so indicators are cheap.
"""
from dataclasses import dataclass

import numpy as np

from . import legs
from .params import N_LEGS, N_STATES

STUCK, SLIP_POS, SLIP_NEG, SMOOTH = 0, 1, -1, 2
N_INDICATORS = 3 * N_LEGS + 1               # s. 7.3: three per leg, then z_dom
I_DOM = 3 * N_LEGS                           # index of z_dom (0-based)
EVENT_KINDS = ("stick", "breakaway", "reversal", "contact_lower_on", "contact_lower_off",
               "contact_upper_on", "contact_upper_off")
MAX_SWEEPS = 10                              # s. 7.4: "at most 10 sweeps"


def friction_model(params):
    fm = int(params.get("frictionModel", 2))
    if fm not in (1, 2):
        raise ValueError(f"frictionModel must be 1 (smooth) or 2 (stick-slip), got {fm}")
    return fm


@dataclass
class Modes:
    """Discrete state: ``mode`` (int array (6,)), ``lower``, ``upper`` (bool arrays (6,))."""
    mode: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        self.mode = np.array(self.mode, dtype=int).reshape(N_LEGS)
        self.lower = np.array(self.lower, dtype=bool).reshape(N_LEGS)
        self.upper = np.array(self.upper, dtype=bool).reshape(N_LEGS)
        if not np.all(np.isin(self.mode, (STUCK, SLIP_POS, SLIP_NEG, SMOOTH))):
            raise ValueError(f"invalid friction mode(s) {self.mode}")

    def copy(self):
        return Modes(self.mode.copy(), self.lower.copy(), self.upper.copy())

    def __eq__(self, other):
        return (isinstance(other, Modes) and np.array_equal(self.mode, other.mode)
                and np.array_equal(self.lower, other.lower)
                and np.array_equal(self.upper, other.upper))

    @property
    def stuck(self):
        return self.mode == STUCK

    def __repr__(self):
        name = {STUCK: "stuck", SLIP_POS: "slip+", SLIP_NEG: "slip-", SMOOTH: "smooth"}
        return ("Modes(mode=[" + ", ".join(name[int(m)] for m in self.mode) + "], lower="
                + str(self.lower.astype(int).tolist()) + ", upper="
                + str(self.upper.astype(int).tolist()) + ")")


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


def initial_modes(params, x0):
    """Discrete state at the initial state x0 (s. 7.4, last paragraph).

    Contact flags as step 1 of s. 7.4 sets them (none inside the stroke).  frictionModel 2: a
    piston at rest (x_pos_dot = 0) gets decide(F_app) -- at the equilibrium of initial_state
    F_app = 0 to rounding, so every piston starts stuck; a moving piston (a user-supplied x0)
    slips in the direction of its velocity.  frictionModel 1: every mode is SMOOTH."""
    X = _legs(x0)
    lower, upper = contact_flags_from_position(params, x0)
    if friction_model(params) == 1:
        return Modes(np.full(N_LEGS, SMOOTH), lower, upper)
    p_d, x_pos, v, d, d_dot = X.T
    F_app = legs.applied_force(params, p_d, x_pos, d, d_dot, lower, upper)
    mode = np.where(v == 0.0, _decide(params, F_app), np.where(v > 0.0, SLIP_POS, SLIP_NEG))
    return Modes(mode, lower, upper)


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


def event_indicators(params, x, u=None, F_ext=None, M_ext=None, modes=None, pressures=None):
    """The 19 event indicators of s. 7.3: index 3 (i-1) + k (k = 0 friction, 1 lower stop,
    2 upper stop), then z_dom at index 18.  Each is positive while the current mode holds (z_dom:
    inside the domain).  (u, F_ext, M_ext are accepted for the FMI-like signature; the
    indicators depend on the per-leg states only.)  ``pressures``: the chamber pressures of
    z_dom, see _chamber_pressures."""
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
    return np.r_[g.reshape(-1), domain_indicator(params, x, pressures)]


def _handle_event(params, x, modes):
    """s. 7.4.  Returns (x_new, modes_new, changed_states, transitions); transitions is the
    list of (leg (1-based), kind) in the order they happened."""
    fm = _check_modes(params, modes)
    x = np.array(x, dtype=float)
    X = _legs(x)                       # a view: writes go to x
    m = modes.copy()
    L = legs.stroke(params)
    Fs0 = params["F_s0"]
    transitions = []
    reset = False                      # "x_pos_dot was set" (s. 7.4 step 3)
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
            if fm != 2:
                continue
            # 2. friction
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
        if not changed:
            break
    return x, m, reset, transitions


def handle_event(params, x, u=None, F_ext=None, M_ext=None, modes=None):
    """Event iteration of s. 7.4 (fmi2NewDiscreteStates): sweeps over the legs until nothing
    changes (at most 10).  Returns (x_new, modes_new, changed_states).

    ``changed_states`` is s. 7.4 step 3 read literally: True whenever the rule
    "slip and dir x_pos_dot <= 0 -> x_pos_dot := 0" fired, even when x_pos_dot already was
    exactly 0 (so it is True after every breakaway, whose second sweep sees the new slip mode at
    zero velocity).  ``not np.array_equal(x_new, x)`` tells whether a value actually changed."""
    if modes is None:
        raise ValueError("handle_event needs the discrete state (modes)")
    x_new, m, reset, _ = _handle_event(params, x, modes)
    return x_new, m, reset
