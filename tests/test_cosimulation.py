"""Co-Simulation (the FMU's own integrators, cs.method: docs/model.md 13): agreement with Model Exchange, events inside a step, FMU
state rollback and serialization, solver parameters, failure handling, threads."""
import sys
import threading
from pathlib import Path

import ctypes

import numpy as np
import pytest

from harness import INPUT_NAMES, CSInstance, FMICallException, Instance
from stewartpneumatic import simulate_held

ERROR, DISCARD = 3, 2
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
OUT = ["pose.x", "pose.z", "pose.gamma", "leg[1].d", "leg[4].d", "leg[1].p_p", "leg[1].x_pos"]


def _inputs(t):
    """Valve steps and a sine: pistons break away, reverse and stick (stick-slip default)."""
    U = np.zeros((len(t), 12))
    U[:, 0] = np.where(t >= 0.05, 2.0, 0.0)
    U[:, 3] = 1.5 * np.sin(2 * np.pi * 3.0 * np.floor(t / 0.01) * 0.01)
    U[:, 8] = np.where(t >= 0.2, -60.0, 0.0)
    return U


def run_cs(fmu_path, h, T, params=None, U_fn=_inputs, cs=None, int_params=None):
    """Step a CS instance with inputs held over each communication step."""
    inst = CSInstance(fmu_path)
    inst.initialize(params={**(params or {}), **(cs or {})}, int_params=int_params)
    n = int(round(T / h))
    t = np.arange(n + 1) * h
    U = U_fn(t)
    rows = []
    for k in range(n + 1):
        rows.append(inst.get(*OUT))
        if k < n:
            inst.set_named(dict(zip(INPUT_NAMES, U[k])))
            inst.step(h)
    inst.free()
    return t, np.array(rows), inst


@pytest.mark.parametrize("h", [1e-3, 1e-2, 5e-2])
def test_cs_matches_me_for_several_step_sizes(fmu_path, h):
    """Same held inputs (constant over each communication step), stick-slip friction with
    breakaways and sticks inside the steps. CS at cs.rtol = cs.atol = 1e-9 vs ME (fmpy CVODE,
    exact hold, rtol 1e-9): both integrate the same hybrid ODE to a tolerance ~1e-9 relative, so
    pose and legs agree to 1e-6 m (measured ~1e-8..1e-7; the bound allows for event times
    located independently by two solvers, ~1e-7 s at piston speeds < 0.3 m/s)."""
    T = 0.4
    t, cs_rows, _ = run_cs(fmu_path, h, T, cs={"cs.rtol": 1e-9, "cs.atol": 1e-9})
    me = simulate_held(t, _inputs(t), OUT, rtol=1e-9, fmu_path=fmu_path)
    assert me["n_events"] > 5  # the scenario has stick-slip events
    for j, n in enumerate(OUT):
        err = np.max(np.abs(cs_rows[:, j] - me[n]))
        bound = 1.0 if n.endswith("p_p") else 1e-6
        assert err < bound, f"h = {h}: {n} differs by {err:g}"


def test_rollback_is_bit_for_bit(fmu_path):
    inst = CSInstance(fmu_path)
    inst.initialize()
    inst.set_named({"u[1]": 3.0, "u[2]": -2.0})
    for _ in range(20):
        inst.step(5e-3)                 # into the motion, modes changed on the way
    s = inst.fmu.getFMUstate()
    t0 = inst.time
    inst.set_named({"u[3]": 4.0})
    for _ in range(10):
        inst.step(5e-3)
    first = inst.get(*OUT)
    inst.fmu.setFMUstate(s)
    inst.time = t0
    assert inst.get("u[3]")[0] == 0.0  # inputs are part of the state
    inst.set_named({"u[3]": 4.0})
    for _ in range(10):
        inst.step(5e-3)
    again = inst.get(*OUT)
    assert np.array_equal(first, again)  # bit for bit
    inst.fmu.freeFMUstate(s)
    inst.free()


@pytest.mark.parametrize("kind", ["CS", "ME"])
def test_serialized_state_continues_identically_in_a_fresh_instance(fmu_path, kind):
    if kind == "CS":
        a = CSInstance(fmu_path, "a")
        a.initialize(params={"pose0.gamma": 0.05})
        a.set_named({"u[2]": 2.5, "F_ext[1]": 30.0})
        for _ in range(30):
            a.step(2e-3)
        blob = a.fmu.serializeFMUstate(s := a.fmu.getFMUstate())
        b = CSInstance(fmu_path, "b")                      # fresh, never initialised
        sb = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(sb)
        b.time = a.time
        for inst in (a, b):
            for _ in range(30):
                inst.step(2e-3)
        assert np.array_equal(a.get(*OUT), b.get(*OUT))
        assert b.get("pose0.gamma")[0] == 0.05 and b.get("u[2]")[0] == 2.5
    else:
        a = Instance(fmu_path, "a")
        a.initialize()
        a.set_named({"u[5]": 1.0})
        x = a.states()
        x[2] = 0.01
        a.set_states(x)
        blob = a.fmu.serializeFMUstate(s := a.fmu.getFMUstate())
        b = Instance(fmu_path, "b")
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        assert np.array_equal(a.states(), b.states())
        assert np.array_equal(a.derivatives(), b.derivatives())
        nz = a.md.numberOfEventIndicators
        za, zb = (np.zeros(nz) for _ in range(2))
        a.fmu.getEventIndicators(za.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), nz)
        b.fmu.getEventIndicators(zb.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), nz)
        assert np.array_equal(za, zb) and np.all(np.isfinite(za))
    a.free()
    b.free()


def test_bad_or_truncated_buffer_is_rejected(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize()
    a.step(1e-3)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    cases = {
        "truncated": (blob[:-10], "truncated or padded"),
        "garbage": (b"\x00" * len(blob), "bad magic"),
        "corrupted": (blob[:100] + bytes([blob[100] ^ 0xFF]) + blob[101:], "checksum mismatch"),
        "too short": (blob[:8], "bad magic or too short"),
    }
    for name, (buf, needle) in cases.items():
        with pytest.raises(FMICallException) as e:
            a.fmu.deSerializeFMUstate(buf)
        assert e.value.status == ERROR
        assert needle in a.texts()[-1], (name, a.texts()[-1])
    # an ME buffer into a CS instance
    m = Instance(fmu_path)
    m.initialize()
    me_blob = m.fmu.serializeFMUstate(m.fmu.getFMUstate())
    with pytest.raises(FMICallException):
        a.fmu.deSerializeFMUstate(me_blob)
    assert "of a Model Exchange instance, this one is Co-Simulation" in a.texts()[-1]
    # still usable
    a.step(1e-3)
    a.free()
    m.free()


def test_domain_end_terminates_cleanly_at_the_last_good_point(fmu_path):
    """The paper valve (valveModel = 1) held fully open drives a chamber pressure towards zero:
    the domain indicator z_dom reaches 0 (p_n down to 1 % of p_atm, docs/model.md 11). No
    smaller step cures that: fmi2DoStep returns fmi2Discard with the reason, fmi2Terminated is
    true, and the instance is unchanged at the start of the failed step (fmi2LastSuccessfulTime)
    so a master stops there. A further fmi2DoStep is refused quickly; an earlier FMU state set
    back clears fmi2Terminated and the instance goes on."""
    a = CSInstance(fmu_path)
    a.initialize(int_params={"valveModel": 1})
    saved = a.fmu.getFMUstate()
    a.set_named({"u[1]": 10.0})
    last_good = None
    with pytest.raises(FMICallException) as e:
        for _ in range(200):
            last_good = (a.time, a.get(*OUT))
            a.step(0.01)
    assert e.value.status == DISCARD
    msg = a.texts()[-1]
    assert "fmi2DoStep: the simulation ends at t = " in msg and "fmi2Terminated is true" in msg, msg
    assert "end of the model's domain: leg 1 chamber pressure p_n fell to" in msg, msg
    assert a.fmu.getBooleanStatus(3) == 1  # fmi2Terminated
    assert np.array_equal(a.get(*OUT), last_good[1])
    assert a.fmu.getRealStatus(2) == pytest.approx(last_good[0])  # fmi2LastSuccessfulTime
    # the paper valve reaches the floor in about 0.22 s (measured 0.2 s < t < 0.25 s)
    assert 0.2 < last_good[0] < 0.25, last_good[0]
    with pytest.raises(FMICallException) as e:
        a.fmu.doStep(currentCommunicationPoint=last_good[0], communicationStepSize=0.01)
    assert e.value.status == DISCARD and "the simulation ended at t = " in a.texts()[-1]
    # back to the saved state: not terminated, and it steps on
    a.fmu.setFMUstate(saved)
    a.time = 0.0
    assert a.fmu.getBooleanStatus(3) == 0
    a.step(0.01)
    a.free()


def test_retryable_failure_keeps_terminated_false(fmu_path):
    """A failure that a smaller step can cure is not the end of the simulation: with cs.h_max
    forcing the integrator into more internal steps than it may take (mxstep) over one long
    step, the step is discarded with terminated false, and the same interval in smaller steps
    succeeds. (A valve is open: at rest the step would be skipped by the at-rest shortcut.)"""
    a = CSInstance(fmu_path)
    a.initialize()
    a.set_named({"cs.h_max": 1e-7, "u[1]": 0.5})
    with pytest.raises(FMICallException) as e:
        a.step(0.05)
    assert e.value.status == DISCARD
    assert "the FMU stays at" in a.texts()[-1]
    assert a.fmu.getBooleanStatus(3) == 0
    a.set_named({"cs.h_max": 0.0})
    for _ in range(5):
        a.step(0.01)
    a.free()


def test_solver_parameters_are_tunable_and_checked(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize()
    a.set_named({"cs.rtol": 1e-8, "cs.h_max": 1e-4})     # between steps: tunable
    a.step(1e-3)
    with pytest.raises(FMICallException):
        a.set_named({"cs.rtol": 0.0})
    assert "invalid parameter cs.rtol" in a.texts()[-1]
    with pytest.raises(FMICallException):
        a.set_named({"cs.h_max": -1.0})
    assert a.get("cs.rtol", "cs.h_max").tolist() == [1e-8, 1e-4]
    with pytest.raises(FMICallException):
        a.fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=1e-3)
    assert "is not the FMU's time" in a.texts()[-1]
    a.free()


def test_reset_returns_to_instantiated(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize(params={"m": 60.0})
    a.set_named({"u[1]": 2.0})
    for _ in range(10):
        a.step(0.01)
    a.fmu.reset()
    a.time = 0.0
    with pytest.raises(FMICallException):
        a.get("m")                      # getReal is not allowed in Instantiated
    a.initialize()
    assert a.get("m")[0] == 50.0 and a.get("u[1]")[0] == 0.0
    z0 = a.get("pose.z")[0]
    a.step(0.01)
    assert abs(a.get("pose.z")[0] - z0) < 1e-9  # at rest again
    a.free()


def _closed_loop(fmu_path, name, target_dz, steps, out):
    """A Python controller stepping the FMU at 1 kHz: the default scenario's per-leg PID with
    rate feed-forward (examples/default_scenario.py) regulating the platform to a heave of
    target_dz, reached along the scenario's 0.5 s quintic fade-in. For a pure heave of the
    symmetric platform all legs have the same length, d^2 = d0^2 - z0^2 + (z0 + dz)^2."""
    import default_scenario as ds
    inst = CSInstance(fmu_path, name)
    inst.initialize()
    legs = [f"leg[{i}].d" for i in range(1, 7)]
    d0 = inst.get(*legs)
    z0 = inst.get("pose.z")[0]
    pid = ds.LegPID(ds.Gains(), 10.0, 1e-3, d0)
    for k in range(steps):
        s, s_dot = ds.fade(k * 1e-3)
        z = z0 + target_dz * s
        d_ref = np.sqrt(d0 ** 2 - z0 ** 2 + z ** 2)
        d_ref_dot = z * target_dz * s_dot / d_ref
        u = pid.update(d_ref, d_ref_dot, inst.get(*legs))
        inst.set_named(dict(zip([f"u[{i}]" for i in range(1, 7)], u)))
        inst.step(1e-3)
    out[name] = inst.get("pose.z", *legs)
    inst.free()


def test_closed_loop_at_1kHz_and_two_instances_in_parallel_threads(fmu_path):
    """Two controllers (different targets) in two threads, each with its own instance; fmpy's
    ctypes calls release the GIL, so the two instances really run concurrently. Each must give
    exactly what it gives alone, and reach its target heave."""
    alone = {}
    _closed_loop(fmu_path, "up", 0.02, 800, alone)
    _closed_loop(fmu_path, "down", -0.02, 800, alone)
    par = {}
    th = [threading.Thread(target=_closed_loop, args=(fmu_path, n, dz, 800, par)) for n, dz in (("up", 0.02), ("down", -0.02))]
    for x in th:
        x.start()
    for x in th:
        x.join()
    for n in ("up", "down"):
        assert np.array_equal(par[n], alone[n]), n
    # the loops work: measured 0.41 mm / 0.44 mm from the target after 0.8 s (the pistons stick
    # there: static friction holds the residual error); bound 1 mm
    assert abs(alone["up"][0] - (0.6 + 0.02)) < 1e-3
    assert abs(alone["down"][0] - (0.6 - 0.02)) < 1e-3
