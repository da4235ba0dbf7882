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

Joint stops (docs/model.md s. 6.1, not in the paper), derived here from their potential and
dissipation rather than from s. 6.1's transverse-force wrench: a joint J in contact has the
potential V_J = 1/2 k_joint e_J^2 and the damper c_joint e_J_dot on its excess angle
e_J(q) = theta_J(q) - theta_J_max, clamped to a compressive moment
tau_J = max(0, k_joint e_J + c_joint e_J_dot), so its generalised force in q is

    Q_stop = - sum_J tau_J d theta_J/dq,        e_J_dot = d theta_J/dq . q_dot,

with d theta_J/dq the complex-step gradient of theta_J(q) through the inverse kinematics
(kinematics.joint_angle_gradients).  It enters like Q_ext: M q_ddot + C q_dot + G = J_q^T F +
Q_ext + Q_stop, i.e. M* d_ddot + C* d_dot + G* = F + J_q^-T Q_ext + J_q^-T Q_stop.
"""
import operator

import numpy as np

from .kinematics import (FKError, STOPS, _T_w_list, _cosine_gradients_cs_batch, _ik, _jacobian_q,
                         _rotation_list, _trig, geometry, joint_angles, joint_model)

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


_INERTIA = {}
_INERTIA_KEYS = operator.itemgetter("m", "c_B[1]", "c_B[2]", "c_B[3]", "I_xx", "I_yy", "I_zz")


def _inertia(params):
    """(m, c_B[3], I_B diagonal[3]) of params as arrays, cached by their values (the hot paths
    would otherwise rebuild the small arrays at every call)."""
    key = _INERTIA_KEYS(params)
    val = _INERTIA.get(key)
    if val is None:
        if len(_INERTIA) > 64:
            _INERTIA.clear()
        cB, IB = np.array(key[1:4]), np.array(key[4:7])
        cB.setflags(write=False)
        IB.setflags(write=False)
        val = _INERTIA[key] = (key[0], cB, IB)
    return val


def _c_B(params):
    return _inertia(params)[1]


_VEE_ROW = np.array([2, 0, 1])
_VEE_COL = np.array([1, 2, 0])
_DIAG3 = np.arange(3)


def _kin_core(params, ang):
    """For angle triples ang[n, 3] (real or complex):
    Jva[n, 3, 3]: column j = d(R c_B)/dTheta_j  (angular part of J_v = d r_cg/dq),
    Eb[n, 3, 3]:  column j = vee(R^T dR/dTheta_j) (body angular velocity omega_B = Eb Theta_dot,
                  from [omega_B]x = R^T R_dot), and R[n, 3, 3].  Complex-analytic."""
    R, dR = _rot_batch(ang)
    Jva = np.swapaxes(dR @ _c_B(params), 1, 2)              # (n, comp, j)
    W = np.swapaxes(R, 1, 2)[:, None] @ dR                  # R^T dR_j, (n, j, 3, 3)
    Eb = np.swapaxes(W[:, :, _VEE_ROW, _VEE_COL], 1, 2)     # vee: (W21, W02, W10), (n, comp, j)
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
    m, _, IB = _inertia(params)
    n = Jva.shape[0]
    M = np.zeros((n, 6, 6), Jva.dtype)
    M[:, _DIAG3, _DIAG3] = m
    mJva = m * Jva
    M[:, :3, 3:] = mJva
    M[:, 3:, :3] = np.swapaxes(mJva, 1, 2)                  # m Jva^T
    JvaT = np.swapaxes(Jva, 1, 2)
    EbT = np.swapaxes(Eb, 1, 2)
    M[:, 3:, 3:] = m * (JvaT @ Jva) + (EbT * IB) @ Eb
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
    A = np.empty((3, 3), complex)
    A[:] = q[3:6]
    A.flat[::4] += 1j * H_CS                                 # the diagonal: angle j perturbed in row j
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


def _checked_inverse(Jq, q):
    """J_q^-1, or FKError (a ModelDomainError) when J_q is singular: LAPACK fails, the inverse is
    not finite or the 1-norm condition number exceeds 1e12."""
    try:
        Jq_inv = np.linalg.inv(Jq)
    except np.linalg.LinAlgError:
        raise FKError(f"singular Jacobian J_q at pose {q}") from None
    # 1-norm condition number; a non-finite inverse makes it NaN or inf, which fails too
    if not (np.abs(Jq).sum(0).max() * np.abs(Jq_inv).sum(0).max()) <= 1e12:
        raise FKError(f"singular Jacobian J_q at pose {q}")
    return Jq_inv


def joint_space(params, q, d_dot, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), J_q=None, Q_gen=None):
    """Joint-space dynamics (eqs. 44-47 corrected) at pose q and leg rates d_dot:
    returns dict with M_star, C_star, G_star, Q_ext_star (= J_q^-T Q_ext), J_q, q_dot such that
        M* d_ddot + C* d_dot + G* = F + Q_ext*  (+ Q_gen*).
    ``J_q`` may pass J_q(q) when already known (forward kinematics computes it).

    ``Q_gen`` (optional): a further generalised force in the pose coordinates q (the joint
    stops' Q_stop), a 6-vector or a callable of q_dot (joint_space's own q_dot = J_q^-1 d_dot)
    returning one; then the dict also has ``Q_gen`` and ``Q_gen_star`` = J_q^-T Q_gen, mapped
    exactly as Q_ext.  Without it the result is the same as before, bit for bit."""
    q = np.asarray(q, dtype=float)
    if J_q is None:
        a, bB = geometry(params)
        Jq = _jacobian_q(a, bB, q)
    else:
        Jq = J_q
    d_dot = np.asarray(d_dot, dtype=float)
    Jq_inv = _checked_inverse(Jq, q)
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
    out = {"M_star": M_star, "C_star": C_star, "G_star": G_star, "Q_ext_star": Qe_star,
           "J_q": Jq, "q_dot": q_dot, "M": M, "C": C, "G": G, "J_q_inv": Jq_inv}
    if Q_gen is not None:
        Qg = np.asarray(Q_gen(q_dot) if callable(Q_gen) else Q_gen, dtype=float)
        out["Q_gen"] = Qg
        out["Q_gen_star"] = JqT_inv @ Qg                            # as Q_ext: J_q^-T Q
    return out


def leg_accelerations(params, q, d_dot, F, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), J_q=None,
                      Q_gen=None):
    """Solve M* d_ddot = F + Q_ext* - C* d_dot - G* (+ Q_gen*) (eq. 44) for d_ddot; ``Q_gen`` as
    in joint_space (the joint stops' generalised force)."""
    js = joint_space(params, q, d_dot, F_ext, M_ext, J_q, Q_gen)
    rhs = np.asarray(F, dtype=float) + js["Q_ext_star"] - js["C_star"] @ np.asarray(d_dot, dtype=float) - js["G_star"]
    if "Q_gen_star" in js:
        rhs = rhs + js["Q_gen_star"]
    return np.linalg.solve(js["M_star"], rhs), js


# --------------------------------------------------------------------------- a batch of states
# The implicit integrator evaluates the right-hand side at its three collocation points at once
# (solvers.RadauFloor).  The functions below are joint_space / leg_accelerations for k poses
# side by side: the same operations on stacked arrays (numpy applies each elementwise operation,
# matrix product, inverse and solve to each member as to a single array), so each member's
# result is bit for bit the single evaluation's -- checked by reference.accuracy and by the
# simulations being identical with and without the batch.
def _mass_and_partials_batch(params, Q):
    """_mass_and_partials for poses Q[k, 6]: (M[k], D[k] (dM/dq_i), Jva[k], Jwa[k])."""
    k = Q.shape[0]
    A = np.empty((k, 3, 3), complex)
    A[:] = Q[:, None, 3:6]
    A[:, _DIAG3, _DIAG3] += 1j * H_CS                     # member b, row j: angle j perturbed
    Jva, Eb, R = _kin_core(params, A.reshape(3 * k, 3))
    Mb = _mass_from_core(params, Jva, Eb).reshape(k, 3, 6, 6)
    D = np.zeros((k, 6, 6, 6))
    D[:, 3:] = Mb.imag / H_CS
    Jva0, Eb0, R0 = Jva[::3], Eb[::3], R[::3]
    return Mb[:, 0].real, D, Jva0.real, (R0 @ Eb0).real


def _jacobian_q_dot_batch(params, Q, Q_dot):
    """jacobian_q_dot for poses Q[k, 6] and rates Q_dot[k, 6]: the directional complex steps of
    J_q, each member's complex IK as kinematics._ik_terms evaluates it."""
    a, bB = geometry(params)
    Qc = Q + 1j * H_CS * Q_dot
    trs = [_trig(pl) for pl in Qc.tolist()]                 # eq. 15, T_w: per member, as scalars
    R = np.array([_rotation_list(*tr) for tr in trs])
    Tw = np.array([_T_w_list(*tr[:4]) for tr in trs])
    Rb = bB @ np.swapaxes(R, 1, 2)                          # eqs. 10-13 and 25 on the stack
    Dv = Qc[:, None, :3] + Rb - a
    d = np.sqrt((Dv * Dv).sum(axis=2))
    s = Dv / d[:, :, None]
    Jq = np.empty((Qc.shape[0], 6, 6), complex)
    Jq[:, :, :3] = s
    Jq[:, :, 3:] = _cross_rows(Rb, s) @ Tw
    return Jq.imag / H_CS


def _cross_rows(u, v):
    """Row-wise u x v over the last axis (kinematics._cross for stacked arrays)."""
    return (u.take(_I1, axis=-1) * v.take(_I2, axis=-1) - u.take(_I2, axis=-1) * v.take(_I1, axis=-1))


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def _matvec(A, v):
    """A[b] @ v[b] for stacks A[k, n, n], v[k, n] (each as the single matrix-vector product)."""
    return (A @ v[:, :, None])[:, :, 0]


def _leg_accelerations_batch(params, Q, D_dot, F, F_ext, M_ext, Jq, Jq_inv, Q_gen=None):
    """leg_accelerations for k members: poses Q[k, 6], leg rates D_dot[k, 6], rod forces F[k, 6],
    J_q[k] and its (checked) inverse; ``Q_gen``: None or a callable q_dot[k, 6] -> Q_gen[k, 6]
    (the joint stops).  Returns (d_ddot[k, 6], q_dot[k, 6])."""
    q_dot = _matvec(Jq_inv, D_dot)                                   # q_dot = J_q^-1 d_dot
    M, D, Jva, Jwa = _mass_and_partials_batch(params, Q)
    t1 = np.einsum("bikj,bi->bkj", D, q_dot)                        # coriolis_matrix, stacked
    t2 = np.einsum("bjki,bi->bkj", D, q_dot)
    t3 = np.einsum("bkij,bi->bkj", D, q_dot)
    C = 0.5 * (t1 + t2 - t3)
    k = Q.shape[0]
    G = np.empty((k, 6))
    G[:, :3] = (0.0, 0.0, 1.0)
    G[:, 3:] = Jva[:, 2]
    G = params["m"] * params["g"] * G                               # dU/dq
    Qe = np.empty((k, 6))
    Qe[:, :3] = np.asarray(F_ext, dtype=float)
    Qe[:, 3:] = np.swapaxes(Jwa, 1, 2) @ np.asarray(M_ext, dtype=float)
    Jqd = _jacobian_q_dot_batch(params, Q, q_dot)
    JqT_inv = np.swapaxes(Jq_inv, 1, 2)
    M_star = JqT_inv @ M @ Jq_inv                                   # eq. 45 (J -> J_q)
    C_star = JqT_inv @ (C - M @ Jq_inv @ Jqd) @ Jq_inv              # eq. 46 corrected
    G_star = _matvec(JqT_inv, G)                                    # eq. 47 (J -> J_q)
    Qe_star = _matvec(JqT_inv, Qe)
    rhs = np.asarray(F, dtype=float) + Qe_star - _matvec(C_star, D_dot) - G_star
    if Q_gen is not None:
        rhs = rhs + _matvec(JqT_inv, np.asarray(Q_gen(q_dot), dtype=float))
    return np.linalg.solve(M_star, rhs[:, :, None])[:, :, 0], q_dot


# --------------------------------------------------------------------------- joint stops (s. 6.1)
def joint_stop_force(params, q, q_dot, contact_A, contact_B):
    """The joint stops at pose q and Euler rates q_dot with the contact flags contact_A[6]
    (base joints), contact_B[6] (platform joints), docs/model.md s. 6.1:

        e_J = theta_J - theta_J_max,   e_J_dot = (d theta_J/dq) . q_dot,
        tau_J = max(0, k_joint e_J + c_joint e_J_dot) while J's flag is set, else 0,
        Q_stop = - sum_J tau_J d theta_J/dq      (generalised force in q = (x, y, z, alpha, beta, gamma))

    -tau_J d theta_J/dq is -dV_J/dq of V_J = 1/2 k_joint e_J^2 plus the damper's
    -c_joint e_J_dot d theta_J/dq (power -c_joint e_J_dot^2), clamped to a compressive moment.
    jointModel = 1 (free): no stops, every tau and Q_stop are 0 whatever the flags say.

    Returns a dict: tau_A, tau_B, e_A, e_B, e_dot_A, e_dot_B, theta_A, theta_B (each (6,)),
    dtheta_A_dq, dtheta_B_dq ((6, 6), row i = leg i), Q (6,)."""
    q = np.asarray(q, dtype=float)
    a, bB = geometry(params)
    _, s, _ = _ik(a, bB, q)
    th, g, e, ed, tau, Q = _stop_core(params, a, bB, q, s, q_dot, contact_A, contact_B)
    return {"tau_A": tau[0], "tau_B": tau[1], "e_A": e[0], "e_B": e[1], "e_dot_A": ed[0],
            "e_dot_B": ed[1], "theta_A": th[0], "theta_B": th[1], "dtheta_A_dq": g[0],
            "dtheta_B_dq": g[1], "Q": Q}


def _stop_core(params, a, bB, q, s, q_dot, contact_A, contact_B):
    """joint_stop_force at the real pose q with unit legs s (its IK), both joint kinds at once
    (row 0: base joints A, row 1: platform joints B): (theta (2, 6), d theta/dq (2, 6, 6), e,
    e_dot, tau (2, 6), Q_stop (6,)).  The angles and their gradients are those of
    kinematics.joint_angle_gradients (the cosines' complex-step gradients, one batch of six
    complex IK evaluations, and the chain rule of acos), bit for bit; so are tau and Q_stop."""
    out = _stop_core_batch(params, a, bB, np.asarray(q, dtype=float)[None], np.asarray(s)[None],
                           np.asarray(q_dot, dtype=float)[None], contact_A, contact_B)
    return tuple(v[0] for v in out)


def _stop_core_batch(params, a, bB, Q, S, Q_dot, contact_A, contact_B, R=None):
    """_stop_core for k members: poses Q[k, 6], their unit legs S[k, 6, 3], rates Q_dot[k, 6]
    (and their rotations R[k, 3, 3], if known); (theta, d theta/dq, e, e_dot, tau, Q_stop), each
    with the leading axis k."""
    k = Q.shape[0]
    flags = np.empty((2, 6), dtype=bool)
    flags[0] = np.asarray(contact_A, dtype=bool).reshape(6)
    flags[1] = np.asarray(contact_B, dtype=bool).reshape(6)
    if R is None:
        R = np.array([_rotation_list(*_trig(pl)) for pl in Q.tolist()])
    nB = R[:, :, 2]                                 # R e_z
    c = np.empty((k, 2, 6))
    c[:, 0] = S[:, :, 2]                            # c_A = s . e_z      (kinematics.joint_cosines)
    c[:, 1] = _matvec(S, nB)                        # c_B = s . R e_z
    gc = _cosine_gradients_cs_batch(a, bB, Q)       # dc/dq, (k, 2, 6, 6)
    c = np.clip(c, -1.0, 1.0)                       # kinematics._angle_and_gradient, every row
    th = np.arccos(c)
    sn = np.sqrt((1.0 - c) * (1.0 + c))
    # d theta/dq = -(dc/dq)/sin(theta); a leg on its joint's neutral axis (sin = 0, acos not
    # differentiable) gets a zero gradient
    g = np.divide(-gc, sn[..., None], out=np.zeros((k, 2, 6, 6)), where=(sn > 0.0)[..., None])
    e = th - np.array([[params["theta_A_max"]], [params["theta_B_max"]]])
    ed = (g @ Q_dot[:, None, :, None])[..., 0]
    if joint_model(params) == STOPS:
        tau = np.where(flags, np.maximum(0.0, params["k_joint"] * e + params["c_joint"] * ed), 0.0)
    else:
        tau = np.zeros((k, 2, 6))
    # only joints in contact contribute (a free joint's gradient may be anything)
    QJ = np.where((tau > 0.0)[..., None], tau[..., None] * g, 0.0).sum(axis=2)
    return th, g, e, ed, tau, -(QJ[:, 0] + QJ[:, 1])


def joint_stop_potential(params, q, contact_A, contact_B):
    """V = sum over joints in contact with e_J > 0 of 1/2 k_joint e_J^2 (the springs of the
    stops, s. 6.1; 0 for jointModel = 1)."""
    if joint_model(params) != STOPS:
        return 0.0
    thA, thB = joint_angles(params, q)
    eA, eB = thA - params["theta_A_max"], thB - params["theta_B_max"]
    k = params["k_joint"]
    vA = np.where(np.asarray(contact_A, dtype=bool) & (eA > 0.0), 0.5 * k * eA ** 2, 0.0)
    vB = np.where(np.asarray(contact_B, dtype=bool) & (eB > 0.0), 0.5 * k * eB ** 2, 0.0)
    return float(vA.sum() + vB.sum())
