"""scipy's Radau and BDF with one change to the Newton convergence test: an increment at the
rounding floor of the state counts as converged.

Why: scipy declares the simplified Newton iteration of Radau/BDF *diverged* as soon as two
successive increments do not shrink (``rate = |dW_k| / |dW_k-1| >= 1``), however small they are.
Near rest -- a stuck piston, a platform at equilibrium -- the stage increments are far below the
ulp of the states (d ~ 0.7 m, h d_dot ~ 1e-18 m), so y + Z rounds to y, the right-hand side
cannot follow the increments and successive increments are rounding noise of equal size
(rate ~ 1).  scipy then halves the step again and again (measured: steps of 1e-7 s and ~900 LU
decompositions per millisecond with the platform at rest, for either friction model).

The change: if the scaled increment norm ``|dW / scale|`` is at most ``EPS / rtol`` -- an
increment of about one ulp of the state (scale = atol + rtol |y|), i.e. nothing the iteration
could still improve -- the iteration is converged.  This floor is ``newton_tol / 140`` at
rtol 1e-9 (scipy: ``newton_tol = max(10 EPS / rtol, min(0.03, rtol^0.5))``), so it never
accepts an iterate that the usual test would have rejected for accuracy; the error estimate
and step-size control are untouched.  Everything else is scipy's code (scipy 1.17,
scipy/integrate/_ivp/radau.py and bdf.py, BSD-3-Clause), called through the solver classes
themselves: the replacement is installed only for the duration of each ``step``.

Two further changes affect only the run time, not a single bit of the results: RadauFloor can
evaluate the three collocation points of a Newton iteration in one call (``fun_batch``, the
caller's guarantee that it returns what three calls would), and both solvers' dense LU
factorisations and solves call LAPACK getrf / getrs directly, as scipy.linalg.lu_factor /
lu_solve do (see _lapack_lu).
"""
import warnings

import numpy as np
from scipy.integrate import BDF, Radau
from scipy.integrate._ivp import bdf as _bdf
from scipy.integrate._ivp import radau as _radau
from scipy.integrate._ivp.common import norm
from scipy.linalg import LinAlgWarning, get_lapack_funcs

EPS = np.finfo(float).eps


def _lapack_lu(solver):
    """(lu, solve_lu) for a dense solver: scipy.linalg.lu_factor / lu_solve without their
    wrappers -- the same LAPACK getrf / getrs calls with the same arguments (overwrite_a,
    overwrite_b), hence the same numbers bit for bit, but without the finiteness scan and the
    batching wrapper, which cost several times the 30 x 30 factorisation itself.  (Radau's
    matrices MU / h I - J are finite: a non-finite J fails earlier, in the Newton iteration.)"""
    getrf = {np.dtype(float): get_lapack_funcs("getrf", dtype=float),
             np.dtype(complex): get_lapack_funcs("getrf", dtype=complex)}
    getrs = {np.dtype(float): get_lapack_funcs("getrs", dtype=float),
             np.dtype(complex): get_lapack_funcs("getrs", dtype=complex)}

    def lu(A):
        solver.nlu += 1
        lu_, piv, info = getrf[A.dtype](A, overwrite_a=True)
        if info < 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrf (lu_factor)")
        if info > 0:
            warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.",
                          LinAlgWarning, stacklevel=2)
        return lu_, piv

    def solve_lu(LU, b):
        lu_, piv = LU
        dtype = lu_.dtype if lu_.dtype == b.dtype else np.result_type(lu_.dtype, b.dtype)
        x, info = getrs[dtype](lu_, piv, b, overwrite_b=True)
        if info != 0:
            raise ValueError(f"illegal value in {-info}th argument of internal gesv|posv")
        return x

    return lu, solve_lu


def _radau_collocation(floor, memory, batch=None):
    T, TI, TI_REAL, TI_COMPLEX = _radau.T, _radau.TI, _radau.TI_REAL, _radau.TI_COMPLEX
    C, MU_REAL, MU_COMPLEX = _radau.C, _radau.MU_REAL, _radau.MU_COMPLEX
    NEWTON_MAXITER = _radau.NEWTON_MAXITER

    def solve_collocation_system(fun, t, y, h, Z0, scale, tol, LU_real, LU_complex, solve_lu):
        n = y.shape[0]
        M_real = MU_REAL / h
        M_complex = MU_COMPLEX / h
        W = TI.dot(Z0)
        Z = Z0
        F = np.empty((3, n))
        ch = h * C
        dW_norm_old = None
        dW = np.empty_like(W)
        converged = False
        rate = None
        for k in range(NEWTON_MAXITER):
            if batch is None:
                for i in range(3):
                    F[i] = fun(t + ch[i], y + Z[i])
            else:                                      # <-- change 3: the three stages at once
                F[:] = batch(t + ch, y + Z)
            if not np.all(np.isfinite(F)):
                break
            f_real = F.T.dot(TI_REAL) - M_real * W[0]
            f_complex = F.T.dot(TI_COMPLEX) - M_complex * (W[1] + 1j * W[2])
            dW_real = solve_lu(LU_real, f_real)
            dW_complex = solve_lu(LU_complex, f_complex)
            dW[0] = dW_real
            dW[1] = dW_complex.real
            dW[2] = dW_complex.imag
            dW_norm = norm(dW / scale)
            if dW_norm <= floor:                       # <-- the one change: rounding floor
                W += dW
                Z = T.dot(W)
                converged = True
                break
            if dW_norm_old is not None:
                rate = dW_norm / dW_norm_old
            elif memory["rate"] is not None:          # <-- change 2: first iteration, the
                theta = max(memory["rate"], EPS) ** 0.8   # contraction of the last step (RADAU5)
                if theta < 1 and theta / (1 - theta) * dW_norm < tol:
                    W += dW
                    Z = T.dot(W)
                    converged = True
                    break
            if (rate is not None and (rate >= 1 or
                    rate ** (NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol)):
                break
            W += dW
            Z = T.dot(W)
            if (dW_norm == 0 or
                    rate is not None and rate / (1 - rate) * dW_norm < tol):
                converged = True
                break
            dW_norm_old = dW_norm
        if converged:
            if rate is not None:
                memory["rate"] = rate
        else:
            memory["rate"] = None
        return converged, k + 1, Z, rate

    return solve_collocation_system


def _bdf_system(floor, memory):
    NEWTON_MAXITER = _bdf.NEWTON_MAXITER

    def solve_bdf_system(fun, t_new, y_predict, c, psi, LU, solve_lu, scale, tol):
        d = 0
        y = y_predict.copy()
        dy_norm_old = None
        converged = False
        rate = None
        for k in range(NEWTON_MAXITER):
            f = fun(t_new, y)
            if not np.all(np.isfinite(f)):
                break
            dy = solve_lu(LU, c * f - psi - d)
            dy_norm = norm(dy / scale)
            if dy_norm <= floor:                       # <-- the one change: rounding floor
                y += dy
                d += dy
                converged = True
                break
            if dy_norm_old is None:
                rate = None
                if memory["rate"] is not None:        # <-- change 2 (see module docstring)
                    theta = max(memory["rate"], EPS) ** 0.8
                    if theta < 1 and theta / (1 - theta) * dy_norm < tol:
                        y += dy
                        d += dy
                        converged = True
                        break
            else:
                rate = dy_norm / dy_norm_old
            if (rate is not None and (rate >= 1 or
                    rate ** (NEWTON_MAXITER - k) / (1 - rate) * dy_norm > tol)):
                break
            y += dy
            d += dy
            if (dy_norm == 0 or
                    rate is not None and rate / (1 - rate) * dy_norm < tol):
                converged = True
                break
            dy_norm_old = dy_norm
        if converged:
            if rate is not None:
                memory["rate"] = rate
        else:
            memory["rate"] = None
        return converged, k + 1, y, d

    return solve_bdf_system


class RadauFloor(Radau):
    """scipy's Radau (order 5) with the rounding-floor Newton test (module docstring).

    ``fun_batch`` (optional): (t[3], y[3, n]) -> f[3, n], the right-hand side at the three
    collocation points in one call, row i the value fun(t[i], y[i]) would return (the caller
    guarantees that; reference.model._rhs_batch does it bit for bit).  The Newton iteration
    then evaluates its stages through it (counted in nfev as three evaluations); everything
    else still calls ``fun``."""

    def __init__(self, *args, newton_rate=None, fun_batch=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.newton_memory = {"rate": newton_rate}
        batch = None
        if fun_batch is not None:
            def batch(t, y):
                self.nfev += y.shape[0]
                return fun_batch(t, y)
        self._collocation = _radau_collocation(EPS / self.rtol, self.newton_memory, batch)
        if not isinstance(self.J, np.ndarray):
            return                                      # (a sparse Jacobian keeps splu)
        self.lu, self.solve_lu = _lapack_lu(self)

    def _step_impl(self):
        saved = _radau.solve_collocation_system
        _radau.solve_collocation_system = self._collocation
        try:
            return super()._step_impl()
        finally:
            _radau.solve_collocation_system = saved


class BDFFloor(BDF):
    """scipy's BDF with the rounding-floor Newton test (module docstring)."""

    def __init__(self, *args, newton_rate=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.newton_memory = {"rate": newton_rate}
        self._system = _bdf_system(EPS / self.rtol, self.newton_memory)
        if not isinstance(self.J, np.ndarray):
            return                                      # (a sparse Jacobian keeps splu)
        self.lu, self.solve_lu = _lapack_lu(self)

    def _step_impl(self):
        saved = _bdf.solve_bdf_system
        _bdf.solve_bdf_system = self._system
        try:
            return super()._step_impl()
        finally:
            _bdf.solve_bdf_system = saved
