"""The joint stops of the independent Python reference (docs/model.md 6.1, 7.3, 7.4 step 3, 10;
issue 28): the stop law and its generalised force in the pose coordinates, the 12 joint
indicators and the event iteration's joint flags, the initial equilibrium held by a stop, energy
conservation and dissipation through contact events (two-chamber plant), and jointModel = 1 /
no contact reproducing the reference's earlier results.

No FMU is needed.  Every tolerance is stated with its reason.  Runtime about 30 s on the 2-core
machine, most of it in the two energy simulations.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import reference as ref                                   # noqa: E402
from reference import dynamics, hybrid, model              # noqa: E402
from reference import two_chamber as tc                   # noqa: E402

EPS = np.finfo(float).eps
POSE = ("x", "y", "z", "alpha", "beta", "gamma")
# a pose with the base joint of leg 6 (0.033 rad) and the platform joints of legs 2, 5, 6
# (0.036, 0.061, 0.129 rad) beyond their 50 deg limits, leg lengths 0.571..0.814 m
Q_BEYOND = np.array([-0.199, 0.1968, 0.5536, 0.2427, 0.1624, 0.0695])
# a reachable pose0 with leg 1's base joint and platform joint 2.0e-4 rad beyond their
# limits and every other joint at least 0.023 rad inside (found by a constrained least-squares
# search, rounded to 1e-6): the stop moments are ~115 N.m, small enough for the rods to carry
Q_EQ = np.array([-0.172331, -0.246109, 0.537106, -0.078816, 0.026669, 0.006724])


def pose0(q):
    return {f"pose0.{n}": float(v) for n, v in zip(POSE, q)}


def flags_beyond(P, q):
    thA, thB = ref.joint_angles(P, q)
    return thA > P["theta_A_max"], thB > P["theta_B_max"]


def state_at(P, q, q_dot=None):
    """Default-layout state at pose q with Euler rates q_dot: d = IK(q), d_dot = J_q q_dot,
    rods unloaded (x_pos = d - d_min), p_d = 0, pistons at rest."""
    d = ref.ik(P, q)[0]
    X = np.zeros((6, 5))
    X[:, 1] = d - P["d_min"]
    X[:, 3] = d
    if q_dot is not None:
        X[:, 4] = ref.jacobian_q(P, q) @ q_dot
    return X.reshape(-1)


def stuck_modes(jA=None, jB=None):
    return ref.Modes(np.zeros(6), np.zeros(6), np.zeros(6), jA, jB)


# ----------------------------------------------------------------------------- the stop law
def test_stop_force_is_minus_the_gradient_of_the_stop_potential():
    """Q_stop at rest (dynamics.joint_stop_force: -sum tau_J d theta_J/dq, complex-step gradients
    through the inverse kinematics) equals -grad V, V = sum 1/2 k_joint e_J^2 over the joints in
    contact, by central differences of V, at a pose beyond a base and three platform limits.

    Step and tolerance: the central difference errs by h^2/6 |V'''| (truncation) plus about
    4 eps |V| / h (rounding of V, ~6.5e3 J here).  |V'''| is estimated from second differences of
    Q with h = 1e-3 (~1e7 J/m^3 here); h = 2e-6 balances the two (optimum (3 eps V / V''')^(1/3)
    ~ 2e-6): ~7e-6 + ~3e-6 N, against |Q| ~ 1.4e5 N.  The tolerance is twice that estimate
    (~2e-5 N, 1.5e-10 of |Q|); a gradient missing one dependence (say that of n_B = R e_z on the
    angles) is off by O(|Q|)."""
    P = ref.load_params()
    fA, fB = flags_beyond(P, Q_BEYOND)
    assert fA.sum() == 1 and fB.sum() == 3                       # the premise: both kinds beyond
    st = ref.joint_stop_force(P, Q_BEYOND, np.zeros(6), fA, fB)
    Q = st["Q"]
    assert np.all(st["tau_A"][fA] > 0) and np.all(st["tau_A"][~fA] == 0) and np.all(st["tau_B"][~fB] == 0)
    assert np.allclose(st["tau_A"][fA], P["k_joint"] * st["e_A"][fA], rtol=1e-15)   # at rest: k e

    def V(q):
        return ref.joint_stop_potential(P, q, fA, fB)

    h3 = 1e-3
    third = max(np.max(np.abs(ref.joint_stop_force(P, Q_BEYOND + h3 * e, np.zeros(6), fA, fB)["Q"]
                              - 2 * Q + ref.joint_stop_force(P, Q_BEYOND - h3 * e, np.zeros(6), fA, fB)["Q"]))
                / h3 ** 2 for e in np.eye(6))
    h = 2e-6
    grad = np.array([(V(Q_BEYOND + h * e) - V(Q_BEYOND - h * e)) / (2 * h) for e in np.eye(6)])
    tol = 2 * (h ** 2 / 6 * third + 4 * EPS * V(Q_BEYOND) / h)
    err = np.max(np.abs(Q + grad))
    print(f"|Q + grad V| = {err:.2e} N (tolerance {tol:.2e}, |Q| = {np.max(np.abs(Q)):.3e})")
    assert err <= tol
    # only joints in contact contribute: the flags select the terms
    st1 = ref.joint_stop_force(P, Q_BEYOND, np.zeros(6), fA, np.zeros(6, bool))
    grad1 = np.array([(ref.joint_stop_potential(P, Q_BEYOND + h * e, fA, np.zeros(6, bool))
                       - ref.joint_stop_potential(P, Q_BEYOND - h * e, fA, np.zeros(6, bool))) / (2 * h)
                      for e in np.eye(6)])
    assert np.max(np.abs(st1["Q"] + grad1)) <= tol
    assert np.max(np.abs(st1["Q"] - Q)) > 1e3                  # the platform joints' share is large


def test_damper_power_is_minus_c_e_dot_squared():
    """With c_joint only (k_joint = 0) the stops' power Q_stop . q_dot is -sum c_joint e_dot^2
    over the joints in contact whose damper pushes (e_dot > 0; the clamp max(0, .) lets no
    damper pull), for random rates at the pose beyond the limits; with both k and c, -sum tau
    e_dot.  Exact to rounding: a sum of 12 products, 1e-12 of the sum of their magnitudes."""
    P = ref.load_params(k_joint=0.0)
    Pk = ref.load_params()
    fA, fB = flags_beyond(P, Q_BEYOND)
    rng = np.random.default_rng(28)
    clamped = active = 0
    for _ in range(20):
        q_dot = rng.normal(size=6) * np.r_[0.05, 0.05, 0.05, 0.3, 0.3, 0.3]
        st = ref.joint_stop_force(P, Q_BEYOND, q_dot, fA, fB)
        e_dot = np.r_[st["e_dot_A"][fA], st["e_dot_B"][fB]]
        tau = np.r_[st["tau_A"][fA], st["tau_B"][fB]]
        want = -P["c_joint"] * np.sum(np.maximum(e_dot, 0.0) ** 2)
        got = st["Q"] @ q_dot
        assert abs(got - want) <= 1e-12 * P["c_joint"] * np.sum(e_dot ** 2) + 1e-300
        assert np.array_equal(tau == 0.0, e_dot <= 0.0)          # the clamp, joint by joint
        clamped += int(np.sum(e_dot < 0))
        active += int(np.sum(e_dot > 0))
        stk = ref.joint_stop_force(Pk, Q_BEYOND, q_dot, fA, fB)
        tk = np.r_[stk["tau_A"][fA], stk["tau_B"][fB]]
        assert abs(stk["Q"] @ q_dot + tk @ e_dot) <= 1e-12 * np.abs(tk) @ np.abs(e_dot)
    assert clamped > 5 and active > 5                            # both branches were exercised


def test_docs_closed_form_wrench_and_rates_agree():
    """docs/model.md 6.1's own form -- the transverse force f_i = (M x s_i)/d_i at B_i and the
    couple -M_B, M_J = tau_J (s x n_J)/|s x n_J| -- mapped to the Euler coordinates like an
    external wrench ([f; T_w^T m]) is the reference's Q_stop; and the rates c_A_dot = n_A.s_dot,
    c_B_dot = n_B.s_dot + s.(omega x n_B), s_dot = (u - (s.u) s)/d, u = v + omega x R b, are the
    reference's (dc/dq).q_dot.  Both are rounding-level identities (1e-12 relative): they check
    section 6.1, which the FMU implements, against the reference's independent derivation."""
    P = ref.load_params()
    fA, fB = flags_beyond(P, Q_BEYOND)
    rng = np.random.default_rng(6)
    q_dot = rng.normal(size=6) * 0.2
    st = ref.joint_stop_force(P, Q_BEYOND, q_dot, fA, fB)
    d, s, Rb = ref.ik(P, Q_BEYOND)
    R = ref.rotation(*Q_BEYOND[3:])
    nA, nB = np.array([0.0, 0.0, 1.0]), R[:, 2]
    W = np.zeros(6)
    for i in range(6):
        MA = st["tau_A"][i] * np.cross(s[i], nA) / np.linalg.norm(np.cross(s[i], nA))
        MB = st["tau_B"][i] * np.cross(s[i], nB) / np.linalg.norm(np.cross(s[i], nB))
        f = np.cross(MA + MB, s[i]) / d[i]
        W += np.r_[f, np.cross(Rb[i], f) - MB]
    Qw = np.r_[W[:3], ref.T_w(Q_BEYOND[3], Q_BEYOND[4]).T @ W[3:]]
    assert np.max(np.abs(Qw - st["Q"])) <= 1e-12 * np.max(np.abs(st["Q"]))
    # rates
    x = state_at(P, Q_BEYOND, q_dot)
    js = ref.joint_state(P, x, pose_guess=Q_BEYOND)
    assert np.array_equal(js["q"], Q_BEYOND)
    t = np.linalg.solve(ref.jacobian(P, Q_BEYOND), x[4::5])
    v, w = t[:3], t[3:]
    cA_dot, cB_dot = np.empty(6), np.empty(6)
    for i in range(6):
        u = v + np.cross(w, Rb[i])
        s_dot = (u - (s[i] @ u) * s[i]) / d[i]
        cA_dot[i] = nA @ s_dot
        cB_dot[i] = nB @ s_dot + s[i] @ np.cross(w, nB)
    scale = np.max(np.abs(np.r_[cA_dot, cB_dot]))
    assert np.max(np.abs(js["c_A_dot"] - cA_dot)) <= 1e-12 * scale
    assert np.max(np.abs(js["c_B_dot"] - cB_dot)) <= 1e-12 * scale
    # e_dot = -c_dot / sin(theta) (6.1)
    assert np.allclose(st["e_dot_B"], -js["c_B_dot"] / np.sqrt(1 - js["c_B"] ** 2), rtol=1e-12, atol=0)


# ----------------------------------------------------------------------------- indicators, events
def _line(s):
    """Poses on the segment from the home pose (s = 0) to Q_EQ (s = 1): leg 1's joints reach
    their limits just before s = 1."""
    home = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0])
    return home + s * (Q_EQ - home)


def _crossing(P, which):
    from scipy.optimize import brentq
    k = 0 if which == "A" else 1
    lim = P["theta_A_max"] if which == "A" else P["theta_B_max"]
    return brentq(lambda s: ref.joint_angles(P, _line(s))[k][0] - lim, 0.5, 1.0, xtol=1e-15)


@pytest.mark.parametrize("which", ["A", "B"])
def test_indicators_and_flags_just_inside_and_outside_a_limit(which):
    """Leg 1's base (A) / platform (B) joint at poses 1e-7 (in s, ~5e-8 in the cosine, far above
    rounding) inside and outside its limit: the indicator 19 + 2 (i-1) + 0/1 has the sign of
    7.3 (out of contact c - cos(theta_max), in contact cos(theta_max) - c, exactly), and the event
    iteration sets the flag outside / clears it inside (step 3), logging joint_<J>_on/off; after
    it no indicator is negative (what the simulation's restart scheme relies on)."""
    P = ref.load_params()
    k, idx = (0, hybrid.I_JOINT) if which == "A" else (1, hybrid.I_JOINT + 1)
    flag = "joint_" + which
    c_max = np.cos(P["theta_A_max"] if which == "A" else P["theta_B_max"])
    s0 = _crossing(P, which)
    for ds, outside in ((-1e-7, False), (1e-7, True)):
        q = _line(s0 + ds)
        c = ref.joint_cosines(P, q)[k][0]
        assert (c < c_max) == outside
        x = state_at(P, q)
        for in_contact in (False, True):
            m = stuck_modes()
            getattr(m, flag)[0] = in_contact
            g = ref.event_indicators(P, x, modes=m, pose_guess=q)
            assert g.shape == (31,) and ref.N_INDICATORS == 31
            assert g[idx] == (c_max - c if in_contact else c - c_max)
            assert (g[idx] > 0) == (in_contact == outside)       # positive while the mode holds
            x1, m1, changed, tr = hybrid._handle_event(P, x, m, pose_guess=q)
            assert getattr(m1, flag)[0] == outside and np.array_equal(x1, x) and changed is False
            if in_contact != outside:
                assert (1, flag + ("_on" if outside else "_off")) in tr
            assert np.all(ref.event_indicators(P, x1, modes=m1, pose_guess=q) >= 0.0)
            # the other 19 indicators are those without joint flags, bit for bit
            assert np.array_equal(g[:19], ref.event_indicators(P, x, modes=stuck_modes(), pose_guess=q)[:19])
    # jointModel 1: indicators 1, no flag ever set
    P1 = ref.load_params(jointModel=1)
    x = state_at(P1, _line(s0 + 1e-7))
    assert np.all(ref.event_indicators(P1, x, modes=stuck_modes())[19:] == 1.0)
    assert ref.handle_event(P1, x, modes=stuck_modes())[1] == stuck_modes()


@pytest.mark.parametrize("which", ["A", "B"])
def test_tie_at_the_limit_is_decided_by_the_rate(which):
    """At c_J = cos(theta_J_max) exactly (theta_J_max tuned by ulps to the pose's cosine) the
    indicator is exactly 0 and the rate decides (7.4 step 3): c_dot < 0 (the angle growing) sets
    the flag, c_dot > 0 clears it, c_dot = 0 (at rest) keeps it either way."""
    P = ref.load_params()
    k = 0 if which == "A" else 1
    name = "theta_A_max" if which == "A" else "theta_B_max"
    flag = "joint_" + which
    q = _line(_crossing(P, which))
    c = ref.joint_cosines(P, q)[k][0]
    th = np.arccos(c)
    for _ in range(200):                     # the nearest angle whose cosine is c exactly
        if np.cos(th) == c:
            break
        th = np.nextafter(th, np.inf if np.cos(th) > c else -np.inf)
    assert np.cos(th) == c
    P = ref.load_params(**{name: th})
    direction = Q_EQ - _line(0.0)            # towards the limit and beyond: the angle grows
    idx = hybrid.I_JOINT + k
    for sign, want_from_clear, want_from_set in ((1.0, True, True), (-1.0, False, False), (0.0, False, True)):
        x = state_at(P, q, sign * 0.01 * direction)
        js = ref.joint_state(P, x, pose_guess=q)
        c_dot = js["c_A_dot" if which == "A" else "c_B_dot"][0]
        assert np.sign(c_dot) == -sign                       # the premise: the rate's sign
        for start, want in ((False, want_from_clear), (True, want_from_set)):
            m = stuck_modes()
            getattr(m, flag)[0] = start
            assert ref.event_indicators(P, x, modes=m, pose_guess=q)[idx] == 0.0
            m1 = ref.handle_event(P, x, modes=m, pose_guess=q)[1]
            assert getattr(m1, flag)[0] == want, (sign, start)


def test_modes_joint_flags_default_false_and_take_part_in_equality():
    m = ref.Modes(np.zeros(6), np.zeros(6), np.zeros(6))
    assert not m.joint_A.any() and not m.joint_B.any() and m.joint_A.dtype == bool
    m2 = m.copy()
    assert m2 == m
    m2.joint_B[3] = True
    assert m2 != m and m.copy() == m and m2.copy() == m2
    assert "joint_B=[0, 0, 0, 1, 0, 0]" in repr(m2) and "joint" not in repr(m)
    assert "joint_A_on" in ref.EVENT_KINDS and "joint_B_off" in ref.EVENT_KINDS


# ----------------------------------------------------------------------------- initial state
@pytest.mark.parametrize("fm", [1, 2])
def test_initial_equilibrium_held_by_the_stops(fm):
    """pose0 = Q_EQ puts leg 1's base and platform joints beyond their limits: they start in
    contact (7.4), the rod forces balance gravity and the stops' wrench at rest (10 step 2), and
    every derivative is zero to rounding at u = 0, for both plants.

    Tolerance: with forward kinematics warm-started at pose0 (which it returns as it is, its
    residual being 0) only rounding is left in M* d_ddot = F + Q_ext* + Q_stop* - G*: about
    k_rod ulp(x_pos) = 2e6 N/m * 5.6e-17 m = 1.1e-10 N per leg, plus k_joint ulp(theta) /
    d ~ 1e-10 N from the stop moments.  Divided by the smallest eigenvalue of M* (computed)
    and with a factor 10 for the six legs and the sums: the bound on d_ddot; the same residual
    force on the piston (the rod force recomputed from the rounded x_pos) over M_p bounds
    x_pos_ddot where the pistons are free (frictionModel 1; stuck ones have exactly 0)."""
    P = ref.load_params(frictionModel=fm, **pose0(Q_EQ))
    fA, fB = flags_beyond(P, Q_EQ)
    assert fA.tolist() == fB.tolist() == [True] + [False] * 5
    x0 = ref.initial_state(P)
    m0 = ref.initial_modes(P, x0)
    assert m0.joint_A.tolist() == m0.joint_B.tolist() == [True] + [False] * 5
    dx = ref.derivatives(P, x0, np.zeros(6), modes=m0, pose_guess=Q_EQ).reshape(6, 5)
    js = ref.joint_space(P, Q_EQ, np.zeros(6))
    lam = np.min(np.linalg.eigvalsh(0.5 * (js["M_star"] + js["M_star"].T)))
    f_res = P["k_rod"] * np.spacing(np.max(x0[1::5])) + P["k_joint"] * EPS / np.min(x0[3::5])
    tol_d, tol_x = 10 * f_res / lam, 10 * f_res / P["M_p"]
    print(f"d_ddot {np.max(np.abs(dx[:, 4])):.2e} (bound {tol_d:.2e}), x_pos_ddot "
          f"{np.max(np.abs(dx[:, 2])):.2e} (bound {tol_x:.2e})")
    assert np.all(dx[:, [0, 1, 3]] == 0.0)
    assert np.max(np.abs(dx[:, 2])) <= tol_x and np.max(np.abs(dx[:, 4])) <= tol_d
    out = ref.outputs(P, x0, m0, pose_guess=Q_EQ)
    assert out["leg[1].M_A"] > 100.0 and out["leg[1].M_B"] > 100.0           # ~115 N.m
    assert all(out[f"leg[{i}].M_A"] == out[f"leg[{i}].M_B"] == 0.0 for i in range(2, 7))
    # the two-chamber plant: the same equilibrium
    x36 = tc.initial_state(P)
    d36 = tc.derivatives(P, x36, np.zeros(6), modes=tc.initial_modes(P, x36), pose_guess=Q_EQ).reshape(6, 6)
    assert np.all(d36[:, [0, 1, 2, 4]] == 0.0)
    assert np.max(np.abs(d36[:, 3])) <= tol_x and np.max(np.abs(d36[:, 5])) <= tol_d
    # the stops' wrench is what holds it: the equilibrium without it (jointModel 1) is not one
    # with the stops, and vice versa (accelerations of ~10 m/s^2, 1e10 times the bound)
    P1 = ref.load_params(frictionModel=fm, jointModel=1, **pose0(Q_EQ))
    x1 = ref.initial_state(P1)
    assert np.max(np.abs(ref.derivatives(P1, x1, np.zeros(6), modes=ref.initial_modes(P1, x1),
                                         pose_guess=Q_EQ)[4::5])) <= tol_d
    assert np.max(np.abs(ref.derivatives(P, x1, np.zeros(6), modes=m0, pose_guess=Q_EQ)[4::5])) > 1.0
    assert np.max(np.abs(ref.derivatives(P1, x0, np.zeros(6), modes=m0, pose_guess=Q_EQ)[4::5])) > 1.0


def test_at_rest_in_contact_stays_at_rest():
    """simulate from the equilibrium of Q_EQ (default plant, u = 0) for 20 ms: no event, the
    states stay within the integration tolerance (1e-9 of the nominals at rtol 1e-9), the
    stop moments are outputs (~115 N.m on leg 1, 0 elsewhere)."""
    P = ref.load_params(**pose0(Q_EQ))
    t = np.linspace(0.0, 0.02, 5)
    r = ref.simulate(P, t, None, rtol=1e-9)
    assert r["n_events"] == 0 and not r["terminated"]
    nom = np.asarray(ref.state_nominals())
    assert np.max(np.abs(r["x"] - r["x"][0]) / nom) < 1e-9
    assert np.all(r["leg[1].M_A"] > 100.0) and np.all(r["leg[1].M_B"] > 100.0)
    assert np.all(r["leg[2].M_A"] == 0.0) and np.all(r["leg[6].M_B"] == 0.0)


def test_newton_jacobian_carries_the_stops_stiffness():
    """model.ode_jacobian in contact adds -M*^-1 (k_joint, c_joint) g g^T to the d_ddot rows
    (g = d theta/d d): against central differences of the derivatives (h = 1e-7 nominal) its
    d_ddot-by-d and -by-d_dot blocks err by under 1 % of their largest entry (the
    approximation drops the curvature and the configuration dependence of M*, C*, G*), where
    without the stop terms the error is most of the block (the stop stiffness dominates)."""
    P = ref.load_params(frictionModel=1, **pose0(Q_EQ))
    x0 = ref.initial_state(P)
    m = ref.initial_modes(P, x0)
    x0[4::5] = 0.01 * np.arange(1, 7)
    J, _, _ = model.ode_jacobian(P, x0, np.zeros(6), modes=m, pose_guess=Q_EQ)
    J0, _, _ = model.ode_jacobian(P, x0, np.zeros(6), modes=stuck_modes(), pose_guess=Q_EQ)
    nom = np.asarray(ref.state_nominals())
    fd = np.empty((30, 30))
    for k in range(30):
        e = np.zeros(30)
        e[k] = 1e-7 * nom[k]
        fd[:, k] = (ref.derivatives(P, x0 + e, np.zeros(6), modes=m, pose_guess=Q_EQ)
                    - ref.derivatives(P, x0 - e, np.zeros(6), modes=m, pose_guess=Q_EQ)) / (2 * e[k])
    for cols in (slice(3, None, 5), slice(4, None, 5)):
        A = fd[4::5, cols]
        scale = np.max(np.abs(A))
        assert np.max(np.abs(J[4::5, cols] - A)) < 0.01 * scale
        assert np.max(np.abs(J0[4::5, cols] - A)) > 0.3 * scale


# ----------------------------------------------------------------------------- energy
CONSERVATIVE = dict(frictionModel=1, b=0.0, F_c0=0.0, F_s0=0.0, c_rod=0.0, c_stop=0.0)


def _released_from_the_stop(c_joint):
    """Parameters, x0 and modes0 of the two-chamber plant at pose0 = Q_EQ, at rest and in
    equilibrium under the external wrench that cancels the stops' wrench (Q_ext = -Q_stop: the
    rods carry only gravity), and the wrench."""
    P = ref.load_params(c_joint=c_joint, **CONSERVATIVE, **pose0(Q_EQ))
    fA, fB = model.initial_joint_contacts(P)
    Qs = ref.joint_stop_force(P, Q_EQ, np.zeros(6), fA, fB)["Q"]
    _, Jw, _ = dynamics._kin_terms(P, Q_EQ)
    F_ext, M_ext = -Qs[:3], np.linalg.solve(Jw[:, 3:].T, -Qs[3:])     # [F; J_w^T M] = -Q_stop
    x0 = tc.initial_state(P, F_ext, M_ext)
    m0 = tc.initial_modes(P, x0)
    dx = tc.derivatives(P, x0, np.zeros(6), F_ext, M_ext, modes=m0, pose_guess=Q_EQ)
    assert np.max(np.abs(dx)) < 1e-9                        # held: an equilibrium (rounding, as above)
    assert m0.joint_A[0] and m0.joint_B[0]
    return P, x0, m0


def _position_modes(P, x, q):
    """The contact flags the run has at x: they switch where the overlap or excess angle
    crosses 0, so between events 'flag set and beyond' is 'beyond' (for the energy only)."""
    X = x.reshape(6, 6)
    L = P["d_max"] - P["d_min"]
    thA, thB = ref.joint_angles(P, q)
    return ref.Modes(np.full(6, ref.SMOOTH), X[:, 2] < 0, X[:, 2] > L, thA > P["theta_A_max"],
                     thB > P["theta_B_max"])


def _energies(P, r):
    E = []
    for k, x in enumerate(r["x"]):
        q = np.array([r[f"pose.{n}"][k] for n in POSE])
        E.append(tc.energy(P, x, _position_modes(P, x, q), pose_guess=q)["total"])
    return np.array(E)


def _energy_bound(P, x, q, rtol, atol):
    """sum_k |dE/dx_k| (atol_k + rtol |x_k|): the change of E that a state error of one
    tolerance unit in every state could make, with dE/dx_k by central differences (h = 1e-6
    nominal; an estimate of a bound, so a few digits suffice)."""
    m = _position_modes(P, x, q)
    nom = np.asarray(tc.state_nominals())
    g = np.empty(len(x))
    for k in range(len(x)):
        e = np.zeros(len(x))
        e[k] = 1e-6 * nom[k]
        g[k] = (tc.energy(P, x + e, m, pose_guess=q)["total"]
                - tc.energy(P, x - e, m, pose_guess=q)["total"]) / (2 * e[k])
    return float(np.sum(np.abs(g) * (atol + rtol * np.abs(x))))


def test_energy_is_conserved_through_joint_contact_events():
    """Two-chamber plant, valves closed (u = 0), no friction (frictionModel 1, b = F_c0 = F_s0 =
    0), c_rod = c_stop = c_joint = 0: released at t = 0 from the wrench that held it against
    the stops, the platform leaves both stops of leg 1, swings back into the platform stop and
    leaves it again (4 contact events in 0.13 s).  The energy of two_chamber.energy (platform,
    gravity, pistons, rods, stops, gas p v/(gamma1 - 1)) is then a first integral.

    Bound: the integrator (Radau, rtol 1e-8, atol = rtol * nominal) keeps each state's global
    error at about one tolerance unit atol_k + rtol |x_k| (docs/reference.md, Accuracy: rtol
    1e-9 vs 1e-11 differ by 1.1e-9 x nominal); E changes by at most sum_k |dE/dx_k| times that
    (evaluated at the start and the end, the larger taken), ~3e-5 J, dominated by the gas
    (rtol * p v / (gamma1 - 1) over 2.3e3 J).  The events add nothing to first order: they
    change no state, and the stop moment k_joint e is 0 where the flags switch.  Measured:
    |E - E0| <= 7e-8 J, 4e-4 of the bound, while 0.023 J (the stops' stored energy) is
    exchanged."""
    rtol = 1e-8
    P, x0, m0 = _released_from_the_stop(0.0)
    t = np.linspace(0.0, 0.13, 131)
    r = tc.simulate(P, t, None, rtol=rtol, x0=x0, modes0=m0)
    kinds = [(leg, kind) for _, leg, kind in r["events"]]
    assert kinds == [(1, "joint_B_off"), (1, "joint_A_off"), (1, "joint_B_on"), (1, "joint_B_off")]
    E = _energies(P, r)
    atol = rtol * np.asarray(tc.state_nominals())
    qs = [np.array([r[f"pose.{n}"][k] for n in POSE]) for k in (0, -1)]
    B = max(_energy_bound(P, r["x"][k], qs[i], rtol, atol) for i, k in enumerate((0, -1)))
    drift = np.max(np.abs(E - E[0]))
    stored = tc.energy(P, x0, m0, pose_guess=Q_EQ)["joint_stops"]
    print(f"energy drift {drift:.2e} J, bound {B:.2e} J, stops' stored energy {stored:.3e} J")
    assert 0.02 < stored and B < 1e-2 * stored                  # the bound resolves the exchange
    assert drift <= B
    assert np.max([tc.energy(P, x, pose_guess=None)["platform_kinetic"] for x in r["x"][1:20]]) > 0.5 * stored


def test_energy_decreases_monotonically_with_the_stop_damper():
    """The same release with c_joint = 573 N.m.s/rad (the default): while the stops act the
    damper dissipates, so E never rises by more than the bound of the conservative test (per
    output interval, which is conservative), and it falls by far more than that bound (here
    0.0104 J of the 0.023 J stored in the stops, measured)."""
    rtol = 1e-8
    P, x0, m0 = _released_from_the_stop(ref.load_params()["c_joint"])
    t = np.linspace(0.0, 0.03, 31)
    r = tc.simulate(P, t, None, rtol=rtol, x0=x0, modes0=m0)
    assert [k for _, _, k in r["events"]] == ["joint_B_off", "joint_A_off"]
    E = _energies(P, r)
    atol = rtol * np.asarray(tc.state_nominals())
    B = _energy_bound(P, r["x"][0], Q_EQ, rtol, atol)
    print(f"largest rise {np.max(np.diff(E)):.2e} J (bound {B:.2e}), dissipated {E[0] - E[-1]:.4e} J")
    assert np.max(np.diff(E)) <= B
    assert E[0] - E[-1] > 100 * B


def test_energy_function_kinetic_part_matches_the_lagrangian_mass_matrix():
    """energy()'s platform kinetic energy, from the twist with I_c = R I R^T, equals
    1/2 q_dot^T M(q) q_dot of dynamics.mass_matrix (the Lagrangian's, written independently),
    with a c.g. offset: 1e-12 relative (rounding of two different formulas)."""
    P = ref.load_params(**{"c_B[1]": 0.03, "c_B[2]": -0.02, "c_B[3]": 0.05})
    rng = np.random.default_rng(9)
    for _ in range(5):
        q = Q_EQ + rng.normal(size=6) * 0.01
        q_dot = rng.normal(size=6) * np.r_[0.1, 0.1, 0.1, 0.5, 0.5, 0.5]
        x = state_at(P, q, q_dot)
        T = ref.energy(P, x, pose_guess=q)["platform_kinetic"]
        assert abs(T - ref.kinetic_energy(P, q, q_dot)) <= 1e-12 * T


# ----------------------------------------------------------------------------- jointModel 1
def test_jointModel_1_and_no_contact_reproduce_the_previous_model():
    """At a pose beyond four limits: jointModel = 1 ignores joint flags (derivatives, outputs,
    Newton Jacobian bit for bit those without flags; modes=None has no stops either), its joint
    indicators are 1, the event iteration sets no flag, M_A = M_B = 0; jointModel 2 without flags
    is the same bit for bit; jointModel 2 with the flags is not (the stops act)."""
    P1 = ref.load_params(jointModel=1, frictionModel=1)
    P2 = ref.load_params(frictionModel=1)
    fA, fB = flags_beyond(P2, Q_BEYOND)
    rng = np.random.default_rng(1)
    x = state_at(P2, Q_BEYOND, rng.normal(size=6) * 0.05)
    x[1::5] += rng.uniform(-1e-4, 1e-4, 6)
    x[2::5] = rng.uniform(-0.05, 0.05, 6)
    x[0::5] = rng.uniform(-1e5, 1e5, 6)
    u = rng.uniform(-2, 2, 6)
    Fe, Me = (10.0, -20.0, 5.0), (1.0, 2.0, -3.0)
    on = ref.Modes(np.full(6, ref.SMOOTH), np.zeros(6), np.zeros(6), fA, fB)
    off = ref.Modes(np.full(6, ref.SMOOTH), np.zeros(6), np.zeros(6))
    base = ref.derivatives(P1, x, u, Fe, Me, modes=off, pose_guess=Q_BEYOND)
    for P, m in ((P1, on), (P2, off)):
        assert np.array_equal(ref.derivatives(P, x, u, Fe, Me, modes=m, pose_guess=Q_BEYOND), base)
        assert np.array_equal(model.ode_jacobian(P, x, u, Fe, Me, pose_guess=Q_BEYOND, modes=m)[0],
                              model.ode_jacobian(P1, x, u, Fe, Me, pose_guess=Q_BEYOND, modes=off)[0])
    # modes=None (the pre-hybrid model, a different code path for friction and end stops) has
    # no joint stops with either jointModel
    assert np.array_equal(ref.derivatives(P2, x, u, Fe, Me, pose_guess=Q_BEYOND),
                          ref.derivatives(P1, x, u, Fe, Me, pose_guess=Q_BEYOND))
    o1 = ref.outputs(P1, x, on, pose_guess=Q_BEYOND)
    o2 = ref.outputs(P2, x, off, pose_guess=Q_BEYOND)
    assert o1 == o2 and all(o1[f"leg[{i}].{k}"] == 0.0 for i in range(1, 7) for k in ("M_A", "M_B"))
    g1 = ref.event_indicators(P1, x, modes=on)
    g2 = ref.event_indicators(P2, x, modes=off, pose_guess=Q_BEYOND)
    assert np.all(g1[19:] == 1.0) and np.array_equal(g1[:19], g2[:19])
    assert np.sum(g2[19:] < 0) == 4                           # jointModel 2: four joints beyond
    assert ref.handle_event(P1, x, modes=off)[1] == off
    assert not ref.initial_modes(P1, x).any_joint_contact
    # jointModel 2 with the flags: the stops act (d_ddot changes by ~1e3 m/s^2 here)
    d2 = ref.derivatives(P2, x, u, Fe, Me, modes=on, pose_guess=Q_BEYOND)
    legs_only = np.arange(30) % 5 != 4                        # all but d_ddot: the stops act on
    assert np.array_equal(d2[legs_only], base[legs_only])    # the platform only (no axial part)
    assert np.max(np.abs(d2 - base)) > 10.0
    o = ref.outputs(P2, x, on, pose_guess=Q_BEYOND)
    assert o["leg[6].M_A"] > 0 and o["leg[1].M_A"] == 0.0 and o["leg[6].M_B"] > 0


def test_simulation_without_contact_is_the_same_bit_for_bit():
    """A valve-driven run that stays far from the limits (stick-slip events, an external force):
    jointModel 2 (with its 12 joint indicators solving forward kinematics at every step) and
    jointModel 1 give the same trajectory, outputs and events bit for bit -- the joint
    indicators' poses never enter the right-hand side's warm start."""
    t = np.round(np.arange(0.0, 0.05 + 5e-4, 1e-3), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = np.where(t >= 0.005, 1.5, 0.0)
    U[:, 3] = np.where(t >= 0.02, -0.8, 0.0)
    U[:, 7] = 20.0
    r2 = ref.simulate(ref.load_params(), t, U, rtol=1e-8)
    r1 = ref.simulate(ref.load_params(jointModel=1), t, U, rtol=1e-8)
    assert r2["n_events"] >= 2 and r2["events"] == r1["events"]
    assert np.array_equal(r2["x"], r1["x"])
    assert all(np.array_equal(r2[k], r1[k]) for k in ref.output_names())
    assert np.all(np.r_[[r2[f"leg[{i}].M_A"] for i in range(1, 7)]] == 0.0)
    assert np.max(np.r_[[r2[f"leg[{i}].theta_B"] for i in range(1, 7)]]) < ref.load_params()["theta_B_max"] - 0.1
