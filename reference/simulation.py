"""Time integration of the reference model with scipy.integrate.solve_ivp."""
import numpy as np
from scipy.integrate import solve_ivp

from .model import _rhs, initial_state, ode_jacobian, outputs
from .params import N_STATES, output_names, state_nominals

POSE_KEYS = ("pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma")


def simulate(params, t_grid, inputs, rtol=1e-9, atol=None, method="Radau", x0=None, jac="approx"):
    """Simulate on ``t_grid``; ``inputs`` has shape (len(t_grid), 12): u1..u6, F_ext1..3, M_ext1..3.
    Row k is held constant on [t_k, t_{k+1}) (as fmpy's Model Exchange simulate holds inputs);
    each interval is a separate solve_ivp call that ends exactly on t_{k+1}.

    atol defaults to rtol * nominal of each state (modelDescription: p_d 1e5 Pa, x_pos 0.1 m,
    x_pos_dot 0.1 m/s, d 0.7 m, d_dot 0.1 m/s).  x0 defaults to initial_state with the first
    row's F_ext/M_ext.  ``jac``: 'approx' (default) gives the implicit method the approximate
    analytic Jacobian of model.ode_jacobian, 'fd' lets solve_ivp difference the derivatives
    (slower; same solution to within the tolerances).  Returns {'t': t_grid, 'x': (N, 30), <every output name>: (N,)}."""
    t_grid = np.asarray(t_grid, dtype=float)
    n = len(t_grid)
    if inputs is None:
        inputs = np.zeros((n, 12))
    inputs = np.asarray(inputs, dtype=float)
    if inputs.ndim == 1:
        inputs = np.broadcast_to(inputs, (n, 12))
    if inputs.shape != (n, 12):
        raise ValueError(f"inputs must have shape ({n}, 12), got {inputs.shape}")
    if np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid must be strictly increasing")
    if atol is None:
        atol = rtol * np.asarray(state_nominals())
    if x0 is None:
        x0 = initial_state(params, inputs[0, 6:9], inputs[0, 9:12])
    x = np.array(x0, dtype=float)
    if x.shape != (N_STATES,):
        raise ValueError(f"x0 must have shape ({N_STATES},)")

    names = output_names()
    X = np.empty((n, N_STATES))
    Y = {name: np.empty(n) for name in names}
    # warm start of forward kinematics: the last few (d, pose, J_q); for new leg lengths d the
    # guess is the first-order extrapolation pose + J_q^-1 (d - d_k) from the nearest cached d_k
    # (Radau revisits each stage point once per Newton iteration).  fk() accepts a guess only if
    # its leg-length residual is <= 1e-12 m; otherwise scipy.optimize.root solves from it.
    nc = 8
    cache_d = np.full((nc, 6), np.inf)
    cache_q = [None] * nc
    cache_J = [None] * nc
    slot = [0]

    def guess(xx):
        d = xx[3::5]
        k = int(np.argmin(np.abs(cache_d - d).max(axis=1)))
        qk, Jk = cache_q[k], cache_J[k]
        if qk is None:
            return None
        if Jk is None:
            return qk
        g = qk + np.linalg.solve(Jk, d - cache_d[k])
        return g if np.isfinite(g).all() else qk

    def remember(xx, q, Jq):
        k = slot[0]
        cache_d[k] = xx[3::5]
        cache_q[k], cache_J[k] = q, Jq
        slot[0] = (k + 1) % nc

    def record(k, xk):
        X[k] = xk
        out = outputs(params, xk, pose_guess=guess(xk))
        q = np.array([out[kk] for kk in POSE_KEYS])
        remember(xk, q, None)
        for name in names:
            Y[name][k] = out[name]

    record(0, x)
    for k in range(n - 1):
        u = inputs[k, :6].copy()
        Fe = inputs[k, 6:9].copy()
        Me = inputs[k, 9:12].copy()

        def f(t, xx):
            dx, q, Jq = _rhs(params, xx, u, Fe, Me, guess(xx))
            remember(xx, q, Jq)
            return dx

        def fjac(t, xx):
            Jac, q, Jq = ode_jacobian(params, xx, u, Fe, Me, pose_guess=guess(xx))
            remember(xx, q, Jq)
            return Jac

        kw = {}
        if jac == "approx" and method in ("Radau", "BDF", "LSODA"):
            kw["jac"] = fjac
        elif jac not in ("approx", "fd"):
            raise ValueError("jac must be 'approx' or 'fd'")
        sol = solve_ivp(f, (t_grid[k], t_grid[k + 1]), x, method=method, rtol=rtol, atol=atol,
                        t_eval=None, dense_output=False, **kw)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed on [{t_grid[k]}, {t_grid[k + 1]}]: {sol.message}")
        x = sol.y[:, -1].copy()
        record(k + 1, x)

    res = {"t": t_grid.copy(), "x": X}
    res.update(Y)
    return res
