"""Self-checks of the independent Python reference (reference/), on its own.

Every tolerance is stated with its reason.  "Rounding" below means double-precision round-off
amplified by the few (< 1e3) arithmetic operations and the condition numbers involved; the
complex-step derivatives used by the reference are exact to rounding (no truncation error).
"""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import reference as ref                      # noqa: E402
from reference import dynamics, legs, paper  # noqa: E402

MD = ROOT / "modelDescription" / "modelDescription.xml"
H = 1e-20   # complex step used by the tests' own derivatives


def skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.fixture(scope="module")
def P0():
    return ref.load_params()


@pytest.fixture(scope="module")
def P():
    """Non-default parameters that switch on every coupling: c.g. offset, asymmetric inertia."""
    return ref.load_params(**{"c_B[1]": 0.03, "c_B[2]": -0.02, "c_B[3]": 0.05,
                              "I_xx": 1.7, "I_yy": 2.3, "I_zz": 3.1})


def random_pose(rng):
    """A reachable pose (legs well inside [d_min, d_max] for the default geometry)."""
    return np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(0.56, 0.68), rng.uniform(-0.2, 0.2, 3)]


# ----------------------------------------------------------------------------- parameters
def test_params_are_the_xml_defaults():
    root = ET.parse(MD).getroot()
    # Real parameters parse with float(), Integer ones (frictionModel) with int()
    conv = {"Real": float, "Integer": int, "Enumeration": int}
    xml = {sv.get("name"): conv[next(iter(sv)).tag](next(iter(sv)).get("start"))
           for sv in root.iter("ScalarVariable") if sv.get("causality") == "parameter"}
    p = ref.load_params()
    assert p == xml                                    # exact: same strings parsed by float()
    assert type(p["valveModel"]) is int and p["valveModel"] == 2      # model.md s. 8: default 2
    q = ref.load_params(**{"pose0.z": 0.65}, c_B_3=0.01)
    assert q["pose0.z"] == 0.65 and q["c_B[3]"] == 0.01 and q["r_A"] == xml["r_A"]
    with pytest.raises(KeyError):
        ref.load_params(no_such_parameter=1.0)


def test_output_names_match_xml(P0):
    out = ref.outputs(P0, ref.initial_state(P0))
    root = ET.parse(MD).getroot()
    names = [sv.get("name") for sv in root.iter("ScalarVariable") if sv.get("causality") == "output"]
    assert list(out) == names


# ----------------------------------------------------------------------------- kinematics
def test_geometry_eqs_2_to_8(P0):
    a, bB = ref.geometry(P0)
    # radii exact to rounding (|cos, sin| = 1 to 1 ulp)
    assert np.allclose(np.linalg.norm(a, axis=1), P0["r_A"], rtol=0, atol=1e-15)
    assert np.allclose(np.linalg.norm(bB, axis=1), P0["r_B"], rtol=0, atol=1e-15)
    lam = np.arctan2(a[:, 1], a[:, 0])
    phi = np.arctan2(bB[:, 1], bB[:, 0])
    sep = lambda x, y: np.angle(np.exp(1j * (y - x)))
    for k in (0, 2, 4):      # pair separations are the parameters theta_A, theta_B (eqs. 4, 8)
        assert abs(sep(lam[k], lam[k + 1]) - P0["theta_A"]) < 1e-14
        assert abs(sep(phi[k], phi[k + 1]) - P0["theta_B"]) < 1e-14
        # eqs. 3, 7: lambda_i = i pi/3 - theta_A/2 for odd i = k+1
        assert abs(sep((k + 1) * np.pi / 3 - P0["theta_A"] / 2, lam[k])) < 1e-14


def test_rotation_eq15_matches_zyx_product():
    rng = np.random.default_rng(0)
    for _ in range(10):
        ang = rng.uniform(-1.5, 1.5, 3)
        R15 = ref.rotation(*ang)                       # eq. 15 entry by entry (kinematics)
        Rp, dR = dynamics._rot_batch(ang[None, :])     # Rz Ry Rx product (dynamics)
        assert np.max(np.abs(R15 - Rp[0])) < 1e-15 * 4        # a few ulp of O(1) entries
        assert np.max(np.abs(R15.T @ R15 - np.eye(3))) < 1e-15 * 8
        assert abs(np.linalg.det(R15) - 1) < 1e-14
        for j in range(3):                             # analytic partials vs complex step of eq. 15
            a = ang.astype(complex)
            a[j] += 1j * H
            assert np.max(np.abs(ref.rotation(*a).imag / H - dR[0, j])) < 1e-15 * 8


def test_T_w_is_the_angular_velocity_map():
    """omega from [omega]x = R_dot R^T (R_dot by complex step along the angle rates) equals
    T_w theta_dot (docs/model.md section 3); exact to rounding -> 1e-14."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        ang = rng.uniform(-1.2, 1.2, 3)
        rate = rng.normal(size=3)
        Rdot = ref.rotation(*(ang + 1j * H * rate)).imag / H
        w = vee(Rdot @ ref.rotation(*ang).T)
        assert np.max(np.abs(ref.T_w(ang[0], ang[1]) @ rate - w)) < 1e-14 * (1 + np.abs(w).max())


def test_ik_matches_expanded_eq14(P0):
    """Eq. 14 (expanded |p + R b_i - a_i|^2) with b_ix, b_iy read as the platform-frame
    components b_iu, b_iv of eq. 6 reproduces d_i^2 (to rounding, 1e-14 m^2)."""
    rng = np.random.default_rng(20)
    a, bB = ref.geometry(P0)
    for _ in range(10):
        q = random_pose(rng)
        x, y, z = q[:3]
        R = ref.rotation(*q[3:])
        d = ref.ik(P0, q)[0]
        bu, bv = bB[:, 0], bB[:, 1]
        d2 = (x ** 2 + y ** 2 + z ** 2 + P0["r_A"] ** 2 + P0["r_B"] ** 2
              + 2 * (R[0, 0] * bu + R[0, 1] * bv) * (x - a[:, 0])
              + 2 * (R[1, 0] * bu + R[1, 1] * bv) * (y - a[:, 1])
              + 2 * (R[2, 0] * bu + R[2, 1] * bv) * z - 2 * (x * a[:, 0] + y * a[:, 1]))
        assert np.max(np.abs(d2 - d ** 2)) < 1e-14


def test_jacobian_matches_central_differences_of_ik(P0):
    """J_q = J diag(I, T_w) (eq. 25) against central differences of IK, step 1e-6: truncation
    O(h^2 |d'''|) ~ 1e-12 and rounding O(eps/h) ~ 1e-10, so 1e-8 is a safe bound."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(10):
        q = random_pose(rng)
        Jq = ref.jacobian_q(P0, q)
        Jfd = np.empty((6, 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            Jfd[:, k] = (ref.ik(P0, q + e)[0] - ref.ik(P0, q - e)[0]) / (2 * h)
        assert np.max(np.abs(Jq - Jfd)) < 1e-8
        J = ref.jacobian(P0, q)
        assert np.max(np.abs(J[:, :3] - Jq[:, :3])) == 0.0
        assert np.max(np.abs(J[:, 3:] @ ref.T_w(q[3], q[4]) - Jq[:, 3:])) < 1e-15 * 8


def test_fk_inverts_ik(P0):
    """fk(ik(q)) == q: fk guarantees a leg-length residual <= 1e-12 m; with cond(J_q) < ~1e2
    the pose error is then < ~1e-10 (m, rad)."""
    rng = np.random.default_rng(3)
    for k in range(20):
        q = random_pose(rng)
        d = ref.ik(P0, q)[0]
        guess = None if k % 2 == 0 else q + rng.normal(size=6) * 0.01
        qf = ref.fk(P0, d, guess=guess)
        assert np.max(np.abs(ref.ik(P0, qf)[0] - d)) <= 1e-12
        assert np.max(np.abs(qf - q)) < 1e-10


def test_fk_raises_on_unreachable_lengths(P0):
    with pytest.raises(ref.FKError):
        ref.fk(P0, np.array([0.6, 0.6, 0.6, 0.6, 0.6, 3.0]))


def test_joint_angles(P0):
    """At the symmetric home pose all legs make the same angle with both normals; the angle is
    acos(s_z) with s_z = z / d (exact to rounding)."""
    q = np.array([0, 0, P0["pose0.z"], 0, 0, 0])
    thA, thB = ref.joint_angles(P0, q)
    d = ref.ik(P0, q)[0]
    assert np.allclose(thA, np.arccos(q[2] / d), rtol=0, atol=1e-14)
    assert np.allclose(thB, thA, rtol=0, atol=1e-14)
    # a pure platform tilt changes theta_B by the tilt relative to theta_A for the normal
    q2 = np.array([0, 0, 0.62, 0.0, 0.1, 0.0])
    _, s, _ = ref.ik(P0, q2)
    thA2, thB2 = ref.joint_angles(P0, q2)
    nB = ref.rotation(0, 0.1, 0)[:, 2]
    assert np.allclose(np.cos(thB2), s @ nB, atol=1e-14) and np.allclose(np.cos(thA2), s[:, 2], atol=1e-14)


# ----------------------------------------------------------------------------- task-space dynamics
def test_mass_matrix_spd_and_equals_kinetic_energy(P):
    """M symmetric positive definite, and 1/2 qd^T M qd equals the kinetic energy computed from
    the rigid-body definition (v_cg by complex step of r_cg(q), omega from R_dot R^T) -- an
    independent route to M.  Both exact to rounding: 1e-12 relative."""
    rng = np.random.default_rng(4)
    cB = np.array([P["c_B[1]"], P["c_B[2]"], P["c_B[3]"]])
    IB = np.diag([P["I_xx"], P["I_yy"], P["I_zz"]])
    for _ in range(20):
        q = np.r_[random_pose(rng)[:3], rng.uniform(-1.2, 1.2, 3)]
        M = ref.mass_matrix(P, q)
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.abs(M).max()
        assert np.linalg.eigvalsh(M).min() > 0
        qd = rng.normal(size=6)
        qc = q + 1j * H * qd
        R = ref.rotation(*q[3:])
        v_cg = (qc[:3] + ref.rotation(*qc[3:]) @ cB).imag / H
        w = vee((ref.rotation(*qc[3:]).imag / H) @ R.T)
        T_def = 0.5 * P["m"] * v_cg @ v_cg + 0.5 * w @ (R @ IB @ R.T) @ w
        assert abs(0.5 * qd @ M @ qd - T_def) <= 1e-12 * T_def


def test_paper_eq33_is_xyz_not_zyx(P):
    """Finding E-M1 (docs/reference.md): eq. 33 is the rotational inertia of the X-Y-Z convention
    R = Rx(alpha) Ry(beta) Rz(gamma), not of eq. 15's Z-Y-X.  With c_B = 0 our block must equal
    eq. 33 evaluated for XYZ (to rounding) and differ from it for ZYX (by O(I))."""
    p = dict(P, **{"c_B[1]": 0.0, "c_B[2]": 0.0, "c_B[3]": 0.0})
    Ix, Iy, Iz = p["I_xx"], p["I_yy"], p["I_zz"]
    rng = np.random.default_rng(5)
    for _ in range(5):
        ang = rng.uniform(-0.6, 0.6, 3)
        ours = ref.mass_matrix(p, np.r_[0, 0, 0.6, ang])[3:, 3:]
        eq33 = paper.M_rot_eq33(ang[1], ang[2], Ix, Iy, Iz)
        E = np.empty((3, 3))                       # body rates of the XYZ convention
        R = paper.rotation_xyz(*ang)
        for j in range(3):
            a = ang.astype(complex)
            a[j] += 1j * H
            E[:, j] = vee(R.T @ (paper.rotation_xyz(*a).imag / H))
        xyz = E.T @ np.diag([Ix, Iy, Iz]) @ E
        assert np.max(np.abs(xyz - eq33)) < 1e-13
        assert np.max(np.abs(ours - eq33)) > 0.1


def test_coriolis_skew_symmetry(P):
    """M_dot - 2C is skew-symmetric; M_dot here is an independent directional complex step of M
    along q_dot (not the partials used to build C).  Exact to rounding: 1e-12 of |M_dot|."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = np.r_[random_pose(rng)[:3], rng.uniform(-1.2, 1.2, 3)]
        qd = rng.normal(size=6)
        M, C, G = ref.task_space(P, q, qd)
        Mdot = ref.mass_matrix(P, q + 1j * H * qd).imag / H
        N = Mdot - 2 * C
        scale = np.abs(Mdot).max() + 1e-300
        assert np.max(np.abs(N + N.T)) <= 1e-12 * scale
        assert abs(qd @ N @ qd) <= 1e-12 * scale * (qd @ qd)


def test_coriolis_is_lagrange_equation(P):
    """C q_dot = M_dot q_dot - dT/dq (Lagrange: d/dt dT/dqd - dT/dq = M qdd + C qd), with dT/dq
    by complex step of the scalar kinetic energy.  Exact to rounding: 1e-11 of the terms."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = np.r_[random_pose(rng)[:3], rng.uniform(-1.2, 1.2, 3)]
        qd = rng.normal(size=6)
        _, C, _ = ref.task_space(P, q, qd)
        Mdot = ref.mass_matrix(P, q + 1j * H * qd).imag / H
        dTdq = np.empty(6)
        for k in range(6):
            e = np.zeros(6, complex)
            e[k] = 1j * H
            dTdq[k] = (0.5 * qd @ ref.mass_matrix(P, q + e) @ qd).imag / H
        lhs, rhs = C @ qd, Mdot @ qd - dTdq
        assert np.max(np.abs(lhs - rhs)) <= 1e-11 * (1 + np.abs(rhs).max())


def test_paper_eq35_is_not_the_coriolis_matrix_of_eq33(P):
    """Finding E-C1: eqs. 35-40 are not the Christoffel C of eq. 33's M.  After correcting k3
    (eq. 38) to s_beta c_gamma s_gamma (I_x - I_y) and adding the dropped terms of dM46/dbeta =
    I_z c_beta, they are (to rounding, 1e-13)."""
    Ix, Iy, Iz = P["I_xx"], P["I_yy"], P["I_zz"]
    rng = np.random.default_rng(8)
    for _ in range(5):
        ang = rng.uniform(-0.6, 0.6, 3)
        ad, bd, gd = rng.normal(size=3)
        D = np.empty((3, 3, 3))
        for i in range(3):
            a = ang.astype(complex)
            a[i] += 1j * H
            D[i] = paper.M_rot_eq33(a[1], a[2], Ix, Iy, Iz).imag / H
        qd = np.array([ad, bd, gd])
        Cc = 0.5 * (np.einsum("ikj,i->kj", D, qd) + np.einsum("jki,i->kj", D, qd)
                    - np.einsum("kij,i->kj", D, qd))
        C35 = paper.C22_eq35(ang[1], ang[2], ad, bd, gd, Ix, Iy, Iz)
        assert np.max(np.abs(C35 @ qd - Cc @ qd)) > 1e-3          # wrong even as a vector
        b, g = ang[1], ang[2]
        fix = C35.copy()
        fix[0, 1] += (np.cos(g) * np.sin(g) ** 2 - np.sin(b) * np.cos(g) * np.sin(g)) * (Ix - Iy) * bd
        fix += 0.5 * Iz * np.cos(b) * np.array([[0, gd, bd], [-gd, 0, -ad], [bd, ad, 0]])
        assert np.max(np.abs(fix - Cc)) < 1e-13


def test_gravity_and_external_generalized_forces(P):
    """G = dU/dq (complex step of U = m g z_cg) and G = -T^T W_grav; Q_ext . q_dot equals the
    power F_ext . v + M_ext . omega.  Exact to rounding: 1e-12 relative."""
    rng = np.random.default_rng(9)
    cB = np.array([P["c_B[1]"], P["c_B[2]"], P["c_B[3]"]])
    for _ in range(10):
        q = random_pose(rng)
        G = ref.gravity_vector(P, q)
        Gcs = np.empty(6)
        for k in range(6):
            e = np.zeros(6, complex)
            e[k] = 1j * H
            qc = q + e
            Gcs[k] = (P["m"] * P["g"] * (qc[2] + (ref.rotation(*qc[3:]) @ cB)[2])).imag / H
        assert np.max(np.abs(G - Gcs)) <= 1e-12 * np.abs(G).max()
        Tw = ref.T_w(q[3], q[4])
        fg = np.array([0, 0, -P["m"] * P["g"]])
        W = np.r_[fg, np.cross(ref.rotation(*q[3:]) @ cB, fg)]
        assert np.max(np.abs(G + np.r_[W[:3], Tw.T @ W[3:]])) <= 1e-12 * np.abs(G).max()
        Fe, Me, qd = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6)
        Qe = ref.generalized_external_force(P, q, Fe, Me)
        assert abs(Qe @ qd - (Fe @ qd[:3] + Me @ (Tw @ qd[3:]))) <= 1e-13 * 10


def test_free_flight_conserves_energy_momentum_and_cg_parabola(P):
    """Platform alone (no leg forces): M qdd = -C qd - G over 0.5 s of tumbling free flight.
    Physics: T + U constant, the c.g. follows the ballistic parabola, the angular momentum about
    the c.g. (R I_B R^T omega) is constant.  Integrated with DOP853 at rtol = atol = 1e-12, so the
    global error is ~1e-10 relative; bounds 1e-8 leave margin.  Fails for a wrong C, G or M."""
    cB = np.array([P["c_B[1]"], P["c_B[2]"], P["c_B[3]"]])
    IB = np.diag([P["I_xx"], P["I_yy"], P["I_zz"]])
    q0 = np.array([0.01, -0.02, 0.6, 0.1, -0.2, 0.3])
    qd0 = np.array([0.1, -0.2, 0.5, 1.0, 0.8, -1.2])

    def rhs(t, y):
        q, qd = y[:6], y[6:]
        M, C, G = ref.task_space(P, q, qd)
        return np.r_[qd, np.linalg.solve(M, -C @ qd - G)]

    def invariants(y):
        q, qd = y[:6], y[6:]
        R = ref.rotation(*q[3:])
        w = ref.T_w(q[3], q[4]) @ qd[3:]
        E = ref.kinetic_energy(P, q, qd) + ref.potential_energy(P, q)
        L = R @ IB @ R.T @ w
        rcg = q[:3] + R @ cB
        vcg = qd[:3] + np.cross(w, R @ cB)
        return E, L, rcg, vcg

    T = 0.5
    sol = solve_ivp(rhs, (0, T), np.r_[q0, qd0], method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    assert sol.status == 0
    E0, L0, r0, v0 = invariants(sol.y[:, 0])
    g = np.array([0, 0, -P["g"]])
    betas = []
    for t in np.linspace(0, T, 11):
        y = sol.sol(t)
        E, L, rcg, vcg = invariants(y)
        betas.append(y[4])
        assert abs(E - E0) <= 1e-8 * abs(E0)
        assert np.max(np.abs(L - L0)) <= 1e-8 * np.abs(L0).max()
        assert np.max(np.abs(rcg - (r0 + v0 * t + 0.5 * g * t * t))) <= 1e-8
    assert max(np.abs(betas)) < 1.3          # stayed clear of the Euler singularity beta = pi/2


# ----------------------------------------------------------------------------- joint space
def newton_euler_d_ddot(p, q, d_dot, F, F_ext, M_ext):
    """docs/model.md section 5, written independently here: Newton-Euler about p in twist
    coordinates, then d_ddot_i = s_i . (a_Bi) + (|u_i|^2 - d_dot_i^2) / d_i."""
    d, s, Rb = ref.ik(p, q)
    J = np.concatenate([s, np.cross(Rb, s)], axis=1)
    v, w = np.split(np.linalg.solve(J, d_dot), 2)
    R = ref.rotation(*q[3:])
    rc = R @ np.array([p["c_B[1]"], p["c_B[2]"], p["c_B[3]"]])
    m = p["m"]
    Ic = R @ np.diag([p["I_xx"], p["I_yy"], p["I_zz"]]) @ R.T
    Ip = Ic - m * skew(rc) @ skew(rc)
    fg = np.array([0.0, 0.0, -m * p["g"]])
    W = J.T @ F
    Fs = W[:3] + fg + F_ext
    Ms = W[3:] + np.cross(rc, fg) + M_ext
    A = np.block([[m * np.eye(3), -m * skew(rc)], [m * skew(rc), Ip]])
    b = np.r_[Fs - m * np.cross(w, np.cross(w, rc)),
              Ms - np.cross(w, Ic @ w) - m * np.cross(rc, np.cross(w, np.cross(w, rc)))]
    vd, wd = np.split(np.linalg.solve(A, b), 2)
    u = v + np.cross(w, Rb)
    return np.array([s[i] @ (vd + np.cross(wd, Rb[i]) + np.cross(w, np.cross(w, Rb[i])))
                     + (u[i] @ u[i] - d_dot[i] ** 2) / d[i] for i in range(6)])


def test_joint_space_lagrangian_equals_newton_euler(P):
    """The reference's M* d_ddot + C* d_dot + G* = F + Q_ext* (eqs. 44-47 corrected) against an
    independent Newton-Euler computation.  Both exact up to rounding amplified by cond(J_q)^2 and
    cond(M*) (~1e3 together): 1e-10 relative to the acceleration scale (~10-100 m/s^2)."""
    rng = np.random.default_rng(10)
    for _ in range(20):
        q = random_pose(rng)
        d_dot = rng.normal(size=6) * 0.3
        F = rng.normal(size=6) * 300 + 100
        Fe, Me = rng.normal(size=3) * 50, rng.normal(size=3) * 20
        dd_ref, js = ref.leg_accelerations(P, q, d_dot, F, Fe, Me)
        dd_ne = newton_euler_d_ddot(P, q, d_dot, F, Fe, Me)
        assert np.max(np.abs(dd_ref - dd_ne)) <= 1e-10 * (1 + np.abs(dd_ne).max())
        Ms = js["M_star"]
        assert np.max(np.abs(Ms - Ms.T)) <= 1e-13 * np.abs(Ms).max()
        assert np.linalg.eigvalsh(Ms).min() > 0


def test_paper_eq46_uncorrected_is_wrong(P):
    """Finding E-J1: eq. 46 taken as printed (C* = J^-T (C - M J_dot) with J_q, i.e. without the
    J^-1 factors) does not reproduce the dynamics, while the corrected form does (previous test).
    The uncorrected d_ddot differs from Newton-Euler by far more than rounding (> 1e-3 m/s^2)."""
    rng = np.random.default_rng(11)
    q = random_pose(rng)
    d_dot = rng.normal(size=6) * 0.3
    F = rng.normal(size=6) * 300 + 100
    js = ref.joint_space(P, q, d_dot)
    Jq, M, C, G = js["J_q"], js["M"], js["C"], js["G"]
    Jqd = ref.jacobian_q_dot(P, q, js["q_dot"])
    Ji = np.linalg.inv(Jq)
    Cs_printed = Ji.T @ (C - M @ Jqd)
    dd_printed = np.linalg.solve(js["M_star"], F - Cs_printed @ d_dot - js["G_star"])
    dd_ne = newton_euler_d_ddot(P, q, d_dot, F, np.zeros(3), np.zeros(3))
    assert np.max(np.abs(dd_printed - dd_ne)) > 1e-3


# ----------------------------------------------------------------------------- legs
def test_friction_smooth_model(P0):
    v = np.linspace(-0.5, 0.5, 2001)
    f = legs.friction(P0, v)
    assert np.max(np.abs(f + legs.friction(P0, -v))) == 0.0         # odd (exact by symmetry)
    assert legs.friction(P0, 0.0) == 0.0
    # far above v_s, v_eps: viscous + Coulomb (exp(-2500) underflows to 0, tanh(500) = 1)
    assert abs(legs.friction(P0, 0.5) - (P0["b"] * 0.5 + P0["F_c0"])) < 1e-12
    # near v ~ 3 v_eps the Stribeck peak approaches F_s0 > F_c0
    assert legs.friction(P0, 3 * P0["v_eps"]) > 0.95 * P0["F_s0"]
    # slope matches a central difference (h = 1e-7 m/s << v_eps: truncation ~1e-6 relative)
    for vv in (-0.02, -1e-3, 0.0, 5e-4, 0.03):
        h = 1e-7
        fd = (legs.friction(P0, vv + h) - legs.friction(P0, vv - h)) / (2 * h)
        assert abs(legs.friction_slope(P0, vv) - fd) <= 1e-5 * abs(fd)


def test_pneumatics_is_eq61():
    """valveModel = 1 (the paper's ideal source): p_d_dot = (a - b) x_pos_dot + (c - d) V with
    eq. 61's a, b, c, d (exact to rounding)."""
    P0 = ref.load_params(valveModel=1)
    rng = np.random.default_rng(12)
    g1, A, K = P0["gamma1"], P0["A_pn"], P0["k_v"] * P0["gamma1"] * P0["R_g"] * P0["T_s"]
    for _ in range(10):
        p_d, x, xd, u = rng.uniform(-2e5, 2e5), rng.uniform(0, 0.3), rng.normal(), rng.uniform(-12, 12)
        pp, pn = P0["p_m"] + p_d / 2, P0["p_m"] - p_d / 2
        vp, vn = P0["V_0p"] + A * x, P0["V_0n"] + A * (P0["d_max"] - P0["d_min"] - x)
        V = np.clip(u, -P0["u_max"], P0["u_max"])
        a, b = -g1 * A * pp / vp, g1 * A * pn / vn
        c, d = K / vp, -K / vn
        expect = (a - b) * xd + (c - d) * V
        assert abs(legs.pressure_rate(P0, p_d, x, xd, u) - expect) <= 1e-12 * (abs(expect) + 1e3)


def test_end_stops(P0):
    L = P0["d_max"] - P0["d_min"]
    k, c = P0["k_stop"], P0["c_stop"]
    assert np.all(legs.end_stop(P0, np.array([0.0, 0.1, L]), np.array([-1.0, 5.0, 1.0])) == 0.0)
    assert legs.end_stop(P0, -1e-4, -0.01) == pytest.approx(k * 1e-4 + c * 0.01, rel=1e-14)
    assert legs.end_stop(P0, -1e-4, 1.0) == 0.0                      # separating: no pull
    # (L + 1e-4) - L cancels digits: ulp(0.3 m) / 1e-4 m ~ 6e-13 relative
    assert legs.end_stop(P0, L + 1e-4, 0.01) == pytest.approx(-(k * 1e-4 + c * 0.01), rel=2e-12)


# ----------------------------------------------------------------------------- assembled model
@pytest.mark.parametrize("case", ["default", "offset"])
def test_initial_state_is_equilibrium(case):
    """derivatives(x0, u=0) = 0.  'Zero' is round-off of the force balances: k_rod (2e6 N/m)
    times the ulp of x_pos (~3e-17 m) is ~1e-10 N, over M_p = 1 kg -> 1e-9 m/s^2 bound for the
    piston; the platform's balance is rounding of ~500 N forces over ~50 kg -> 1e-9 m/s^2;
    p_d_dot and the kinematic rows are exactly 0 (x_pos_dot = d_dot = 0)."""
    if case == "default":
        p, Fe, Me = ref.load_params(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    else:
        p = ref.load_params(**{"c_B[1]": 0.03, "c_B[2]": -0.02, "c_B[3]": 0.05, "pose0.x": 0.02,
                               "pose0.alpha": 0.1, "pose0.beta": 0.05, "pose0.gamma": -0.04})
        Fe, Me = (10.0, -5.0, -30.0), (2.0, -3.0, 1.0)
    x0 = ref.initial_state(p, Fe, Me)
    dx = ref.derivatives(p, x0, np.zeros(6), Fe, Me).reshape(6, 5)
    assert np.all(dx[:, 0] == 0.0) and np.all(dx[:, 1] == 0.0) and np.all(dx[:, 3] == 0.0)
    assert np.max(np.abs(dx[:, 2])) <= 1e-9
    assert np.max(np.abs(dx[:, 4])) <= 1e-9
    out = ref.outputs(p, x0)
    pose0 = [p[f"pose0.{n}"] for n in ("x", "y", "z", "alpha", "beta", "gamma")]
    assert np.max(np.abs(np.array([out[f"pose.{n}"] for n in ("x", "y", "z", "alpha", "beta", "gamma")])
                         - pose0)) < 1e-12
    F = np.array([out[f"leg[{i}].F"] for i in range(1, 7)])
    # rod forces balance gravity + external wrench: J^T F + W_grav + W_ext = 0 (model.md s. 10)
    q = np.array(pose0)
    R = ref.rotation(*q[3:])
    rc = R @ np.array([p["c_B[1]"], p["c_B[2]"], p["c_B[3]"]])
    fg = np.array([0, 0, -p["m"] * p["g"]])
    W = ref.jacobian(p, q).T @ F + np.r_[fg, np.cross(rc, fg)] + np.r_[Fe, Me]
    assert np.max(np.abs(W)) < 1e-9


def test_initial_state_unreachable_names_the_leg():
    p = ref.load_params(**{"pose0.z": 0.82})          # leg lengths ~0.886 m > d_max = 0.85 m
    with pytest.raises(ValueError, match=r"leg \d"):
        ref.initial_state(p)


def test_domain_errors(P0):
    x0 = ref.initial_state(P0)
    x = x0.copy()
    x[5 * 2 + 0] = 2 * (P0["p_m"] + 1.01 * P0["p_atm"])   # leg 3: p_n = -1.01 p_atm
    with pytest.raises(ref.ModelDomainError, match="leg 3"):
        ref.derivatives(P0, x, np.zeros(6))
    # between -p_atm and p_floor: the continuous extension is evaluated (model.md s. 11), the
    # orifice sees choked inflow from the supply and from the atmosphere (8.1: r <= 0 <= b_cr)
    x[5 * 2 + 0] = 2 * (P0["p_m"] + 0.05 * P0["p_atm"])   # p_n = -0.05 p_atm
    for u3 in (-10.0, 10.0):
        u = np.zeros(6)
        u[2] = u3
        assert np.all(np.isfinite(ref.derivatives(P0, x, u)))
    mp, mn, _ = legs.mass_flows(P0, x[10], -10.0)
    K = ref.valve.conductance_K(P0)
    assert mn == K * P0["p_s"] and mp < 0      # V < 0: n fed from the supply, choked
    mp, mn, _ = legs.mass_flows(P0, x[10], 10.0)
    assert mn == K * P0["p_atm"]               # V > 0: n "exhausts" to atmosphere: choked inflow
    x = x0.copy()
    x[5 * 4 + 3] = P0["d_max"] + 0.1               # leg 5 beyond the allowed length
    with pytest.raises(ref.ModelDomainError, match="leg 5"):
        ref.derivatives(P0, x, np.zeros(6))


def test_outputs_velocity_consistent(P):
    """vel/omega outputs equal the twist of the pose trajectory: for a state built from (q, qd),
    outputs give v = p_dot and omega = T_w theta_dot (to rounding x cond(J) -> 1e-12)."""
    rng = np.random.default_rng(13)
    q, qd = random_pose(rng), rng.normal(size=6) * 0.1
    d = ref.ik(P, q)[0]
    d_dot = ref.jacobian_q(P, q) @ qd
    X = np.zeros((6, 5))
    X[:, 1] = d - P["d_min"]
    X[:, 3] = d
    X[:, 4] = d_dot
    out = ref.outputs(P, X.ravel())
    v = np.array([out[f"vel[{k}]"] for k in (1, 2, 3)])
    w = np.array([out[f"omega[{k}]"] for k in (1, 2, 3)])
    assert np.max(np.abs(v - qd[:3])) < 1e-12
    assert np.max(np.abs(w - ref.T_w(q[3], q[4]) @ qd[3:])) < 1e-12
    assert out["leg[2].p_p"] == P["p_m"] and out["leg[2].p_n"] == P["p_m"]


def test_ode_jacobian_approximates_fd(P0):
    """The approximate Newton Jacobian (model.ode_jacobian) against a central-difference Jacobian
    of derivatives() away from equilibrium.  The neglected d- and d_dot-dependence of M*, C*, G*
    is ~1e2 1/s^2 against stiff entries ~1e6-1e7, so 1e-4 relative (Frobenius) is expected."""
    from reference.model import ode_jacobian
    x0 = ref.initial_state(P0)
    rng = np.random.default_rng(14)
    x = x0 + np.tile([2e3, 1e-4, 0.02, 1e-4, 0.02], 6) * rng.normal(size=30)
    u = rng.uniform(-1, 1, 6)
    Ja, _, _ = ode_jacobian(P0, x, u)
    scale = np.tile([1e3, 1e-7, 1e-6, 1e-7, 1e-6], 6)
    Jfd = np.empty((30, 30))
    for k in range(30):
        e = np.zeros(30)
        e[k] = scale[k]
        Jfd[:, k] = (ref.derivatives(P0, x + e, u) - ref.derivatives(P0, x - e, u)) / (2 * scale[k])
    # compare column-scaled (state nominal) so that all columns weigh alike
    nom = np.tile([1e5, 0.1, 0.1, 0.7, 0.1], 6)
    rel = np.linalg.norm((Ja - Jfd) * nom) / np.linalg.norm(Jfd * nom)
    assert rel < 1e-3


def test_simulate_valve_step_and_tolerance_convergence(P0):
    """A +2 V step on leg 1's valve raises its p_p and extends leg 1 (sign check of eqs. 53-55 and
    the rod coupling: ~3e-5 m in 30 ms against breakaway friction and the platform's inertia);
    tightening rtol from 1e-8 to 1e-10 changes every state by < 1e-6 of its nominal (the solver
    meets its tolerance with a factor ~100 margin for error accumulation over the steps)."""
    t = np.linspace(0.0, 0.03, 4)
    inputs = np.zeros((len(t), 12))
    inputs[:, 0] = 2.0
    r1 = ref.simulate(P0, t, inputs, rtol=1e-8)
    r2 = ref.simulate(P0, t, inputs, rtol=1e-10)
    assert set(r1) >= {"t", "x", "events", "n_events", "terminated", "t_stop", "reason"} | set(ref.output_names())
    assert r1["terminated"] is False and r1["reason"] is None and r1["t_stop"] == t[-1]
    assert r1["x"].shape == (4, 30) and np.all(r1["t"] == t)
    assert r1["leg[1].p_p"][-1] > r1["leg[1].p_p"][0] + 1e3
    assert r1["leg[1].d"][-1] > r1["leg[1].d"][0] + 1e-5
    nom = np.asarray(ref.state_nominals())
    assert np.max(np.abs(r1["x"] - r2["x"]) / nom) < 1e-6
    # at rest stays at rest (u = 0): drift bounded by the integration tolerance
    r0 = ref.simulate(P0, t, np.zeros((len(t), 12)))
    assert np.max(np.abs(r0["x"] - r0["x"][0]) / nom) < 1e-9


# the reference's modules bottom-up: each may import only modules before it (issue 19: no circle,
# no import hidden inside a function to get round one)
REFERENCE_LAYERS = ["params", "solvers", "paper", "kinematics", "dynamics", "valve", "legs", "hybrid", "model",
                    "valve_sizing", "simulation", "two_chamber", "accuracy", "__init__"]


def test_reference_modules_import_only_those_below_them():
    import ast
    here = Path(ref.__file__).parent
    assert {p.stem for p in here.glob("*.py")} == set(REFERENCE_LAYERS)
    for k, name in enumerate(REFERENCE_LAYERS):
        tree = ast.parse((here / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                targets = [node.module] if node.module else [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name.split(".", 1)[1] for a in node.names if a.name.startswith("reference.")]
            else:
                continue
            for t in targets:
                t = t.split(".")[0]
                assert t in REFERENCE_LAYERS[:k], f"reference/{name}.py imports {t}, which is not below it"
                if name != "__init__":
                    assert node.col_offset == 0, f"reference/{name}.py imports {t} inside a function"
