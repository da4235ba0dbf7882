"""Geometry, inverse/forward kinematics, Jacobian and joint angles (paper eqs. 2-25).

All functions that take a pose are written with plain arithmetic, ``sin``/``cos``/``sqrt`` and
matrix products only, so that they are complex-analytic: the dynamics differentiates them by
complex step (``f(q + i h e)`` with ``h = 1e-20``, exact to rounding).  No ``abs``, ``conj`` or
``norm`` may appear on a pose-dependent path.
"""
import cmath
import functools
import math
import operator
import warnings

import numpy as np
from scipy.optimize import least_squares, leastsq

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


_GEOMETRY_KEYS = operator.itemgetter("r_A", "r_B", "theta_A", "theta_B")


def geometry(params):
    """(a[6,3], b_B[6,3]): base joints A_i in the base frame (eq. 2), platform joints B_i in the
    platform frame (eq. 6)."""
    return _geometry(*_GEOMETRY_KEYS(params))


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
def _trig(pose):
    """(ca, sa, cb, sb, cg, sg) of a pose's angles as Python scalars (float, or complex for a
    complex pose): math/cmath give the same numbers as numpy's cos/sin, bit for bit, at a
    fraction of the per-call cost of numpy scalars (the hot paths call this ~10^5 times)."""
    al, be, ga = pose[3], pose[4], pose[5]
    if isinstance(al, complex) or isinstance(be, complex) or isinstance(ga, complex):
        cos, sin = cmath.cos, cmath.sin
    else:
        cos, sin = math.cos, math.sin
    return cos(al), sin(al), cos(be), sin(be), cos(ga), sin(ga)


def _rotation_list(ca, sa, cb, sb, cg, sg):
    """eq. 15 entry by entry (the same expressions as rotation()), as nested lists."""
    return [[ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
            [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
            [-sb, cb * sg, cb * cg]]


def _T_w_list(ca, sa, cb, sb):
    """T_w (model.md s. 3) from the trigonometric values (the expressions of T_w()), as lists."""
    z = 0 * ca
    return [[z, -sa, ca * cb],
            [z, ca, sa * cb],
            [z + 1, z, -sb]]


def _rotation_from(ca, sa, cb, sb, cg, sg):
    """eq. 15 entry by entry (the same expressions as rotation())."""
    return np.array(_rotation_list(ca, sa, cb, sb, cg, sg))


def _T_w_from(ca, sa, cb, sb):
    """T_w (model.md s. 3) from the trigonometric values (the expressions of T_w())."""
    return np.array(_T_w_list(ca, sa, cb, sb))


def _pose_list(pose):
    pose = np.asarray(pose)
    return pose, pose.tolist()


def _ik(a, bB, pose):
    pose, pl = _pose_list(pose)
    R = _rotation_from(*_trig(pl))
    Rb = bB @ R.T                              # R b_i, base frame (eq. 12's R_B^A b_i)
    D = pose[:3] + Rb - a                      # eq. 12
    d = np.sqrt((D * D).sum(axis=1))           # eq. 13 (positive root)
    s = D / d[:, None]                         # eq. 10
    return d, s, Rb


def _ik_terms(a, bB, pose):
    """IK and the Euler-coordinate Jacobian at one pose in one pass, the same numbers as _ik and
    _jacobian_q: (d, s, Rb, R, T_w, J_q)."""
    pose, pl = _pose_list(pose)
    tr = _trig(pl)
    R = _rotation_from(*tr)
    Rb = bB @ R.T                              # eq. 12
    D = pose[:3] + Rb - a
    d = np.sqrt((D * D).sum(axis=1))           # eq. 13
    s = D / d[:, None]                         # eq. 10
    return _jq_terms(d, s, Rb, R, tr)


def _ik_terms_batch(a, bB, Q):
    """_ik_terms for poses Q[n, 6] (real): (d, s, Rb, R, T_w, J_q), each with the leading axis n;
    member b bit for bit _ik_terms(a, bB, Q[b]) (eq. 15 and T_w per member, as scalars; the rest
    the same operations on stacked arrays)."""
    trs = [_trig(pl) for pl in Q.tolist()]
    R = np.array([_rotation_list(*tr) for tr in trs])
    Tw = np.array([_T_w_list(*tr[:4]) for tr in trs])
    Rb = bB @ np.swapaxes(R, 1, 2)             # eq. 12
    D = Q[:, None, :3] + Rb - a
    d = np.sqrt((D * D).sum(axis=2))           # eq. 13
    s = D / d[:, :, None]                      # eq. 10
    U = Rb.take(_I12, axis=2)
    V = s.take(_I12, axis=2)
    Jq = np.concatenate((s, (U[..., :3] * V[..., 3:] - U[..., 3:] * V[..., :3]) @ Tw), axis=2)
    return d, s, Rb, R, Tw, Jq


def _jq_terms(d, s, Rb, R, tr):
    """(d, s, Rb, R, T_w, J_q) from the IK at a pose with trigonometric values tr: J_q = J diag(I,
    T_w), J's rows [s^T, ((R b) x s)^T] (eq. 25)."""
    Tw = _T_w_from(*tr[:4])
    U = Rb.take(_I12, axis=1)                  # (R b) x s row by row: the two index rotations
    V = s.take(_I12, axis=1)                   # of _cross at once
    Jq = np.concatenate((s, (U[:, :3] * V[:, 3:] - U[:, 3:] * V[:, :3]) @ Tw), axis=1)
    return d, s, Rb, R, Tw, Jq


def ik(params, pose):
    """Inverse kinematics: leg lengths d[6], unit leg vectors s[6,3] (A_i -> B_i, base frame) and
    R b_i [6,3] for pose q = (x, y, z, alpha, beta, gamma)."""
    a, bB = geometry(params)
    return _ik(a, bB, pose)


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])
_I12 = np.r_[_I1, _I2]


def _cross(u, v):
    """Row-wise u x v for (n, 3) arrays (np.cross is slow for small arrays)."""
    return u.take(_I1, axis=1) * v.take(_I2, axis=1) - u.take(_I2, axis=1) * v.take(_I1, axis=1)


def _jac_from(s, Rb):
    return np.concatenate([s, _cross(Rb, s)], axis=1)         # eq. 25 rows [s^T, ((R b) x s)^T]


def jacobian(params, pose):
    """Twist Jacobian J (eq. 25): d_dot = J [v; omega], row i = [s_i^T, ((R b_i) x s_i)^T]."""
    _, s, Rb = ik(params, pose)
    return _jac_from(s, Rb)


def _jacobian_q(a, bB, pose):
    return _ik_terms(a, bB, pose)[5]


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
    q, terms = _fk_terms(params, d, guess, check_singular)
    return q, terms[5]


def _fk_terms(params, d, guess=None, check_singular=True):
    """fk returning (pose, the IK terms at the pose: (d, s, R b, R, T_w, J_q) of _ik_terms),
    so that a caller need not evaluate the inverse kinematics there again.

    scipy.optimize.leastsq (MINPACK lmder: what scipy.optimize.root(method='lm') calls, with
    the same options, so the same iterates; called directly to skip root's wrappers) on
    IK(q) - d with the analytic J_q; at each iterate the residual and, when lmder asks for it,
    J_q come from one IK evaluation."""
    a, bB = geometry(params)
    d = np.asarray(d, dtype=float)
    q0 = _default_guess(a, bB, d) if guess is None else np.asarray(guess, dtype=float)
    if not (all(map(math.isfinite, d.tolist())) and all(map(math.isfinite, q0.tolist()))):
        raise FKError(f"forward kinematics: non-finite leg lengths {d} or guess {q0}")
    q = q0.copy()
    key = (a.tobytes(), bB.tobytes(), d.tobytes(), q.tobytes())
    terms = _FK_SOLVED.get(key)
    if terms is None:
        terms = _ik_terms(a, bB, q)
        # a residual that is not finite fails the test as well (NaN <= tol is False)
        if not np.abs(terms[0] - d).max() <= FK_TOL:
            q, terms = _fk_solve(a, bB, d, q0, terms)
        _remember_solution(key[:3] + (q.tobytes(),), terms)
    Jq = terms[5]
    if check_singular and (not np.isfinite(Jq).all() or np.linalg.cond(Jq) > 1e12):
        raise FKError(f"forward kinematics: singular Jacobian at pose {q}")
    return q, terms


def _fk_terms_batch(params, Dm, guesses):
    """_fk_terms(params, Dm[b], guesses[b], check_singular=False) for the rows of Dm[m, 6], in
    order: a list of (pose, IK terms) or the FKError it raises.  The residual test of the
    guesses not remembered in _FK_SOLVED is one stacked IK (_ik_terms_batch, the same numbers);
    a guess that fails it is solved by scipy as in _fk_terms."""
    a, bB = geometry(params)
    ab = (a.tobytes(), bB.tobytes())
    out, todo = [], []
    for b, (d, guess) in enumerate(zip(Dm, guesses)):
        q0 = _default_guess(a, bB, d) if guess is None else np.asarray(guess, dtype=float)
        if not (all(map(math.isfinite, d.tolist())) and all(map(math.isfinite, q0.tolist()))):
            out.append(FKError(f"forward kinematics: non-finite leg lengths {d} or guess {q0}"))
            continue
        q = q0.copy()
        key = ab + (d.tobytes(), q.tobytes())
        terms = _FK_SOLVED.get(key)
        out.append((q, terms, key))
        if terms is None:
            todo.append(b)
    if todo:
        T = _ik_terms_batch(a, bB, np.array([out[b][0] for b in todo]))
        ok = np.abs(T[0] - Dm[todo]).max(axis=1) <= FK_TOL   # (NaN fails, as in _fk_terms)
        for j, b in enumerate(todo):
            q, _, key = out[b]
            if ok[j]:
                terms = tuple(v[j] for v in T)
            else:
                try:
                    q, terms = _fk_solve(a, bB, Dm[b], q, tuple(v[j] for v in T))
                except FKError as e:
                    out[b] = e
                    continue
            _remember_solution(key[:3] + (q.tobytes(),), terms)
            out[b] = (q, terms, None)
    return [r if isinstance(r, FKError) else r[:2] for r in out]


# Forward kinematics started from a pose it has returned for the same leg lengths returns that
# pose again with the IK terms it computed there (its residual passes the test): the last few
# solutions are kept, keyed by (geometry, d, pose), so such a call (the joint indicators after
# the pose of the step end was solved, the Newton matrix at the step end where the right-hand
# side was just evaluated, a solver restarting where the last one stopped) skips the IK.  The
# arrays are shared, hence read-only.
_FK_SOLVED = {}


def _remember_solution(key, terms):
    for v in terms:
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    if len(_FK_SOLVED) >= 16:
        del _FK_SOLVED[next(iter(_FK_SOLVED))]          # the oldest
    _FK_SOLVED[key] = terms


def _fk_solve(a, bB, d, q0, terms0=None):
    """The scipy part of _fk_terms, from the guess q0 whose residual was too large (terms0: the
    IK terms at q0, if known)."""
    last = [None, None, None]           # (q bytes, IK at q, the terms with J_q or None)
    if terms0 is not None:
        last[:] = q0.tobytes(), (terms0[0], terms0[1], terms0[2], terms0[3], _trig(q0.tolist())), terms0

    def ik_at(q):
        key = q.tobytes()
        if last[0] != key:
            pl = q.tolist()
            tr = _trig(pl)
            R = _rotation_from(*tr)
            Rb = bB @ R.T                                     # _ik_terms, up to J_q
            D = q[:3] + Rb - a
            dd = np.sqrt((D * D).sum(axis=1))
            last[0], last[1], last[2] = key, (dd, D / dd[:, None], Rb, R, tr), None
        return last

    def terms_at(q):
        m = ik_at(q)
        if m[2] is None:
            m[2] = _jq_terms(*m[1])
        return m[2]

    def fun(q):
        return ik_at(q)[1][0] - d

    def jac(q):
        return terms_at(q)[5].copy()     # lmder keeps its own copy; never hand out ours

    def accept(q):
        """(residual ok, IK terms) at q; the terms are None if q or the residual is not finite."""
        if not np.isfinite(q).all():
            return False, None
        terms = terms_at(q)
        r = terms[0] - d
        if not np.isfinite(r).all():
            return False, None
        return bool(np.max(np.abs(r)) <= FK_TOL), terms

    with warnings.catch_warnings():     # as root(method='lm'): lmder's status is not a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        q = leastsq(fun, q0, Dfun=jac, xtol=1e-15, ftol=1e-15, gtol=0.0, maxfev=400)[0]
    good, terms = accept(q)
    if not good:
        start = q if np.all(np.isfinite(q)) else q0
        ls = least_squares(fun, start, jac=jac, method="trf",
                           xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        q = ls.x
        good, terms = accept(q)
        if not good:
            res = np.max(np.abs(fun(q))) if np.all(np.isfinite(q)) else np.inf
            raise FKError(f"forward kinematics did not converge: max leg-length residual {res:.3e} m "
                          f"> {FK_TOL:g} m (d = {d}, guess = {q0})")
    return q, terms


# --------------------------------------------------------------------------- joint angles (eqs. 5, 9)
def joint_angles(params, pose):
    """theta_A[6] = acos(s_i . e_z) (eq. 5 with n_A = base normal) and
    theta_B[6] = acos(s_i . R e_z) (eq. 9 with n_B = platform normal), docs/model.md s. 4."""
    pose = np.asarray(pose, dtype=float)
    _, s, _ = ik(params, pose)
    R = _rotation_from(*_trig(pose.tolist()))
    thA = np.arccos(np.clip(s[:, 2], -1.0, 1.0))
    thB = np.arccos(np.clip(s @ R[:, 2], -1.0, 1.0))
    return thA, thB


# --------------------------------------------------------------------------- joint stops (s. 6.1)
H_CS_JOINT = 1e-20      # complex-step size of the joint-angle gradients (exact to rounding)
FREE, STOPS = 1, 2      # jointModel (docs/model.md s. 6.1)


def joint_model(params):
    """jointModel of docs/model.md s. 6.1: 1 = free (limits only warned about), 2 = stops
    (the default, also when params lacks it)."""
    jm = int(params.get("jointModel", STOPS))
    if jm not in (FREE, STOPS):
        raise ValueError(f"jointModel must be 1 (free) or 2 (stops), got {jm}")
    return jm


def _joint_cosines(a, bB, pose):
    pose = np.asarray(pose)
    _, s, _ = _ik(a, bB, pose)
    R = _rotation_from(*_trig(pose.tolist()))
    return s[:, 2], s @ R[:, 2]


def joint_cosines(params, pose):
    """(c_A[6], c_B[6]) = (s_i . n_A, s_i . n_B), n_A = e_z, n_B = R e_z (docs/model.md s. 6.1):
    the cosines of the joint angles.  Complex-analytic in ``pose`` (IK and eq. 15 only)."""
    a, bB = geometry(params)
    return _joint_cosines(a, bB, pose)


def _cosine_gradients_cs(a, bB, q):
    """The gradients dc_A/dq, dc_B/dq (2, 6 legs, 6) at a real pose q by complex step,
    Im c(q + i h e_j) / h through the inverse kinematics (h = 1e-20: no subtractive
    cancellation, truncation O(h^2), so exact to rounding), the six perturbed poses evaluated as
    one batch: each perturbed pose's IK and eq. 15 are the same operations as _joint_cosines on
    it, so the gradients are bit for bit those of a loop over j."""
    return _cosine_gradients_cs_batch(a, bB, np.asarray(q, dtype=float)[None])[0]


_DIAG6 = np.arange(6)


def _cosine_gradients_cs_batch(a, bB, Q):
    """_cosine_gradients_cs for poses Q[k, 6]: (k, 2, 6, 6), the 6 k complex IK evaluations
    as one stack (the same operations on each member, so the same numbers)."""
    k = Q.shape[0]
    Qc = np.empty((k, 6, 6), complex)
    Qc[:] = Q[:, None, :]
    Qc[:, _DIAG6, _DIAG6] += 1j * H_CS_JOINT        # [b, j]: q_b + i h e_j
    al, be, ga = Qc[..., 3], Qc[..., 4], Qc[..., 5]
    ca, sa, cb, sb, cg, sg = np.cos(al), np.sin(al), np.cos(be), np.sin(be), np.cos(ga), np.sin(ga)
    casb, sasb = ca * sb, sa * sb                   # eq. 15 entry by entry, per perturbation
    R = np.stack((ca * cb, casb * sg - sa * cg, casb * cg + sa * sg,
                  sa * cb, sasb * sg + ca * cg, sasb * cg - ca * sg,
                  -sb, cb * sg, cb * cg), axis=-1).reshape(k, 6, 3, 3)
    Rb = bB @ np.swapaxes(R, -1, -2)                # (b, j, leg, 3): R b_i (eq. 12)
    D = Qc[:, :, None, :3] + Rb - a
    d = np.sqrt((D * D).sum(axis=-1))               # eq. 13
    s = D / d[..., None]                            # eq. 10
    g = np.empty((k, 2, N_LEGS, 6))
    g[:, 0] = np.swapaxes(s[..., 2].imag / H_CS_JOINT, 1, 2)                    # c_A = s . e_z
    g[:, 1] = np.swapaxes((s @ R[..., 2, None])[..., 0].imag / H_CS_JOINT, 1, 2)  # c_B = s . R e_z
    return g


def joint_cosine_gradients(params, pose):
    """(c_A[6], c_B[6], dc_A/dq[6, 6], dc_B/dq[6, 6]) at a real pose q; row i of a gradient is
    leg i's d c/d q_j, j over q = (x, y, z, alpha, beta, gamma).  The gradients are complex steps
    Im c(q + i h e_j) / h through the inverse kinematics (h = 1e-20: no subtractive cancellation,
    truncation O(h^2), so exact to rounding; _cosine_gradients_cs); the cosines are the real
    evaluation, bit for bit those of joint_angles."""
    a, bB = geometry(params)
    q = np.asarray(pose, dtype=float)
    cA, cB = _joint_cosines(a, bB, q)
    g = _cosine_gradients_cs(a, bB, q)
    return cA, cB, g[0], g[1]


def _rotation_partials(ca, sa, cb, sb, cg, sg):
    """dR/dalpha, dR/dbeta, dR/dgamma (3, 3, 3): eq. 15's entries differentiated one by one."""
    return np.array([
        [[-sa * cb, -sa * sb * sg - ca * cg, -sa * sb * cg + ca * sg],       # d/d alpha
         [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
         [0.0, 0.0, 0.0]],
        [[-ca * sb, ca * cb * sg, ca * cb * cg],                             # d/d beta
         [-sa * sb, sa * cb * sg, sa * cb * cg],
         [-cb, -sb * sg, -sb * cg]],
        [[0.0, ca * sb * cg + sa * sg, -ca * sb * sg + sa * cg],             # d/d gamma
         [0.0, sa * sb * cg - ca * sg, -sa * sb * sg - ca * cg],
         [0.0, cb * cg, -cb * sg]]])


def _joint_cosine_gradients_closed(params, pose):
    """joint_cosine_gradients in closed form through the inverse kinematics (eqs. 10-15), an
    independent check of the complex steps (reference.accuracy; not used by the model):

        D = p + R b - a,  s = D / d,  d s = (I - s s^T) dD / d,
        dD/dp = I,  dD/dTheta_j = (dR/dTheta_j) b,  d(R e_z)/dTheta_j = (dR/dTheta_j) e_z,
        dc_A = w_A . dD,                          w_A = (e_z - c_A s) / d,
        dc_B = w_B . dD + s . (dR/dTheta_j) e_z,  w_B = (n_B - c_B s) / d."""
    a, bB = geometry(params)
    q = np.asarray(pose, dtype=float)
    d, s, _ = _ik(a, bB, q)
    tr = _trig(q.tolist())
    R = _rotation_from(*tr)
    nB = R[:, 2]
    cA, cB = s[:, 2], s @ nB
    w = np.stack([np.array([0.0, 0.0, 1.0]) - cA[:, None] * s, nB - cB[:, None] * s]) / d[:, None]
    dR = _rotation_partials(*tr)
    dD = bB @ np.swapaxes(dR, 1, 2)                # dD[j, i] = (dR/dTheta_j) b_i
    g = np.empty((2, N_LEGS, 6))
    g[:, :, :3] = w
    g[:, :, 3:] = np.einsum("aik,jik->aij", w, dD)
    g[1, :, 3:] += s @ dR[:, :, 2].T               # s . (dR/dTheta_j) e_z
    return cA, cB, g[0], g[1]


def _joint_cosine_gradients_loop(params, pose):
    """joint_cosine_gradients as a loop over the six complex steps (the batch's definition;
    for the check that the batch is the same bit for bit)."""
    a, bB = geometry(params)
    q = np.asarray(pose, dtype=float)
    cA, cB = _joint_cosines(a, bB, q)
    gA = np.empty((N_LEGS, 6))
    gB = np.empty((N_LEGS, 6))
    for j in range(6):
        qc = q.astype(complex)
        qc[j] += 1j * H_CS_JOINT
        zA, zB = _joint_cosines(a, bB, qc)
        gA[:, j] = zA.imag / H_CS_JOINT
        gB[:, j] = zB.imag / H_CS_JOINT
    return cA, cB, gA, gB


def _angle_and_gradient(c, g):
    """theta = acos(c) (clipped as joint_angles does) and d theta/dq = -dc/dq / sin(theta),
    sin(theta) = sqrt((1 - c)(1 + c)); rows with sin(theta) = 0 (a leg on its joint's neutral
    axis, where acos is not differentiable) get a zero gradient."""
    c = np.clip(c, -1.0, 1.0)
    th = np.arccos(c)
    sn = np.sqrt((1.0 - c) * (1.0 + c))
    with np.errstate(divide="ignore", invalid="ignore"):
        dth = np.where((sn > 0.0)[:, None], -g / sn[:, None], 0.0)
    return th, dth


def joint_angle_gradients(params, pose):
    """(theta_A[6], theta_B[6], d theta_A/dq[6, 6], d theta_B/dq[6, 6]) at a real pose q
    (docs/model.md s. 6.1: theta_J = acos(c_J)); the angles equal joint_angles' bit for bit, the
    gradients are the chain rule d acos(c)/dq = -(dc/dq) / sin(theta) on the complex-step
    gradients of joint_cosine_gradients.  The joint angles' rates are e_J_dot = theta_J_dot =
    (d theta_J/dq) . q_dot."""
    cA, cB, gA, gB = joint_cosine_gradients(params, pose)
    thA, dA = _angle_and_gradient(cA, gA)
    thB, dB = _angle_and_gradient(cB, gB)
    return thA, thB, dA, dB
