"""The two-chamber FMU (docs/model.md 8.5, dist/StewartPneumaticTwoChamber.fmu: 36 states, per
leg p_p, p_n, x_pos, x_pos_dot, d, d_dot) against the independent Python reference
(reference/two_chamber.py, written from docs/model.md): its interface, the initial state (and
the default FMU's at t = 0), derivatives, flows, outputs and the 31 event indicators at random
states with independent chamber pressures (reverse flow, sub-atmospheric chambers, the
continuous extension below p_floor), the domain refusal, and trajectories on identical held
inputs (ME through stewartpneumatic.simulate_held and fmpy.simulate_fmu ME + CS) with both
friction models, an overload the default model cannot carry, and a drained chamber's domain end.

Modelled on test_fmu_vs_reference.py, test_fmu_vs_reference_valve.py and
test_fmu_vs_reference_hybrid.py; the tolerances are theirs where the physics is the same, and
each difference is justified where it is set.  Runtime on the 2-core machine (loaded): about
2 min, nearly all of it in the reference's eight trajectories."""
import ctypes
from functools import lru_cache

import numpy as np
import pytest

import reference as ref
from harness import INPUT_NAMES, FMICallException, Instance, held_input_signal
from reference import two_chamber as tc
from stewartpneumatic import simulate_held
from test_fmu_vs_reference import random_state
from test_fmu_vs_reference_hybrid import _compare_events, fmu_events
from test_fmu_vs_reference_valve import _valve_scenario, random_inputs

SMOOTH = {"frictionModel": 1}
RNG_SEED = 20261221
PP, PN, XP, XD, D, DD = range(6)
FIELDS = ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")
FLOW_OUT = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("mdot_p", "mdot_n")] + ["mdot_supply"]
POSE_OUT = [f"pose.{n}" for n in ("x", "y", "z", "alpha", "beta", "gamma")]
OTHER_OUT = (POSE_OUT + [f"vel[{k}]" for k in (1, 2, 3)] + [f"omega[{k}]" for k in (1, 2, 3)]
             + [f"leg[{i}].{n}" for i in range(1, 7)
                for n in ("d", "F", "p_p", "p_n", "p_d", "theta_A", "theta_B", "F_fr")])


@pytest.fixture(scope="module")
def smooth_inst(two_chamber_fmu):
    """A Model Exchange instance of the two-chamber FMU, frictionModel 1, initialised."""
    i = Instance(two_chamber_fmu)
    i.fmu.setInteger([i.vr["frictionModel"]], [1])
    i.initialize()
    yield i
    i.free()


def _pressures(rng, P, n=6):
    """Chamber pressures drawn independently per chamber (so p_p + p_n is anything, not 2 p_m):
    mostly uniform in (2e4, 9e5) Pa (above p_s = 7e5 the supply orifice flows backwards into
    the supply, below p_atm the exhaust orifice draws air in), some on the orifice law's region
    boundaries for either path (r = r_lam, b_cr of the supply and the exhaust path, exactly
    p_s, p_atm), sub-atmospheric down to the continuous extension of docs/model.md 11 (0,
    -0.05 and -0.6 p_atm) and compressed far above p_s (3 p_s)."""
    p_s, p_atm, rl, b = P["p_s"], P["p_atm"], P["r_lam"], P["b_cr"]
    special = [p_s, p_s * rl, p_s * b, p_atm, p_atm / rl, p_atm / b, p_s * 0.9999, 0.5 * p_atm,
               0.01 * p_atm, 0.0, -0.05 * p_atm, -0.6 * p_atm, 1.2 * p_s, 3.0 * p_s]
    p = rng.uniform(2e4, 9e5, n)
    k = rng.integers(0, 3)
    idx = rng.choice(n, k, replace=False)
    p[idx] = rng.choice(special, k)
    return p


def random_state36(rng, P):
    """random_state of test_fmu_vs_reference (legs from IK of a random pose, random twist, rods
    deflected by up to 0.1 mm) with both chamber pressures drawn by _pressures."""
    _, x30 = random_state(rng)
    x = tc.from_default_state(P, x30).reshape(6, 6)
    x[:, PP] = _pressures(rng, P)
    x[:, PN] = _pressures(rng, P)
    return x.reshape(-1)


def _indicators(inst):
    zc = (ctypes.c_double * 31)()
    inst.fmu.fmi2GetEventIndicators(inst.fmu.component, zc, 31)
    return np.array(zc)


# ------------------------------------------------------------------------------- the interface
def test_interface_is_the_default_fmus_with_two_pressure_states(two_chamber_fmu, fmu_path):
    """modelIdentifier, ME + CS, 36 states in the order of 8.5 with their derivatives, 31 event
    indicators; the same inputs and parameters (names and start values: the reference's
    parameters are the default XML's) and outputs as the default FMU, plus leg[i].p_d."""
    from fmpy import read_model_description
    md = read_model_description(str(two_chamber_fmu))
    md0 = read_model_description(str(fmu_path))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "StewartPneumaticTwoChamber"
    assert md.numberOfContinuousStates == 36 and md.numberOfEventIndicators == 31
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == tc.state_names()
    assert [d.variable.name for d in md.derivatives] == [f"der({n})" for n in states]
    v1 = {v.name: v for v in md.modelVariables}
    v0 = {v.name: v for v in md0.modelVariables}
    for n, v in v0.items():
        if v.causality in ("input", "parameter", "output"):
            assert n in v1 and v1[n].causality == v.causality, n
            assert v1[n].start == v.start and v1[n].unit == v.unit, n
    for i in range(1, 7):
        assert v1[f"leg[{i}].p_d"].causality == "output"
    assert [float(v1[n].nominal or 1.0) for n in states] == tc.state_nominals()


def test_initial_state_matches_reference_and_the_default_fmu(two_chamber_fmu, fmu_path):
    """Tilted pose, offset c.g., external wrench: the FMU's initial state equals the reference's
    (1e-9 relative, the bound of the default FMU's test: same equations, different linear
    solvers), is at rest (every derivative < 1e-8: rounding of ~1e3 N over ~1 kg), and (8.5)
    equals the default FMU's at t = 0 mapped by p_p = p_m + p_d/2, p_n = p_m - p_d/2 (1e-12
    relative: the same equilibrium code; expected bit for bit), with der(p_p) - der(p_n) equal to
    the default FMU's der(p_d) once valves open (u = 3 V on every valve; 1e-10 relative, the
    derivative bound below)."""
    params = {"pose0.x": 0.02, "pose0.beta": -0.1, "pose0.gamma": 0.12, "c_B[1]": 0.03, "c_B[3]": 0.05}
    inputs = {"F_ext[2]": 40.0, "M_ext[1]": -8.0}
    P = ref.load_params(**params)
    insts = []
    for path in (two_chamber_fmu, fmu_path):
        i = Instance(path)
        i.initialize(params=params, inputs=inputs)
        insts.append(i)
    a, b = insts
    x = a.states()
    want = tc.initial_state(P, F_ext=(0, 40.0, 0), M_ext=(-8.0, 0, 0))
    assert np.allclose(x, want, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(a.derivatives())) < 1e-8
    x0 = tc.from_default_state(P, b.states())
    assert np.allclose(x, x0, rtol=1e-12, atol=0), (x - x0)
    u = {f"u[{k}]": 3.0 * (-1) ** k for k in range(1, 7)}
    a.set_named(u)
    b.set_named(u)
    da, db = a.derivatives().reshape(6, 6), b.derivatives().reshape(6, 5)
    assert np.all(np.abs((da[:, PP] - da[:, PN]) - db[:, 0]) <= 1e-10 * np.max(np.abs(db[:, 0])))
    assert np.all(np.abs(da[:, 2:] - db[:, 1:]) <= 1e-10 * max(1.0, np.max(np.abs(db[:, 1:]))))
    for i in insts:
        i.free()


# ------------------------------------------------------------------- derivatives and outputs
def test_derivatives_flows_and_outputs_match_reference(smooth_inst):
    """300 random states with independent chamber pressures (_pressures: reverse flow above p_s
    and below p_atm, region boundaries, sub-atmospheric and the continuous extension below
    p_floor), valve commands beyond saturation, exactly 0 and tiny (1e-9 V), external wrench.
    The bounds of the default FMU's valve comparison (justified there): derivatives 1e-10
    relative to the largest of the same kind; flows 1e-12 of the full-opening choked flow
    K p_s; other outputs 1e-9 relative (min 1); leg[i].p_d is p_p - p_n exactly in both
    (the same subtraction of the same states)."""
    inst = smooth_inst
    P = ref.load_params(**SMOOTH)
    modes = ref.Modes(np.full(6, ref.SMOOTH), np.zeros(6, bool), np.zeros(6, bool))  # the FMU's
    rng = np.random.default_rng(RNG_SEED)
    fscale = ref.valve.conductance_K(P) * P["p_s"]
    reverse = below = 0
    worst = np.zeros(6)
    for n in range(300):
        x = random_state36(rng, P)
        u, F_ext, M_ext = random_inputs(rng, n)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, *F_ext, *M_ext])))
        inst.set_states(x)
        a = inst.derivatives().reshape(6, 6)
        b = tc.derivatives(P, x, u, F_ext, M_ext, modes=modes).reshape(6, 6)
        scale = np.max(np.abs(b), axis=0)
        rel = np.max(np.abs(a - b), axis=0) / scale
        worst = np.maximum(worst, rel)
        assert np.all(rel <= 1e-10), (x.reshape(6, 6)[:, :2], u, rel)
        o = tc.outputs(P, x, modes, u=u)
        got = inst.get(*FLOW_OUT)
        want = np.array([o[k] for k in FLOW_OUT])
        assert np.all(np.abs(got - want) <= 1e-12 * fscale), \
            [(k, g, w) for k, g, w in zip(FLOW_OUT, got, want) if abs(g - w) > 1e-12 * fscale]
        got = inst.get(*OTHER_OUT)
        want = np.array([o[k] for k in OTHER_OUT])
        assert np.all(np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want))), \
            [(k, g, w) for k, g, w in zip(OTHER_OUT, got, want) if abs(g - w) > 1e-9 * max(1, abs(w))]
        assert np.array_equal(inst.get(*[f"leg[{i}].p_d" for i in range(1, 7)]),
                              x[PP::6] - x[PN::6])
        # count the cases the draw was for: an orifice flowing backwards, a chamber below p_atm
        mp, mn = np.array([o[f"leg[{i}].mdot_p"] for i in range(1, 7)]), np.array([o[f"leg[{i}].mdot_n"] for i in range(1, 7)])
        pos = np.clip(u, -P["u_max"], P["u_max"]) > 0
        neg = np.clip(u, -P["u_max"], P["u_max"]) < 0
        reverse += int(np.sum((pos & (mp < 0)) | (neg & (mn < 0)) | (pos & (mn > 0)) | (neg & (mp > 0))))
        below += int(np.sum(x[PP::6] < P["p_atm"]) + np.sum(x[PN::6] < P["p_atm"]))
    inst.set_named(dict(zip(INPUT_NAMES, [0.0] * 12)))
    print("worst relative derivative difference per field:", dict(zip(FIELDS, worst)))
    assert reverse > 100 and below > 100


def test_event_indicators_match_reference(two_chamber_fmu):
    """The 31 indicators (7.3) at 100 random states in the initial modes (stick-slip: all stuck,
    no contact), pressures independent (_pressures), so that z_dom's minimum is sometimes
    min(p_p, p_n) of a chamber, sometimes a leg length, with p_p + p_n != 2 p_m (the
    fixed-mean z_dom of the same p_d would differ).  The bounds of the default FMU's test: each
    kind within 1e-9 of its largest value, z_dom 1e-12 absolute (O(1), the same formula); the
    joints' within 1e-11 (the poses' forward-kinematics tolerance, test_fmu_vs_reference_joints)."""
    P = ref.load_params()
    inst = Instance(two_chamber_fmu)
    inst.initialize()
    modes = tc.initial_modes(P, inst.states())
    assert np.all(modes.mode == ref.STUCK)
    rng = np.random.default_rng(RNG_SEED + 1)
    which, differs = set(), 0
    for _ in range(100):
        x = random_state36(rng, P)
        x[XD::6] = 0.0
        u = rng.uniform(-5, 5, 6)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, 0, 0, 0, 0, 0, 0])))
        inst.set_states(x)
        z = _indicators(inst)
        zr = tc.event_indicators(P, x, u, (0, 0, 0), (0, 0, 0), modes)
        for k in range(3):
            scale = np.max(np.abs(zr[k:18:3]))
            assert np.max(np.abs(z[k:18:3] - zr[k:18:3])) <= 1e-9 * scale, (k, z[k:18:3], zr[k:18:3])
        assert abs(z[18] - zr[18]) <= 1e-12, (z[18], zr[18], x.reshape(6, 6)[:, :2])
        assert np.max(np.abs(z[19:] - zr[19:])) <= 1e-11, (z[19:], zr[19:])
        which.add(int(np.argmin(tc.domain_terms(P, x)) % 3))
        differs += abs(ref.domain_indicator(P, tc.to_pd(x)) - zr[18]) > 1e-3
    assert which >= {0, 1} and differs > 50
    inst.free()


def test_domain_refusal(smooth_inst):
    """docs/model.md 11 with the states p_p, p_n: a chamber at or below -p_atm (either chamber,
    whatever the other holds), a non-positive chamber volume or a leg length beyond
    [d_lo, d_hi] is refused by fmi2GetDerivatives (fmi2Discard, a message naming the leg), as
    by the reference (ModelDomainError naming the leg); just inside (-0.99 p_atm) both evaluate
    and agree (1e-10 relative)."""
    inst = smooth_inst
    P = ref.load_params(**SMOOTH)
    modes = ref.Modes(np.full(6, ref.SMOOTH), np.zeros(6, bool), np.zeros(6, bool))
    x0 = inst.states()
    L = P["d_max"] - P["d_min"]
    u = np.full(6, 4.0)
    inst.set_named(dict(zip(INPUT_NAMES, [*u, 0, 0, 0, 0, 0, 0])))
    for k, val in [(PN, -P["p_atm"]), (PP, -1.5 * P["p_atm"]), (XP, -1.01 * P["V_0p"] / P["A_pn"]),
                   (XP, L + 1.01 * P["V_0n"] / P["A_pn"]), (D, P["d_max"] + 0.06 * L)]:
        x = x0.copy()
        x[6 * 2 + k] = val                                    # leg 3
        if k == PN:
            x[6 * 2 + PP] = 6e5                               # the other chamber far from it
        with pytest.raises(ref.ModelDomainError, match="leg 3"):
            tc.derivatives(P, x, u, modes=modes)
        inst.messages.clear()
        inst.set_states(x)
        with pytest.raises(FMICallException) as e:
            inst.derivatives()
        assert e.value.status == 2                            # fmi2Discard
        assert any("leg 3" in m or "leg[3]" in m for m in inst.texts()), inst.texts()
        print(inst.texts()[-1])
    x = x0.copy()
    x[6 * 2 + PN] = -0.99 * P["p_atm"]
    inst.set_states(x)
    a = inst.derivatives()
    b = tc.derivatives(P, x, u, modes=modes)
    assert np.all(np.abs(a - b) <= 1e-10 * np.max(np.abs(b)))
    inst.set_states(x0)
    inst.set_named(dict(zip(INPUT_NAMES, [0.0] * 12)))


# ------------------------------------------------------------------------------ trajectories
# The exact-hold driver (simulate_held: fmpy's CVODE through FMU2Model, each input row held on
# [t_k, t_k+1), rtol 1e-9) against reference.two_chamber.simulate (Radau, rtol 1e-8), as in the
# default FMU's comparisons (the overload 10x tighter: _rtols).
DT = 1e-3
LEG_TRAJ = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("d", "F", "p_p", "p_n", "p_d")]
TRAJ_OUT = POSE_OUT + LEG_TRAJ + FLOW_OUT


def _scenario(name):
    """The valve scenarios of test_fmu_vs_reference_valve: 'saturated step' (valve 1 at 12 V from
    20 ms, 0.25 s), 'random' (all six valves uniform in [-u_max, u_max], a new value every 10 ms,
    seed 8, 0.15 s), 'reversing sine' (valve 1 at 10 V sin(2 pi 4 Hz t), 0.3 s); and
    'overload' (-8 kN and 300 N m on the platform from 10 ms with the valves closed, 0.15 s:
    the load that ends the default model at 0.0435 s, carried here by the compressed chambers,
    up to 80 bar)."""
    if name != "overload":
        return _valve_scenario(name)
    t = np.round(np.arange(0.0, 0.15 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 8] = np.where(t >= 0.01, -8000.0, 0.0)
    U[:, 9] = np.where(t >= 0.01, 300.0, 0.0)
    return t, U


def _rtols(name):
    """(FMU's, reference's) rtol: 1e-9 and 1e-8 as in the default comparisons, except for the
    overload, whose chambers at up to 80 bar are air springs ~10x stiffer (k_air ~ gamma1 A_pn^2
    p / v) and ring faster: there an rtol-1e-8 Radau run alone is 5.8e-8 rad off the converged
    solution (measured against rtol 1e-10; the FMU at 1e-9: 4.3e-8 rad, while the FMU at 1e-11
    and the reference at 1e-10 agree to 6.5e-10 rad), so both run 10x tighter and keep the
    default bounds (measured: 1e-8 rad)."""
    return (1e-10, 1e-9) if name == "overload" else (1e-9, 1e-8)


@lru_cache(maxsize=None)
def _reference(name, friction_model):
    t, U = _scenario(name)
    return tc.simulate(ref.load_params(frictionModel=friction_model), t, U, rtol=_rtols(name)[1])


def _pressure_bound(r):
    """1 Pa on chambers of ~1e5 Pa (the default comparisons' bound: 1e-5 relative, the global
    error of two rtol-1e-8/1e-9 integrations), scaled with the largest chamber pressure of the
    run: 1e-5 of it, at least 1 Pa (the overload compresses chambers to 80 bar)."""
    pmax = max(np.max(np.abs(r[f"leg[{i}].{n}"])) for i in range(1, 7) for n in ("p_p", "p_n"))
    return max(1.0, 1e-5 * pmax)


def _bound(name_out, pbound):
    if ".p_" in name_out:
        return pbound
    if name_out.endswith(".F"):
        return 0.5
    if "mdot" in name_out:
        return 1e-6
    return 5e-8


@pytest.mark.parametrize("name", ["saturated step", "random", "reversing sine", "overload"])
def test_trajectory_smooth_friction_matches_reference(two_chamber_fmu, name):
    """frictionModel 1, the bounds of the default FMU's trajectory tests (justified there): 5e-8
    m and rad on legs and pose, 1 Pa on pressures (1e-5 relative of the largest chamber pressure
    where the overload raises it beyond 1e5 Pa: _pressure_bound), 0.5 N on rod forces (the
    overload: the forces follow p_d * A_pn, 1e-5 relative of ~4 kN is 0.04 N), flows 1e-6 kg/s
    (the pressure bound times the orifice's steepest slope 5.1e-7 kg/(s.Pa)).  Tolerances of the
    integrations: _rtols."""
    t, U = _scenario(name)
    a = simulate_held(t, U, TRAJ_OUT, start_values=SMOOTH, rtol=_rtols(name)[0], fmu_path=two_chamber_fmu)
    b = _reference(name, 1)
    assert not b["terminated"], b["reason"]
    pb = _pressure_bound(b)
    worst = {}
    for n in TRAJ_OUT:
        err = float(np.max(np.abs(a[n] - b[n])))
        bound = _bound(n, pb)
        assert err < bound, f"{name}: {n} differs by {err:g} (bound {bound:g})"
        kind = n.split(".")[-1] if n.startswith("leg") else ("pose" if n.startswith("pose") else n)
        worst[kind] = max(worst.get(kind, 0.0), err)
    print(f"{name}: worst differences {worst}")
    assert max(np.ptp(b[f"leg[{i}].d"]) for i in range(1, 7)) > 5e-3          # it moves
    # the two-chamber physics is exercised: the mean pressure leaves p_m
    P = ref.load_params()
    assert max(np.max(np.abs((b[f"leg[{i}].p_p"] + b[f"leg[{i}].p_n"]) / 2 - P["p_m"]))
               for i in range(1, 7)) > 1e3


@pytest.mark.parametrize("name", ["saturated step", "random", "reversing sine", "overload"])
def test_trajectory_stick_slip_matches_reference(two_chamber_fmu, name):
    """frictionModel 2 (default): the same transitions (leg, kind, order) at times within
    1e-6 s, pose and legs within 3e-7 m / rad, pressures as in the smooth case (the bounds of
    test_fmu_vs_reference_hybrid and _valve, justified there; tolerances: _rtols)."""
    t, U = _scenario(name)
    names = POSE_OUT + [f"leg[{i}].{n}" for i in range(1, 7) for n in ("d", "p_p", "p_n")]
    a = simulate_held(t, U, names, rtol=_rtols(name)[0], fmu_path=two_chamber_fmu)
    b = _reference(name, 2)
    assert not b["terminated"], b["reason"]
    ea = fmu_events(a["events"])
    assert len(ea) >= 3                                  # the scenario breaks pistons away
    _compare_events(ea, list(b["events"]), 1e-6)
    pb = _pressure_bound(b)
    worst = {"pose/legs": 0.0, "pressures": 0.0}
    for n in names:
        err = float(np.max(np.abs(a[n] - b[n])))
        if ".p_" in n:
            assert err < pb, (n, err, pb)
            worst["pressures"] = max(worst["pressures"], err)
        else:
            assert err < 3e-7, (n, err)
            worst["pose/legs"] = max(worst["pose/legs"], err)
    dt = max((abs(x[0] - y[0]) for x, y in zip(sorted(ea), sorted(b["events"]))), default=0.0)
    print(f"{name}: {len(ea)} events, worst {worst}, event times within {dt:.2g} s")


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_fmpy_simulate_fmu_matches_reference(two_chamber_fmu, fmi_type):
    """The plain user path, fmpy.simulate_fmu, in both interfaces, on the saturated step with
    smooth friction. The bound of the default FMU's test (justified there): 5e-6 m / rad on
    pose and legs (ME: fmpy's root function sees interpolated inputs, ~1e-7 s shift per
    change; CS: cs.rtol = cs.atol = 1e-8, 1 ms communication steps)."""
    from fmpy import simulate_fmu
    t, U = _scenario("saturated step")
    sv = dict(SMOOTH)
    if fmi_type == "CoSimulation":
        sv.update({"cs.rtol": 1e-8, "cs.atol": 1e-8})
    names = POSE_OUT + [f"leg[{i}].d" for i in range(1, 7)]
    a = simulate_fmu(str(two_chamber_fmu), fmi_type=fmi_type, stop_time=float(t[-1]), output_interval=DT,
                     input=held_input_signal(t, U), relative_tolerance=1e-8, start_values=sv, output=names)
    _, first = np.unique(a["time"], return_index=True)   # input events record two rows (ME)
    a = a[first]
    assert np.allclose(a["time"], t, atol=1e-12)
    b = _reference("saturated step", 1)
    errs = {n: float(np.max(np.abs(a[n] - b[n]))) for n in names}
    print(f"{fmi_type}: worst {max(errs.values()):.2g}")
    assert max(errs.values()) < 5e-6, errs


# -------------------------------------------------------------------------- the domain end
# valveModel 1 with valve 1 held at -10 V from 10 ms: the ideal source draws k_v u_max from
# chamber p whatever its pressure, and drains it to p_floor (8.5: the two-chamber model still
# ends there): the reference stops at t = 0.1692 s, leg 1, p_p.
DRAIN_T = np.round(np.arange(0.0, 0.25 + DT / 2, DT), 12)
DRAIN_U = np.zeros((len(DRAIN_T), 12))
DRAIN_U[:, 0] = np.where(DRAIN_T >= 0.01, -10.0, 0.0)
DRAIN_OUT = [f"leg[{i}].{n}" for i in range(1, 7) for n in ("p_p", "p_n")]


@pytest.fixture(scope="module")
def drain_reference():
    b = tc.simulate(ref.load_params(valveModel=1), DRAIN_T, DRAIN_U, rtol=1e-8)
    assert b["terminated"] and "leg 1" in b["reason"] and "p_p" in b["reason"], b["reason"]
    return b


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_drained_chamber_ends_at_the_reference_domain_end(two_chamber_fmu, drain_reference, fmi_type):
    """The bounds of the default FMU's domain-end tests (test_fmu_vs_reference_valve, justified
    there). ME (fmpy.simulate_fmu, rtol 1e-9): ends at the z_dom root, within 1e-6 s of the
    reference's, the reason logged once naming leg 1, the lowest chamber at p_floor within 1 Pa
    in both. CS (1 ms steps, cs.rtol 1e-9): the results end at the start of the step that
    contains the reference's root."""
    from stewartpneumatic.fmpy_compat import simulate_fmu_with_log
    b = drain_reference
    sv = {"valveModel": 1}
    if fmi_type == "CoSimulation":
        sv.update({"cs.rtol": 1e-9, "cs.atol": 1e-9})
    a, msgs = simulate_fmu_with_log(str(two_chamber_fmu), fmi_type=fmi_type, stop_time=float(DRAIN_T[-1]),
                                    output_interval=DT, input=held_input_signal(DRAIN_T, DRAIN_U),
                                    relative_tolerance=1e-9, start_values=sv, output=DRAIN_OUT)
    reasons = [m[2] for m in msgs if "end of the model's domain" in m[2]]
    t_fmu = float(a["time"][-1])
    print(f"{fmi_type}: FMU stop {t_fmu!r} s, reference {b['t_stop']!r} s; {reasons}")
    assert len(reasons) == 1, [m[2] for m in msgs][-5:]
    assert "leg 1" in reasons[0] and "p_p" in reasons[0], reasons[0]
    p_floor = 0.01 * ref.load_params()["p_atm"]
    assert abs(min(b[n][-1] for n in DRAIN_OUT) - p_floor) < 1.0
    if fmi_type == "ModelExchange":
        assert t_fmu < DRAIN_T[-1] and abs(t_fmu - b["t_stop"]) < 1e-6, (t_fmu, b["t_stop"])
        assert abs(min(a[n][-1] for n in DRAIN_OUT) - p_floor) < 1.0
    else:
        assert t_fmu < DRAIN_T[-1] and t_fmu <= b["t_stop"] < t_fmu + DT + 1e-12, (t_fmu, b["t_stop"])
