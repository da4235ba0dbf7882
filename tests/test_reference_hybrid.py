"""The hybrid reference (docs/model.md ss. 6-7): stick-slip modes, end-stop contact flags, the
18 event indicators, the event iteration and the event-driven simulation.

Every tolerance is stated with its reason.  Runtimes (2-core machine): about 20 s in all, most of
it in the sine (b) and end-stop (c) simulations.
"""
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import reference as ref                      # noqa: E402
from reference import legs                   # noqa: E402
from reference.model import ode_jacobian     # noqa: E402

MD = ROOT / "modelDescription" / "modelDescription.xml"


@pytest.fixture(scope="module")
def P():
    return ref.load_params()


@pytest.fixture(scope="module")
def P1():
    """The paper valve (valveModel = 1): the analytic breakaway time of breakaway_time() holds
    for its ideal flow source k_v V only (the physical valve's flow depends on the pressures)."""
    return ref.load_params(valveModel=1)


def stroke(p):
    return p["d_max"] - p["d_min"]


def breakaway_time(p, x0, t, V):
    """Analytic breakaway time of leg 1 from the equilibrium x0 under the held valve voltages V
    (saturated; row k on [t_k, t_k+1)), all other valves closed.

    While every piston is stuck and the platform is at rest (the rods see fixed piston positions,
    so nothing moves), v_p and v_n are constant and
        p_d_dot = gamma1 R_g T_s k_v V (1/v_p + 1/v_n) =: kappa V,   F_app = A_pn (p_d - p_d0).
    With V piecewise constant, F_app(t) = A_pn kappa I(t), I(t) = int_0^t V exactly:
        I(t_m) = sum_{j<m} V_j (t_{j+1} - t_j),  I(t) = I(t_m) + V_m (t - t_m) on [t_m, t_m+1).
    Breakaway is |F_app| = F_s0, i.e. |I(t)| = I* = F_s0 / (A_pn kappa), in the first interval m
    where |I| reaches I*:  t_b = t_m + (sgn(V_m) I* - I(t_m)) / V_m.
    Returns (t_b, dF_app/dt at t_b, kappa, I on the grid)."""
    vp, vn = legs.chamber_volumes(p, x0[1])
    kappa = p["gamma1"] * p["R_g"] * p["T_s"] * p["k_v"] * (1.0 / vp + 1.0 / vn)
    Istar = p["F_s0"] / (p["A_pn"] * kappa)
    I = np.concatenate([[0.0], np.cumsum(V[:-1] * np.diff(t))])
    m = int(np.nonzero(np.abs(I) >= Istar)[0][0]) - 1
    tb = t[m] + (np.sign(V[m]) * Istar - I[m]) / V[m]
    assert t[m] <= tb <= t[m + 1]
    return tb, p["A_pn"] * kappa * abs(V[m]), kappa, I


def leg_events(res, leg):
    return [(t, k) for t, l, k in res["events"] if l == leg]


# ----------------------------------------------------------------------------- parameters
def test_frictionModel_parameter(P, tmp_path):
    """frictionModel is read as an int (XML start 2), overridable, range-checked, and defaults to
    2 when an (older) modelDescription lacks it."""
    assert P["frictionModel"] == 2 and type(P["frictionModel"]) is int
    p1 = ref.load_params(frictionModel=1)
    assert p1["frictionModel"] == 1 and type(p1["frictionModel"]) is int
    assert p1["F_s0"] == P["F_s0"]
    with pytest.raises(ValueError):
        ref.load_params(frictionModel=3)
    with pytest.raises(ValueError):
        ref.load_params(frictionModel=1.5)
    s = MD.read_text()
    i = s.index('<ScalarVariable name="frictionModel"')
    j = s.index("</ScalarVariable>", i) + len("</ScalarVariable>")
    old = tmp_path / "md_without_frictionModel.xml"
    old.write_text(s[:i] + s[j:])
    q = ref.load_params(md_path=str(old))
    assert q["frictionModel"] == 2
    assert ref.load_params(md_path=str(old), frictionModel=1)["frictionModel"] == 1


# ----------------------------------------------------------------------------- modes, indicators
def test_initial_modes_indicators_and_noop_event(P):
    """At the equilibrium every piston is stuck (F_app = 0 to rounding of ~100 N rod forces:
    < 1e-9 N), no contact flag is set, the indicators are those of s. 7.3 exactly, and the event
    iteration at t = 0 is a no-op (x unchanged bit for bit, changed_states False)."""
    x0 = ref.initial_state(P)
    m = ref.initial_modes(P, x0)
    assert np.all(m.mode == ref.STUCK) and not m.lower.any() and not m.upper.any()
    F_app = ref.applied_forces(P, x0, m)
    assert np.max(np.abs(F_app)) < 1e-9
    g19 = ref.event_indicators(P, x0, np.zeros(6), np.zeros(3), np.zeros(3), m)
    assert g19.shape == (31,) and ref.N_INDICATORS == 31          # 19 + 12 joint indicators (issue 28)
    assert g19[18] == ref.domain_indicator(P, x0) > 0.0          # z_dom (s. 7.3), inside
    g = g19[:18].reshape(6, 3)
    assert np.array_equal(g[:, 0], P["F_s0"] - np.abs(F_app))
    assert np.array_equal(g[:, 1], x0[1::5])
    assert np.array_equal(g[:, 2], stroke(P) - x0[1::5])
    x1, m1, changed = ref.handle_event(P, x0, np.zeros(6), np.zeros(3), np.zeros(3), m)
    assert np.array_equal(x1, x0) and m1 == m and changed is False
    # frictionModel 1: no friction modes, friction indicators 1
    p1 = ref.load_params(frictionModel=1)
    m1 = ref.initial_modes(p1, x0)
    assert np.all(m1.mode == ref.SMOOTH)
    assert np.all(ref.event_indicators(p1, x0, modes=m1)[0:18:3] == 1.0)
    # outputs: stuck flags with modes; F_fr of a stuck piston = F_app (static friction)
    out = ref.outputs(P, x0, m)
    assert all(out[f"leg[{i}].stuck"] == 1.0 for i in range(1, 7))
    assert np.array_equal([out[f"leg[{i}].F_fr"] for i in range(1, 7)], F_app)
    assert all(ref.outputs(P, x0)[f"leg[{i}].stuck"] == 0.0 for i in range(1, 7))


def test_modes_none_is_smooth_model_with_position_contacts(P):
    """derivatives(modes=None) (the pre-hybrid model) equals frictionModel 1 with the contact
    flags set from the position, also with pistons beyond both ends of the stroke: the same
    formulas in a different order of operations (1e-12 relative of the largest derivative of each
    kind).  With stick-slip modes a stuck piston has der(x_pos) = der(x_pos_dot) = 0 exactly."""
    rng = np.random.default_rng(3)
    p1 = ref.load_params(frictionModel=1)
    L = stroke(P)
    x0 = ref.initial_state(P)
    for trial in range(20):
        x = x0.copy()
        x[0::5] += rng.uniform(-2e4, 2e4, 6)
        x[2::5] = rng.uniform(-0.05, 0.05, 6)
        x[4::5] = rng.uniform(-0.05, 0.05, 6)
        x[1::5] = np.where(rng.random(6) < 0.3, rng.choice([-1e-4, L + 1e-4], 6), x[1::5])
        x[3::5] = x[1::5] + P["d_min"] + rng.uniform(-1e-4, 1e-4, 6)
        lower, upper = x[1::5] < 0, x[1::5] > L
        m = ref.Modes(np.full(6, ref.SMOOTH), lower, upper)
        u = rng.uniform(-3, 3, 6)
        a = ref.derivatives(P, x, u).reshape(6, 5)
        b = ref.derivatives(p1, x, u, modes=m).reshape(6, 5)
        scale = np.max(np.abs(a), axis=0) + 1e-30
        assert np.all(np.max(np.abs(a - b), axis=0) <= 1e-12 * scale)
        ms = ref.Modes(np.where(rng.random(6) < 0.5, ref.STUCK, ref.SLIP_POS), lower, upper)
        xs = x.copy()
        xs[2::5] = np.where(ms.mode == ref.STUCK, 0.0, np.abs(xs[2::5]))
        c = ref.derivatives(P, xs, u, modes=ms).reshape(6, 5)
        st = ms.mode == ref.STUCK
        assert np.all(c[st, 1] == 0.0) and np.all(c[st, 2] == 0.0)


def test_handle_event_rules(P):
    """s. 7.4 rule by rule on constructed states (leg 1; F_app shifted through p_d)."""
    x0 = ref.initial_state(P)
    A, Fs, L = P["A_pn"], P["F_s0"], stroke(P)
    stuck = ref.Modes(np.zeros(6), np.zeros(6), np.zeros(6))

    def with_leg1(dp=0.0, x_pos=None, v=0.0):
        """x0 with leg 1's p_d shifted by dp, its piston at x_pos (d moved with it, so the rod
        deflection and F_app stay those of x0 + the dp shift) and velocity v."""
        x = x0.copy()
        x[0] += dp
        if x_pos is not None:
            x[3] += x_pos - x[1]
            x[1] = x_pos
        x[2] = v
        return x

    # breakaway at |F_app| >= F_s0 (exactly F_s0 counts), direction sgn(F_app)
    for dF, want in [(Fs + 1.0, ref.SLIP_POS), (-(Fs + 1.0), ref.SLIP_NEG)]:
        x = with_leg1(dp=dF / A)
        x1, m1, changed = ref.handle_event(P, x, modes=stuck)
        assert m1.mode[0] == want and np.all(m1.mode[1:] == ref.STUCK)
        assert np.array_equal(x1, x)          # v stays 0
        assert changed is True                # 2nd sweep: new slip at v = 0 -> "x_pos_dot := 0"
    x = with_leg1(dp=0.9 * Fs / A)
    assert ref.handle_event(P, x, modes=stuck)[1] == stuck
    # slip+ reaching v <= 0: stick below F_s0, reversal at F_app <= -F_s0; v := 0 either way
    slip = ref.Modes([ref.SLIP_POS] + [ref.STUCK] * 5, np.zeros(6), np.zeros(6))
    for dF, want, kind in [(5.0, ref.STUCK, "stick"), (-(Fs + 2.0), ref.SLIP_NEG, "reversal")]:
        x = with_leg1(dp=dF / A, v=-1e-7)
        x1, m1, changed = ref.handle_event(P, x, modes=slip)
        assert m1.mode[0] == want and x1[2] == 0.0 and changed is True
        assert np.array_equal(np.delete(x1, 2), np.delete(x, 2))
    # slip+ still moving forward: nothing
    x = with_leg1(v=1e-3)
    x1, m1, changed = ref.handle_event(P, x, modes=slip)
    assert m1 == slip and np.array_equal(x1, x) and changed is False
    # contact flags: set at x < 0 or (x = 0, moving in); cleared at x > 0 or (x = 0, moving out)
    cases = [(-1e-6, 0.0, False, True), (0.0, -1e-3, False, True), (0.0, 0.0, False, False),
             (0.0, 1e-3, True, False), (1e-6, 0.0, True, False), (0.0, -1e-3, True, True)]
    for xp, v, before, after in cases:
        m = ref.Modes([ref.SLIP_POS if v > 0 else ref.SLIP_NEG if v < 0 else ref.STUCK] + [0] * 5,
                      [before] + [False] * 5, np.zeros(6))
        x = with_leg1(x_pos=xp, v=v)
        assert ref.handle_event(P, x, modes=m)[1].lower[0] == after, (xp, v, before)
    for xp, v, before, after in [(L + 1e-6, 0.0, False, True), (L, 1e-3, False, True),
                                 (L - 1e-6, 0.0, True, False), (L, -1e-3, True, False)]:
        m = ref.Modes([ref.SLIP_POS if v > 0 else ref.SLIP_NEG if v < 0 else ref.STUCK] + [0] * 5,
                      np.zeros(6), [before] + [False] * 5)
        x = with_leg1(x_pos=xp, v=v)
        assert ref.handle_event(P, x, modes=m)[1].upper[0] == after, (xp, v, before)
    # post-condition the restart scheme relies on: after the iteration no indicator is negative
    rng = np.random.default_rng(5)
    for _ in range(200):
        x = x0.copy()
        x[0::5] += rng.uniform(-1.5, 1.5, 6) * Fs / A
        x[1::5] = rng.choice([-1e-5, 0.0, 0.1, L, L + 1e-5], 6)
        x[3::5] = x0[3::5] + (x[1::5] - x0[1::5])
        x[2::5] = rng.choice([-1e-3, 0.0, 1e-3], 6)
        m = ref.Modes(rng.choice([ref.STUCK, ref.SLIP_POS, ref.SLIP_NEG], 6),
                      rng.random(6) < 0.5, rng.random(6) < 0.5)
        x1, m1, _ = ref.handle_event(P, x, modes=m)
        assert np.all(ref.event_indicators(P, x1, modes=m1) >= 0.0)


# ----------------------------------------------------------------------------- (a) breakaway
def test_slow_ramp_breakaway_time_is_analytic(P1):
    """(a) Valve 1 ramps at 1 V/s (held on a 1 ms grid) from rest.  Until the applied force
    reaches F_s0 every piston stays stuck: x_pos bit-identical, x_pos_dot exactly 0, stuck = 1.
    The breakaway is the first event and its time equals the exact staircase integral
    (breakaway_time).  Tolerance 1e-12 s: p_d is piecewise linear and Radau integrates it exactly
    (to rounding, ~1e-14 N in A p_d); the only other terms of F_app that move are c_rod d_dot and
    k_rod d, driven by the equilibrium residual (|d_dot| < 1e-14 m/s -> < 2e-11 N); at
    dF_app/dt ~ 200 N/s that is < 1e-13 s, plus brentq's 4 eps t ~ 3e-16 s (measured: 4e-16 s)."""
    h = 1e-3
    t = np.round(np.arange(0.0, 0.31 + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 1.0 * t
    x0 = ref.initial_state(P1)
    res = ref.simulate(P1, t, U, rtol=1e-9)
    tb_exact, rate, kappa, I = breakaway_time(P1, x0, t, np.clip(U[:, 0], -P1["u_max"], P1["u_max"]))
    assert res["events"][0][1:] == (1, "breakaway")
    tb = res["events"][0][0]
    print(f"breakaway t = {tb!r} s, analytic {tb_exact!r} s, diff {tb - tb_exact:.2e} s, "
          f"dF_app/dt = {rate:.1f} N/s")
    assert abs(tb - tb_exact) < 1e-12
    before = t < tb
    X = res["x"]
    assert np.all(X[before][:, 1::5] == x0[1::5])            # every piston, bit for bit
    assert np.all(X[before][:, 2::5] == 0.0)
    assert np.all(res["leg[1].stuck"][before] == 1.0)
    assert np.all(X[before][:, 3::5] == x0[3::5])            # the platform does not move
    # after it, leg 1 slips outwards (slip+: p_d rose)
    after = t > tb
    assert np.all(res["leg[1].stuck"][after] == 0.0)
    assert np.all(X[after][:, 2] > 0.0) and X[-1, 1] > x0[1]
    # on the grid before t_b, F_app = A_pn (p_d - p_d0) is the exact staircase integral A kappa I:
    # rounding of p_d (ulp ~1.5e-11 Pa) accumulated over 300 intervals is < 1e-8 Pa -> 1e-9 N
    F_app = P1["A_pn"] * (X[before, 0] - x0[0])
    assert np.max(np.abs(F_app - P1["A_pn"] * kappa * I[before])) < 1e-9
    assert np.max(F_app) < P1["F_s0"]


# ----------------------------------------------------------------------------- (b) sine
def test_reversing_sine_stick_slip_pattern(P1):
    """(b) u1 = 1.5 V sin(2 pi 2 Hz t), held on a 2 ms grid, 0.9 s, rtol 1e-8.
    Measured: 28 events (leg 1: 4 breakaways, 3 sticks; legs 2-6 stick and slip as the platform
    moves), shortest spacing of two events of one leg 3.3 ms, runtime ~10 s.
    Asserted: the first event is leg 1's breakaway at the analytic time (as in (a), 1e-12 s); leg
    1 alternates breakaway/stick, slipping in alternating directions; it sticks once per half
    period of the command, within the quarter period after the command reverses (the piston
    lags the force); while stuck its x_pos is constant and x_pos_dot exactly 0 on the grid; no
    chattering: at most 60 events per second in all (2x measured) and no two events of one leg
    closer than 0.5 ms."""
    h, T, f = 2e-3, 0.9, 2.0
    t = np.round(np.arange(0.0, T + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 1.5 * np.sin(2 * np.pi * f * t)
    x0 = ref.initial_state(P1)
    res = ref.simulate(P1, t, U, rtol=1e-8)
    ev = res["events"]
    counts = {}
    for _, leg, kind in ev:
        counts[(leg, kind)] = counts.get((leg, kind), 0) + 1
    print(f"{res['n_events']} events in {T} s: {sorted(counts.items())}")
    assert res["n_events"] == len(ev)
    assert [e[0] for e in ev] == sorted(e[0] for e in ev)
    tb_exact = breakaway_time(P1, x0, t, U[:, 0])[0]
    assert ev[0][1:] == (1, "breakaway") and abs(ev[0][0] - tb_exact) < 1e-12
    e1 = leg_events(res, 1)
    kinds = [k for _, k in e1]
    assert kinds == ["breakaway", "stick"] * (len(kinds) // 2) + ["breakaway"] * (len(kinds) % 2)
    sticks = [tt for tt, k in e1 if k == "stick"]
    breaks = [tt for tt, k in e1 if k == "breakaway"]
    # command reversals at n/(2f); each is followed by exactly one stick within 1/(4f)
    n_rev = int(np.floor(T * 2 * f - 1e-9))
    expected = [n / (2 * f) for n in range(1, n_rev + 1) if n / (2 * f) + 1 / (4 * f) <= T]
    assert len(sticks) >= len(expected)
    for n, tr in enumerate(expected):
        assert tr < sticks[n] < tr + 1 / (4 * f), (n, sticks[n])
    X = res["x"]
    dirs = []
    for tt in breaks:
        k = int(np.searchsorted(t, tt, side="right"))
        dirs.append(np.sign(X[k, 2]))
    assert all(d != 0 for d in dirs) and all(a == -b for a, b in zip(dirs, dirs[1:]))
    for ts, tb in zip(sticks, breaks[1:]):
        inside = (t > ts) & (t < tb)
        assert np.all(X[inside, 2] == 0.0) and np.all(X[inside, 1] == X[inside, 1][0])
        assert np.all(res["leg[1].stuck"][inside] == 1.0)
    assert res["n_events"] <= 60 * T
    for leg in range(1, 7):
        tl = [tt for tt, _ in leg_events(res, leg)]
        if len(tl) > 1:
            assert np.min(np.diff(tl)) > 5e-4, leg


# ----------------------------------------------------------------------------- (c) end stop
def test_end_stop_penetration_bounded(P):
    """(c) Leg 1 starts 13 mm above its lower stop (pose0.z = 0.455 m) and is driven down at
    -4 V, then +4 V from 80 ms; 0.25 ms grid, rtol 1e-8.  It hits the stop (contact_lower_on) at
    ~0.5 m/s, bounces (the platform rebounds on the rods) and leaves it again (contact_lower_off).
    Penetration bound by energy: with F_max = max |A_pn p_d - F_rod| (everything on the piston
    but stop and friction; friction only dissipates while slipping) and v_imp the speed at
    contact, the first penetration obeys 1/2 k d^2 <= 1/2 M_p v_imp^2 + F_max d; a piston stuck
    inside holds |F_app| < F_s0, i.e. k d < F_max + F_s0, and a restart from rest reaches at most
    2 F_max / k.  All are below (2 F_max + F_s0)/k_stop + v_imp sqrt(M_p/k_stop).  F_max and the
    penetration are sampled on the grid: the contact oscillation (~3000 rad/s, 2 ms period, 8
    samples) is under-sampled by at most 1 - cos(pi/8) < 8 %, hence F_max x 1.1.
    Measured: penetration 0.269 mm, F_max / k_stop 0.269 mm, bound 0.76 mm."""
    p = ref.load_params(**{"pose0.z": 0.455})
    h, T = 2.5e-4, 0.12
    t = np.round(np.arange(0.0, T + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = np.where(t < 0.08, -4.0, 4.0)
    res = ref.simulate(p, t, U, rtol=1e-8)
    X = res["x"]
    e1 = leg_events(res, 1)
    on = [tt for tt, k in e1 if k == "contact_lower_on"]
    off = [tt for tt, k in e1 if k == "contact_lower_off"]
    assert on and off and on[0] < off[0]
    assert not any(k.startswith("contact_upper") for _, _, k in res["events"])
    k_on = int(np.searchsorted(t, on[0]))
    v_imp = abs(X[k_on - 1, 2])
    F_max = 1.1 * np.max(np.abs(p["A_pn"] * X[:, 0] - res["leg[1].F"]))
    ks = p["k_stop"]
    bound = (2 * F_max + p["F_s0"]) / ks + v_imp * np.sqrt(p["M_p"] / ks)
    pen = -np.min(X[:, 1])
    print(f"v_imp {v_imp:.3f} m/s, penetration {pen * 1e3:.4f} mm, F_max/k_stop "
          f"{F_max / 1.1 / ks * 1e3:.4f} mm, bound {bound * 1e3:.4f} mm, events {res['n_events']}")
    assert 0.0 < pen <= bound
    # contact is event-switched: on the grid, x_pos < 0 only between an 'on' and the next 'off'
    inside = np.zeros(len(t), dtype=bool)
    for a, b in zip(on, off + [np.inf]):
        inside |= (t > a) & (t < b)
    assert np.all(inside[X[:, 1] < 0.0])
    assert np.all(X[:, 1::5] <= stroke(p))


# ----------------------------------------------------------------------------- (d) smooth model
def test_frictionModel_1_reproduces_pre_hybrid_smooth_model():
    """(d) frictionModel = 1, valve steps on legs 1 and 4 and an external force, 60 ms on a 1 ms
    grid, no end stop reached: the event-driven simulate (no events at all) against a plain
    solve_ivp(Radau) of derivatives(modes=None) -- the pre-hybrid model -- interval by interval.
    Both integrate the same ODE at rtol 1e-9 with different Newton convergence tests (the
    reference's solvers.RadauFloor vs scipy's), so they agree to their global errors: 1e-7 of the
    nominal (measured 1.1e-10).  The smooth law really acts: the pistons creep (x_pos_dot != 0)."""
    p = ref.load_params(frictionModel=1)
    h, T = 1e-3, 0.06
    t = np.round(np.arange(0.0, T + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = np.where(t >= 0.005, 2.0, 0.0)
    U[:, 3] = np.where(t >= 0.02, -1.5, 0.0)
    U[:, 6] = np.where(t >= 0.03, 40.0, 0.0)
    res = ref.simulate(p, t, U, rtol=1e-9)
    assert res["n_events"] == 0 and res["events"] == []
    assert np.all(res["leg[1].stuck"] == 0.0)
    nom = np.asarray(ref.state_nominals())
    x = ref.initial_state(p)
    Xs = [x]
    for k in range(len(t) - 1):
        u, Fe, Me = U[k, :6], U[k, 6:9], U[k, 9:12]
        sol = solve_ivp(lambda tt, xx: ref.derivatives(p, xx, u, Fe, Me), (t[k], t[k + 1]), x,
                        method="Radau", rtol=1e-9, atol=1e-9 * nom,
                        jac=lambda tt, xx: ode_jacobian(p, xx, u, Fe, Me)[0])
        assert sol.status == 0
        x = sol.y[:, -1]
        Xs.append(x)
    Xs = np.array(Xs)
    err = np.max(np.abs(Xs - res["x"]) / nom)
    print(f"frictionModel 1 vs pre-hybrid smooth model: max |dx|/nominal = {err:.2e}")
    assert err < 1e-7
    assert np.ptp(res["x"][:, 1]) > 1e-4 and np.all(res["x"][t >= 0.01, 2::5] != 0.0)
    L = stroke(p)
    assert np.all((res["x"][:, 1::5] > 0) & (res["x"][:, 1::5] < L))
