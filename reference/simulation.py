"""Time integration of the hybrid reference model (docs/model.md ss. 6-7, 9).

Within each input interval [t_k, t_k+1) the continuous states are integrated with one of
scipy's implicit ODE solvers (Radau by default, BDF) -- the very solver objects that
``scipy.integrate.solve_ivp`` drives -- while the discrete state (``reference.Modes``: stick-slip
modes, end-stop and joint-stop contact flags) is held.  The 31 event indicators of s. 7.3 are
monitored as terminal events with direction -1 (each is positive while its mode holds); at a
crossing the event is located on the step's dense output, the event iteration of s. 7.4
(``handle_event``) is applied and the integration restarts from the event point with the new
modes.  The 19th (index 18), the domain indicator z_dom, is not a mode change: at its root the
simulation ends (s. 11) and returns what it has, with the reason.  The joint indicators (19..30,
jointModel 2) need the pose: it is solved once per leg-length vector and memoised (see
``simulate``), never fed into the right-hand side's warm start.

Why our own loop over the solver object rather than ``solve_ivp(events=...)``: solve_ivp returns
the brentq root, which may lie a few ulps on *either* side of the sign change, and gives no
reliable access to the interpolant of the step in which the root lies (it drops it when the root
coincides with the previous step's end).  The loop below is solve_ivp's stepping and event
detection (same solver, same brentq with xtol = rtol = 4 eps), plus:

* **Event point past the root.**  After brentq, the event time is moved right (4 eps |t|,
  doubling, at most to the step end, where the indicator is known to be negative) to the first
  point where the crossing indicator is *strictly negative*.  There the transition rule of s. 7.4
  is guaranteed to fire (each rule is the exact complement of its indicator being >= 0), so
  every located event changes the discrete state or x_pos_dot: no "event that does nothing",
  hence no loop at a fixed time.
* **Restart scheme: exact zeros count as "mode holds".**  The monitored function is
  ``G = g if g != 0 else +1``; a crossing is ``G_old > 0`` and ``G_new < 0``.  After
  ``handle_event`` every indicator is >= 0 by construction (e.g. stuck: |F_app| < F_s0 > 0; a
  fresh slip has dir x_pos_dot = 0 exactly; a contact flag set at x_pos = 0 exactly has
  indicator 0), so at the restart point G > 0 and the root that was just handled can never be
  re-detected.  A fresh slip's indicator dir x_pos_dot starts at 0 and grows (the acceleration
  (|F_app| - F_c0)/M_p > 0 points in dir), so it is monitored from the first step on -- unlike a
  "dead time" after a restart, nothing is switched off, and unlike arming an indicator only once
  it has been seen positive, an indicator that stays exactly 0 (a piston stuck at exactly
  x_pos = 0) and later goes negative is still caught.
* No indicator is ever evaluated between an event and its handling with the old modes.

Stuck pistons: der(x_pos) = der(x_pos_dot) = 0 exactly and the Newton matrix has zero rows and
columns for them (model.ode_jacobian), so their states stay bit-identical while stuck.

Run time: with Radau the three collocation points of each Newton iteration are evaluated as one
batch (ModelFunctions.rhs_batch, model._rhs_batch), each row bit for bit what a call of the
right-hand side gives, with forward kinematics warm-started exactly as three calls in turn
would warm-start it (_WarmStart.plan); the results are the same as without the batch.
"""
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import DOP853, LSODA, RK23, RK45
from scipy.optimize import brentq

from . import hybrid, model
from .hybrid import I_DOM
from .kinematics import STOPS, ModelDomainError, _fk, joint_model
from .params import N_STATES, output_names, state_nominals
from .solvers import BDFFloor, RadauFloor

POSE_KEYS = ("pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma")
_SOLVERS = {"Radau": RadauFloor, "BDF": BDFFloor, "LSODA": LSODA, "RK45": RK45, "RK23": RK23, "DOP853": DOP853}
EPS = np.finfo(float).eps
MAX_EVENTS_PER_INTERVAL = 5000         # a guard against an event storm (Zeno), not a model limit


@dataclass(frozen=True)
class ModelFunctions:
    """What ``simulate`` needs of a model, for its state layout: the number of states, where
    the leg lengths d are in x (the warm start of forward kinematics), the states' nominals
    (the default atol) and the model's functions, with the signatures of the default model's
    (reference.model, reference.hybrid).  DEFAULT_MODEL is the 30-state model of
    docs/model.md s. 9; reference.two_chamber.MODEL the 36-state model of s. 8.5."""
    n_states: int
    d_index: slice
    nominals: Callable
    initial_state: Callable
    rhs: Callable                 # (params, x, u, F_ext, M_ext, pose_guess, modes) -> (dx, q, J_q)
    # (params, X[k, n], u, F_ext, M_ext, warm, modes) -> (dx[k, n], domain error or None): rhs
    # at k states, as k calls with pose_guess = warm.guess(x) then warm.remember(x, q, J_q)
    # would give it (Radau's three collocation points per Newton iteration); None: k calls
    ode_jacobian: Callable        # (params, x, u, F_ext, M_ext, pose_guess=, modes=) -> (Jac, q, J_q)
    outputs: Callable
    event_indicators: Callable    # (params, x, modes=, pose_guess=) -> (31,)
    handle_event: Callable        # (params, x, modes, pose_guess=) -> (x, modes, reset, transitions)
    initial_modes: Callable
    domain_reason: Callable
    rhs_batch: Callable = None


DEFAULT_MODEL = ModelFunctions(
    n_states=N_STATES, d_index=slice(3, None, 5), nominals=state_nominals,
    initial_state=model.initial_state, rhs=model._rhs, ode_jacobian=model.ode_jacobian,
    outputs=model.outputs, event_indicators=hybrid.event_indicators,
    handle_event=hybrid._handle_event, initial_modes=hybrid.initial_modes,
    domain_reason=hybrid.domain_reason, rhs_batch=model._rhs_batch)


class _WarmStart:
    """The warm start of forward kinematics in simulate: the last ``n`` (d, pose, J_q) of the
    right-hand side's evaluations.  guess(x): for the leg lengths d of x, the first-order
    extrapolation pose_k + J_q,k^-1 (d - d_k) from the nearest remembered d_k (max norm, the
    first of equals), or pose_k itself when J_q,k is not known or the extrapolation is not
    finite, or None while nothing is remembered; remember(x, pose, J_q) overwrites the oldest.

    plan(X): the guesses for the rows of X[k] as k alternating guess / remember calls would give
    them, for as many leading rows as do not depend on a pose remembered for a row before them
    (whose own d_j is then nearest): the rows' guesses are those of the entries they would find,
    which the rows before them do not overwrite, so they are final before those rows' poses are
    known.  In Radau's later Newton iterations each stage point's nearest entry is its own
    previous iterate, so all three are planned at once."""

    def __init__(self, i_d, n=8):
        self.i_d, self.n = i_d, n
        self.d = np.full((n, 6), np.inf)
        self.q = [None] * n
        self.J = [None] * n
        self.slot = 0

    def _from(self, k, d):
        qk, Jk = self.q[k], self.J[k]
        if qk is None:
            return None
        if Jk is None:
            return qk
        g = qk + np.linalg.solve(Jk, d - self.d[k])
        return g if np.isfinite(g).all() else qk

    def guess(self, xx):
        d = xx[self.i_d]
        return self._from(int(np.abs(self.d - d).max(axis=1).argmin()), d)

    def remember(self, xx, q, Jq):
        k = self.slot
        self.d[k] = xx[self.i_d]
        self.q[k], self.J[k] = q, Jq
        self.slot = (k + 1) % self.n

    def plan(self, X):
        Dm = X[:, self.i_d]
        dist = np.abs(self.d[None] - Dm[:, None]).max(axis=2)          # (rows, entries)
        nearest = [int(dist[0].argmin())]
        if len(X) > 1:
            pair = np.abs(Dm[:, None] - Dm[None]).max(axis=2)          # |d_j - d_i|, (rows, rows)
            for i in range(1, min(len(X), self.n)):
                mine = [(self.slot + j) % self.n for j in range(i)]   # rows 0..i-1's entries
                di = dist[i]
                di[mine] = pair[i, :i]
                k = int(di.argmin())
                if k in mine:
                    break
                nearest.append(k)
        if len(nearest) == 1:
            return [self._from(nearest[0], Dm[0])]
        out = [None] * len(nearest)             # the solves of _from as one stack
        ext = [i for i, k in enumerate(nearest) if self.q[k] is not None and self.J[k] is not None]
        for i, k in enumerate(nearest):
            if self.q[k] is not None and self.J[k] is None:
                out[i] = self.q[k]
        if ext:
            ks = [nearest[i] for i in ext]
            G = np.array([self.q[k] for k in ks]) + np.linalg.solve(
                np.array([self.J[k] for k in ks]), (Dm[ext] - self.d[ks])[:, :, None])[:, :, 0]
            fin = np.isfinite(G).all(axis=1)
            for j, i in enumerate(ext):
                out[i] = G[j] if fin[j] else self.q[nearest[i]]
        return out


def _G(g):
    """Monitored indicator values: exact zeros count as 'the mode still holds' (see above)."""
    return np.where(g == 0.0, 1.0, g)


def simulate(params, t_grid, inputs, rtol=1e-9, atol=None, method="Radau", x0=None, jac="approx",
             modes0=None, model=None):
    """Simulate the hybrid model on ``t_grid``; ``inputs`` has shape (len(t_grid), 12):
    u1..u6, F_ext1..3, M_ext1..3.  Row k is held constant on [t_k, t_{k+1}) (as fmpy's Model
    Exchange simulate holds inputs).

    atol defaults to rtol * nominal of each state (modelDescription: p_d 1e5 Pa, x_pos 0.1 m,
    x_pos_dot 0.1 m/s, d 0.7 m, d_dot 0.1 m/s).  x0 defaults to initial_state with the first
    row's F_ext/M_ext, ``modes0`` to initial_modes(params, x0).  ``jac``: 'approx' (default)
    gives the implicit method the approximate analytic Jacobian of model.ode_jacobian, 'fd'
    lets the solver difference the derivatives.  frictionModel (params) selects smooth (1) or
    stick-slip (2) friction; end-stop contacts are events in both, and so are the joint stops'
    contacts with jointModel 2 (kinds joint_A_on/off, joint_B_on/off; s. 6.1, 7.4 step 3).
    ``modes0`` (optional) is a reference.Modes, e.g. with joint flags for a user x0.

    ``model`` (a ModelFunctions, default DEFAULT_MODEL, the 30-state model) selects the model
    and its state layout (reference.two_chamber.simulate passes its own).

    Returns {'t': t_grid, 'x': (N, n_states), <every output name>: (N,) (including 'leg[i].stuck',
    0/1), 'events': [(t, leg (1-based), kind), ...] in time order, 'n_events': len(events),
    'terminated': bool, 't_stop': float, 'reason': str or None}, kind in hybrid.EVENT_KINDS.
    The state and outputs at t_k are those after any event at t_k that the interval starting
    there handles first; the valve flows at t_k (k > 0) are those of the input held on
    [t_k-1, t_k) (as simulate_held reads them before it sets the next input).

    Domain end (docs/model.md s. 11): where the domain indicator z_dom (index 18) reaches 0 the
    simulation stops there: 'terminated' is True, 't_stop' the root, 'reason' the message (leg,
    quantity, value, what to change), and 't', 'x' and the outputs hold the grid points before
    t_stop plus a last row at t_stop.  Likewise when the solver fails because the model cannot
    be evaluated (a ModelDomainError at every step size down to the solver's minimum): t_stop is
    the last successful time.  Otherwise 'terminated' is False, 't_stop' = t_grid[-1]."""
    t_grid = np.asarray(t_grid, dtype=float)
    n = len(t_grid)
    if inputs is None:
        inputs = np.zeros((n, 12))
    inputs = np.asarray(inputs, dtype=float)
    if inputs.ndim == 1:
        inputs = np.broadcast_to(inputs, (n, 12))
    if inputs.shape != (n, 12):
        raise ValueError(f"inputs must have shape ({n}, 12), got {inputs.shape}")
    if np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid must be strictly increasing")
    if method not in _SOLVERS:
        raise ValueError(f"method must be one of {sorted(_SOLVERS)}")
    if jac not in ("approx", "fd"):
        raise ValueError("jac must be 'approx' or 'fd'")
    Solver = _SOLVERS[method]
    mf = DEFAULT_MODEL if model is None else model
    n_states, i_d = mf.n_states, mf.d_index
    _rhs, ode_jacobian, outputs = mf.rhs, mf.ode_jacobian, mf.outputs
    event_indicators, _handle_event = mf.event_indicators, mf.handle_event
    if atol is None:
        atol = rtol * np.asarray(mf.nominals())
    if x0 is None:
        x0 = mf.initial_state(params, inputs[0, 6:9], inputs[0, 9:12])
    x = np.array(x0, dtype=float)
    if x.shape != (n_states,):
        raise ValueError(f"x0 must have shape ({n_states},)")

    names = output_names()
    X = np.empty((n + 1, n_states))          # one spare row for a domain end between grid points
    T = np.empty(n + 1)
    Y = None
    events = []
    # warm start of forward kinematics: the last few (d, pose, J_q); for new leg lengths d the
    # guess is the first-order extrapolation pose + J_q^-1 (d - d_k) from the nearest cached d_k
    # (Radau revisits each stage point once per Newton iteration).  fk() accepts a guess only if
    # its leg-length residual is <= 1e-12 m; otherwise scipy.optimize solves from it.
    warm = _WarmStart(i_d)
    guess, remember = warm.guess, warm.remember

    # the pose of the joint indicators and of the event iteration's step 3 (jointModel 2): one
    # forward-kinematics solution per leg-length vector, memoised, so that the indicator that
    # located an event, the event iteration there and the restart's indicators see the same pose
    # bit for bit (after step 3 every joint indicator is then >= 0, as the restart scheme needs).
    # It is solved from the warm start but never stored in it: the right-hand side's warm starts,
    # and with them every result of a run without contact, are those without the joint
    # indicators.  jointModel 1: no forward kinematics at all.
    joints = joint_model(params) == STOPS
    pose_memo = {}

    def pose_of(xx):
        if not joints:
            return None
        d = np.array(xx[i_d], dtype=float)
        key = d.tobytes()
        q = pose_memo.get(key)
        if q is None:
            g = guess(xx)                 # None before the first evaluation: start from pose0
            q = _fk(params, d, hybrid._pose0(params) if g is None else g, check_singular=False)[0]
            if len(pose_memo) >= 256:
                pose_memo.clear()
            pose_memo[key] = q
        return q

    def indicators(xx, mm):
        return event_indicators(params, xx, modes=mm, pose_guess=pose_of(xx))

    def record(k, tk, xk, mk, uk):
        nonlocal Y
        X[k] = xk
        T[k] = tk
        out = outputs(params, xk, mk, pose_guess=guess(xk), u=uk)
        if Y is None:
            Y = {name: np.empty(n + 1) for name in out}
        q = np.array([out[kk] for kk in POSE_KEYS])
        remember(xk, q, None)
        for name, val in out.items():
            Y[name][k] = val

    def apply_event(t, xx, mm):
        """handle_event at (t, xx) with modes mm; log the transitions."""
        x_new, m_new, _, tr = _handle_event(params, xx, mm, pose_guess=pose_of(xx))
        events.extend((float(t), leg, kind) for leg, kind in tr)
        return x_new, m_new, len(tr) > 0 or not np.array_equal(x_new, xx)

    modes = mf.initial_modes(params, x, pose_guess=pose_of(x)) if modes0 is None else modes0.copy()
    hybrid._check_modes(params, modes)
    if indicators(x, modes)[I_DOM] < 0.0:
        raise ValueError("initial state outside the model's domain: " + mf.domain_reason(params, x))
    # s. 7.4 at t = 0: after initial_modes this is a no-op (nothing is logged)
    x, modes, _ = apply_event(t_grid[0], x, modes)
    record(0, t_grid[0], x, modes, inputs[0, :6])
    n_rec, reason, t_stop = n, None, float(t_grid[-1])
    for k in range(n - 1):
        u = inputs[k, :6].copy()
        Fe = inputs[k, 6:9].copy()
        Me = inputs[k, 9:12].copy()
        t, t_end = float(t_grid[k]), float(t_grid[k + 1])
        # indicators at the start of the interval: inputs do not enter them, so after the
        # previous interval they normally all hold; a negative one is handled here
        g = indicators(x, modes)
        g[I_DOM] = 1.0
        if np.any(g < 0.0):
            x, modes, _ = apply_event(t, x, modes)
        n_ev = 0
        if k == 0:
            h_next = rate_next = None
        while t < t_end:
            m_seg = modes.copy()

            def f(tt, xx, m_seg=m_seg):
                try:
                    dx, q, Jq = _rhs(params, xx, u, Fe, Me, guess(xx), m_seg)
                except ModelDomainError as e:
                    # outside the domain (s. 11) at a trial point: a NaN makes the implicit
                    # solver's Newton iteration fail, so it retries with a smaller step (as a
                    # recoverable error makes CVODE do); remembered for a final failure
                    last_domain_error[0] = str(e)
                    return np.full(n_states, np.nan)
                remember(xx, q, Jq)
                return dx

            def fjac(tt, xx, m_seg=m_seg):
                Jac, q, Jq = ode_jacobian(params, xx, u, Fe, Me, pose_guess=guess(xx), modes=m_seg)
                remember(xx, q, Jq)
                return Jac

            def f_batch(tt, Y, m_seg=m_seg):
                dx, err = mf.rhs_batch(params, Y, u, Fe, Me, warm, m_seg)
                if err is not None:                   # as f: remembered for a final failure
                    last_domain_error[0] = err
                return dx

            kw = {"jac": fjac} if (jac == "approx" and method in ("Radau", "BDF", "LSODA")) else {}
            if method == "Radau" and mf.rhs_batch is not None:
                kw["fun_batch"] = f_batch
            if h_next is not None:
                kw["first_step"] = min(h_next, t_end - t)
                if method in ("Radau", "BDF"):
                    kw["newton_rate"] = rate_next
            solver = Solver(f, t, x, t_end, rtol=rtol, atol=atol, **kw)
            last_domain_error = [None]
            hit = _integrate_segment(params, solver, m_seg, last_domain_error, mf, indicators)
            if hit is not None and hit[0] == "domain":           # s. 11: stop with the reason
                _, t_stop, x_stop, reason = hit
                break
            if hit is None:                                      # reached t_end
                x, t = solver.y.copy(), t_end
                # the next interval starts with the step size the solver would take next: an
                # input step is only a jump of p_d_dot (p_d stays continuous), and the error
                # control rejects the step if it is too long.  After an event the solver picks
                # its first step afresh (select_initial_step): the modes have just changed.
                h_next = getattr(solver, "h_abs", None)
                rate_next = getattr(solver, "newton_memory", {}).get("rate")
                break
            h_next = None
            _, t_ev, x_ev = hit
            x, modes, changed = apply_event(t_ev, x_ev, m_seg)
            if not changed:      # cannot happen: the event point is past the root (see above)
                raise RuntimeError(f"event at t = {t_ev!r} changed nothing (modes {m_seg})")
            t = t_ev
            n_ev += 1
            if n_ev > MAX_EVENTS_PER_INTERVAL:
                raise RuntimeError(f"more than {MAX_EVENTS_PER_INTERVAL} events in "
                                   f"[{t_grid[k]}, {t_end}] (event storm); last: {events[-5:]}")
        if reason is not None:
            if t_stop > T[k]:
                record(k + 1, t_stop, x_stop, modes, u)
                n_rec = k + 2
            else:                                # stopped at the start of the interval
                n_rec = k + 1
            break
        record(k + 1, t_grid[k + 1], x, modes, u)

    res = {"t": T[:n_rec].copy(), "x": X[:n_rec].copy()}
    res.update({name: Y[name][:n_rec].copy() for name in names})
    res.update({name: v[:n_rec].copy() for name, v in Y.items() if name not in res})
    res["events"] = events
    res["n_events"] = len(events)
    res["terminated"] = reason is not None
    res["t_stop"] = t_stop
    res["reason"] = reason
    return res


def _integrate_segment(params, solver, modes, last_domain_error=(None,), model=None, indicators=None):
    """Step ``solver`` to its t_bound with the discrete state ``modes`` held.  Returns None at
    t_bound; ("event", t_event, x_event) at the first crossing of a mode indicator, with x_event
    on the far side of the root (the crossing indicator strictly negative); ("domain", t, x,
    reason) at the root of z_dom (index 18, s. 11), or at the last successful time when the
    solver failed on a model that cannot be evaluated (last_domain_error[0] set).  ``model``: a
    ModelFunctions (default DEFAULT_MODEL); ``indicators``: (x, modes) -> the event indicators
    (default: the model's, with forward kinematics from its neutral guess)."""
    mf = DEFAULT_MODEL if model is None else model
    domain_reason = mf.domain_reason
    if indicators is None:
        def indicators(xx, mm):
            return mf.event_indicators(params, xx, modes=mm)
    G_old = _G(indicators(solver.y, modes))
    if np.any(G_old < 0.0):
        raise RuntimeError("segment starts with a violated event indicator")     # see module doc
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            if last_domain_error[0] is not None:
                # no step size cures it (s. 11): stop at the last successful time
                return ("domain", float(solver.t), solver.y.copy(),
                        f"t = {solver.t:.9g} s: the model cannot be evaluated beyond this time "
                        f"({type(solver).__name__}: {msg}): {last_domain_error[0]}")
            raise RuntimeError(f"{type(solver).__name__} failed at t = {solver.t}: {msg}")
        t_old, t_new, y_new = solver.t_old, solver.t, solver.y
        G_new = _G(indicators(y_new, modes))
        crossed = np.nonzero(G_new < 0.0)[0]                 # G_old > 0 always holds here
        if crossed.size == 0:
            G_old = G_new
            continue
        dense = solver.dense_output()

        def G_of(j, tt):
            # at the step ends use the solver's own states (the interpolant reproduces them only
            # to rounding), so that the bracket [t_old, t_new] is a sign change of G_j
            if tt == t_old:
                return G_old[j]
            if tt == t_new:
                return G_new[j]
            return _G(indicators(dense(tt), modes))[j]

        roots = [brentq(lambda tt, j=j: G_of(j, tt), t_old, t_new, xtol=4 * EPS, rtol=4 * EPS)
                 for j in crossed]
        i = int(np.argmin(roots))
        j, tr = int(crossed[i]), float(roots[i])
        if j == I_DOM:
            # the domain ends at the root (s. 11): the state there (z_dom = 0 to brentq's
            # tolerance, still evaluable: min pressure ~ p_floor > 0)
            xr = y_new.copy() if tr == t_new else dense(tr)
            return "domain", tr, xr, domain_reason(params, xr, tr)
        # move to the first point past the root where indicator j is strictly negative
        delta = 4 * EPS * max(1.0, abs(tr))
        tb = tr
        while True:
            if tb >= t_new:
                return "event", t_new, y_new.copy()
            if tb > t_old:
                xb = dense(tb)
                if _G(indicators(xb, modes))[j] < 0.0:
                    return "event", tb, xb
            tb = min(tr + delta, t_new)
            delta *= 2.0
    return None
