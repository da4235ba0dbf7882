"""Self-checks of the reference's two-chamber model (docs/model.md 8.5, reference/two_chamber.py)
on the reference alone (no FMU): its agreement with the default model where both must agree,
the physics that only the two-chamber model has (adiabatic gas springs, chambers settling at
their source pressures whatever p_m is), its Jacobian, hybrid wrappers and domain.  Every
tolerance is stated with its reason.  Runtime on the 2-core machine: about 30 s, most of it in
the closed-valve (b) and saturation (c) simulations."""
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import reference as ref                      # noqa: E402
from reference import legs                   # noqa: E402
from reference import two_chamber as tc      # noqa: E402

EPS = np.finfo(float).eps
RNG_SEED = 20261220
PP, PN, XP, XD, D, DD = range(6)


def _pose(rng):
    return np.array([*rng.uniform(-0.08, 0.08, 2), rng.uniform(0.55, 0.68), *rng.uniform(-0.15, 0.15, 3)])


def random_default_state(rng, P, p_d_range=7.5e5):
    """A default-layout (30) state near the kinematic manifold (as tests/test_fmu_vs_reference):
    legs from IK of a random pose, leg rates from a random twist, rods deflected by up to 0.1 mm,
    random p_d."""
    q = _pose(rng)
    d, _, _ = ref.ik(P, q)
    dd = ref.jacobian(P, q) @ rng.uniform(-0.3, 0.3, 6)
    x = np.zeros(30)
    for i in range(6):
        x[5 * i:5 * i + 5] = [rng.uniform(-p_d_range, p_d_range), d[i] - P["d_min"] + rng.uniform(-1e-4, 1e-4),
                              dd[i] + rng.uniform(-0.01, 0.01), d[i], dd[i]]
    return x


def random_modes(rng, P):
    if P["frictionModel"] == 1:
        mode = np.full(6, ref.SMOOTH)
    else:
        mode = rng.choice([ref.STUCK, ref.SLIP_POS, ref.SLIP_NEG], 6)
    return ref.Modes(mode, rng.uniform(size=6) < 0.2, rng.uniform(size=6) < 0.2)


def _chamber_term_scale(P, x36, u):
    """sum of |terms| of eqs. 53-54 per leg: the scale of the rounding of der(p_p) - der(p_n)."""
    X = x36.reshape(6, 6)
    g1, A, c = P["gamma1"], P["A_pn"], P["R_g"] * P["T_s"]
    vp, vn = legs.chamber_volumes(P, X[:, XP])
    mp, mn, _ = tc.chamber_flows(P, X[:, PP], X[:, PN], u)
    v = X[:, XD]
    return g1 / vp * (np.abs(c * mp) + np.abs(X[:, PP] * A * v)) + g1 / vn * (np.abs(c * mn) + np.abs(X[:, PN] * A * v))


# ------------------------------------------------------------------------------- layout, API
def test_layout_and_conversions():
    """36 states in the order of 8.5; from_default_state maps p_d to p_m +- p_d/2 exactly as
    legs.chamber_pressures does; to_pd copies the mechanical states bit for bit; the
    initial state is the default's mapped (p_p0 + p_n0 = 2 p_m to rounding)."""
    P = ref.load_params()
    assert tc.state_names()[:6] == [f"leg[1].{n}" for n in ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")]
    assert len(tc.state_names()) == tc.N_STATES == 36
    nom = np.array(tc.state_nominals()).reshape(6, 6)
    nom5 = np.array(ref.state_nominals()).reshape(6, 5)
    assert np.array_equal(nom[:, :2], nom5[:, [0, 0]]) and np.array_equal(nom[:, 2:], nom5[:, 1:])
    x30 = ref.initial_state(P)
    x36 = tc.initial_state(P)
    assert x36.shape == (36,)
    X6, X5 = x36.reshape(6, 6), x30.reshape(6, 5)
    assert np.array_equal(X6[:, PP], P["p_m"] + 0.5 * X5[:, 0])
    assert np.array_equal(X6[:, PN], P["p_m"] - 0.5 * X5[:, 0])
    assert np.array_equal(X6[:, 2:], X5[:, 1:])
    assert np.array_equal(x36, tc.from_default_state(P, x30))
    back = tc.to_pd(x36).reshape(6, 5)
    assert np.array_equal(back[:, 1:], X5[:, 1:])
    # p_p - p_n recovers p_d to the rounding of p_m +- p_d/2: 2 ulp(p_m + |p_d|/2)
    assert np.all(np.abs(back[:, 0] - X5[:, 0]) <= 2 * np.spacing(P["p_m"] + np.abs(X5[:, 0]) / 2))
    o = tc.outputs(P, x36)
    for i in range(1, 7):
        assert o[f"leg[{i}].p_p"] == X6[i - 1, PP] and o[f"leg[{i}].p_n"] == X6[i - 1, PN]
        assert o[f"leg[{i}].p_d"] == X6[i - 1, PP] - X6[i - 1, PN]
    with pytest.raises(ValueError, match="36"):
        tc.derivatives(P, x30, np.zeros(6))


# ------------------------------------------------------------------------- (a) = default model
@pytest.mark.parametrize("vm, fm", [(2, 2), (2, 1), (1, 2)])
def test_initial_state_derivatives_equal_the_default_models(vm, fm):
    """At t = 0 both models are in the same state (8.5): with u != 0 (the valves opening) the
    shared states' derivatives equal the default's, and der(p_p) - der(p_n) its der(p_d).
    Stick-slip: every piston stuck, the mechanical rows do not depend on p_d at all, so they are
    bit-identical.  Smooth friction (modes None): x_pos_ddot sees A_pn (p_p - p_n) instead of
    A_pn p_d, which differ by the rounding of p_m +- p_d/2 (2 ulp(4.4e5 Pa) = 1.2e-10 Pa): bound
    A_pn * 4 ulp / M_p plus 4 eps of the largest piston force term (rounding of the sum).
    Pressure rows: the same terms grouped differently (eq. 53 - eq. 54 vs the p_d form of
    s. 8): bound 16 eps of the sum of the terms' magnitudes per leg (measured 0.96 eps; x_pos_ddot
    7e-14 m/s^2 with smooth friction)."""
    P = ref.load_params(valveModel=vm, frictionModel=fm)
    x30 = ref.initial_state(P, (10.0, -20.0, 5.0), (1.0, 0.5, -2.0))
    x36 = tc.initial_state(P, (10.0, -20.0, 5.0), (1.0, 0.5, -2.0))
    m5, m6 = ref.initial_modes(P, x30), tc.initial_modes(P, x36)
    assert m5 == m6
    u = np.array([2.0, -3.0, 10.0, -12.0, 0.5, 0.0])
    for modes5, modes6 in ((m5, m6), (None, None)):
        d5 = ref.derivatives(P, x30, u, modes=modes5).reshape(6, 5)
        d6 = tc.derivatives(P, x36, u, modes=modes6).reshape(6, 6)
        assert np.array_equal(d6[:, [XP, D, DD]], d5[:, [1, 3, 4]])
        dpd = np.abs(tc.to_pd(x36)[0::5] - x30[0::5])
        o = ref.outputs(P, x30, modes5)
        F = np.array([o[f"leg[{i}].F"] for i in range(1, 7)])
        Ffr = np.array([o[f"leg[{i}].F_fr"] for i in range(1, 7)])
        bound = (P["A_pn"] * (dpd + 4 * np.spacing(P["p_m"]))
                 + 4 * EPS * (np.abs(P["A_pn"] * x30[0::5]) + np.abs(F) + np.abs(Ffr))) / P["M_p"]
        assert np.all(np.abs(d6[:, XD] - d5[:, 2]) <= bound), (d6[:, XD] - d5[:, 2], bound)
        if modes5 is not None and fm == 2:
            assert np.array_equal(d6[:, XD], d5[:, 2])            # stuck: exactly 0 in both
        S = _chamber_term_scale(P, x36, u)
        err = np.abs((d6[:, PP] - d6[:, PN]) - d5[:, 0])
        assert np.all(err <= 16 * EPS * S), err / (EPS * S)
        assert np.max(np.abs(d5[:, 0])) > 1e5                    # the valves do move p_d


@pytest.mark.parametrize("vm, fm", [(2, 2), (2, 1), (1, 1)])
def test_random_states_agree_with_the_default_model(vm, fm):
    """100 random states of the default layout mapped consistently (p_p + p_n = 2 p_m,
    from_default_state), random valve commands beyond saturation, external wrench, random modes
    (and modes None): (1) the mechanical rows equal the default model's evaluated at
    to_pd(x36) bit for bit (the same code on the same numbers: the two-chamber model adds only
    the chamber rows); (2) der(p_p) - der(p_n) equals the default's der(p_d) at x30 within 16 eps
    of the sum of the terms' magnitudes (regrouped sums; the default's p_p, p_n are the same
    bits as the states here); (3) the outputs agree: flows exactly (the same pressures into
    valve.flows), everything else to 1e-9 relative (a p_d that differs by rounding moves F_fr of a
    stuck piston by A_pn * 1e-10 Pa).  Measured: (2) within 2.0 eps of the terms."""
    P = ref.load_params(valveModel=vm, frictionModel=fm)
    rng = np.random.default_rng(RNG_SEED + 10 * vm + fm)
    worst = 0.0
    for n in range(100):
        x30 = random_default_state(rng, P)
        x36 = tc.from_default_state(P, x30)
        u = rng.uniform(-12, 12, 6)
        Fe, Me = rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)
        m = None if n % 4 == 0 else random_modes(rng, P)
        d6 = tc.derivatives(P, x36, u, Fe, Me, modes=m).reshape(6, 6)
        dm = ref.derivatives(P, tc.to_pd(x36), u, Fe, Me, modes=m).reshape(6, 5)
        assert np.array_equal(d6[:, 2:], dm[:, 1:])
        d5 = ref.derivatives(P, x30, u, Fe, Me, modes=m).reshape(6, 5)
        S = _chamber_term_scale(P, x36, u)
        err = np.abs((d6[:, PP] - d6[:, PN]) - d5[:, 0])
        assert np.all(err <= 16 * EPS * S), err / (EPS * S)
        worst = max(worst, float(np.max(err / (EPS * S))))
        o6, o5 = tc.outputs(P, x36, m, u=u), ref.outputs(P, x30, m, u=u)
        for k, w in o5.items():
            if "mdot" in k or ".p_p" in k or ".p_n" in k:
                assert o6[k] == w, k
            else:
                assert abs(o6[k] - w) <= 1e-9 * max(1.0, abs(w)), (k, o6[k], w)
    print(f"worst der(p_p) - der(p_n) vs der(p_d): {worst:.2f} eps of the terms")


# ------------------------------------------------------------- (b) closed valves: gas springs
def test_closed_chambers_are_adiabatic_gas_springs_pointwise():
    """With u = 0 both valve models give zero flow, and eqs. 53-54 say d/dt (p v^gamma1) = 0 in
    each chamber: p_dot / p + gamma1 v_dot / v = 0 with v_dot = +-A_pn x_pos_dot.  At 100
    random states (pressures anywhere in (2e4, 9e5) Pa, independently) this holds to rounding:
    |p_dot/p + gamma1 v_dot/v| <= 8 eps gamma1 A_pn |x_pos_dot| / v (the sizes of the two
    cancelling terms).  The fixed-mean model fails it (its chambers exchange air through the
    mean): checked on the same states, where it is off by far more."""
    P = ref.load_params(frictionModel=1)
    g1, A = P["gamma1"], P["A_pn"]
    rng = np.random.default_rng(RNG_SEED + 1)
    default_off = 0.0
    for vm in (1, 2):
        P["valveModel"] = vm
        for _ in range(50):
            x36 = tc.from_default_state(P, random_default_state(rng, P))
            X = x36.reshape(6, 6)
            X[:, PP], X[:, PN] = rng.uniform(2e4, 9e5, 6), rng.uniform(2e4, 9e5, 6)
            d = tc.derivatives(P, x36, np.zeros(6)).reshape(6, 6)
            vp, vn = legs.chamber_volumes(P, X[:, XP])
            bp = 8 * EPS * g1 * A * np.abs(X[:, XD]) / vp
            bn = 8 * EPS * g1 * A * np.abs(X[:, XD]) / vn
            assert np.all(np.abs(d[:, PP] / X[:, PP] + g1 * A * X[:, XD] / vp) <= bp)
            assert np.all(np.abs(d[:, PN] / X[:, PN] - g1 * A * X[:, XD] / vn) <= bn)
            # the default model at the same x_pos_dot and p_d: its p_p (= p_m + p_d/2) does not
            # follow p_p_dot = -gamma1 p_p A x_pos_dot / v_p
            x30 = tc.to_pd(x36)
            d5 = ref.derivatives(P, x30, np.zeros(6)).reshape(6, 5)
            pp5 = P["p_m"] + x30[0::5] / 2
            default_off = max(default_off, float(np.max(np.abs(d5[:, 0] / 2 / pp5 + g1 * A * X[:, XD] / vp)
                                                        / (g1 * A * np.abs(X[:, XD]) / vp))))
    assert default_off > 0.1


def test_closed_valves_conserve_p_v_gamma_over_a_run():
    """Valves closed (u = 0), smooth friction, a downward force and a roll moment on the
    platform for 50 ms (-400 N, 40 N m) then released: the pistons move (by > 1 cm) and swing
    back.  Each chamber's p v^gamma1 stays constant to the solver's tolerance: Radau at rtol 1e-8
    (atol 1e-8 of the nominals), bound 1e-7 relative (10 rtol; the global error of the pressures
    and positions after ~200 steps; measured 1.3e-10).  The chambers' mean (p_p + p_n)/2 is
    free (8.5): it leaves p_m by more than 1 kPa (measured 12 kPa), which the default model
    cannot."""
    P = ref.load_params(frictionModel=1)
    DT = 1e-3
    t = np.round(np.arange(0.0, 0.15 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    on = (t >= 0.01) & (t < 0.06)
    U[:, 8] = np.where(on, -400.0, 0.0)
    U[:, 9] = np.where(on, 40.0, 0.0)
    r = tc.simulate(P, t, U, rtol=1e-8)
    assert not r["terminated"] and r["x"].shape == (len(t), 36)
    X = r["x"].reshape(len(t), 6, 6)
    vp, vn = legs.chamber_volumes(P, X[:, :, XP])
    g1 = P["gamma1"]
    Ip, In = X[:, :, PP] * vp ** g1, X[:, :, PN] * vn ** g1
    err = max(np.max(np.abs(Ip / Ip[0] - 1)), np.max(np.abs(In / In[0] - 1)))
    print(f"p v^gamma1 constant to {err:.2g} (relative)")
    assert err < 1e-7
    assert np.max(np.ptp(X[:, :, XP], axis=0)) > 1e-2
    assert np.max(np.abs((X[:, :, PP] + X[:, :, PN]) / 2 - P["p_m"])) > 1e3
    # the outputs are the states, and p_d their difference
    for i in range(1, 7):
        assert np.array_equal(r[f"leg[{i}].p_p"], X[:, i - 1, PP])
        assert np.array_equal(r[f"leg[{i}].p_d"], X[:, i - 1, PP] - X[:, i - 1, PN])


# -------------------------------------------------------------- (c) saturated: source pressures
@pytest.mark.parametrize("sign, p_m", [(1, 3.0e5), (-1, 5.0e5)])
def test_saturated_valves_settle_at_the_source_pressures(sign, p_m):
    """valveModel 2, all valves at +-u_max from rest, smooth friction, 0.8 s, with p_m off the
    mean of p_s and p_atm (3 and 5 bar, where the fixed-mean model would drive a chamber to
    2 p_m - p_s = -1 bar, or above p_s, 8.4): no warning (8.5), the pistons run to their stops
    and every chamber settles at its source pressure, the charged one at p_s, the exhausted one
    at p_atm, within 1e-2 Pa (the bound of the default model's saturation test; the laminar
    approach, rate ~3e2 1/s, leaves < 1e-10 of the gap after 0.3 s at the stop; measured 0 Pa:
    the source pressure is a fixed point of eqs. 53-54, where the flow is exactly 0), and no
    more air is drawn (|mdot_supply| < 1e-9 kg/s).  Radau at rtol 1e-7 (half the runtime of
    1e-8): the tolerance shapes the transient only, not the fixed point it settles at."""
    P = ref.load_params(frictionModel=1, p_m=p_m)
    h = 0.02
    t = np.round(np.arange(0.0, 0.8 + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, :6] = sign * 10.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # no p_m warning (8.5), no other either
        r = tc.simulate(P, t, U, rtol=1e-7)
    with pytest.warns(RuntimeWarning, match="p_m"):  # the default model does warn here
        ref.initial_state(P)
    assert not r["terminated"]
    hi, lo = ("p_p", "p_n") if sign > 0 else ("p_n", "p_p")
    stop = P["d_max"] - P["d_min"] if sign > 0 else 0.0
    for i in range(1, 7):
        assert abs(r[f"leg[{i}].{hi}"][-1] - P["p_s"]) <= 1e-2, (i, r[f"leg[{i}].{hi}"][-1])
        assert abs(r[f"leg[{i}].{lo}"][-1] - P["p_atm"]) <= 1e-2, (i, r[f"leg[{i}].{lo}"][-1])
        assert abs(r["x"][-1, 6 * (i - 1) + XP] - stop) < 1e-3      # at the stop (< 1 mm in)
    assert abs(r["mdot_supply"][-1]) < 1e-9
    # the mean pressure moved far from p_m: both chambers follow their own sources
    mean = (r["leg[1].p_p"][-1] + r["leg[1].p_n"][-1]) / 2
    assert abs(mean - p_m) > 0.5e5


# ---------------------------------------------------------------- (d) Jacobian, hybrid, domain
def test_ode_jacobian_matches_central_differences():
    """The approximate Newton Jacobian's chamber rows are the exact partials of eqs. 53-54 and
    its mechanical rows the default model's with the p_d column split into +p_p / -p_n.  Against
    central differences of tc.derivatives (steps 1e-6 of each state's nominal), at 8 random
    states with chamber pressures in (1.5e5, 6.5e5) Pa (away from the orifice law's kink at
    r_lam and from V = 0), entries scaled by the nominals (the change of a rate per nominal
    change of a state): chamber rows within 1e-6 of each row's largest entry (difference error
    h^2 f'''/6 ~ 1e-12 relative, rounding eps |f| / h ~ 1e-9 of the entries); the x_pos_ddot
    row's p_p and p_n entries are +-A_pn / M_p exactly, and the differences agree likewise.
    A wrong sign or a missing volume derivative is O(1) of the row."""
    P = ref.load_params(frictionModel=1)
    rng = np.random.default_rng(RNG_SEED + 2)
    nom = np.array(tc.state_nominals())
    worst = 0.0
    for _ in range(8):
        x36 = tc.from_default_state(P, random_default_state(rng, P))
        X = x36.reshape(6, 6)
        X[:, PP], X[:, PN] = rng.uniform(1.5e5, 6.5e5, 6), rng.uniform(1.5e5, 6.5e5, 6)
        u = rng.uniform(1.0, 10.0, 6) * rng.choice([-1, 1], 6)
        Fe, Me = rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)
        J, _, _ = tc.ode_jacobian(P, x36, u, Fe, Me)
        Jn = J * nom                                   # change of each rate per nominal change
        for i in range(6):
            cols = 6 * i + np.array([PP, PN, XP, XD])
            fd = np.empty((36, 4))
            for c, j in enumerate(cols):
                h = 1e-6 * nom[j]
                xp, xm = x36.copy(), x36.copy()
                xp[j] += h
                xm[j] -= h
                fd[:, c] = (tc.derivatives(P, xp, u, Fe, Me) - tc.derivatives(P, xm, u, Fe, Me)) / (2e-6)
            for r in (6 * i + PP, 6 * i + PN):
                got = Jn[r, cols]
                scale = np.max(np.abs(got))
                assert np.all(np.abs(got - fd[r]) <= 1e-6 * scale), (r, got, fd[r])
                worst = max(worst, float(np.max(np.abs(got - fd[r])) / scale))
            r = 6 * i + XD                             # x_pos_ddot: +-A_pn / M_p on p_p, p_n
            assert J[r, 6 * i + PP] == -J[r, 6 * i + PN] == P["A_pn"] / P["M_p"]
            assert np.all(np.abs(Jn[r, cols[:2]] - fd[r, :2]) <= 1e-6 * abs(Jn[r, cols[0]]))
    print(f"chamber rows vs central differences: worst {worst:.2g} of the row's largest entry")


def test_hybrid_wrappers_are_the_default_models_at_p_d():
    """Event indicators: the 18 of the modes are the default's at p_d = p_p - p_n bit for bit;
    z_dom uses the states p_p, p_n (7.3), not p_m +- p_d/2: a leg with both chambers at
    500 Pa (p_d = 0, which the default model reads as two chambers at p_m) is outside the
    domain, named in the reason.  The event iteration changes x_pos_dot only, as the default's,
    and keeps the pressures bit for bit."""
    P = ref.load_params()
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(30):
        x36 = tc.from_default_state(P, random_default_state(rng, P, 3e5))
        X = x36.reshape(6, 6)
        X[:, PP] += rng.uniform(-5e4, 5e4, 6)          # mean no longer p_m
        m = random_modes(rng, P)
        z6 = tc.event_indicators(P, x36, modes=m)
        z5 = ref.event_indicators(P, tc.to_pd(x36), modes=m)
        assert z6.shape == (31,) and np.array_equal(z6[:18], z5[:18])    # 19 + 12 joints (issue 28)
        pfloor, L = 0.01 * P["p_atm"], P["d_max"] - P["d_min"]
        want = min(np.min((np.minimum(X[:, PP], X[:, PN]) - pfloor) / P["p_atm"]),
                   np.min((X[:, D] - (P["d_min"] - 0.05 * L)) / L), np.min((P["d_max"] + 0.05 * L - X[:, D]) / L))
        assert z6[18] == want == tc.domain_indicator(P, x36)
        xn, mn, ch = tc.handle_event(P, x36, modes=m)
        x5n, m5n, ch5 = ref.handle_event(P, tc.to_pd(x36), modes=m)
        assert mn == m5n and ch == ch5
        assert np.array_equal(xn.reshape(6, 6)[:, 2:], x5n.reshape(6, 5)[:, 1:])
        assert np.array_equal(xn.reshape(6, 6)[:, :2], X[:, :2])
    x36 = tc.initial_state(P)
    x36[6 * 3 + PP] = x36[6 * 3 + PN] = 500.0                # leg 4
    assert tc.domain_indicator(P, x36) < 0 < ref.domain_indicator(P, tc.to_pd(x36))
    reason = tc.domain_reason(P, x36)
    assert "leg 4" in reason and "p_p = 500 Pa" in reason and "8.5" in reason


def test_domain_checks():
    """s. 11 with the states p_p, p_n: a chamber pressure <= -p_atm, a non-positive volume or a
    leg length outside [d_lo, d_hi] is refused (ModelDomainError naming the leg) by derivatives
    and outputs; a pressure between -p_atm and p_floor is evaluated (the continuous extension),
    including with p_p + p_n far from 2 p_m (p_n = -0.5 p_atm next to p_p = 3 bar: the default
    layout's p_d = 3.5e5 Pa would put both chambers at 2.25 and 5.75 bar)."""
    P = ref.load_params()
    x0 = tc.initial_state(P)
    u = np.full(6, 3.0)
    x = x0.copy()
    x[6 * 2 + PN], x[6 * 2 + PP] = -0.5 * P["p_atm"], 3e5
    assert np.all(np.isfinite(tc.derivatives(P, x, u)))
    assert np.isfinite(tc.outputs(P, x, u=u)["leg[3].mdot_n"])
    for k, val, what in [(PN, -P["p_atm"], "pressure"), (PP, -1.2 * P["p_atm"], "pressure"),
                         (XP, -1.01 * P["V_0p"] / P["A_pn"], "volume"),
                         (XP, P["d_max"] - P["d_min"] + 1.01 * P["V_0n"] / P["A_pn"], "volume"),
                         (D, P["d_max"] + 0.06 * (P["d_max"] - P["d_min"]), "leg length")]:
        x = x0.copy()
        x[6 * 4 + k] = val
        with pytest.raises(ref.ModelDomainError, match=f"leg 5: .*{what}"):
            tc.derivatives(P, x, u)
        with pytest.raises(ref.ModelDomainError, match="leg 5"):
            tc.outputs(P, x)
