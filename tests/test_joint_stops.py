"""The joint stops (docs/model.md 6.1, issue 28) in the FMUs: energy, events, the workspace they
keep, linearisation on a stop, the switch that keeps the earlier model, parameters and FMU state.
(Derivatives and trajectories against the reference: tests/test_fmu_vs_reference_joints.py; the
survival matrix: tests/test_survival.py.)"""
import re

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import ROOT, TWO_CHAMBER_FMU
from harness import CSInstance, Instance
from test_fmi3 import F3, new3, unz3, fmu3  # noqa: F401  (the FMI 3.0 instances of test_fmi3.py)

LEGS = range(1, 7)
POSE = [f"pose.{c}" for c in ("x", "y", "z", "alpha", "beta", "gamma")]
NAMES = (POSE + [f"vel[{k}]" for k in (1, 2, 3)] + [f"omega[{k}]" for k in (1, 2, 3)]
         + [f"leg[{i}].{q}" for i in LEGS for q in ("x_pos", "x_pos_dot", "d", "p_p", "p_n", "theta_A", "theta_B",
                                                     "M_A", "M_B")])
EVENT = re.compile(r"t = ([-+\d.e]+) s: leg (\d)'s (base|platform) joint (reaches|leaves) its stop")
# a conservative mechanism (docs/model.md 6.1, Energy): valves closed (u = 0), no friction
# (smooth law with b = F_c0 = F_s0 = 0), no rod or end-stop damping; the joint limits just beyond
# the home pose's 0.505 rad, so that a push reaches them
CONSERVATIVE = {"b": 0.0, "F_c0": 0.0, "F_s0": 0.0, "c_rod": 0.0, "c_stop": 0.0,
                "theta_A_max": 0.53, "theta_B_max": 0.53}
PUSH_T = 0.15                         # the push (F_ext[1] = 400 N, M_ext[3] = 60 N.m) until then


def _rot(a, b, g):
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    return np.array([[ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
                     [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg], [-sb, cb * sg, cb * cg]])


def _geometry(P):
    import sys
    sys.path.insert(0, str(ROOT / "examples"))
    import default_scenario as ds
    return ds.geometry(P)


def mechanical_energy(P, y):
    """The two-chamber plant's energy (docs/model.md 6.1, Energy) from its outputs and states y
    (NAMES): the platform's kinetic energy (c.g. at p: c_B = 0) and weight, the pistons' kinetic
    energy, the rods' springs, the gas (p v / (gamma1 - 1) per chamber: adiabatic, exact with the
    valves closed), the end stops' and the joint stops' springs (1/2 k e^2 beyond the limit)."""
    v = dict(zip(NAMES, y))
    R = _rot(v["pose.alpha"], v["pose.beta"], v["pose.gamma"])
    Ic = R @ np.diag([P["I_xx"], P["I_yy"], P["I_zz"]]) @ R.T
    vel = np.array([v[f"vel[{k}]"] for k in (1, 2, 3)])
    om = np.array([v[f"omega[{k}]"] for k in (1, 2, 3)])
    E = 0.5 * P["m"] * vel @ vel + 0.5 * om @ Ic @ om + P["m"] * P["g"] * v["pose.z"]
    stroke = P["d_max"] - P["d_min"]
    for i in LEGS:
        x, xd, d = v[f"leg[{i}].x_pos"], v[f"leg[{i}].x_pos_dot"], v[f"leg[{i}].d"]
        E += 0.5 * P["M_p"] * xd ** 2 + 0.5 * P["k_rod"] * (P["d_min"] + x - d) ** 2
        vp, vn = P["V_0p"] + P["A_pn"] * x, P["V_0n"] + P["A_pn"] * (stroke - x)
        E += (v[f"leg[{i}].p_p"] * vp + v[f"leg[{i}].p_n"] * vn) / (P["gamma1"] - 1)
        E += 0.5 * P["k_stop"] * max(-x, x - stroke, 0.0) ** 2
        for J in "AB":
            E += 0.5 * P["k_joint"] * max(v[f"leg[{i}].theta_{J}"] - P[f"theta_{J}_max"], 0.0) ** 2
    return E


def excess_and_rates(P, y):
    """Per joint (leg 1 A, leg 1 B, ...): the excess angle e = theta - theta_max, its rate from
    the pose and twist (docs/model.md 6.1: s_dot from the velocity of B_i), and the stop's moment."""
    v = dict(zip(NAMES, y))
    a, b = _geometry(P)
    R = _rot(v["pose.alpha"], v["pose.beta"], v["pose.gamma"])
    p = np.array([v[f"pose.{c}"] for c in "xyz"])
    vel = np.array([v[f"vel[{k}]"] for k in (1, 2, 3)])
    om = np.array([v[f"omega[{k}]"] for k in (1, 2, 3)])
    nB = R[:, 2]
    out = []
    for i in range(6):
        Rb = R @ b[i]
        D = p + Rb - a[i]
        d = np.linalg.norm(D)
        s = D / d
        u = vel + np.cross(om, Rb)
        sd = (u - (s @ u) * s) / d
        for c, cd, J in ((s[2], sd[2], "A"), (s @ nB, sd @ nB + s @ np.cross(om, nB), "B")):
            th = np.arccos(c)
            out.append((th - P[f"theta_{J}_max"], -cd / np.sin(th), v[f"leg[{i + 1}].M_{J}"]))
    return out


def _push_and_release(c_joint, h, T=0.6, tol=1e-9):
    """The two-chamber CS plant (cs.method bdf, rtol = atol = tol), CONSERVATIVE, pushed until
    PUSH_T and released, stepped by h; every contact event splits its step (the step redone from
    a saved FMU state up to 1e-9 s past the event time the log gives to 9 digits), so that the
    samples include the contacts' starts. Returns the samples after the release: times, energy,
    the stops' dissipated power just before and just after each sample (docs/model.md 6.1:
    (tau - k_joint e) e_dot over the joints in contact, 0 for a joint just coming into contact),
    the number of contacts made and the largest energy stored in the stops."""
    a = CSInstance(TWO_CHAMBER_FMU, logging_on=True)
    par = {**CONSERVATIVE, "c_joint": c_joint, "cs.rtol": tol, "cs.atol": tol}
    a.initialize(params=par, int_params={"frictionModel": 1, "cs.method": 4})
    P = {v.name: float(v.start) for v in a.md.modelVariables if v.causality == "parameter" and v.type == "Real"}
    P.update(par)

    def power(y, before_contact=False):
        return sum((tau - P["k_joint"] * max(e, 0.0)) * ed for e, ed, tau in excess_and_rates(P, y)
                   if (e > 0 or tau > 0) and not (before_contact and e < 1e-7))

    def stored(y):
        return sum(0.5 * P["k_joint"] * e ** 2 for e, _, _ in excess_and_rates(P, y) if e > 0)

    rows, n_on, V_max, t = [], 0, 0.0, 0.0
    for k in range(int(round(T / h))):
        pushing = t < PUSH_T - 1e-12
        a.set_named({"F_ext[1]": 400.0 if pushing else 0.0, "M_ext[3]": 60.0 if pushing else 0.0})
        s, n0 = a.fmu.getFMUstate(), len(a.messages)
        a.fmu.doStep(t, h)
        events = sorted({(float(m.group(1)), m.group(4)) for m in (EVENT.search(x[2]) for x in a.messages[n0:]) if m})
        if events:
            a.fmu.setFMUstate(s)
            del a.messages[n0:]
            tt = t
            for te, kind in events:
                te += 1e-9
                if not (tt + 1e-12 < te < t + h - 1e-12):
                    continue
                a.fmu.doStep(tt, te - tt)
                tt = te
                y = a.get(*NAMES)
                p = power(y)
                if not pushing:
                    rows.append((te, mechanical_energy(P, y), power(y, True) if kind == "reaches" else p, p))
                    n_on += kind == "reaches"
            a.fmu.doStep(tt, t + h - tt)
        a.fmu.freeFMUstate(s)
        t = (k + 1) * h
        y = a.get(*NAMES)
        V_max = max(V_max, stored(y))
        if t >= PUSH_T - 1e-12:
            p = power(y)
            rows.append((t, mechanical_energy(P, y), p, p))
    a.free()
    R = np.array(rows)
    return R[:, 0], R[:, 1], R[:, 2], R[:, 3], n_on, V_max


def test_energy_is_conserved_on_undamped_stops():
    """docs/model.md 6.1, Energy: with no dissipation anywhere (CONSERVATIVE, c_joint = 0) the
    stops store and return energy. After the release the platform swings on the air springs and
    bounces on its stops (several contacts); the energy stays constant to the solver's tolerance:
    measured 2.1e-6 J of 2790 J (gas energy mostly) with up to 9 J in the stops at a time. Bound
    1e-8 of the total: cs.rtol = 1e-9 bounds each state's local error by 1e-9 of it, the energy
    is a sum of terms each of which moves by about that relative amount, over a few hundred steps
    of local errors that do not all add up (the bound is 5x what was measured, and a stop whose
    wrench were not the potential's gradient, or one off by a factor, would violate it by orders:
    9 J stored and returned at every bounce)."""
    t, E, _, _, n_on, V_max = _push_and_release(0.0, 1e-3)
    assert n_on >= 4 and V_max > 1.0, (n_on, V_max)
    assert np.ptp(E) <= 1e-8 * abs(E[0]), (np.ptp(E), E[0])
    assert np.ptp(E) < 1e-5 * V_max


def test_energy_dissipated_by_the_stops_is_accounted_for():
    """With the default c_joint the stops dissipate: the energy lost after the release (6.39 J)
    is the integral of their dissipated power (tau - k_joint e) e_dot (docs/model.md 6.1), which
    the power samples integrate by the trapezoid rule between samples that include the contacts'
    starts (where the power jumps). The rule's error is second order in the step: measured 0.062
    J at 0.5 ms and 0.016 J at 0.25 ms (ratio 3.9; it must lie in [3, 5] for a second-order
    rule), and the Richardson extrapolation of the two meets the energy lost to 8e-5 of it (bound
    1e-3: a missing or wrong term of the power, e.g. the clamp's released spring energy or a
    joint's rate, was ~0.3 % of it)."""
    D = []
    for h in (5e-4, 2.5e-4):
        t, E, P_left, P_right, n_on, _ = _push_and_release(572.9577951308232, h)
        D.append(np.sum(0.5 * (P_right[:-1] + P_left[1:]) * np.diff(t)))
        lost = E[0] - E[-1]
        assert n_on >= 4
    assert lost > 1.0
    err = [abs(d - lost) for d in D]
    assert 3.0 < err[0] / err[1] < 5.0, err
    richardson = D[1] + (D[1] - D[0]) / 3
    assert abs(richardson - lost) <= 1e-3 * lost, (richardson, lost, D)


def test_the_stops_keep_the_mechanism_away_from_singular_poses(fmu_path):
    """The bound COND1_BOUND = 50 of tests/test_survival.py: no pose the stops allow (every joint
    within its limit plus 0.03 rad, far more than any run's excess; every leg length within
    [d_lo, d_hi]) has cond1(J) above 43.5. A constrained maximisation of log cond1(J) (SLSQP) from
    60 fixed-seed starts finds 43.5 at most (a yawed, lowered pose: z = 0.536 m, alpha = 1.29
    rad), at least 2x the home pose's 21.7; the poses the runs without stops ended at had 1.8e3
    to 1.2e5."""
    from scipy.optimize import minimize
    md = read_model_description(str(fmu_path))
    P = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"}
    a, b = _geometry(P)
    stroke = P["d_max"] - P["d_min"]
    d_lo, d_hi = P["d_min"] - 0.05 * stroke, P["d_max"] + 0.05 * stroke
    t_max = min(P["theta_A_max"], P["theta_B_max"]) + 0.03

    def kin(q):
        R = _rot(q[3], q[4], q[5])
        Rb = b @ R.T
        D = q[:3] + Rb - a
        d = np.linalg.norm(D, axis=1)
        s = D / d[:, None]
        return np.hstack([s, np.cross(Rb, s)]), d, np.arccos(np.clip(s[:, 2], -1, 1)), np.arccos(np.clip(s @ R[:, 2], -1, 1))

    def cond(q):
        J = kin(q)[0]
        return np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1)

    cons = [{"type": "ineq", "fun": lambda q: t_max - kin(q)[2]}, {"type": "ineq", "fun": lambda q: t_max - kin(q)[3]},
            {"type": "ineq", "fun": lambda q: kin(q)[1] - d_lo}, {"type": "ineq", "fun": lambda q: d_hi - kin(q)[1]}]
    rng = np.random.default_rng(1)
    best = 0.0
    for _ in range(60):
        q0 = np.array([0, 0, 0.6, 0, 0, 0]) + rng.uniform(-1, 1, 6) * [0.15, 0.15, 0.12, 0.6, 0.3, 0.3]
        q = minimize(lambda q: -np.log(cond(q)), q0, constraints=cons, method="SLSQP", options={"maxiter": 200}).x
        _, d, tA, tB = kin(q)
        if np.all(tA <= t_max + 1e-6) and np.all(tB <= t_max + 1e-6) and np.all(d >= d_lo - 1e-6) and np.all(d <= d_hi + 1e-6):
            best = max(best, cond(q))
    from test_survival import COND1_BOUND
    assert 2 * 21.7 < best <= 43.6 < COND1_BOUND, best


def test_joint_model_free_is_the_earlier_model(fmu_path):
    """jointModel = 1 (the limits only warned about) and the default stops give the same bits as
    long as no joint reaches its limit (1 s of valve commands, 1 ms CS steps), and beyond the
    limits jointModel = 1 has no stop (moments 0, joint indicators 1) where the stops carry."""
    out = POSE + [f"leg[{i}].{q}" for i in LEGS for q in ("d", "theta_A", "theta_B")]
    res = {}
    for jm in (1, 2):
        a = CSInstance(fmu_path)
        a.initialize(int_params={"jointModel": jm}, inputs={"u[1]": 1.5, "u[4]": -1.0})
        rows = []
        for _ in range(1000):
            a.step(1e-3)
            rows.append(a.get(*out))
        res[jm] = np.array(rows)
        a.free()
    assert np.max(res[2][:, 7:]) < 0.873 and np.ptp(res[2][:, 2]) > 1e-3   # moved, no limit reached
    assert np.array_equal(res[1], res[2])
    for jm, carrying in ((1, False), (2, True)):
        m = Instance(fmu_path)
        m.fmu.setInteger([m.vr["jointModel"], m.vr["frictionModel"]], [jm, 1])
        m.initialize(params={"theta_A_max": 0.5, "k_joint": 2e3})     # home: 0.505 rad
        import ctypes
        M = m.get(*[f"leg[{i}].M_A" for i in LEGS])
        zc = (ctypes.c_double * 31)()
        m.fmu.fmi2GetEventIndicators(m.fmu.component, zc, 31)
        assert (np.all(M > 0) if carrying else np.all(M == 0)), (jm, M)
        z = np.array(zc)[19:]
        assert np.all(z[0::2] > 0) if carrying else np.all(z == 1.0), (jm, z)    # base joints in contact
        m.free()


def test_fmi3_event_mode_reports_the_contacts(new3):  # noqa: F811
    """FMI 3.0 Co-Simulation with Event Mode and early return: each contact ends the step early at
    its time (eventHandlingNeeded), is handled in Event Mode (fmi3UpdateDiscreteStates logs it),
    and the same contacts come at the same times as in plain Co-Simulation, where fmi3DoStep
    handles them itself: within 1e-6 s, test_fmi3.py's bound for events found by two integrations
    (an early return restarts the next step from the event with another first step, so the two
    runs differ by the integrator's error, at cs.rtol = cs.atol = 1e-9 as there, over the
    indicator's slope; at the default 1e-6 they differ by 1.1e-6 s)."""
    def run(event_mode):
        inst = new3("CS", logging_on=True, event_mode=event_mode, early_return=event_mode)
        inst.fmu.setInt32([inst.vr["frictionModel"]], [1])
        inst.init(params={**CONSERVATIVE, "c_joint": 572.9577951308232, "cs.rtol": 1e-9, "cs.atol": 1e-9},
                  event_mode=event_mode)
        inst.fmu.setFloat64([inst.vr["F_ext"]], [400.0, 0.0, 0.0])
        inst.fmu.setFloat64([inst.vr["M_ext"]], [0.0, 0.0, 60.0])
        t, early = 0.0, []
        for k in range(300):
            target = (k + 1) * 1e-3
            for _ in range(50):
                st, ev, term, er, last = inst.st_do_step(t, target - t)
                assert st == 0 and not term, inst.messages[-3:]
                t = last
                if not er:
                    break
                early.append(last)
                assert ev
                inst.fmu.enterEventMode()
                while inst.fmu.updateDiscreteStates()[0]:
                    pass
                inst.fmu.enterStepMode()
        contacts = [(float(m.group(1)), int(m.group(2)), m.group(3), m.group(4))
                    for m in (EVENT.search(x) for x in inst.texts()) if m]
        return contacts, early

    c_event, early = run(True)
    c_plain, none = run(False)
    assert none == [] and len(c_event) >= 4
    assert [c[1:] for c in c_event] == [c[1:] for c in c_plain]
    spread = max(abs(x[0] - y[0]) for x, y in zip(c_event, c_plain))
    print(f"contacts: {len(c_event)}, largest time difference event mode vs plain {spread:.3g} s")
    assert spread < 1e-6, spread
    # every contact was an early return at its time (the log prints 9 digits)
    for tc, *_ in c_event:
        assert min(abs(tc - te) for te in early) < 1e-9 * max(1.0, tc) + 5e-10, tc


def test_linearisation_on_a_stop_has_its_stiffness_and_names_the_joints(fmu_path):
    """At a pose resting on its base joints' stops (limits 1 mrad below the home pose's angles:
    each stop carries k_joint * 1e-3 = 573 N.m at rest) the linear model is an equilibrium, names
    the six joints in contact, and its rigid-body modes are the stops': the six slowest
    oscillating modes of the free platform, 1.56 Hz and up on the air springs, stiffen to beyond
    20 Hz (measured 27.9 Hz), while the pistons' modes (227-237 Hz) stay where they were."""
    from stewartpneumatic import linearize
    free = linearize(fmu_path=fmu_path, outputs=["leg[1].theta_A"])
    assert free.joints_in_contact == []
    on = linearize(fmu_path=fmu_path, params={"theta_A_max": float(free.y0[0]) - 1e-3})
    assert on.is_equilibrium
    assert on.joints_in_contact == [f"leg[{i}].A" for i in LEGS]
    assert "joints on their stops" in on.summary()

    def oscillating_hz(lin):
        ev = np.linalg.eigvals(lin.A)
        return np.sort(np.abs(ev[ev.imag > 1e-6]) / (2 * np.pi))

    f0, f1 = oscillating_hz(free), oscillating_hz(on)
    assert f0[0] == pytest.approx(1.56, abs=0.01) and f1[0] > 20.0, (f0[:6], f1[:6])
    assert np.allclose(f0[-6:], f1[-6:], rtol=0.05)                   # the pistons' modes


@pytest.mark.parametrize("name,value,needle", [
    ("k_joint", -1.0, "invalid parameter k_joint"), ("c_joint", -1.0, "invalid parameter c_joint"),
    ("theta_A_max", np.pi, "invalid parameter theta_A_max"), ("theta_B_max", 0.0, "invalid parameter theta_B_max"),
    ("k_joint", 1e15, "the platform on the twelve joint stops")])
def test_bad_joint_parameters_are_refused(fmu_path, name, value, needle):
    a = Instance(fmu_path)
    with pytest.raises(Exception):
        a.initialize(params={name: value})
    assert any(needle in m for m in a.texts()), a.texts()


def test_joint_model_3_is_refused(fmu_path):
    a = Instance(fmu_path)
    a.fmu.setInteger([a.vr["jointModel"]], [3])
    with pytest.raises(Exception):
        a.initialize()
    assert any("invalid parameter jointModel: 3 is not 1 (free) or 2 (stops)" in m for m in a.texts()), a.texts()


def test_a_state_on_the_stops_is_restored_bit_for_bit(fmu_path):
    """An FMU state taken while joints are in contact, kept in memory and serialized (format
    version 5 carries the contact flags): both continue the run bit for bit."""
    a = CSInstance(fmu_path)
    a.initialize(params={"theta_A_max": 0.53, "theta_B_max": 0.53}, int_params={"frictionModel": 1})
    a.set_named({"F_ext[1]": 400.0, "M_ext[3]": 60.0})   # the push that drives the joints onto their stops
    for _ in range(200):
        a.step(1e-3)
    moments = [f"leg[{i}].M_{J}" for i in LEGS for J in "AB"]
    assert np.any(a.get(*moments) > 0)
    s = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(s)
    t0, rows = a.time, []
    for _ in range(100):
        a.step(1e-3)
        rows.append(a.get(*POSE, *moments))
    for restore in ("memory", "bytes"):
        a.fmu.setFMUstate(s if restore == "memory" else a.fmu.deSerializeFMUstate(blob))
        a.time = t0
        again = []
        for _ in range(100):
            a.step(1e-3)
            again.append(a.get(*POSE, *moments))
        assert np.array_equal(np.array(rows), np.array(again)), restore
    a.fmu.freeFMUstate(s)
    a.free()


def test_an_end_on_the_stops_names_the_joints(fmu_path):
    """A run that still ends names the joints resting on their stops (docs/model.md 11): pushed
    onto its stops (limits 0.53 rad, smooth friction), then the paper's ideal valve of leg 1 held
    at -10 V from 0.2 s empties a chamber (docs/model.md 8: its domain end), and the reason says
    which legs' joints are on their stops, base or platform, since when, and cond1(J) of the last
    accepted pose, a well-conditioned one (measured: ends at 0.377 s, legs 2 platform, 3 and 6
    base, cond1(J) 21.7). (A -8 kN load, which empties a chamber of the free platform, does not
    end this one: its stops carry what the chambers cannot.)"""
    from fmpy.fmi1 import FMICallException
    a = CSInstance(fmu_path)
    a.initialize(params={"theta_A_max": 0.53, "theta_B_max": 0.53}, int_params={"frictionModel": 1, "valveModel": 1})
    a.set_named({"F_ext[1]": 400.0, "M_ext[3]": 60.0})
    ended = None
    for k in range(1000):
        if k == 200:
            a.set_named({"u[1]": -10.0})
        try:
            a.step(1e-3)
        except FMICallException:
            ended = a.time
            break
    assert ended is not None and 0.2 < ended < 1.0, ended
    last = a.texts()[-1]
    assert "chamber pressure p_" in last and "joints on their stops: legs" in last, last
    m = re.search(r"joints on their stops: legs (.*?); largest angle", last)
    assert m and re.search(r"\d \((base|platform|base and platform), since t = [\d.e-]+ s\)", m.group(1)), last
    cond = float(re.search(r"has cond1\(J\) = (\S+) ", last).group(1))
    assert cond < 50, last
    a.free()
