"""The joint stops (docs/model.md 6.1, issue 28): the FMU (C: the stops' moments carried into the
platform as transverse forces at the joints, events located by the integrators) against the
independent Python reference (reference/: the stops' generalised force as minus the gradient of
their potential through its own Lagrangian formulation, its own event loop over scipy's Radau).

- derivatives, outputs (the stops' moments among them) and the 31 event indicators at random
  states with every joint on its stop;
- a trajectory that slams the platform into its stops and rests on them: the same contact events
  on the same joints, the pose within the bounds of the other trajectory comparisons, at rest on
  the stops at the end with the same moments.
"""
import ctypes
import re

import numpy as np
import pytest

import reference as ref
from harness import INPUT_NAMES, Instance
from stewartpneumatic import simulate_held
from test_fmu_vs_reference_hybrid import KIND as PISTON_KIND

DT = 1e-3
POSE = [f"pose.{n}" for n in ("x", "y", "z", "alpha", "beta", "gamma")]
# every joint beyond a 0.45 rad limit near the home pose (its joints lean 0.505 rad); a soft stop
# (k_joint 2e3 N.m/rad: moments ~100 N.m) so that the chambers can hold the initial equilibrium,
# and a damper (50 N.m.s/rad: ~20 N.m at the random rates below) that leaves every moment positive
IN_CONTACT = {"theta_A_max": 0.45, "theta_B_max": 0.45, "k_joint": 2e3, "c_joint": 50.0}
# the FMU's logEvents wording -> the reference's event kinds: the pistons' (test_fmu_vs_reference_hybrid.py)
# and the joints'
KIND = {**PISTON_KIND,
        "base joint reaches its stop": "joint_A_on", "base joint leaves its stop": "joint_A_off",
        "platform joint reaches its stop": "joint_B_on", "platform joint leaves its stop": "joint_B_off"}


def fmu_events(messages):
    """(t, leg, kind) of the FMU's logEvents lines, pistons and joints."""
    out = []
    for e in messages:
        m = re.match(r"t = ([-+\d.e]+) s: (?:piston of leg (\d)|leg (\d)'s) (.+?) \(", e)
        if m:
            out.append((float(m.group(1)), int(m.group(2) or m.group(3)), KIND[m.group(4)]))
    return out


def _near_home_state(rng, P):
    """A state near the home pose (5 mm, 0.02 rad) moving (a random twist), rods deflected by up
    to 0.1 mm, pressures off equilibrium: every joint stays 0.02 rad or more beyond 0.45 rad."""
    q = np.array([0, 0, 0.6, 0, 0, 0]) + rng.uniform(-1, 1, 6) * [5e-3, 5e-3, 5e-3, 0.02, 0.02, 0.02]
    d, _, _ = ref.ik(P, q)
    dd = ref.jacobian(P, q) @ rng.uniform(-0.2, 0.2, 6)
    x = np.zeros(30)
    for i in range(6):
        x[5 * i:5 * i + 5] = [rng.uniform(-3e5, 3e5), d[i] - P["d_min"] + rng.uniform(-1e-4, 1e-4),
                              dd[i] + rng.uniform(-0.01, 0.01), d[i], dd[i]]
    return q, x


@pytest.mark.parametrize("plant", ["default", "two"])
def test_derivatives_outputs_and_indicators_on_the_stops(fmu_path, two_chamber_fmu, plant):
    """Both plants: 100 random states with all twelve joints on their stops (the flags the initialisation set
    at the home pose, which the reference's initial modes give too) and random inputs. The two
    implementations reach the platform's accelerations by different routes (Newton-Euler with the
    transverse forces vs the Lagrangian with the gradient of the stops' potential), so they agree
    to rounding and to the forward kinematics' tolerance: tests/test_fmu_vs_reference.py's 1e-10
    relative to the largest derivative of its kind, but 1e-9 for d_ddot. A stop's moment depends
    on the pose through its excess angle e (~0.05 rad), and both implementations solve the pose
    only to 1e-12 m on the legs: the angles agree to ~1.5e-12 rad (measured 3e-12 relative), the
    moments to about that over e (measured 3.7e-11 relative), d_ddot to 1.0e-10 relative
    (measured; 8e-13 without the stops). A stop's moment is ~1e2 N.m here against rod forces
    ~1e2 N, so a wrong lever or sign moves d_ddot by far more. Outputs 1e-9 (of max(1,
    |value|)); the joint indicators (cosines minus cos(theta_max), ~0.03) to 1e-11 absolute (the
    cosines carry the poses' 1.5e-12 rad: measured 1.1e-12)."""
    P = ref.load_params(frictionModel=1, **IN_CONTACT)
    model = ref if plant == "default" else ref.two_chamber
    inst = Instance(fmu_path if plant == "default" else two_chamber_fmu)
    inst.fmu.setInteger([inst.vr["frictionModel"]], [1])
    inst.initialize(params=IN_CONTACT)
    x0 = inst.states()
    modes = model.initial_modes(P, x0)
    assert modes.joint_A.all() and modes.joint_B.all()
    names = POSE + [f"leg[{i}].{n}" for i in range(1, 7) for n in ("F", "theta_A", "theta_B", "M_A", "M_B")]
    rng = np.random.default_rng(2028)
    n_ev = inst.md.numberOfEventIndicators
    assert n_ev == 31
    npl = 5 if plant == "default" else 6
    for _ in range(100):
        _, x = _near_home_state(rng, P)
        if plant == "two":     # the chambers about p_m, their difference the random p_d
            x = ref.two_chamber.from_default_state(P, x)
        u = rng.uniform(-12, 12, 6)
        F_ext, M_ext = rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, *F_ext, *M_ext])))
        inst.set_states(x)
        a = inst.derivatives().reshape(6, npl)
        b = model.derivatives(P, x, u, F_ext, M_ext, modes=modes).reshape(6, npl)
        scale = np.max(np.abs(b), axis=0)
        # p_d (p_p, p_n), x_pos, x_pos_dot, d: 1e-10; d_dot: 1e-9
        bound = np.array([1e-10] * (npl - 1) + [1e-9])
        assert np.all(np.max(np.abs(a - b), axis=0) <= bound * scale), (a - b) / scale
        o = model.outputs(P, x, modes=modes)
        got, want = inst.get(*names), np.array([o[n] for n in names])
        assert np.all(np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want))), \
            [(n, g, w) for n, g, w in zip(names, got, want) if abs(g - w) > 1e-9 * max(1, abs(w))]
        assert min(o[f"leg[{i}].M_{J}"] for i in range(1, 7) for J in "AB") > 0   # every stop carries
        zc = (ctypes.c_double * n_ev)()
        inst.fmu.fmi2GetEventIndicators(inst.fmu.component, zc, n_ev)
        zr = model.event_indicators(P, x, u, F_ext, M_ext, modes)
        assert np.max(np.abs(np.array(zc)[19:] - zr[19:])) <= 1e-11
        assert np.all(np.array(zc)[19:] > 0)          # in contact: positive while it holds
    inst.free()


def test_trajectory_slams_into_the_stops_and_rests_on_them(fmu_path):
    """The valves closed, a lateral push and a yawing moment from 0.05 s held on: the platform
    swings out, its legs' joints reach their stops (limits 0.53 rad, just beyond the home pose's
    0.505; the default k_joint and c_joint), it bounces on them and comes to rest there, held by
    the stops (smooth friction, so the pistons' friction does not hold it first). FMU (fmpy's
    CVODE on the 31 indicators, Model Exchange) against the reference (Radau, its own event
    loop): the same contact events on the same joints in the same order, times within 1e-6 s,
    the pose within 3e-7 m / rad (the bounds of tests/test_fmu_vs_reference_hybrid.py: both
    solvers at rtol 1e-9 / 1e-8), and at the end at rest on the stops with the same moments
    (1e-6 relative: they are k_joint e with e ~ 3e-4 rad known to ~1e-10 rad at these
    tolerances)."""
    lim = {"theta_A_max": 0.53, "theta_B_max": 0.53}
    P = ref.load_params(frictionModel=1, **lim)
    T = 0.8
    t = np.round(np.arange(0.0, T + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, 6] = np.where(t >= 0.05, 400.0, 0.0)     # F_ext[1]
    U[:, 11] = np.where(t >= 0.05, 60.0, 0.0)     # M_ext[3]
    moments = [f"leg[{i}].M_{J}" for i in range(1, 7) for J in "AB"]
    a = simulate_held(t, U, POSE + moments, start_values={"frictionModel": 1, **lim}, rtol=1e-9)
    b = ref.simulate(P, t, U, rtol=1e-8)
    ea = [e for e in fmu_events(a["events"]) if e[2].startswith("joint")]
    eb = [e for e in b["events"] if e[2].startswith("joint")]
    assert len(ea) >= 4 and any(k.endswith("_off") for _, _, k in ea)   # contacts made and left: bounces
    assert len(ea) == len(eb), (ea, eb)
    for x, y in zip(sorted(ea, key=lambda e: (round(e[0], 6), e[1], e[2])), sorted(eb, key=lambda e: (round(e[0], 6), e[1], e[2]))):
        assert x[1:] == y[1:] and abs(x[0] - y[0]) < 1e-6, (x, y)
    dt = max(abs(x[0] - y[0]) for x, y in zip(sorted(ea, key=lambda e: (round(e[0], 6), e[1], e[2])),
                                               sorted(eb, key=lambda e: (round(e[0], 6), e[1], e[2]))))
    dq = max(np.max(np.abs(a[n] - b[n])) for n in POSE)
    print(f"{len(ea)} contact events, times within {dt:.2g} s, pose within {dq:.2g}")
    for n in POSE:
        assert np.max(np.abs(a[n] - b[n])) < 3e-7, n
    # resting on the stops at the end: the same stops carry without a break through the last
    # 200 ms with settling moments (within 2 %, measured 0.9 %: the bounces have died out; the
    # pistons' slow creep under the load, smooth friction holding nothing at rest, still moves
    # the pose by ~1e-5 m per 100 ms), equal to the reference's
    end = np.array([a[n][-1] for n in moments])
    carrying = [n for n in moments if np.all(a[n][-200:] > 0)]
    assert carrying and set(carrying) == {n for n, v in zip(moments, end) if v > 0}, carrying
    for n in carrying:
        assert np.ptp(a[n][-200:]) < 2e-2 * a[n][-1], n
    np.testing.assert_allclose(end, [b[n][-1] for n in moments], rtol=1e-6, atol=1e-6 * end.max())
