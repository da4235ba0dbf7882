"""The physical valve (docs/model.md 8, valveModel = 2, the default): the FMU (C) against the
independent Python reference (reference/, written from docs/model.md alone): derivatives,
flows and the 31 event indicators at random states, trajectories on identical held inputs
(ME through stewartpneumatic.simulate_held, the exact-hold driver of the other comparisons),
the pressures at saturation against their analytic limit, and the domain end (s. 11)."""
import ctypes
import os

import numpy as np
import pytest

import reference as ref
from harness import INPUT_NAMES, Instance
from stewartpneumatic import simulate_held
from test_fmu_vs_reference import random_state
from test_fmu_vs_reference_hybrid import _compare_events, fmu_events

SMOOTH = {"frictionModel": 1}
RNG_SEED = 20261216
LEG_NAMES = ("d", "F", "p_p", "p_n", "mdot_p", "mdot_n")
FLOW_OUT = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("mdot_p", "mdot_n")] + ["mdot_supply"]
OTHER_OUT = ([f"pose.{n}" for n in ("x", "y", "z", "alpha", "beta", "gamma")]
             + [f"leg[{i}].{n}" for i in range(1, 7) for n in ("d", "F", "p_p", "p_n")])


def random_inputs(rng, n):
    """Valve commands beyond saturation (+-12 V) with one valve closed and, every third draw n,
    one just open (+-1e-9 V: the orifice law at a vanishing opening); a random wrench."""
    u = rng.uniform(-12, 12, 6)
    u[rng.integers(0, 6)] = 0.0
    if n % 3 == 0:
        u[rng.integers(0, 6)] = 1e-9 * rng.choice([-1, 1])
    return u, rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)


def _pressure_draws(rng, P):
    """p_d per leg: mostly random within +-7.5e5 Pa (chambers from 2.5e4 to 7.75e5 Pa: reverse
    flow into the supply above p_s, air drawn in below p_atm), some on the region boundaries of
    the orifice law (a chamber at r = r_lam and r = b_cr of a path, exactly at p_s or p_atm), and
    chambers at 0, -0.05 and -0.6 p_atm, where docs/model.md 11 evaluates the equations'
    continuous extension (a solver's trial step beyond the domain event)."""
    p_m, p_s, p_atm = P["p_m"], P["p_s"], P["p_atm"]
    special = [2 * (p_s - p_m), 2 * (p_s * P["r_lam"] - p_m), 2 * (p_s * P["b_cr"] - p_m),
               2 * (p_m - p_atm), 2 * (p_m - p_atm / P["r_lam"]), 2 * (p_m - p_atm / P["b_cr"]),
               2 * (p_s * 0.9999 - p_m),
               # a chamber at 0 and below: the continuous extension of model.md s. 11
               2 * p_m, 2 * (p_m + 0.05 * p_atm), 2 * (p_m + 0.6 * p_atm)]
    pd = rng.uniform(-7.5e5, 7.5e5, 6)
    k = rng.integers(0, 3)
    pd[:k] = rng.choice(special, k) * rng.choice([-1, 1], k)
    return pd


@pytest.fixture(scope="module")
def inst(smooth_me):
    return smooth_me


def test_valve_defaults_in_fmu(inst):
    """The FMU declares the parameters of s. 8 with the reference's values (both read the XML),
    and valveModel = 2 is the default."""
    P = ref.load_params()
    assert inst.fmu.getInteger([inst.vr["valveModel"]])[0] == 2 == P["valveModel"]
    for n in ("p_s", "p_atm", "C_v", "b_cr", "r_lam", "rho_0", "T_0"):
        assert inst.get(n)[0] == P[n], n


def test_derivatives_and_flows_match_reference(inst):
    """300 random states (as test_fmu_vs_reference, with chamber pressures over the whole range
    of the orifice law, see _pressure_draws) and valve commands (beyond saturation, exactly 0,
    and tiny, 1e-9 V, where the opening is 1e-10). Derivatives: 1e-10 relative to the largest of
    the same kind (the bound of the paper-valve comparison, justified there). Flows: 1e-12 of
    the full-opening choked flow K p_s (6.7e-3 kg/s): both evaluate the same closed form, and the
    ellipse's sqrt(1 - s^2) near r_lam amplifies rounding by s^2 / (1 - s^2) < 400."""
    P = ref.load_params(**SMOOTH)
    rng = np.random.default_rng(RNG_SEED)
    K = ref.valve.conductance_K(P)
    fscale = K * P["p_s"]
    for n in range(300):
        _, x = random_state(rng)
        x[0::5] = _pressure_draws(rng, P)
        u, F_ext, M_ext = random_inputs(rng, n)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, *F_ext, *M_ext])))
        inst.set_states(x)
        a = inst.derivatives().reshape(6, 5)
        b = ref.derivatives(P, x, u, F_ext, M_ext).reshape(6, 5)
        scale = np.max(np.abs(b), axis=0)
        assert np.all(np.max(np.abs(a - b), axis=0) <= 1e-10 * scale), (x[0::5], u, (a - b) / scale)
        o = ref.outputs(P, x, u=u)
        got = inst.get(*FLOW_OUT)
        want = np.array([o[k] for k in FLOW_OUT])
        assert np.all(np.abs(got - want) <= 1e-12 * fscale), \
            [(k, g, w) for k, g, w in zip(FLOW_OUT, got, want) if abs(g - w) > 1e-12 * fscale]
        got = inst.get(*OTHER_OUT)
        want = np.array([o[k] for k in OTHER_OUT])
        assert np.all(np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want)))
    inst.set_named(dict(zip(INPUT_NAMES, [0.0] * 12)))


def test_event_indicators_match_reference(fmu_path):
    """The 31 indicators (docs/model.md 7.3) at 100 random states in the initial modes (stuck,
    no contact), with the pressures of _pressure_draws so that z_dom's minimum is sometimes a
    chamber pressure, sometimes a leg length: each kind within 1e-9 of its largest value (the
    bound of the 18-indicator comparison, justified there); z_dom is O(1) and computed from the
    same states by the same formula, so 1e-12 absolute; the joints' within 1e-11 (the poses'
    forward-kinematics tolerance, test_fmu_vs_reference_joints)."""
    P = ref.load_params()
    inst = Instance(fmu_path)
    inst.initialize()
    x0 = inst.states()
    modes = ref.initial_modes(P, x0)
    rng = np.random.default_rng(RNG_SEED + 1)
    which = set()
    for _ in range(100):
        _, x = random_state(rng)
        x[2::5] = 0.0
        x[0::5] = _pressure_draws(rng, P)
        u = rng.uniform(-5, 5, 6)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, 0, 0, 0, 0, 0, 0])))
        inst.set_states(x)
        zc = (ctypes.c_double * 31)()
        inst.fmu.fmi2GetEventIndicators(inst.fmu.component, zc, 31)
        z = np.array(zc)
        zr = ref.event_indicators(P, x, u, (0, 0, 0), (0, 0, 0), modes)
        assert zr.shape == (31,)
        assert np.max(np.abs(z[19:] - zr[19:])) <= 1e-11, (z[19:], zr[19:])
        for k in range(3):
            scale = np.max(np.abs(zr[k:18:3]))
            assert np.max(np.abs(z[k:18:3] - zr[k:18:3])) <= 1e-9 * scale, (k, z[k:18:3], zr[k:18:3])
        assert abs(z[18] - zr[18]) <= 1e-12, (z[18], zr[18], x[0::5])
        which.add(int(np.argmin(ref.hybrid.domain_terms(P, x)) % 3))
    assert which >= {0, 1}          # both the pressure and the leg-length terms were the minimum
    inst.free()


# ---- trajectories --------------------------------------------------------------------------
# The exact-hold driver (simulate_held: fmpy's CVODE through FMU2Model, each input row held on
# [t_k, t_k+1), rtol 1e-9) against reference.simulate (Radau, rtol 1e-8), as in
# test_fmu_vs_reference.py (smooth friction) and test_fmu_vs_reference_hybrid.py (stick-slip).
DT = 1e-3
TRAJ_OUT = OTHER_OUT + FLOW_OUT


def _valve_scenario(name):
    """'saturated step': valve 1 at 12 V (beyond u_max = 10 V) from 20 ms, 0.25 s: leg 1's
    piston runs 0.16 m out against the platform. 'random': all six valves uniform in
    [-u_max, u_max], a new value every 10 ms (seed 8), 0.15 s. 'reversing sine': valve 1 at
    10 V sin(2 pi 4 Hz t), 0.3 s: two reversals at full opening."""
    if name == "saturated step":
        t = np.round(np.arange(0.0, 0.25 + DT / 2, DT), 12)
        U = np.zeros((len(t), 12))
        U[:, 0] = np.where(t >= 0.02, 12.0, 0.0)
    elif name == "random":
        t = np.round(np.arange(0.0, 0.15 + DT / 2, DT), 12)
        U = np.zeros((len(t), 12))
        vals = np.random.default_rng(8).uniform(-10.0, 10.0, (len(t) // 10 + 1, 6))
        U[:, :6] = vals[np.arange(len(t)) // 10]
    else:
        t = np.round(np.arange(0.0, 0.3 + DT / 2, DT), 12)
        U = np.zeros((len(t), 12))
        U[:, 0] = 10.0 * np.sin(2 * np.pi * 4.0 * t)
    return t, U


SCENARIOS = ["saturated step", "random", "reversing sine"]
# CI runs each scenario once (the reference takes 20..60 s per run on a 2-core machine, more
# under load): the step and the random sequence with smooth friction, the reversing sine and the
# random sequence with stick-slip. SP_VALVE_FULL=1 runs the full matrix (both friction models
# for every scenario):  SP_VALVE_FULL=1 .venv/bin/python -m pytest -q tests/test_fmu_vs_reference_valve.py
FULL = os.environ.get("SP_VALVE_FULL") == "1"


def _ci_or_full(friction, names):
    return [n if FULL or n in names else pytest.param(n, marks=pytest.mark.skip(
        reason=f"{friction}: run with SP_VALVE_FULL=1")) for n in SCENARIOS]


@pytest.mark.parametrize("name", _ci_or_full("smooth", ("saturated step", "random")))
def test_trajectory_smooth_friction_matches_reference(fmu_path, name):
    """frictionModel 1, the bounds of test_fmu_vs_reference.test_trajectory_matches_reference
    (justified there): 5e-8 m and rad on legs and pose, 1 Pa on pressures, 0.5 N on rod forces;
    flows 1e-6 kg/s, the pressure bound times the orifice's steepest slope (laminar,
    K psi_lam / (1 - r_lam) = 5.1e-7 kg/(s.Pa)). Measured (on longer versions of these runs):
    pose 5e-10 / 9e-11 / 4e-8 (sine at full opening for 0.6 s), pressures 2e-3 / 1e-4 / 5e-2 Pa,
    flows < 2e-9 kg/s."""
    t, U = _valve_scenario(name)
    a = simulate_held(t, U, TRAJ_OUT, start_values=SMOOTH, rtol=1e-9, fmu_path=fmu_path)
    b = ref.simulate(ref.load_params(**SMOOTH), t, U, rtol=1e-8)
    assert not b["terminated"]
    for n in TRAJ_OUT:
        err = np.max(np.abs(a[n] - b[n]))
        bound = (1.0 if (".p_p" in n or ".p_n" in n) else 0.5 if n.endswith(".F")
                 else 1e-6 if "mdot" in n else 5e-8)
        assert err < bound, f"{name}: {n} differs by {err:g} (bound {bound:g})"
    # the valve really works hard: a chamber leaves the band of the paper-valve scenarios and
    # the supply flow is a sizeable fraction of the full-opening choked flow K p_s
    K = ref.valve.conductance_K(ref.load_params())
    assert np.max(np.abs(b["mdot_supply"])) > 0.3 * K * 7e5
    assert max(np.ptp(b[f"leg[{i}].d"]) for i in range(1, 7)) > 5e-3


@pytest.mark.parametrize("name", _ci_or_full("stick-slip", ("random", "reversing sine")))
def test_trajectory_stick_slip_matches_reference(fmu_path, name):
    """frictionModel 2 (default): the same transitions (leg, kind, order) at times within
    1e-6 s, pose and legs within 3e-7 m / rad (the bounds of test_fmu_vs_reference_hybrid,
    justified there). Measured: 17 / 22 / 30 events (longer runs), pose within 5e-8."""
    t, U = _valve_scenario(name)
    names = OTHER_OUT[:6] + [f"leg[{i}].d" for i in range(1, 7)]
    a = simulate_held(t, U, names, rtol=1e-9, fmu_path=fmu_path)
    b = ref.simulate(ref.load_params(), t, U, rtol=1e-8)
    assert not b["terminated"]
    ea = fmu_events(a["events"])
    assert len(ea) >= 3                                  # the scenario breaks pistons away
    _compare_events(ea, list(b["events"]), 1e-6)
    for n in names:
        assert np.max(np.abs(a[n] - b[n])) < 3e-7, n


@pytest.mark.parametrize("sign", [1, -1])
def test_saturation_pressure_is_the_analytic_limit(fmu_path, sign):
    """8.4: all valves held at +-u_max from rest drive every piston to its end stop (upper for
    +, lower for -), where it is held; the pressures then settle where both flows stop: the
    charged chamber at p_s, the exhausted one at p_atm. FMU (0.6 s) and, for +u_max, the
    reference (0.45 s, the slow part): at the end both within the solver's tolerance of the
    limit, 1e-2 Pa (rtol 1e-9 of the chambers' 1e5..7e5 Pa, the laminar approach's rate
    ~3e2 1/s leaves < 1e-10 of the initial gap after 0.3 s at the stop); every piston at its
    stop. On the way the chambers overshoot the band briefly when the pistons hit their stops
    (measured on the FMU: 11.6 Pa above p_s / below p_atm at t = 0.31 s for +u_max, 9.5 Pa at
    0.255 s for -u_max; the isentropic overshoot of model.md 8.4); the survival tests bound it,
    this test asserts only the settled limit."""
    P = ref.load_params()
    h = 5e-3
    t = np.round(np.arange(0.0, 0.6 + h / 2, h), 12)
    U = np.zeros((len(t), 12))
    U[:, :6] = sign * 10.0
    hi, lo = ("p_p", "p_n") if sign > 0 else ("p_n", "p_p")
    names = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("p_p", "p_n", "x_pos")]
    a = simulate_held(t, U, names + ["mdot_supply"], rtol=1e-9, fmu_path=fmu_path)
    runs = [("FMU", a)]
    if sign > 0:
        k = int(round(0.45 / h)) + 1
        runs.append(("reference", ref.simulate(P, t[:k], U[:k], rtol=1e-8)))
    stop = P["d_max"] - P["d_min"] if sign > 0 else 0.0
    for who, r in runs:
        for i in range(1, 7):
            assert abs(r[f"leg[{i}].{hi}"][-1] - P["p_s"]) <= 1e-2, (who, i, r[f"leg[{i}].{hi}"][-1])
            assert abs(r[f"leg[{i}].{lo}"][-1] - P["p_atm"]) <= 1e-2, (who, i, r[f"leg[{i}].{lo}"][-1])
            x_end = r["x"][-1, 5 * (i - 1) + 1] if who == "reference" else r[f"leg[{i}].x_pos"][-1]
            assert abs(x_end - stop) < 1e-3, (who, i, x_end)   # at the stop (penetration < 1 mm)
        assert abs(r["mdot_supply"][-1]) < 1e-9                # no more air drawn



# ---- the domain end (s. 11) ------------------------------------------------------------------
# -8 kN and 300 N m about x on the platform from 10 ms with the valves closed: beyond the sealed
# chambers' 2 A_pn p_m (docs/model.md 8.4; the case of test_domain_end.py, made asymmetric by the
# moment so that one leg's chamber empties first, not six at once, which would leave the leg
# named in the message to rounding).
DOM_T = np.round(np.arange(0.0, 0.3 + DT / 2, DT), 12)
DOM_U = np.zeros((len(DOM_T), 12))
DOM_U[:, 8] = np.where(DOM_T >= 0.01, -8000.0, 0.0)
DOM_U[:, 9] = np.where(DOM_T >= 0.01, 300.0, 0.0)
DOM_OUT = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("p_p", "p_n")]


@pytest.fixture(scope="module")
def domain_end_reference():
    b = ref.simulate(ref.load_params(), DOM_T, DOM_U, rtol=1e-8)
    assert b["terminated"] and "p_n" in b["reason"], b["reason"]
    return b


def _fmu_domain_end(fmu_path, fmi_type):
    from harness import held_input_signal
    from stewartpneumatic.fmpy_compat import simulate_fmu_with_log
    sv = {"cs.rtol": 1e-9, "cs.atol": 1e-9} if fmi_type == "CoSimulation" else {}
    a, msgs = simulate_fmu_with_log(str(fmu_path), fmi_type=fmi_type, stop_time=float(DOM_T[-1]), output_interval=DT,
                                    input=held_input_signal(DOM_T, DOM_U), relative_tolerance=1e-9, start_values=sv,
                                    output=DOM_OUT)
    return a, [m[2] for m in msgs if "end of the model's domain" in m[2]]


def test_domain_end_cs_matches_reference(fmu_path, domain_end_reference):
    """Co-Simulation (fmpy.simulate_fmu, 1 ms communication steps, cs.rtol 1e-9): the FMU stops
    in the step that contains the reference's z_dom root (the results end at
    fmi2LastSuccessfulTime, the start of that step: t_last <= t_stop < t_last + 1 ms), with the
    reason logged once, naming the reference's leg; the reference's lowest chamber pressure at
    its stop is p_floor = 1000 Pa (1 Pa: z_dom's root on the dense output)."""
    b = domain_end_reference
    a, reasons = _fmu_domain_end(fmu_path, "CoSimulation")
    t_last = float(a["time"][-1])
    print(f"stop: FMU CS last good time {t_last!r} s, reference {b['t_stop']!r} s; {b['reason']}")
    assert t_last < DOM_T[-1] and t_last <= b["t_stop"] < t_last + DT + 1e-12, (t_last, b["t_stop"])
    assert len(reasons) == 1, reasons
    leg = int(b["reason"].split("leg ")[1].split(":")[0])
    assert f"leg {leg}" in reasons[0], (reasons[0], b["reason"])
    pb = min(b[n][-1] for n in DOM_OUT)
    assert abs(pb - 0.01 * ref.load_params()["p_atm"]) < 1.0, pb


def test_domain_end_me_matches_reference(fmu_path, domain_end_reference):
    """Model Exchange (fmpy.simulate_fmu, rtol 1e-9): the run ends at the z_dom root
    (terminateSimulation), reason logged once naming the same leg; stop time within 1e-6 s of the
    reference's (the bound of the other event-time comparisons; fmpy's ME input handling moves
    the load step by ~1e-7 s), lowest chamber pressure p_floor within 1 Pa in both. Measured:
    0.0434675245 s vs 0.0434675255 s (1e-9 s). (Before model.md 11 evaluated the continuous
    extension below p_floor, fmpy's CVODE trial steps beyond p_n = 0 made this run fail.)"""
    b = domain_end_reference
    a, reasons = _fmu_domain_end(fmu_path, "ModelExchange")
    t_fmu = float(a["time"][-1])
    assert t_fmu < DOM_T[-1] and abs(t_fmu - b["t_stop"]) < 1e-6, (t_fmu, b["t_stop"])
    assert len(reasons) == 1, reasons
    leg = int(b["reason"].split("leg ")[1].split(":")[0])
    assert f"leg {leg}" in reasons[0], (reasons[0], b["reason"])
    p_floor = 0.01 * ref.load_params()["p_atm"]
    assert abs(min(a[n][-1] for n in DOM_OUT) - p_floor) < 1.0
    assert abs(min(b[n][-1] for n in DOM_OUT) - p_floor) < 1.0
