"""Platform dynamics by the Lagrangian route (paper eqs. 26-47), in the Euler coordinates
q = (x, y, z, alpha, beta, gamma) of the platform reference point p.

Kinetic energy (eq. 27, written out for a c.g. offset and a rotated inertia tensor):

    r_cg = p + R(Theta) c_B,        v_cg = J_v(q) q_dot,      J_v = d r_cg/dq = [I_3, dR/dTheta_j c_B]
    [omega_B]x = R^T R_dot,         omega_B = E_b(q) Theta_dot, E_b[:, j] = vee(R^T dR/dTheta_j)
    T = 1/2 m v_cg.v_cg + 1/2 omega_B . I_B omega_B = 1/2 q_dot^T M(q) q_dot
    M(q) = m J_v^T J_v + [0 E_b]^T I_B [0 E_b]                   (replaces eqs. 31-33)

(omega_B = R^T omega is the body-frame angular velocity; I_B = diag(I_xx, I_yy, I_zz) about the
c.g. in the platform frame, so the rotational term is 1/2 omega . (R I_B R^T) omega.)

Potential energy (eq. 28): U = m g z_cg, so G = dU/dq = m g J_v[2, :]          (replaces eq. 41)
Coriolis/centrifugal (replaces eqs. 34-40): Christoffel symbols of the first kind,

    C_kj = 1/2 sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) q_dot_i,

with dM/dq by complex-step differentiation of M (exact to rounding; M does not depend on p).
Generalized forces by virtual work: delta W = F . delta d + F_ext . delta p + M_ext . delta phi,
delta d = J_q delta q, delta phi = J_w delta q (J_w = R E_b), so Q = J_q^T F + [F_ext; J_w^T M_ext]
(replaces eq. 42, whose J^T maps to twist, not Euler, coordinates).

Lagrange (eq. 29 without the D.E term; friction acts on the pistons, not on q):
    M q_ddot + C q_dot + G = Q.
Joint space (eqs. 44-47, corrected): with d_dot = J_q q_dot, q_ddot = J_q^-1 (d_ddot - J_q_dot q_dot),
    M* = J_q^-T M J_q^-1                                        (eq. 45 with J -> J_q)
    C* = J_q^-T (C - M J_q^-1 J_q_dot) J_q^-1                   (eq. 46 corrected)
    G* = J_q^-T G                                               (eq. 47 with J -> J_q)
    M* d_ddot + C* d_dot + G* = F + J_q^-T Q_ext                (eq. 44, F_fr* dropped)
"""
import numpy as np

from .kinematics import FKError, _jacobian_q, geometry

H_CS = 1e-20     # complex-step size; any h << 1e-8 gives derivatives exact to rounding


# Elementary rotations as c*K_C + s*K_S + K_1 (c, s = cos, sin of the angle), for the axes
# z (alpha), y (beta), x (gamma):  Rz, Ry, Rx of eq. 15's factorisation R = Rz Ry Rx.
_K_C = np.array([[[1, 0, 0], [0, 1, 0], [0, 0, 0]],
                 [[1, 0, 0], [0, 0, 0], [0, 0, 1]],
                 [[0, 0, 0], [0, 1, 0], [0, 0, 1]]], dtype=float)
_K_S = np.array([[[0, -1, 0], [1, 0, 0], [0, 0, 0]],
                 [[0, 0, 1], [0, 0, 0], [-1, 0, 0]],
                 [[0, 0, 0], [0, 0, -1], [0, 1, 0]]], dtype=float)
_K_1 = np.array([[[0, 0, 0], [0, 0, 0], [0, 0, 1]],
                 [[0, 0, 0], [0, 1, 0], [0, 0, 0]],
                 [[1, 0, 0], [0, 0, 0], [0, 0, 0]]], dtype=float)


def _rot_batch(ang):
    """R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 15, as the product of elementary rotations) and
    dR/dalpha, dR/dbeta, dR/dgamma for a batch of angle triples ang[n, 3] (real or complex).
    Returns R (n, 3, 3) and dR (n, 3, 3, 3) with dR[:, j] = dR/dTheta_j."""
    c = np.cos(ang)[:, :, None, None]
    s = np.sin(ang)[:, :, None, None]
    E = c * _K_C + s * _K_S + _K_1          # E[:, 0] = Rz(alpha), E[:, 1] = Ry(beta), E[:, 2] = Rx(gamma)
    dE = c * _K_S - s * _K_C                # their derivatives w.r.t. their own angle
    Rz, Ry, Rx = E[:, 0], E[:, 1], E[:, 2]
    RyRx = Ry @ Rx
    dR = np.empty(E.shape, E.dtype)
    dR[:, 0] = dE[:, 0] @ RyRx
    dR[:, 1] = Rz @ (dE[:, 1] @ Rx)
    dR[:, 2] = (Rz @ Ry) @ dE[:, 2]
    return Rz @ RyRx, dR


def _c_B(params):
    return np.array([params["c_B[1]"], params["c_B[2]"], params["c_B[3]"]])


def _kin_core(params, ang):
    """For angle triples ang[n, 3] (real or complex):
    Jva[n, 3, 3]: column j = d(R c_B)/dTheta_j  (angular part of J_v = d r_cg/dq),
    Eb[n, 3, 3]:  column j = vee(R^T dR/dTheta_j) (body angular velocity omega_B = Eb Theta_dot,
                  from [omega_B]x = R^T R_dot), and R[n, 3, 3].  Complex-analytic."""
    R, dR = _rot_batch(ang)
    Jva = np.swapaxes(dR @ _c_B(params), 1, 2)              # (n, comp, j)
    W = np.swapaxes(R, 1, 2)[:, None] @ dR                  # R^T dR_j, (n, j, 3, 3)
    Eb = np.swapaxes(W[:, :, [2, 0, 1], [1, 2, 0]], 1, 2)    # vee: (W21, W02, W10), (n, comp, j)
    return Jva, Eb, R


def _kin_batch(params, Q):
    """For poses Q[n, 6]: J_v[n, 3, 6] = d r_cg/dq, J_w[n, 3, 6] (omega = J_w q_dot, base frame)
    and R[n, 3, 3]."""
    Jva, Eb, R = _kin_core(params, Q[:, 3:6])
    n = Q.shape[0]
    Jv = np.zeros((n, 3, 6), R.dtype)
    Jw = np.zeros((n, 3, 6), R.dtype)
    Jv[:, 0, 0] = Jv[:, 1, 1] = Jv[:, 2, 2] = 1.0
    Jv[:, :, 3:] = Jva
    Jw[:, :, 3:] = R @ Eb                                   # omega = R omega_B
    return Jv, Jw, R


def _mass_from_core(params, Jva, Eb):
    """M = m J_v^T J_v + E_b^T I_B E_b (kinetic energy, eq. 27: 1/2 m |v_cg|^2 + 1/2 omega_B.I_B omega_B),
    J_v = [I_3, Jva]."""
    m = params["m"]
    n = Jva.shape[0]
    IB = np.array([params["I_xx"], params["I_yy"], params["I_zz"]])
    M = np.zeros((n, 6, 6), Jva.dtype)
    M[:, 0, 0] = M[:, 1, 1] = M[:, 2, 2] = m
    M[:, :3, 3:] = m * Jva
    M[:, 3:, :3] = m * np.swapaxes(Jva, 1, 2)
    EbT = np.swapaxes(Eb, 1, 2)
    M[:, 3:, 3:] = m * (np.swapaxes(Jva, 1, 2) @ Jva) + (EbT * IB) @ Eb
    return M


def _as_pose(q):
    q = np.asarray(q)
    return q if np.iscomplexobj(q) else q.astype(float)


def _kin_terms(params, q):
    """J_v (3x6), J_w (3x6), R (3x3) at one pose."""
    Jv, Jw, R = _kin_batch(params, _as_pose(q)[None, :])
    return Jv[0], Jw[0], R[0]


def mass_matrix(params, q):
    """Task-space mass matrix M(q) in Euler coordinates, from T = 1/2 q_dot^T M q_dot."""
    Jva, Eb, _ = _kin_core(params, _as_pose(q)[None, 3:6])
    return _mass_from_core(params, Jva, Eb)[0]


def _mass_and_partials(params, q):
    """(M, D, Jva, Jw) at a real pose: D[i, k, j] = dM_kj/dq_i by complex step in the three
    angles (one batched evaluation; M is independent of p, so D[0:3] = 0).  M, Jva (angular
    columns of J_v), Jw (angular columns of J_w, base frame) are real parts of the perturbed
    evaluation (exact to rounding: Re f(q + i h e) = f(q) + O(h^2))."""
    q = np.asarray(q, dtype=float)
    A = np.repeat(q[None, 3:6].astype(complex), 3, axis=0)
    A[[0, 1, 2], [0, 1, 2]] += 1j * H_CS
    Jva, Eb, R = _kin_core(params, A)
    Mb = _mass_from_core(params, Jva, Eb)
    D = np.zeros((6, 6, 6))
    D[3:] = Mb.imag / H_CS
    return Mb[0].real, D, Jva[0].real, (R[0] @ Eb[0]).real


def mass_matrix_partials(params, q):
    """dM/dq_i, i = 0..5, as an array D[i, k, j] = dM_kj/dq_i (complex step; zero for i < 3)."""
    return _mass_and_partials(params, q)[1]


def coriolis_matrix(params, q, q_dot, D=None):
    """C(q, q_dot) from the Christoffel symbols of M: C @ q_dot is the Coriolis/centrifugal term
    and M_dot - 2 C is skew-symmetric."""
    if D is None:
        D = mass_matrix_partials(params, q)
    qd = np.asarray(q_dot, dtype=float)
    t1 = np.einsum("ikj,i->kj", D, qd)      # dM_kj/dq_i q_dot_i  (= M_dot)
    t2 = np.einsum("jki,i->kj", D, qd)      # dM_ki/dq_j q_dot_i
    t3 = np.einsum("kij,i->kj", D, qd)      # dM_ij/dq_k q_dot_i
    return 0.5 * (t1 + t2 - t3)


def gravity_vector(params, q):
    """G(q) = dU/dq, U = m g z_cg (eq. 28; g from params, not eq. 41's 8.9): G = m g dz_cg/dq."""
    Jv, _, _ = _kin_terms(params, np.asarray(q, dtype=float))
    return params["m"] * params["g"] * Jv[2, :]


def potential_energy(params, q):
    """U = m g z_cg, z_cg = z + (R c_B)_z (eq. 28)."""
    q = np.asarray(q, dtype=float)
    _, _, R = _kin_terms(params, q)
    return params["m"] * params["g"] * (q[2] + (R @ _c_B(params))[2])


def kinetic_energy(params, q, q_dot):
    qd = np.asarray(q_dot, dtype=float)
    return 0.5 * qd @ mass_matrix(params, q) @ qd


def task_space(params, q, q_dot):
    """(M[6,6], C[6,6], G[6]) of M q_ddot + C q_dot + G = Q in Euler coordinates."""
    q = np.asarray(q, dtype=float)
    M, D, Jva, _ = _mass_and_partials(params, q)
    C = coriolis_matrix(params, q, q_dot, D)
    G = params["m"] * params["g"] * np.concatenate([[0.0, 0.0, 1.0], Jva[2]])
    return M, C, G


def generalized_external_force(params, q, F_ext, M_ext):
    """Q_ext = [F_ext; J_w^T M_ext] (virtual work of a wrench at p, base frame)."""
    _, Jw, _ = _kin_terms(params, np.asarray(q, dtype=float))
    return _q_ext(Jw, F_ext, M_ext)


def jacobian_q_dot(params, q, q_dot):
    """J_q_dot = d/dt J_q(q) along q_dot, by a directional complex step (exact to rounding)."""
    a, bB = geometry(params)
    qc = np.asarray(q, dtype=float) + 1j * H_CS * np.asarray(q_dot, dtype=float)
    return _jacobian_q(a, bB, qc).imag / H_CS


def _q_ext(Jw, F_ext, M_ext):
    return np.concatenate([np.asarray(F_ext, dtype=float), Jw[:, 3:].T @ np.asarray(M_ext, dtype=float)])


def joint_space(params, q, d_dot, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), J_q=None):
    """Joint-space dynamics (eqs. 44-47 corrected) at pose q and leg rates d_dot:
    returns dict with M_star, C_star, G_star, Q_ext_star (= J_q^-T Q_ext), J_q, q_dot such that
        M* d_ddot + C* d_dot + G* = F + Q_ext*.
    ``J_q`` may pass J_q(q) when already known (forward kinematics computes it)."""
    q = np.asarray(q, dtype=float)
    if J_q is None:
        a, bB = geometry(params)
        Jq = _jacobian_q(a, bB, q)
    else:
        Jq = J_q
    d_dot = np.asarray(d_dot, dtype=float)
    try:
        Jq_inv = np.linalg.inv(Jq)
    except np.linalg.LinAlgError:
        raise FKError(f"singular Jacobian J_q at pose {q}") from None
    if not np.isfinite(Jq_inv).all() or (np.abs(Jq).sum(0).max() * np.abs(Jq_inv).sum(0).max()) > 1e12:
        raise FKError(f"singular Jacobian J_q at pose {q}")           # 1-norm condition number
    q_dot = Jq_inv @ d_dot                                          # q_dot = J_q^-1 d_dot
    M, D, Jva, Jwa = _mass_and_partials(params, q)
    C = coriolis_matrix(params, q, q_dot, D)                        # Christoffel (replaces eqs. 34-40)
    G = params["m"] * params["g"] * np.concatenate([[0.0, 0.0, 1.0], Jva[2]])   # dU/dq (replaces eq. 41)
    Qe = np.concatenate([np.asarray(F_ext, dtype=float), Jwa.T @ np.asarray(M_ext, dtype=float)])
    Jqd = jacobian_q_dot(params, q, q_dot)
    JqT_inv = Jq_inv.T
    M_star = JqT_inv @ M @ Jq_inv                                   # eq. 45 (J -> J_q)
    C_star = JqT_inv @ (C - M @ Jq_inv @ Jqd) @ Jq_inv              # eq. 46 corrected
    G_star = JqT_inv @ G                                            # eq. 47 (J -> J_q)
    Qe_star = JqT_inv @ Qe
    return {"M_star": M_star, "C_star": C_star, "G_star": G_star, "Q_ext_star": Qe_star,
            "J_q": Jq, "q_dot": q_dot, "M": M, "C": C, "G": G}


def leg_accelerations(params, q, d_dot, F, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), J_q=None):
    """Solve M* d_ddot = F + Q_ext* - C* d_dot - G* (eq. 44) for d_ddot."""
    js = joint_space(params, q, d_dot, F_ext, M_ext, J_q)
    rhs = np.asarray(F, dtype=float) + js["Q_ext_star"] - js["C_star"] @ np.asarray(d_dot, dtype=float) - js["G_star"]
    return np.linalg.solve(js["M_star"], rhs), js
