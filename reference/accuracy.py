"""Measure the reference's accuracy figures quoted in docs/reference.md.

    cd /work/main && .venv/bin/python -m reference.accuracy            # quick figures (~3 s)
    cd /work/main && .venv/bin/python -m reference.accuracy --sim      # + simulation figures (~2 min)
    cd /work/main && .venv/bin/python -m reference.accuracy --hybrid   # + hybrid-model figures (~1 min)
"""
import argparse
import time

import numpy as np

from . import dynamics, legs, paper
from .hybrid import SMOOTH, Modes
from .kinematics import (_cosine_gradients_cs_batch, _joint_cosine_gradients_closed,
                         _joint_cosine_gradients_loop, fk, geometry, ik, jacobian, jacobian_q,
                         joint_cosine_gradients, rotation)
from .model import _rhs, _rhs_batch, derivatives, initial_state
from .params import load_params, state_nominals
from .simulation import _WarmStart, simulate

H = 1e-20


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def newton_euler_d_ddot(p, q, d_dot, F, F_ext, M_ext):
    """docs/model.md section 5 (the C model's route), for comparison."""
    d, s, Rb = ik(p, q)
    J = jacobian(p, q)
    v, w = np.split(np.linalg.solve(J, d_dot), 2)
    R = rotation(*q[3:])
    rc = R @ np.array([p["c_B[1]"], p["c_B[2]"], p["c_B[3]"]])
    m = p["m"]
    Ic = R @ np.diag([p["I_xx"], p["I_yy"], p["I_zz"]]) @ R.T
    fg = np.array([0.0, 0.0, -m * p["g"]])
    W = J.T @ F
    A = np.block([[m * np.eye(3), -m * _skew(rc)], [m * _skew(rc), Ic - m * _skew(rc) @ _skew(rc)]])
    b = np.r_[W[:3] + fg + F_ext - m * np.cross(w, np.cross(w, rc)),
              W[3:] + np.cross(rc, fg) + M_ext - np.cross(w, Ic @ w)
              - m * np.cross(rc, np.cross(w, np.cross(w, rc)))]
    vd, wd = np.split(np.linalg.solve(A, b), 2)
    u = v + np.cross(w, Rb)
    return np.array([s[i] @ (vd + np.cross(wd, Rb[i]) + np.cross(w, np.cross(w, Rb[i])))
                     + (u[i] @ u[i] - d_dot[i] ** 2) / d[i] for i in range(6)])


def _pose(rng):
    return np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(0.56, 0.68), rng.uniform(-0.2, 0.2, 3)]


def quick():
    rng = np.random.default_rng(2024)
    P = load_params(**{"c_B[1]": 0.03, "c_B[2]": -0.02, "c_B[3]": 0.05,
                       "I_xx": 1.7, "I_yy": 2.3, "I_zz": 3.1})
    n = 200
    # 1. Lagrangian joint space vs Newton-Euler
    err = scale = 0.0
    for _ in range(n):
        q = _pose(rng)
        dd = rng.normal(size=6) * 0.3
        F = rng.normal(size=6) * 300 + 100
        Fe, Me = rng.normal(size=3) * 50, rng.normal(size=3) * 20
        a = dynamics.leg_accelerations(P, q, dd, F, Fe, Me)[0]
        b = newton_euler_d_ddot(P, q, dd, F, Fe, Me)
        err = max(err, np.abs(a - b).max())
        scale = max(scale, np.abs(b).max())
    print(f"Lagrangian (eqs. 44-47 corrected) vs Newton-Euler d_ddot, {n} random states: "
          f"max |diff| = {err:.2e} m/s^2 (max |d_ddot| = {scale:.1f} m/s^2)")
    # 2. FK round trip
    res = perr = 0.0
    for k in range(n):
        q = _pose(rng)
        d = ik(P, q)[0]
        qf = fk(P, d, None if k % 2 else q + rng.normal(size=6) * 0.01)
        res = max(res, np.abs(ik(P, qf)[0] - d).max())
        perr = max(perr, np.abs(qf - q).max())
    print(f"fk(ik(q)), {n} poses: max leg residual = {res:.2e} m, max pose error = {perr:.2e} (m, rad)")
    # 3. skew symmetry, M vs kinetic energy definition
    sk = 0.0
    for _ in range(n):
        q = np.r_[_pose(rng)[:3], rng.uniform(-1.2, 1.2, 3)]
        qd = rng.normal(size=6)
        _, C, _ = dynamics.task_space(P, q, qd)
        Md = dynamics.mass_matrix(P, q + 1j * H * qd).imag / H
        N = Md - 2 * C
        sk = max(sk, np.abs(N + N.T).max() / np.abs(Md).max())
    print(f"|(M_dot - 2C) + (M_dot - 2C)^T| / |M_dot|, {n} states: max = {sk:.2e}")
    # 4. Jacobian vs central differences
    je = 0.0
    for _ in range(20):
        q = _pose(rng)
        Jq = jacobian_q(P, q)
        Jfd = np.column_stack([(ik(P, q + e)[0] - ik(P, q - e)[0]) / 2e-6 for e in np.eye(6) * 1e-6])
        je = max(je, np.abs(Jq - Jfd).max())
    print(f"J_q vs central differences of IK (h = 1e-6): max |diff| = {je:.2e} (FD truncation/rounding)")
    # 5. equilibrium
    for label, p, Fe, Me in [("default", load_params(), (0, 0, 0), (0, 0, 0)),
                             ("offset+wrench", load_params(**{"c_B[1]": 0.03, "c_B[3]": 0.05,
                                                              "pose0.x": 0.02, "pose0.beta": 0.05}),
                              (10, -5, -30), (2, -3, 1))]:
        x0 = initial_state(p, Fe, Me)
        dx = derivatives(p, x0, np.zeros(6), Fe, Me).reshape(6, 5)
        print(f"initial_state ({label}): max |der| per field (p_d, x_pos, x_pos_dot, d, d_dot) = "
              + ", ".join(f"{v:.1e}" for v in np.abs(dx).max(axis=0)))
    # 6. paper eq. 33 and eq. 35
    p0 = dict(P, **{"c_B[1]": 0.0, "c_B[2]": 0.0, "c_B[3]": 0.0})
    ang = np.array([0.3, -0.4, 0.5])
    ours = dynamics.mass_matrix(p0, np.r_[0, 0, 0.6, ang])[3:, 3:]
    eq33 = paper.M_rot_eq33(ang[1], ang[2], P["I_xx"], P["I_yy"], P["I_zz"])
    print(f"eq. 33 vs correct ZYX rotational mass block at angles {ang}: max |diff| = "
          f"{np.abs(ours - eq33).max():.3f} kg m^2 (|M| ~ {np.abs(ours).max():.2f})")


def joint_stop_checks():
    """The joint stops' numerics (docs/reference.md, *The joint stops*): the complex-step cosine
    gradients against their closed form, and the batched evaluations (the three collocation
    points of a Newton iteration side by side, solvers.RadauFloor) against single ones, which
    must agree bit for bit."""
    rng = np.random.default_rng(28)
    P = load_params(frictionModel=1)
    a, bB = geometry(P)
    rel = 0.0
    same_loop = same_batch = True
    for _ in range(200):
        q = np.r_[_pose(rng)[:3], rng.uniform(-0.4, 0.4, 3)]
        cs = joint_cosine_gradients(P, q)
        cl = _joint_cosine_gradients_closed(P, q)
        rel = max(rel, max(np.abs(x - y).max() / np.abs(y).max() for x, y in zip(cs[2:], cl[2:])))
        same_loop &= all(np.array_equal(x, y) for x, y in zip(cs, _joint_cosine_gradients_loop(P, q)))
        g3 = _cosine_gradients_cs_batch(a, bB, np.array([q, q + 1e-3, q - 2e-3]))
        same_batch &= np.array_equal(g3[0], np.stack(cs[2:]))
    print(f"joint cosine gradients, 200 poses: complex step vs closed form max relative diff "
          f"{rel:.1e}; batch of six complex steps == loop over them: {same_loop}; "
          f"batch of poses == single: {same_batch}")
    # the batched right-hand side vs single calls, at random states beyond the limits
    bad = 0
    for _ in range(50):
        q0 = np.r_[_pose(rng)[:3], rng.uniform(-0.3, 0.3, 3)]
        Y = []
        for _ in range(3):
            q = q0 + rng.normal(size=6) * 1e-3
            X = np.zeros((6, 5))
            X[:, 3] = ik(P, q)[0]
            X[:, 1] = X[:, 3] - P["d_min"] + rng.normal(size=6) * 1e-5
            X[:, 4] = jacobian_q(P, q) @ (rng.normal(size=6) * 0.05)
            X[:, 0] = rng.normal(size=6) * 1e4
            X[:, 2] = rng.normal(size=6) * 0.02
            Y.append(X.reshape(-1))
        Y = np.array(Y)
        m = Modes(np.full(6, SMOOTH), np.zeros(6), np.zeros(6), rng.random(6) < 0.5, rng.random(6) < 0.5)
        u, Fe, Me = rng.uniform(-2, 2, 6), rng.normal(size=3) * 50, rng.normal(size=3) * 10
        w1, w2 = _WarmStart(slice(3, None, 5)), _WarmStart(slice(3, None, 5))
        single = []
        for y in Y:
            dx, q, Jq = _rhs(P, y, u, Fe, Me, w1.guess(y), m)
            w1.remember(y, q, Jq)
            single.append(dx)
        batch, _ = _rhs_batch(P, Y, u, Fe, Me, w2, m)
        bad += int(not np.array_equal(np.array(single), batch))
    print(f"batched right-hand side (3 states, joint stops in contact, valves open) vs single "
          f"calls, 50 cases: {bad} differ in any bit")


def sims():
    p = load_params()
    nom = np.asarray(state_nominals())
    t = np.linspace(0, 0.6, 61)
    inp = np.zeros((len(t), 12))
    inp[:, 0] = 0.5 * np.sin(2 * np.pi * t)
    inp[:, 3] = -0.3
    for fm in (2, 1):
        p = load_params(frictionModel=fm)
        r9 = simulate(p, t, inp, rtol=1e-9)
        r11 = simulate(p, t, inp, rtol=1e-11)
        rfd = simulate(p, t, inp, rtol=1e-9, jac="fd")
        print(f"frictionModel {fm}, valve-sine 0.6 s: max |x(rtol 1e-9) - x(rtol 1e-11)| / nominal = "
              f"{(np.abs(r9['x'] - r11['x']) / nom).max():.1e}; approx vs FD Newton Jacobian: "
              f"{(np.abs(r9['x'] - rfd['x']) / nom).max():.1e}; events {r9['n_events']}")
    t = np.linspace(0, 2, 201)
    for fm in (2, 1):
        p = load_params(frictionModel=fm)
        for label in ("zero input", "1 V step on all valves at 0.1 s", "valve sine/steps"):
            inp = np.zeros((len(t), 12))
            if label.startswith("1 V"):
                inp[t >= 0.1, :6] = 1.0
            elif label.startswith("valve sine"):
                inp[:, 0] = 0.5 * np.sin(2 * np.pi * t)
                inp[:, 3] = -0.3
                inp[t >= 1.0, 1] = 0.4
            t0 = time.perf_counter()
            r = simulate(p, t, inp)
            print(f"frictionModel {fm}, 2 s, {label}, 201-point grid: "
                  f"{time.perf_counter() - t0:.1f} s wall, {r['n_events']} events")


def hybrid():
    """Figures of the hybrid model quoted in docs/reference.md (the same scenarios as
    tests/test_reference_hybrid.py)."""
    p = load_params()
    x0 = initial_state(p)
    # (a) breakaway under a 1 V/s ramp held on a 1 ms grid vs the staircase integral
    h = 1e-3
    t = np.round(np.arange(0.0, 0.31 + h / 2, h), 12)
    inp = np.zeros((len(t), 12))
    inp[:, 0] = t
    t0 = time.perf_counter()
    r = simulate(p, t, inp, rtol=1e-9)
    wall = time.perf_counter() - t0
    vp, vn = legs.chamber_volumes(p, x0[1])
    kappa = p["gamma1"] * p["R_g"] * p["T_s"] * p["k_v"] * (1 / vp + 1 / vn)
    I = np.concatenate([[0.0], np.cumsum(inp[:-1, 0] * np.diff(t))])
    Istar = p["F_s0"] / (p["A_pn"] * kappa)
    m = int(np.nonzero(I >= Istar)[0][0]) - 1
    tb = t[m] + (Istar - I[m]) / inp[m, 0]
    print(f"ramp 1 V/s: breakaway t = {r['events'][0][0]!r} s, analytic {tb!r} s, "
          f"diff {r['events'][0][0] - tb:.1e} s; {wall:.1f} s wall for 0.31 s")
    # (b) reversing sine
    for rtol in (1e-8, 1e-9):
        h, T = 2e-3, 0.9
        t = np.round(np.arange(0.0, T + h / 2, h), 12)
        inp = np.zeros((len(t), 12))
        inp[:, 0] = 1.5 * np.sin(2 * np.pi * 2.0 * t)
        t0 = time.perf_counter()
        r = simulate(p, t, inp, rtol=rtol)
        wall = time.perf_counter() - t0
        kinds = {}
        for _, leg, kind in r["events"]:
            kinds[kind] = kinds.get(kind, 0) + 1
        gaps = [np.min(np.diff([e[0] for e in r["events"] if e[1] == leg]))
                for leg in range(1, 7) if sum(e[1] == leg for e in r["events"]) > 1]
        print(f"sine 1.5 V 2 Hz on valve 1, 0.9 s, rtol {rtol:g}: {r['n_events']} events {kinds}, "
              f"min spacing per leg {min(gaps) * 1e3:.1f} ms; {wall:.1f} s wall")
    # (c) end stop
    p = load_params(**{"pose0.z": 0.455})
    h, T = 2.5e-4, 0.12
    t = np.round(np.arange(0.0, T + h / 2, h), 12)
    inp = np.zeros((len(t), 12))
    inp[:, 0] = np.where(t < 0.08, -4.0, 4.0)
    t0 = time.perf_counter()
    r = simulate(p, t, inp, rtol=1e-8)
    wall = time.perf_counter() - t0
    F_max = np.max(np.abs(p["A_pn"] * r["x"][:, 0] - r["leg[1].F"]))
    print(f"end stop (leg 1 at -4 V into x_pos = 0): penetration {-r['x'][:, 1].min() * 1e3:.4f} mm, "
          f"F_max/k_stop {F_max / p['k_stop'] * 1e3:.4f} mm, {r['n_events']} events; {wall:.1f} s wall")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--sim", action="store_true")
    ap.add_argument("--hybrid", action="store_true")
    args = ap.parse_args()
    quick()
    joint_stop_checks()
    if args.sim:
        sims()
    if args.hybrid:
        hybrid()
