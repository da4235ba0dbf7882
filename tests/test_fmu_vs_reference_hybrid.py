"""The hybrid stick-slip / end-stop model (docs/model.md section 7): the FMU (C, events located by
fmpy's CVODE on the 18 indicators) against the independent reference (its own event loop over
scipy's Radau), on identical held inputs."""
import ctypes
import re

import numpy as np
import pytest

import reference as ref
from stewartpneumatic import simulate_held
from test_stick_slip import analytic_breakaway

DT = 1e-3
KIND = {"breaks away": "breakaway", "sticks": "stick", "reverses without sticking": "reversal",
        "touches its lower end stop": "contact_lower_on", "leaves its lower end stop": "contact_lower_off",
        "touches its upper end stop": "contact_upper_on", "leaves its upper end stop": "contact_upper_off"}


def fmu_events(messages):
    out = []
    for e in messages:
        m = re.match(r"t = ([-+\d.e]+) s: piston of leg (\d) (.+?) \(", e)
        if m:
            out.append((float(m.group(1)), int(m.group(2)), KIND[m.group(3)]))
    return out


def _compare_events(a, b, dt_bound):
    """Same events, same legs, same kinds, in time order (ties between legs at equal times may
    come in either order), times within dt_bound."""
    assert len(a) == len(b), (a, b)
    a = sorted(a, key=lambda e: (round(e[0], 6), e[1]))
    b = sorted(b, key=lambda e: (round(e[0], 6), e[1]))
    for ea, eb in zip(a, b):
        assert ea[1:] == eb[1:], (ea, eb)
        assert abs(ea[0] - eb[0]) < dt_bound, (ea, eb)


def test_breakaway_time_agrees_with_reference_and_analytic():
    # the analytic breakaway time holds for the paper's ideal valve k_v V (valveModel = 1)
    P = ref.load_params(valveModel=1)
    t = np.round(np.arange(0.0, 0.35 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = np.where(t >= 0.1, 2.0 * (t - 0.1), 0.0)
    a = simulate_held(t, U, ["leg[1].x_pos"], start_values={"valveModel": 1}, rtol=1e-9)
    b = ref.simulate(P, t, U, rtol=1e-9)
    ea, eb = fmu_events(a["events"]), list(b["events"])
    assert [e[1:] for e in ea] == [e[1:] for e in eb] == [(1, "breakaway")]
    want = analytic_breakaway(P, a["leg[1].x_pos"][0], t, U[:, 0])
    # FMU: root location + p_d integration error < 1e-8 s (test_stick_slip); the reference
    # locates it by brentq to 1e-12 s (measured 4e-16 s); the FMU's log prints 9 digits (1e-9 s)
    assert abs(eb[0][0] - want) < 1e-10
    assert abs(ea[0][0] - want) < 1e-8


def test_reversing_sine_stick_phases_agree():
    """1.5 V, 2 Hz sine on valve 1 for 0.9 s: pistons break away, reverse and stick on several
    legs (28 transitions: 16 breakaways, 12 sticks). Both implementations must find the same
    transitions on the same legs in the same order. Measured: times within 8e-8 s, pose within
    3e-8 m / rad. Bounds: 1e-6 s (a breakaway is where F_app, which carries k_rod times the rod
    deflection, reaches F_s0: 1e-10 m of state error moves it by ~1e-6 s, and both solvers run at
    rtol 1e-8 to 1e-9), 3e-7 m / rad on the pose (10x)."""
    P = ref.load_params()
    t = np.round(np.arange(0.0, 0.9 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 0] = 1.5 * np.sin(2 * np.pi * 2.0 * t)
    names = ["pose.z", "pose.gamma", "pose.x", "leg[1].d"]
    a = simulate_held(t, U, names, rtol=1e-9, bool_outputs=["leg[1].stuck"])
    b = ref.simulate(P, t, U, rtol=1e-8)
    ea = fmu_events(a["events"])
    kinds = [e[2] for e in ea]
    assert kinds.count("stick") >= 8 and kinds.count("breakaway") >= 10   # the scenario sticks
    _compare_events(ea, list(b["events"]), 1e-6)
    for n in names:
        assert np.max(np.abs(a[n] - b[n])) < 3e-7, n
    # the stuck output agrees except within 1 ms of a transition
    diff = np.flatnonzero(a["leg[1].stuck"] != (b["leg[1].stuck"] > 0.5))
    t_tr = np.array([e[0] for e in ea if e[1] == 1])
    assert all(np.min(np.abs(t_tr - t[k])) < DT for k in diff)
    # no chattering: events per second bounded, and no two transitions of a leg closer than 1 ms
    assert len(ea) / t[-1] < 60
    for leg in range(1, 7):
        tl = np.array([e[0] for e in ea if e[1] == leg])
        assert np.all(np.diff(tl) > 1e-3)


def test_platform_trajectory_with_stick_slip_agrees():
    """External force and moment steps with the valves closed: the pistons hold, then break away
    as the load comes onto them, and the platform settles; pose and legs agree as above."""
    P = ref.load_params()
    t = np.round(np.arange(0.0, 0.5 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 6] = np.where(t >= 0.05, 80.0, 0.0)
    U[:, 11] = np.where(t >= 0.15, 10.0, 0.0)
    U[:, 8] = np.where(t >= 0.25, -150.0, 0.0)
    names = ["pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma"] + [f"leg[{i}].d" for i in range(1, 7)]
    a = simulate_held(t, U, names, rtol=1e-9)
    b = ref.simulate(P, t, U, rtol=1e-8)
    ea = fmu_events(a["events"])
    assert len(ea) >= 6
    _compare_events(ea, list(b["events"]), 1e-6)
    for n in names:
        assert np.max(np.abs(a[n] - b[n])) < 3e-7, n


def test_event_indicators_match_reference(fmu_path):
    """The 18 indicators (docs/model.md 7.3) at 100 random states, in the initial modes (all
    pistons stuck, no contact): F_s0 - |F_app| (F_app from pressures, rod deflection and rod
    damping) and the stop distances. Same formulas, different code: 1e-9 relative to the largest
    indicator of its kind (F_app ~ 1e2..1e3 N here) covers rounding; a missing term (e.g. the
    rod damping c_rod d_dot ~ 10..600 N) is far above it."""
    from harness import INPUT_NAMES, Instance
    from test_fmu_vs_reference import random_state
    P = ref.load_params()
    inst = Instance(fmu_path)
    inst.initialize()
    x0 = inst.states()
    modes = ref.initial_modes(P, x0)
    assert np.all(modes.mode == 0)
    rng = np.random.default_rng(11)
    for _ in range(100):
        _, x = random_state(rng)
        x[2::5] = 0.0                       # stuck pistons: zero velocity
        u = rng.uniform(-5, 5, 6)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, 0, 0, 0, 0, 0, 0])))
        inst.set_states(x)
        zc = (ctypes.c_double * 31)()       # 18 of the modes, z_dom (compared in test_fmu_vs_reference_valve),
        inst.fmu.fmi2GetEventIndicators(inst.fmu.component, zc, 31)   # then the joints' (test_fmu_vs_reference_joints)
        z = np.array(zc)[:18]
        zr = ref.event_indicators(P, x, u, (0, 0, 0), (0, 0, 0), modes)[:18]
        for k in range(3):
            scale = np.max(np.abs(zr[k::3]))
            assert np.max(np.abs(z[k::3] - zr[k::3])) <= 1e-9 * scale, (k, z[k::3], zr[k::3])
    inst.free()
