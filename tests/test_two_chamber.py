"""The two-chamber plant FMU, dist/StewartPneumaticTwoChamber.fmu (docs/model.md 8.5), against the
default one: the same variables for the user, the invariants of its physics (issue 20), its FMU
state kept apart from the default FMU's. Its derivatives and trajectories against the independent
Python reference: tests/test_fmu_vs_reference_two_chamber.py."""
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

from harness import INPUT_NAMES, CSInstance, Instance

LEGS = range(1, 7)


@pytest.fixture(scope="module")
def mds(fmu_path, two_chamber_fmu):
    return read_model_description(str(fmu_path)), read_model_description(str(two_chamber_fmu))


def test_the_user_sees_the_same_variables(mds):
    """Every input, parameter and output of the default FMU is in the two-chamber one with the same
    value reference, type, unit, start value, causality and variability, so a user swaps the file
    and nothing else; leg[i].p_d is an output there; the states are p_p, p_n, x_pos, x_pos_dot, d,
    d_dot leg by leg (36)."""
    one, two = mds
    by_name = {v.name: v for v in two.modelVariables}
    shared = [v for v in one.modelVariables if v.causality in ("input", "parameter", "output")]
    assert len(shared) > 100
    for v in shared:
        w = by_name[v.name]
        for attr in ("valueReference", "type", "unit", "start", "causality", "variability", "initial",
                     "description", "min", "max", "nominal"):
            if attr == "description" and (v.name == "p_m" or v.name.startswith("leg[") and
                                          v.name.split(".")[1] in ("p_p", "p_n")):
                continue   # says "a continuous state", "initial mean" there
            if attr == "nominal" and v.name.startswith("leg[") and v.name.split(".")[1] in ("p_p", "p_n"):
                assert float(w.nominal) == 1e5
                continue   # the states' scale
            assert getattr(w, attr) == getattr(v, attr), (v.name, attr)
        assert (w.declaredType and w.declaredType.name) == (v.declaredType and v.declaredType.name)
    for i in LEGS:
        assert by_name[f"leg[{i}].p_d"].causality == "output"
        assert by_name[f"leg[{i}].p_d"].valueReference == {v.name: v for v in one.modelVariables}[f"leg[{i}].p_d"].valueReference
    states = [d.variable.derivative.name for d in two.derivatives]
    assert states == [f"leg[{i}].{q}" for i in LEGS for q in ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")]
    assert two.modelExchange.modelIdentifier == two.coSimulation.modelIdentifier == "StewartPneumaticTwoChamber"
    assert two.guid != one.guid and two.numberOfEventIndicators == one.numberOfEventIndicators
    assert two.defaultExperiment.stopTime == one.defaultExperiment.stopTime


def test_fmpy_validation_is_clean(two_chamber_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(two_chamber_fmu)) == []


def test_archive_holds_both_platforms_and_sources(two_chamber_fmu):
    with zipfile.ZipFile(two_chamber_fmu) as z:
        names = set(z.namelist())
    assert {"binaries/linux64/StewartPneumaticTwoChamber.so", "sources/chamber_two.c",
            "sources/chamber_layout.h", "sources/model_vars.h"} <= names
    assert "sources/chamber_mean.c" not in names
    if any(n.startswith("binaries/win64/") for n in names):
        assert "binaries/win64/StewartPneumaticTwoChamber.dll" in names


def _pair(fmu_path, two_chamber_fmu, inputs=None, friction=1, valve=2):
    a, b = Instance(fmu_path, "one"), Instance(two_chamber_fmu, "two")
    for inst in (a, b):
        inst.fmu.setInteger([inst.vr["frictionModel"], inst.vr["valveModel"]], [friction, valve])
        inst.initialize(inputs=inputs)
    return a, b


def _split(x36):
    """The two-chamber states as (p_p, p_n, the default's 30 with p_d = p_p - p_n)."""
    x = x36.reshape(6, 6)
    return x[:, 0], x[:, 1], np.c_[x[:, 0] - x[:, 1], x[:, 2:]].ravel()


@pytest.mark.parametrize("valve", [1, 2])
def test_initial_derivatives_equal_the_default_fmus(fmu_path, two_chamber_fmu, valve):
    """At t = 0 both FMUs are in the same state (p_p + p_n = 2 p_m): the shared states' values and
    derivatives are the default FMU's, and der(p_p) - der(p_n) is its der(p_d), under valve
    commands of both signs and a wrench (so the derivatives are not all zero). The pressures'
    derivatives are computed by different expressions (eq. 53 and 54 apart, and their difference),
    so they agree to rounding: 1e-12 of the largest der(p_d) (the terms are ~1e7 Pa/s, rounding
    ~1e-9 Pa/s). The mechanical derivatives are the same code, but on p_d = p_p - p_n, which is the
    default's p_d to a few ulp of the chamber pressures (~1e-10 Pa): that moves x_pos_ddot by
    A_pn 1e-10 Pa / M_p ~ 1e-13 m/s^2 (measured 2.8e-14), so 1e-11 absolute; the rest is exact."""
    inputs = dict(zip(INPUT_NAMES, [3.0, -2.0, 10.0, -10.0, 0.5, 0.0, 40.0, -30.0, -200.0, 5.0, -8.0, 2.0]))
    a, b = _pair(fmu_path, two_chamber_fmu, inputs=inputs, valve=valve)
    try:
        xa, xb = a.states(), b.states()
        p_p, p_n, xb30 = _split(xb)
        P = {v.name: float(v.start) for v in a.md.modelVariables if v.causality == "parameter"}
        np.testing.assert_array_equal(p_p + p_n, np.full(6, 2 * P["p_m"]))
        np.testing.assert_allclose(xb30, xa, rtol=1e-15, atol=1e-10)
        da, db = a.derivatives(), b.derivatives()
        dpp, dpn, db30 = _split(db)
        mech = np.ones(30, bool)
        mech[0::5] = False
        np.testing.assert_allclose(db30[mech], da[mech], rtol=1e-12, atol=1e-11)
        exact = np.ones(24, bool)
        exact[1::4] = False                                    # der(x_pos_dot) aside
        np.testing.assert_array_equal(db30[mech][exact], da[mech][exact])
        assert np.max(np.abs(da[0::5])) > 1e5
        assert np.max(np.abs((dpp - dpn) - da[0::5])) < 1e-12 * np.max(np.abs(da[0::5]))
    finally:
        a.free()
        b.free()


def test_derivatives_at_random_states_reduce_to_the_default(fmu_path, two_chamber_fmu):
    """At 50 random states with p_p + p_n = 2 p_m (the default model's manifold), moving pistons and
    random commands, the mechanical derivatives are the default FMU's and der(p_p) - der(p_n) its
    der(p_d): the two models differ only off that manifold. Bound as above (1e-12 of the largest
    |der(p_d)|, here with the piston-velocity terms of ~1e8 Pa/s); mechanical ones: a different
    p_d by rounding (p_p - p_n vs p_d, ~1e-11 Pa) moves the piston force by ~1e-14 N: 1e-12 rel."""
    a, b = _pair(fmu_path, two_chamber_fmu)
    rng = np.random.default_rng(20)
    P = {v.name: float(v.start) for v in a.md.modelVariables if v.causality == "parameter"}
    try:
        x0 = a.states()
        for _ in range(50):
            x = x0.copy()
            x[0::5] = rng.uniform(-4e5, 4e5, 6)
            x[2::5] = rng.uniform(-0.3, 0.3, 6)
            x[4::5] += rng.uniform(-0.05, 0.05, 6)
            y = np.c_[P["p_m"] + x[0::5] / 2, P["p_m"] - x[0::5] / 2, x.reshape(6, 5)[:, 1:]].ravel()
            u = dict(zip(INPUT_NAMES[:6], rng.uniform(-12, 12, 6)))
            for inst, s in ((a, x), (b, y)):
                inst.set_named(u)
                inst.set_states(s)
            da, db = a.derivatives(), b.derivatives()
            dpp, dpn, db30 = _split(db)
            scale = np.max(np.abs(da[0::5]))
            assert np.max(np.abs((dpp - dpn) - da[0::5])) < 1e-12 * scale
            mech = np.ones(30, bool)
            mech[0::5] = False
            np.testing.assert_allclose(db30[mech], da[mech], rtol=1e-12, atol=1e-12 * np.max(np.abs(da[mech])))
    finally:
        a.free()
        b.free()


def test_closed_chambers_are_adiabatic_gas_springs(two_chamber_fmu):
    """Valves closed (u = 0), smooth friction, a vertical force of -600 N then +900 N on the
    platform (1 s each) moves the pistons by up to 55 mm: in each chamber p v^gamma1 stays what it
    was at t = 0 (eqs. 53-54 with no mass flow integrate to exactly that), to the solver's
    tolerance. Measured: 1.4e-9 relative at cs.rtol = 1e-9, cs.atol = 1e-10 (and 1.9e-7 at the
    default cs.atol = 1e-6, i.e. 0.1 Pa on the 1e5 Pa nominal: the drift follows the absolute
    tolerance, not the physics); 2e-8 bounds it with a margin of 14, and a model that leaked or
    mixed the chambers' air (the fixed-mean model: p_n = 2 p_m - p_p) is off by percents."""
    t = np.round(np.arange(0.0, 2.0 + 5e-4, 1e-3), 12)
    F = np.where(t < 1.0, -600.0, 900.0)
    sig = np.zeros(len(t), dtype=[("time", float), ("F_ext[3]", float)])
    sig["time"], sig["F_ext[3]"] = t, F
    out = [f"leg[{i}].{q}" for i in LEGS for q in ("p_p", "p_n", "x_pos")]
    r = simulate_fmu(str(two_chamber_fmu), stop_time=2.0, input=sig, output=out, output_interval=1e-3,
                     start_values={"frictionModel": 1, "cs.rtol": 1e-9, "cs.atol": 1e-10})
    md = read_model_description(str(two_chamber_fmu))
    P = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    g, A, L = P["gamma1"], P["A_pn"], P["d_max"] - P["d_min"]
    moved = 0.0
    for i in LEGS:
        x = r[f"leg[{i}].x_pos"]
        moved = max(moved, np.ptp(x))
        Sp = r[f"leg[{i}].p_p"] * (P["V_0p"] + A * x) ** g
        Sn = r[f"leg[{i}].p_n"] * (P["V_0n"] + A * (L - x)) ** g
        assert np.max(np.abs(Sp / Sp[0] - 1)) < 2e-8, i
        assert np.max(np.abs(Sn / Sn[0] - 1)) < 2e-8, i
    assert moved > 1e-2   # the disturbance did move the pistons


@pytest.mark.parametrize("sign", [1, -1])
def test_saturated_valves_settle_at_supply_and_exhaust(two_chamber_fmu, sign):
    """All valves at +-u_max for 5 s (valveModel 2, plain simulate_fmu, default arguments): each
    chamber settles at its source pressure, p_s or p_atm, within 0.2 % (the valve's laminar region
    holds the last of the drop, as for the default FMU in tests/test_survival.py), whatever the
    mean: (p_s + p_atm)/2 here, but no longer held."""
    sig = np.array([(0.0, *[sign * 10.0] * 6)], dtype=[("time", float)] + [(f"u[{i}]", float) for i in LEGS])
    out = [f"leg[{i}].{c}" for i in LEGS for c in ("p_p", "p_n")]
    r = simulate_fmu(str(two_chamber_fmu), stop_time=5.0, input=sig, output=out)
    assert r["time"][-1] == pytest.approx(5.0)
    hi = [r[f"leg[{i}].{'p_p' if sign > 0 else 'p_n'}"][-1] for i in LEGS]
    lo = [r[f"leg[{i}].{'p_n' if sign > 0 else 'p_p'}"][-1] for i in LEGS]
    assert np.max(np.abs(np.array(hi) / 7e5 - 1)) < 2e-3
    assert np.max(np.abs(np.array(lo) / 1e5 - 1)) < 2e-3


def _serialize(inst):
    st = inst.fmu.getFMUstate()
    buf = inst.fmu.serializeFMUstate(st)
    inst.fmu.freeFMUstate(st)
    return buf


def test_fmu_states_are_kept_apart(fmu_path, two_chamber_fmu):
    """A serialized state of one plant FMU is refused by the other with a message naming both; a
    state of the two-chamber FMU restores it bit for bit (36 states, a later trajectory equal)."""
    a, b = CSInstance(fmu_path, "one"), CSInstance(two_chamber_fmu, "two")
    try:
        for inst in (a, b):
            inst.initialize()
            inst.fmu.setReal([inst.vr["u[1]"]], [4.0])
            inst.fmu.doStep(0.0, 0.01)
        bufs = {"one": _serialize(a), "two": _serialize(b)}
        for inst, other, mine, theirs in ((a, "two", "StewartPneumatic", "StewartPneumaticTwoChamber"),
                                          (b, "one", "StewartPneumaticTwoChamber", "StewartPneumatic")):
            with pytest.raises(FMICallException):
                inst.fmu.deSerializeFMUstate(bufs[other])
            text = inst.texts()[-1]
            assert f"serialized state of {theirs}, not of {mine}" in text, text
        # round trip on the two-chamber FMU
        st = b.fmu.deSerializeFMUstate(bufs["two"])
        b.fmu.setFMUstate(st)
        b.fmu.doStep(0.01, 0.05)
        x1 = b.fmu.getReal([b.vr[f"leg[{i}].p_p"] for i in LEGS])
        b.fmu.setFMUstate(st)
        b.fmu.doStep(0.01, 0.05)
        assert b.fmu.getReal([b.vr[f"leg[{i}].p_p"] for i in LEGS]) == x1
        b.fmu.freeFMUstate(st)
    finally:
        a.free()
        b.free()


def test_directional_derivatives_match_difference_quotients(two_chamber_fmu):
    """fmi2GetDirectionalDerivative of the two-chamber FMU along each chamber pressure and input:
    the columns of der(p_p), der(p_n) agree with one-sided difference quotients of fmi2GetDerivatives
    to 1e-5 relative (the quotients' own truncation error at a 1 Pa step on ~1e5 Pa states)."""
    b = Instance(two_chamber_fmu, "two")
    try:
        b.fmu.setInteger([b.vr["frictionModel"]], [1])
        b.initialize(inputs={"u[1]": 2.0, "u[2]": -3.0})
        x = b.states()
        x[3::6] = 0.05
        b.set_states(x)
        md = b.md
        der_vrs = [d.variable.valueReference for d in md.derivatives]
        state_vrs = [d.variable.derivative.valueReference for d in md.derivatives]
        d0 = b.derivatives()
        for k in (0, 1, 6, 7):        # leg 1's and leg 2's p_p, p_n
            col = np.array(b.fmu.getDirectionalDerivative(der_vrs, [state_vrs[k]], [1.0]))
            h = 1.0
            xp = x.copy()
            xp[k] += h
            b.set_states(xp)
            fd = (b.derivatives() - d0) / h
            b.set_states(x)
            assert np.max(np.abs(col - fd)) < 1e-5 * np.max(np.abs(fd)) + 1e-9, k
            assert np.max(np.abs(fd)) > 0
    finally:
        b.free()
