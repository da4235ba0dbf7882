"""Geometry, inverse/forward kinematics, Jacobian and joint angles (paper eqs. 2-25).

All functions that take a pose are written with plain arithmetic, ``sin``/``cos``/``sqrt`` and
matrix products only, so that they are complex-analytic: the dynamics differentiates them by
complex step (``f(q + i h e)`` with ``h = 1e-20``, exact to rounding).  No ``abs``, ``conj`` or
``norm`` may appear on a pose-dependent path.
"""
import functools

import numpy as np
from scipy.optimize import least_squares, root

N_LEGS = 6
FK_TOL = 1e-12          # [m] max leg-length residual accepted from forward kinematics (model.md s. 4)


class ModelDomainError(ValueError):
    """The state lies outside the domain of the model (docs/model.md section 11)."""


class FKError(ModelDomainError):
    """Forward kinematics did not converge to the required leg-length residual."""


# --------------------------------------------------------------------------- geometry (eqs. 2-8)
@functools.lru_cache(maxsize=32)
def _geometry(r_A, r_B, theta_A, theta_B):
    lam = np.empty(N_LEGS)
    phi = np.empty(N_LEGS)
    for k in range(N_LEGS):
        i = k + 1
        if i % 2 == 1:                      # eqs. 3 and 7 (i odd)
            lam[k] = i * np.pi / 3 - theta_A / 2
            phi[k] = i * np.pi / 3 - theta_B / 2
        else:                               # eqs. 4 and 8 (i even); theta_A/theta_B are the
            lam[k] = lam[k - 1] + theta_A   # pair separations (parameters), not the joint angles
            phi[k] = phi[k - 1] + theta_B   # of eqs. 5/9 (the paper reuses the symbol)
    a = r_A * np.stack([np.cos(lam), np.sin(lam), np.zeros(N_LEGS)], axis=1)     # eq. 2
    bB = r_B * np.stack([np.cos(phi), np.sin(phi), np.zeros(N_LEGS)], axis=1)    # eq. 6
    a.setflags(write=False)
    bB.setflags(write=False)
    return a, bB


def geometry(params):
    """(a[6,3], b_B[6,3]): base joints A_i in the base frame (eq. 2), platform joints B_i in the
    platform frame (eq. 6)."""
    return _geometry(params["r_A"], params["r_B"], params["theta_A"], params["theta_B"])


# --------------------------------------------------------------------------- rotations (eq. 15)
def rotation(alpha, beta, gamma):
    """R_B^A written out entry by entry as in eq. 15 (= Rz(alpha) Ry(beta) Rx(gamma), ZYX /
    yaw-pitch-roll), platform -> base.  (dynamics.py builds the same matrix as the product of
    elementary rotations; the self-check tests compare the two.)"""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    return np.array([[ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
                     [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
                     [-sb, cb * sg, cb * cg]])


def T_w(alpha, beta):
    """omega = T_w [alpha_dot, beta_dot, gamma_dot]: columns e_z, Rz(a) e_y, Rz(a) Ry(b) e_x
    (docs/model.md section 3)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    z = 0 * ca
    return np.array([[z, -sa, ca * cb],
                     [z, ca, sa * cb],
                     [z + 1, z, -sb]])


# --------------------------------------------------------------------------- IK (eqs. 10-15)
def _ik(a, bB, pose):
    pose = np.asarray(pose)
    R = rotation(pose[3], pose[4], pose[5])
    Rb = bB @ R.T                              # R b_i, base frame (eq. 12's R_B^A b_i)
    D = pose[:3] + Rb - a                      # eq. 12
    d = np.sqrt((D * D).sum(axis=1))           # eq. 13 (positive root)
    s = D / d[:, None]                         # eq. 10
    return d, s, Rb


def ik(params, pose):
    """Inverse kinematics: leg lengths d[6], unit leg vectors s[6,3] (A_i -> B_i, base frame) and
    R b_i [6,3] for pose q = (x, y, z, alpha, beta, gamma)."""
    a, bB = geometry(params)
    return _ik(a, bB, pose)


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def _cross(u, v):
    """Row-wise u x v for (n, 3) arrays (np.cross is slow for small arrays)."""
    return u[:, _I1] * v[:, _I2] - u[:, _I2] * v[:, _I1]


def _jac_from(s, Rb):
    return np.concatenate([s, _cross(Rb, s)], axis=1)         # eq. 25 rows [s^T, ((R b) x s)^T]


def jacobian(params, pose):
    """Twist Jacobian J (eq. 25): d_dot = J [v; omega], row i = [s_i^T, ((R b_i) x s_i)^T]."""
    _, s, Rb = ik(params, pose)
    return _jac_from(s, Rb)


def _jacobian_q(a, bB, pose):
    pose = np.asarray(pose)
    _, s, Rb = _ik(a, bB, pose)
    J = _jac_from(s, Rb)
    Tw = T_w(pose[3], pose[4])
    return np.concatenate([J[:, :3], J[:, 3:] @ Tw], axis=1)


def jacobian_q(params, pose):
    """Euler-coordinate Jacobian J_q = J diag(I_3, T_w): d_dot = J_q q_dot."""
    a, bB = geometry(params)
    return _jacobian_q(a, bB, pose)


# --------------------------------------------------------------------------- FK (eq. 16)
def _default_guess(a, bB, d):
    """Neutral pose (x = y = 0, no rotation) with z fitted to the mean squared leg length."""
    horiz = np.sum((bB - a) ** 2, axis=1)
    z2 = np.mean(np.asarray(d) ** 2 - horiz)
    return np.array([0.0, 0.0, np.sqrt(z2) if z2 > 0 else np.mean(d), 0.0, 0.0, 0.0])


def fk(params, d, guess=None, check_singular=True):
    """Forward kinematics: the pose whose IK leg lengths equal ``d`` (eq. 16), solved with
    scipy.optimize (MINPACK lmder via scipy.optimize.root(method='lm'), analytic Jacobian J_q;
    a scipy.optimize.least_squares polish if the residual is not yet met),
    started from ``guess`` (default: a neutral pose fitted to ``d``).  Raises FKError unless
    max_i |IK(q)_i - d_i| <= 1e-12 m, or if J_q is singular (cond > 1e12) at the solution
    (``check_singular=False`` leaves that check to the caller)."""
    return _fk(params, d, guess, check_singular)[0]


def _fk(params, d, guess=None, check_singular=True):
    """fk returning (pose, J_q at pose)."""
    a, bB = geometry(params)
    d = np.asarray(d, dtype=float)
    q0 = _default_guess(a, bB, d) if guess is None else np.asarray(guess, dtype=float)

    def fun(q):
        return _ik(a, bB, q)[0] - d

    def fun_jac(q):
        dd, s, Rb = _ik(a, bB, q)
        J = _jac_from(s, Rb)
        Jq = np.concatenate([J[:, :3], J[:, 3:] @ T_w(q[3], q[4])], axis=1)
        return dd - d, Jq

    def accept(q):
        """(residual ok, J_q) at q; J_q is None if q or the residual is not finite."""
        if not np.isfinite(q).all():
            return False, None
        r, Jq = fun_jac(q)
        if not np.isfinite(r).all():
            return False, None
        return bool(np.max(np.abs(r)) <= FK_TOL), Jq

    if not np.all(np.isfinite(d)) or not np.all(np.isfinite(q0)):
        raise FKError(f"forward kinematics: non-finite leg lengths {d} or guess {q0}")
    q = q0.copy()
    good, Jq = accept(q)
    if not good:
        sol = root(fun_jac, q0, jac=True, method="lm",
                   options={"xtol": 1e-15, "ftol": 1e-15, "gtol": 0.0, "maxiter": 400})
        q = sol.x
        good, Jq = accept(q)
        if not good:
            start = q if np.all(np.isfinite(q)) else q0
            ls = least_squares(fun, start, jac=lambda qq: fun_jac(qq)[1], method="trf",
                               xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
            q = ls.x
            good, Jq = accept(q)
            if not good:
                res = np.max(np.abs(fun(q))) if np.all(np.isfinite(q)) else np.inf
                raise FKError(f"forward kinematics did not converge: max leg-length residual {res:.3e} m "
                              f"> {FK_TOL:g} m (d = {d}, guess = {q0})")
    if check_singular and (not np.isfinite(Jq).all() or np.linalg.cond(Jq) > 1e12):
        raise FKError(f"forward kinematics: singular Jacobian at pose {q}")
    return q, Jq


# --------------------------------------------------------------------------- joint angles (eqs. 5, 9)
def joint_angles(params, pose):
    """theta_A[6] = acos(s_i . e_z) (eq. 5 with n_A = base normal) and
    theta_B[6] = acos(s_i . R e_z) (eq. 9 with n_B = platform normal), docs/model.md s. 4."""
    pose = np.asarray(pose, dtype=float)
    _, s, _ = ik(params, pose)
    R = rotation(pose[3], pose[4], pose[5])
    thA = np.arccos(np.clip(s[:, 2], -1.0, 1.0))
    thB = np.arccos(np.clip(s @ R[:, 2], -1.0, 1.0))
    return thA, thB
