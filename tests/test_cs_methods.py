"""Co-Simulation integration methods (cs.method = auto / explicit / implicit / bdf, issue 9):
accuracy against a tight reference and against Model Exchange, event location, bit-for-bit
rollback and serialization for every method (also across a switch of auto), the serialized
format version, and the exactness of the at-rest shortcut."""
import struct

import numpy as np
import pytest

import cs_accuracy as ca
from harness import INPUT_NAMES, CSInstance, FMICallException
from stewartpneumatic import simulate_held
from test_fmu_vs_reference_hybrid import _compare_events, fmu_events
from test_stick_slip import PAPER_VALVE, _params, _ramp, analytic_breakaway

METHODS = list(ca.METHODS)

# Today's BDF (the CVODE integrator this FMU had before issue 9, kept as cs.method = bdf) at the
# default cs.rtol = cs.atol = 1e-6: largest position error over the run against the same build's
# CVODE at 1e-10. Measured on main at c11a82e (physical valve, before the CS methods) with
# `python tests/cs_accuracy.py <that FMU>`: default scenario (first 2 s) 8.452e-6 m, reversal
# 1.462e-5 m, end stop 7.774e-6 m. (On the paper's valve, before issue 8: 1.638e-4, 1.580e-5,
# 7.946e-6 m.) cs.method = bdf reproduces them within 10 % (measured 8.106e-6, 1.489e-5,
# 7.774e-6 m: the closed-form platform accelerations change the right-hand side at rounding
# level). Every method must be at least this close.
BDF_BASELINE = {"default": 8.452e-6, "reversal": 1.462e-5, "end_stop": 7.774e-6}

_refs = {}


def _reference(fmu_path, scenario):
    if scenario not in _refs:
        if scenario == "default":
            _refs[scenario] = ca.run_default(fmu_path, method="bdf", rtol=1e-10)[1]
        else:
            _refs[scenario] = ca.run_open_loop(fmu_path, scenario, method="bdf", rtol=1e-10)[1]
    return _refs[scenario]


@pytest.mark.parametrize("scenario", ["default", "reversal", "end_stop"])
def test_every_method_is_at_least_as_accurate_as_todays_bdf(fmu_path, scenario):
    ref = _reference(fmu_path, scenario)
    errs = {}
    for m in METHODS:
        if scenario == "default":
            rows = ca.run_default(fmu_path, method=m)[1]
        else:
            rows = ca.run_open_loop(fmu_path, scenario, method=m)[1]
        errs[m] = ca.error(rows, ref)
    # bdf is today's integrator: it reproduces the baseline (to 10 %: the figure is rounded and
    # the reference is itself within ~1e-9 m), so the baseline is current
    assert errs["bdf"] == pytest.approx(BDF_BASELINE[scenario], rel=0.1), errs
    for m in ("auto", "explicit", "implicit"):  # measured 20..60x closer (README)
        assert errs[m] <= BDF_BASELINE[scenario], (m, errs)


def test_every_method_converges_to_model_exchange(fmu_path):
    """At cs.rtol = cs.atol = 1e-9 every method follows the ME solution (fmpy's CVODE at rtol
    1e-10, inputs held exactly, events located by fmpy) within 1e-7 m: the stick-slip reversal
    scenario, 0.8 s with breakaways and sticks. (Both integrate the same hybrid ODE to ~1e-9
    relative; the bound allows for event times found independently by two solvers.)"""
    T = 0.8
    t = np.arange(int(round(T / ca.H)) + 1) * ca.H
    U = ca._reversal(t)
    me = simulate_held(t, U, ca.POS, rtol=1e-10, fmu_path=fmu_path)
    assert me["n_events"] >= 2
    me_rows = np.column_stack([me[n] for n in ca.POS])
    for m in METHODS:
        inst = CSInstance(fmu_path)
        inst.initialize(params={"cs.rtol": 1e-9, "cs.atol": 1e-9}, int_params={"cs.method": ca.METHODS[m]})
        rows = [inst.get(*ca.POS)]
        for k in range(len(t) - 1):
            inst.set_named(dict(zip(INPUT_NAMES, U[k])))
            inst.step(ca.H)
            rows.append(inst.get(*ca.POS))
        inst.free()
        err = np.max(np.abs(np.array(rows) - me_rows))
        assert err < 1e-7, (m, err)


def _cs_run(fmu_path, method, t, U, rtol=1e-6, params=None, int_params=None):
    inst = CSInstance(fmu_path, logging_on=True)
    inst.initialize(params={"cs.rtol": rtol, "cs.atol": rtol, **(params or {})},
                    int_params={"cs.method": ca.METHODS[method], **(int_params or {})})
    x0 = inst.get("leg[1].x_pos")[0]
    for k in range(len(t) - 1):
        inst.set_named(dict(zip(INPUT_NAMES, U[k])))
        inst.step(t[k + 1] - t[k])
    inst.free()
    return fmu_events(inst.texts()), x0


@pytest.mark.parametrize("method", METHODS)
def test_breakaway_time_for_every_method(fmu_path, method):
    """The valve ramp of test_stick_slip: one breakaway, within 1e-8 s of the analytic time (the
    log prints 9 significant digits, ~1e-9 s), with the paper's valve (valveModel = 1) that the
    analytic staircase assumes. While every piston is stuck p_d then grows linearly within a
    step, which every method integrates exactly, so the root is located to rounding even at
    the default cs.rtol 1e-6."""
    P = _params(fmu_path)
    t, U = _ramp()
    ev, x0 = _cs_run(fmu_path, method, t, U, int_params=PAPER_VALVE)
    assert [e[1:] for e in ev] == [(1, "breakaway")], ev
    want = analytic_breakaway(P, x0, t, U[:, 0])
    assert abs(ev[0][0] - want) < 1e-8, (ev[0][0], want)


def test_reversing_sine_transitions_for_every_method(fmu_path):
    """The reversing sine of test_fmu_vs_reference_hybrid (1.5 V, 2 Hz on valve 1, 0.9 s; the
    ME result there agrees with the reference): every method at cs.rtol 1e-9 finds the same
    transitions on the same legs in the same order as ME at rtol 1e-9, times within 1e-6 s (the
    bound of the reference comparison)."""
    t = np.round(np.arange(0.0, 0.9 + ca.H / 2, ca.H), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 1.5 * np.sin(2 * np.pi * 2.0 * t)
    me = fmu_events(simulate_held(t, U, ["pose.z"], rtol=1e-9, fmu_path=fmu_path)["events"])
    assert len(me) >= 18
    for m in METHODS:
        ev, _ = _cs_run(fmu_path, m, t, U, rtol=1e-9)
        _compare_events(ev, me, 1e-6)


def _steps(inst, n, u=None, h=1e-3, t0=0.0):
    for k in range(n):
        if u is not None:
            inst.set_named(dict(zip(INPUT_NAMES[:6], u(inst.time))))
        inst.step(h)


def _moving(t):
    return [1.5 * np.sin(2 * np.pi * 3.0 * t + i * np.pi / 3) for i in range(6)]


# auto switches between explicit and implicit with the smooth friction model made stiff at
# v = 0 (v_eps = 1e-5 m/s: measured 21 switches in 0.4 s of the moving case, auto 0.48 s of
# CPU against explicit 1.5 s and implicit 0.39 s)
ROLLBACK_CASES = [(m, 2) for m in METHODS] + [("auto", 1)]


@pytest.mark.parametrize("method,friction", ROLLBACK_CASES)
def test_rollback_and_serialization_are_bit_for_bit(fmu_path, method, friction):
    """Steps from a saved state, redone after fmi2SetFMUstate, and continued in a fresh instance
    from the serialized state, give identical outputs: whatever a step depends on (the carried
    step size, the cached Jacobian, the method state of auto) is in the FMU state. For auto with
    the smooth friction model the window contains switches of method (logged under logEvents)."""
    out = ca.POS + ["leg[1].x_pos_dot", "leg[1].p_d"]
    a = CSInstance(fmu_path, "a", logging_on=True)
    a.initialize(params={"v_eps": 1e-5} if friction == 1 else None,
                 int_params={"cs.method": ca.METHODS[method], "frictionModel": friction})
    _steps(a, 150, _moving)
    s = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(s)
    t0, n_msg = a.time, len(a.messages)
    _steps(a, 150, _moving)
    first = a.get(*out)
    switches = [m for m in a.texts()[n_msg:] if "cs.method auto" in m]
    a.fmu.setFMUstate(s)
    a.time = t0
    _steps(a, 150, _moving)
    assert np.array_equal(a.get(*out), first)
    b = CSInstance(fmu_path, "b")
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.time = t0
    _steps(b, 150, _moving)
    assert np.array_equal(b.get(*out), first)
    if (method, friction) == ("auto", 1):
        assert any("to implicit" in m for m in switches) and any("to explicit" in m for m in switches), switches
    a.fmu.freeFMUstate(s)
    a.free()
    b.free()


def test_old_format_version_is_refused_with_the_versions_named(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize()
    blob = bytearray(a.fmu.serializeFMUstate(s := a.fmu.getFMUstate()))
    assert struct.unpack_from("<I", blob, 4)[0] == 5
    # 2: with valveModel, no integrator carry; 3: issue 9's carry or issue 13's checked format alone;
    # 4: without the joint stops' contact flags (issue 28)
    for old in (1, 2, 3, 4):
        struct.pack_into("<I", blob, 4, old)
        with pytest.raises(FMICallException):
            a.fmu.deSerializeFMUstate(bytes(blob))
        assert any(f"version {old} is not supported" in m and "writes version 5 only" in m for m in a.texts()), \
            a.texts()
    a.fmu.freeFMUstate(s)
    a.free()


@pytest.mark.parametrize("method", METHODS)
def test_at_rest_shortcut_is_exact(fmu_path, method):
    """10 s at rest (u = 0 from the equilibrium): the states stay within 1e-12 m of the
    equilibrium; then valve 1 at 2 V for 0.3 s gives the same trajectory, to 1e-9 m, as the
    same command given to an instance that starts at that time (fmi2SetupExperiment) without
    the rest phase: the model is autonomous, so the rest must not leave any trace."""
    names = [f"leg[{i}].{q}" for i in range(1, 7) for q in ("x_pos", "d")]
    a = CSInstance(fmu_path)
    a.initialize(int_params={"cs.method": ca.METHODS[method]})
    x0 = a.get(*names)
    _steps(a, 10000)
    assert np.max(np.abs(a.get(*names) - x0)) <= 1e-12
    b = CSInstance(fmu_path)
    b.fmu.setupExperiment(startTime=a.time)  # the same communication points as a from now on
    b.fmu.setInteger([b.vr["cs.method"]], [ca.METHODS[method]])
    b.fmu.enterInitializationMode()
    b.fmu.exitInitializationMode()
    b.time = a.time
    ra, rb = [], []
    for inst, rows in ((a, ra), (b, rb)):
        inst.set_named({"u[1]": 2.0})
        for _ in range(300):
            inst.step(1e-3)
            rows.append(inst.get(*names))
    assert np.max(np.abs(np.array(ra) - np.array(rb))) < 1e-9
    assert np.max(np.abs(np.array(rb)[-1] - x0)) > 1e-3   # and the command does move it
    a.free()
    b.free()


def test_cs_method_is_checked_and_tunable(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize()
    vr = a.vr["cs.method"]
    assert a.fmu.getInteger([vr]) == [1]            # auto by default
    with pytest.raises(FMICallException):
        a.fmu.setInteger([vr], [5])
    assert any("cs.method" in m for m in a.texts())
    a.set_named({"u[1]": 1.0})
    for m in (4, 2, 3, 1):                          # switched between communication steps
        a.fmu.setInteger([vr], [m])
        a.step(1e-3)
    assert a.fmu.getInteger([vr]) == [1]
    a.free()
