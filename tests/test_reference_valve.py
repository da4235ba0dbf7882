"""Self-checks of the reference's valve (docs/model.md 8), its domain indicator z_dom (7.3) and
the clean stop at the domain end (11), on the reference alone.  Every tolerance is stated with
its reason."""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import reference as ref                      # noqa: E402
from reference import legs, valve, valve_sizing  # noqa: E402

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def P():
    return ref.load_params()


def test_valve_parameters(P):
    """valveModel is an Integer, default 2, range-checked; the Real parameters are the XML's."""
    assert P["valveModel"] == 2 and type(P["valveModel"]) is int
    assert ref.load_params(valveModel=1)["valveModel"] == 1
    with pytest.raises(ValueError):
        ref.load_params(valveModel=3)
    # the default p_m is the mean of p_s and p_atm (8.4): no warning, checks pass
    assert P["p_m"] == 0.5 * (P["p_s"] + P["p_atm"])
    valve.check_params(P)


@pytest.mark.parametrize("bad, match", [
    ({"p_s": 0.9e5}, "p_s"), ({"p_atm": 0.0}, "p_atm"), ({"C_v": -1e-9}, "C_v"),
    ({"b_cr": 1.0}, "b_cr"), ({"r_lam": 0.2}, "r_lam"), ({"r_lam": 1.0}, "r_lam"),
    ({"rho_0": 0.0}, "rho_0"), ({"T_0": -1.0}, "T_0"), ({"p_m": 7.5e5}, "p_m")])
def test_valve_parameter_checks(bad, match):
    """The checks of s. 8 at initialisation reject each bad value, naming the parameter."""
    with pytest.raises(ValueError, match=match):
        ref.initial_state(ref.load_params(**bad))


def test_p_m_off_the_mean_warns():
    """8.4: p_m more than 1 % off (p_s + p_atm)/2 warns; valveModel 1 does not check p_s."""
    with pytest.warns(RuntimeWarning, match="p_m"):
        ref.initial_state(ref.load_params(p_m=4.1e5))
    ref.initial_state(ref.load_params(valveModel=1, p_s=0.5e5))       # unused by the paper valve


# ----------------------------------------------------------------------------- 8.1 the orifice
def test_orifice_choked_zero_and_odd(P):
    """Choked: q = K p_up for p_dn <= b_cr p_up (exact: psi = 1); q(p, p) = 0 exactly; odd under
    swapping the ports, exactly (the same expression with the sign flipped)."""
    K = valve.conductance_K(P)
    assert K == P["C_v"] * P["rho_0"] * np.sqrt(P["T_0"] / P["T_s"])
    p_up = np.array([2e5, 7e5, 1e6])
    for r in (0.0, 0.1, P["b_cr"]):
        assert np.array_equal(ref.orifice_flow(P, p_up, r * p_up), K * p_up)
    p = np.linspace(1e4, 1e6, 101)
    assert np.all(ref.orifice_flow(P, p, p) == 0.0)
    rng = np.random.default_rng(1)
    p1, p2 = rng.uniform(1e4, 1e6, 1000), rng.uniform(1e4, 1e6, 1000)
    q = ref.orifice_flow(P, p1, p2)
    assert np.array_equal(q, -ref.orifice_flow(P, p2, p1))
    assert np.all(np.sign(q) == np.sign(p1 - p2))          # flows from high to low pressure
    assert np.all(np.abs(q) <= K * np.maximum(p1, p2))      # never more than choked


def test_orifice_continuous_at_b_cr_and_r_lam(P):
    """Continuity at both region boundaries: q just below and just above b_cr and r_lam (ratio
    +-1e-12) differ by at most |dq/dr| * 2e-12 p_up plus rounding; the slope jumps by about a
    factor 2 at r_lam (8.1: a kink, not a discontinuity) and is 0 on the choked side of b_cr."""
    K = valve.conductance_K(P)
    p_up = 6e5
    b, rl = P["b_cr"], P["r_lam"]
    slope_max = K * p_up * 60.0           # |dPhi/dr| <= p_up psi_lam / (1 - r_lam) ~ 53.4 p_up
    for r0 in (b, rl):
        lo = ref.orifice_flow(P, p_up, (r0 - 1e-12) * p_up)
        at = ref.orifice_flow(P, p_up, r0 * p_up)
        hi = ref.orifice_flow(P, p_up, (r0 + 1e-12) * p_up)
        bound = slope_max * 2e-12 + 1e3 * EPS * K * p_up
        assert abs(hi - lo) <= bound and abs(at - lo) <= bound, r0
    # the two sides of r_lam agree in value: psi_lam from the ellipse and the laminar line
    assert valve.psi(P, rl) == pytest.approx(
        np.sqrt(1 - ((rl - b) / (1 - b)) ** 2), rel=1e-15)
    # one-sided slopes in r at r_lam: ellipse -(r-b)/((1-b)^2 psi), laminar -psi_lam/(1-r_lam)
    dq = lambda r, h: (ref.orifice_flow(P, p_up, (r + h) * p_up)          # noqa: E731
                       - ref.orifice_flow(P, p_up, r * p_up)) / (h * p_up)
    left, right = dq(rl - 1e-7, 1e-8), dq(rl + 1e-8, 1e-8)
    assert 1.8 < left / right < 2.2 or 1.8 < right / left < 2.2        # the kink of 8.1
    assert dq(b - 1e-6, 1e-7) == 0.0                                    # choked: flat


def test_orifice_laminar_is_linear_in_the_drop(P):
    """r >= r_lam: q = K psi_lam / (1 - r_lam) (p_1 - p_2), the same slope for either sign, so
    the flow is Lipschitz through zero drop and its derivative there is finite (8.1).
    1e-13 relative: a handful of roundings of a product."""
    K = valve.conductance_K(P)
    rl, b = P["r_lam"], P["b_cr"]
    psi_lam = np.sqrt(1 - ((rl - b) / (1 - b)) ** 2)
    G = K * psi_lam / (1 - rl)
    p2 = 4e5
    for dp in (-300.0, -1.0, -1e-6, 1e-6, 1.0, 300.0):
        assert ref.orifice_flow(P, p2 + dp, p2) == pytest.approx(G * dp, rel=1e-13)
    d1, d2 = valve.orifice_flow_slopes(P, p2, p2)
    assert d1 == pytest.approx(G, rel=1e-14) and d2 == pytest.approx(-G, rel=1e-14)


def test_orifice_slopes_match_central_differences(P):
    """orifice_flow_slopes (the Newton matrix's) against central differences inside each region
    (h = 1 Pa: truncation ~ q'' h^2 ~ 1e-9 relative; rounding ~ eps q / h ~ 1e-10)."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        p1, p2 = rng.uniform(2e4, 9e5, 2)
        r = min(p1, p2) / max(p1, p2)
        if min(abs(r - P["b_cr"]), abs(r - P["r_lam"])) < 1e-4:
            continue
        d1, d2 = valve.orifice_flow_slopes(P, p1, p2)
        f1 = (ref.orifice_flow(P, p1 + 1, p2) - ref.orifice_flow(P, p1 - 1, p2)) / 2
        f2 = (ref.orifice_flow(P, p1, p2 + 1) - ref.orifice_flow(P, p1, p2 - 1)) / 2
        s = valve.conductance_K(P) * 60
        assert abs(d1 - f1) <= 1e-6 * s and abs(d2 - f2) <= 1e-6 * s, (p1, p2)


# ----------------------------------------------------------------------------- 8.2 the valve
def test_valve_paths_and_supply_flow(P):
    """8.2: V > 0 feeds p from the supply and exhausts n; V < 0 the other way round; the flow
    scales with the opening |V|/u_max, saturates at u_max, is 0 at V = 0; mdot_supply is the
    supply path's flow.  valveModel 1: k_v V, -k_v V, k_v |V|.  Exact: same expressions."""
    p_s, p_atm, um = P["p_s"], P["p_atm"], P["u_max"]
    pp, pn = np.array([3e5, 4.5e5, 6.9e5]), np.array([5e5, 3.5e5, 1.2e5])
    q = lambda a, b: ref.orifice_flow(P, a, b)                          # noqa: E731
    for V in (2.5, 10.0):
        mp, mn, ms = valve.flows(P, pp, pn, np.full(3, V))
        a = V / um
        assert np.array_equal(mp, a * q(p_s, pp)) and np.array_equal(mn, -a * q(pn, p_atm))
        assert np.array_equal(ms, mp) and np.all(mp > 0) and np.all(mn < 0)
        mp, mn, ms = valve.flows(P, pp, pn, np.full(3, -V))
        assert np.array_equal(mp, -a * q(pp, p_atm)) and np.array_equal(mn, a * q(p_s, pn))
        assert np.array_equal(ms, mn) and np.all(mp < 0) and np.all(mn > 0)
    assert np.all(np.array(valve.flows(P, pp, pn, np.zeros(3))) == 0.0)
    # saturation: u beyond u_max gives the u_max flows (legs.mass_flows saturates first)
    assert np.array_equal(legs.mass_flows(P, pp - pn, np.full(3, 25.0)),
                          legs.mass_flows(P, pp - pn, np.full(3, um)))
    # a chamber above the supply pushes air back: negative supply flow (8.2)
    _, _, ms = valve.flows(P, np.array([7.2e5]), np.array([1.5e5]), np.array([5.0]))
    assert ms[0] < 0
    p1 = ref.load_params(valveModel=1)
    mp, mn, ms = valve.flows(p1, pp, pn, np.array([-3.0, 0.0, 10.0]))
    kv = p1["k_v"]
    assert np.array_equal(mp, kv * np.array([-3.0, 0.0, 10.0])) and np.array_equal(mn, -mp)
    assert np.array_equal(ms, kv * np.array([3.0, 0.0, 10.0]))
    # outputs: mdot_supply is the sum over the legs (valveModel 2, and k_v |V| for model 1)
    x0 = ref.initial_state(P)
    u = np.array([10.0, -10.0, 3.0, 0.0, -1.0, 12.0])
    o = ref.outputs(P, x0, u=u)
    _, _, ms = legs.mass_flows(P, x0[0::5], u)
    assert o["mdot_supply"] == pytest.approx(np.sum(ms), rel=1e-15) and o["mdot_supply"] > 0
    assert all(o[f"leg[{i}].mdot_p"] == 0.0 for i in (4,))                   # V = 0
    assert ref.outputs(P, x0)["mdot_supply"] == 0.0                          # u defaults to 0
    assert ref.outputs(p1, x0, u=u)["mdot_supply"] == pytest.approx(kv * (10 + 10 + 3 + 0 + 1 + 10), rel=1e-15)


def test_pressure_rate_with_flows_is_eqs_53_54(P):
    """p_d_dot = eq. 53 - eq. 54 with the valve's flows (s. 8), evaluated from the two chamber
    equations separately (1e-12 relative: a few roundings)."""
    rng = np.random.default_rng(3)
    g1, A, RT = P["gamma1"], P["A_pn"], P["R_g"] * P["T_s"]
    for _ in range(50):
        p_d, x, xd, u = rng.uniform(-5e5, 5e5), rng.uniform(0, 0.3), rng.normal(), rng.uniform(-12, 12)
        pp, pn = legs.chamber_pressures(P, p_d)
        vp, vn = legs.chamber_volumes(P, x)
        mp, mn, _ = legs.mass_flows(P, p_d, u)
        ppd = g1 / vp * (RT * mp - pp * A * xd)                             # eq. 53
        pnd = g1 / vn * (RT * mn + pn * A * xd)                             # eq. 54
        got = legs.pressure_rate(P, p_d, x, xd, u)
        assert abs(got - (ppd - pnd)) <= 1e-12 * (abs(ppd) + abs(pnd))


def test_valveModel_1_is_the_pre_valve_model_bit_for_bit(P):
    """valveModel = 1 evaluates the pre-valve expression of eq. 61 (legs.pressure_rate): equal
    to gamma1 R_g T_s k_v V (1/v_p + 1/v_n) - gamma1 A (p_p/v_p + p_n/v_n) x_pos_dot written out,
    bit for bit, so that today's results are reproduced exactly."""
    p1 = ref.load_params(valveModel=1)
    rng = np.random.default_rng(4)
    g1, A = p1["gamma1"], p1["A_pn"]
    for _ in range(50):
        p_d, x, xd, u = rng.uniform(-2e5, 2e5), rng.uniform(0, 0.3), rng.normal(), rng.uniform(-12, 12)
        pp, pn = p1["p_m"] + 0.5 * p_d, p1["p_m"] - 0.5 * p_d
        vp, vn = p1["V_0p"] + A * x, p1["V_0n"] + A * (p1["d_max"] - p1["d_min"] - x)
        V = np.clip(u, -p1["u_max"], p1["u_max"])
        old = (-g1 * A * (pp / vp + pn / vn) * xd
               + g1 * p1["R_g"] * p1["T_s"] * p1["k_v"] * V * (1.0 / vp + 1.0 / vn))
        assert legs.pressure_rate(p1, p_d, x, xd, u) == old


# ----------------------------------------------------------------------------- 8.3 default C_v
def test_default_C_v_matches_k_v(P):
    """8.3: the formula gives the documented C_v = 8.0817e-9 m3/(s.Pa) (5 digits), equal on all
    six legs at the default (symmetric) parameters, with one-sided gains 0.963 and 1.037 of the
    paper's; the XML's default (8.0817117e-9, the formula's value to 8 digits: rounding at most
    0.5e-16 / 8.08e-9 = 6.2e-9 relative) reproduces k_v's gain to 1e-8 (measured 2.8e-10)."""
    x0 = ref.initial_state(P)
    cv = valve_sizing.cv_for_kv_per_leg(P, x0)
    assert np.ptp(cv) <= 1e-15 * cv[0]
    assert abs(cv[0] - 8.0817e-9) <= 0.5e-13                 # the documented number, 5 digits
    assert ref.valve_cv_for_kv(P) == pytest.approx(cv[0], rel=1e-15)
    right, left, paper = valve_sizing.input_gains(P, x0)
    assert np.allclose(right / paper, 0.963, atol=5e-4) and np.allclose(left / paper, 1.037, atol=5e-4)
    assert np.max(np.abs((right + left) / 2 / paper - 1)) <= 1e-8
    # with the exact formula value the mean gain is k_v's to rounding
    pe = ref.load_params(C_v=cv[0])
    r2, l2, p2 = valve_sizing.input_gains(pe, x0)
    assert np.max(np.abs((r2 + l2) / 2 / p2 - 1)) <= 1e-14


def test_mean_gain_of_the_derivatives_is_k_v(P):
    """The same through the model: a symmetric central difference of p_d_dot in u at the home
    pose (what fmi2GetDirectionalDerivative returns, 8.3).  Each side is linear in V (the flows
    are a q with q independent of V), so the central difference is the mean of the one-sided
    slopes exactly, up to rounding of p_d_dot ~ 1e6 Pa/s over 2h = 2e-3 V: 1e-10 relative.
    The state matrix rows at rest do not see the valve (flows vanish at V = 0)."""
    x0 = ref.initial_state(P)
    p1 = ref.load_params(valveModel=1)
    h = 1e-3
    for leg in range(6):
        e = np.zeros(6)
        e[leg] = h
        g2 = (ref.derivatives(P, x0, e) - ref.derivatives(P, x0, -e)) / (2 * h)
        g1 = (ref.derivatives(p1, x0, e) - ref.derivatives(p1, x0, -e)) / (2 * h)
        k = 5 * leg
        assert abs(g2[k] / g1[k] - 1) <= 1e-8 + 1e-10, leg      # XML C_v: 8 digits (see above)
        others = np.delete(g2, k)
        assert np.all(others == 0.0)                            # u enters p_d_dot only
    assert np.array_equal(ref.derivatives(P, x0, np.zeros(6)), ref.derivatives(p1, x0, np.zeros(6)))


# ----------------------------------------------------------------------------- 7.3 z_dom, s. 11
def test_domain_indicator(P):
    """z_dom = min over legs of (min(p_p, p_n) - p_floor)/p_atm, (d - d_lo)/stroke,
    (d_hi - d)/stroke (7.3), exactly, and its zero at p = p_floor and d = d_lo, d_hi."""
    x0 = ref.initial_state(P)
    L = P["d_max"] - P["d_min"]
    pp, pn = P["p_m"] + x0[0::5] / 2, P["p_m"] - x0[0::5] / 2
    want = min(np.min((np.minimum(pp, pn) - 0.01 * P["p_atm"]) / P["p_atm"]),
               np.min((x0[3::5] - (P["d_min"] - 0.05 * L)) / L),
               np.min((P["d_max"] + 0.05 * L - x0[3::5]) / L))
    assert ref.domain_indicator(P, x0) == want
    x = x0.copy()
    x[5 * 2] = 2 * (P["p_m"] - 0.01 * P["p_atm"])          # leg 3: p_n = p_floor
    assert abs(ref.domain_indicator(P, x)) <= 1e-15
    assert "leg 3" in ref.hybrid.domain_reason(P, x) and "p_n" in ref.hybrid.domain_reason(P, x)
    x = x0.copy()
    x[5 * 4 + 3] = P["d_max"] + 0.05 * L                   # leg 5 at d_hi
    assert abs(ref.domain_indicator(P, x)) <= 1e-15
    assert "leg 5" in ref.hybrid.domain_reason(P, x) and "upper" in ref.hybrid.domain_reason(P, x)


def test_paper_valve_held_open_ends_cleanly_at_the_domain_end():
    """s. 11 with the issue's case: valveModel 1, u[1] = 10 V held from rest.  The ideal source
    pumps until p_n of leg 1 reaches p_floor; the simulation returns (no exception) with the
    grid points before the stop, a last row at the root, terminated = True and the reason
    (leg 1, p_n, what to change).  At the stop z_dom = 0 to brentq's tolerance on the dense
    output: |p_n - p_floor| <= 1e-6 p_atm (z_dom's slope is ~1e2 1/s, brentq's time tolerance
    4 eps t; the bound is the interpolant's error at rtol 1e-8, generous)."""
    p1 = ref.load_params(valveModel=1, frictionModel=1)
    DT = 5e-3
    t = np.round(np.arange(0.0, 0.5 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 10.0
    r = ref.simulate(p1, t, U, rtol=1e-8)
    assert r["terminated"] is True
    ts = r["t_stop"]
    assert 0.1 < ts < 0.4 and r["t"][-1] == ts
    assert np.array_equal(r["t"][:-1], t[t < ts])
    assert "leg 1" in r["reason"] and "p_n" in r["reason"] and "p_m" in r["reason"]
    p_floor = 0.01 * p1["p_atm"]
    assert abs(r["leg[1].p_n"][-1] - p_floor) <= 1e-6 * p1["p_atm"]
    assert np.all(r["leg[1].p_n"][:-1] > p_floor)
    # the physical valve (default) holds the same command: no stop, p_n stays >= p_atm
    r2 = ref.simulate(ref.load_params(frictionModel=1), t, U, rtol=1e-8)
    assert r2["terminated"] is False and len(r2["t"]) == len(t)
    # p_n exhausts towards p_atm (measured minimum 99577 Pa: 423 Pa below it, the transient
    # overshoot of model.md 8.4); 0.5 p_atm separates it from the paper valve's p_floor
    assert np.min(r2["leg[1].p_n"]) > 0.5 * p1["p_atm"]


@pytest.mark.parametrize("sign", [1, -1])
def test_saturation_limits_for_a_piston_at_its_end_stop(P, sign):
    """8.4: a piston held at its end stop (x_pos = stroke for V = +u_max, 0 for -u_max;
    x_pos_dot = 0) with the valve saturated: p_d_dot = gamma1 R_g T_s (mdot_p/v_p - mdot_n/v_n)
    alone, integrated from the home pose's p_d0 by scipy's Radau (rtol 1e-10, atol 1e-6 Pa)
    for 0.5 s.  Both flows stop where p_p = p_s and p_n = p_atm (V > 0; the mirror image for
    V < 0), i.e. p_d = +-(p_s - p_atm), and p_p = p_m + p_d/2 meets both limits because p_m is
    their mean.  The approach is laminar (linear), with rate gamma1 R_g T_s K psi_lam /
    (1 - r_lam) / 2 (1/v_p + 1/v_n) ~ 3e2 1/s, so after 0.5 s the remaining error is far below
    the 1e-3 Pa (1e-8 of p_atm) asserted, which is the solver's tolerance."""
    from scipy.integrate import solve_ivp
    x0 = ref.initial_state(P)
    L = P["d_max"] - P["d_min"]
    xs = L if sign > 0 else 0.0
    V = sign * P["u_max"]
    sol = solve_ivp(lambda t, y: [float(legs.pressure_rate(P, y[0], xs, 0.0, V))], (0.0, 0.5),
                    [x0[0]], method="Radau", rtol=1e-10, atol=1e-6, dense_output=False)
    assert sol.status == 0
    p_d = sol.y[0, -1]
    pp, pn = legs.chamber_pressures(P, p_d)
    hi, lo = (pp, pn) if sign > 0 else (pn, pp)
    assert abs(hi - P["p_s"]) <= 1e-3 and abs(lo - P["p_atm"]) <= 1e-3, (pp, pn)
    # the flows vanish there (laminar slope ~5e-7 kg/(s.Pa) times 1e-3 Pa)
    mp, mn, ms = legs.mass_flows(P, p_d, V)
    assert max(abs(mp), abs(mn), abs(ms)) <= 1e-9
    # never beyond the limits on the way (charging from below, exhausting from above)
    pps, pns = legs.chamber_pressures(P, sol.y[0])
    assert np.all((pps <= P["p_s"] + 1e-3) & (pns >= P["p_atm"] - 1e-3)) if sign > 0 else \
        np.all((pns <= P["p_s"] + 1e-3) & (pps >= P["p_atm"] - 1e-3))
