"""Per-leg physics, vectorised over the six legs: rod force, piston friction, end stops and
pneumatics (docs/model.md sections 6-8)."""
import numpy as np

from . import valve


def stroke(params):
    return params["d_max"] - params["d_min"]


def rod_force(params, x_pos, x_pos_dot, d, d_dot):
    """F_i = k_rod (d_min + x_pos - d) + c_rod (x_pos_dot - d_dot); > 0 pushes the platform away
    from the base (docs/model.md s. 6; replaces the coupling F_p = M_p x_ddot of eqs. 66-70)."""
    return (params["k_rod"] * (params["d_min"] + x_pos - d)
            + params["c_rod"] * (x_pos_dot - d_dot))


def friction(params, v):
    """Smooth friction (regularised eqs. 48-52):
    F_fr(v) = b v + (F_c0 + (F_s0 - F_c0) exp(-(v/v_s)^2)) tanh(v/v_eps)."""
    v = np.asarray(v, dtype=float)
    Fc, Fs = params["F_c0"], params["F_s0"]
    return (params["b"] * v                                          # eq. 49 (viscous)
            + (Fc + (Fs - Fc) * np.exp(-(v / params["v_s"]) ** 2))   # eqs. 50-51 (Coulomb, Stribeck)
            * np.tanh(v / params["v_eps"]))                          # sgn of eq. 52 regularised


def end_stop(params, x_pos, x_pos_dot):
    """Compressive penalty contact at x_pos = 0 and x_pos = stroke (docs/model.md s. 6)."""
    x_pos = np.asarray(x_pos, dtype=float)
    x_pos_dot = np.asarray(x_pos_dot, dtype=float)
    k, c, L = params["k_stop"], params["c_stop"], stroke(params)
    lo = np.maximum(0.0, k * (-x_pos) - c * x_pos_dot)
    hi = np.maximum(0.0, k * (x_pos - L) + c * x_pos_dot)
    return np.where(x_pos < 0.0, lo, np.where(x_pos > L, -hi, 0.0))


def chamber_pressures(params, p_d):
    """p_p = p_m + p_d/2, p_n = p_m - p_d/2 (eq. 60 with the mean pressure p_m held fixed)."""
    return params["p_m"] + 0.5 * p_d, params["p_m"] - 0.5 * p_d


def chamber_volumes(params, x_pos):
    A = params["A_pn"]
    return params["V_0p"] + A * x_pos, params["V_0n"] + A * (stroke(params) - x_pos)


def valve_command(params, u):
    um = params["u_max"]
    return np.clip(np.asarray(u, dtype=float), -um, um)


def pressure_rate(params, p_d, x_pos, x_pos_dot, u):
    """p_d_dot = eq. 53 - eq. 54 with the valve's mass flows (docs/model.md s. 8):
    gamma1 R_g T_s (mdot_p/v_p - mdot_n/v_n) - gamma1 A (p_p/v_p + p_n/v_n) x_pos_dot.

    valveModel 1 (mdot_p = -mdot_n = k_v V) is evaluated as eq. 61 writes it,
    -gamma1 A (p_p/v_p + p_n/v_n) x_pos_dot + gamma1 R_g T_s k_v V (1/v_p + 1/v_n), the
    pre-valve expression, so that it reproduces the earlier results bit for bit."""
    g1, A = params["gamma1"], params["A_pn"]
    pp, pn = chamber_pressures(params, p_d)
    vp, vn = chamber_volumes(params, x_pos)
    V = valve_command(params, u)
    if valve.valve_model(params) == valve.PAPER:
        return (-g1 * A * (pp / vp + pn / vn) * x_pos_dot
                + g1 * params["R_g"] * params["T_s"] * params["k_v"] * V * (1.0 / vp + 1.0 / vn))
    if not np.count_nonzero(V):         # valves closed: both flows are zero (a = 0), so is the
        return 0.0 - g1 * A * (pp / vp + pn / vn) * x_pos_dot    # flow term: the same number
    mdot_p, mdot_n, _ = valve.flows(params, pp, pn, V)
    return (g1 * params["R_g"] * params["T_s"] * (mdot_p / vp - mdot_n / vn)
            - g1 * A * (pp / vp + pn / vn) * x_pos_dot)


def mass_flows(params, p_d, u):
    """(mdot_p, mdot_n, mdot_s) per leg [kg/s]: into chamber p, into chamber n, drawn from the
    supply (s. 8.2; valveModel 1: k_v V, -k_v V, k_v |V|)."""
    pp, pn = chamber_pressures(params, p_d)
    return valve.flows(params, pp, pn, valve_command(params, u))


def piston_acceleration(params, p_d, x_pos, x_pos_dot, F):
    """M_p x_pos_ddot = A_pn p_d - F_fr(x_pos_dot) - F + F_stop (eq. 55 corrected: no x_ddot
    factor on the friction term, rod load F added)."""
    return (params["A_pn"] * p_d - friction(params, x_pos_dot) - F
            + end_stop(params, x_pos, x_pos_dot)) / params["M_p"]


# ----------------------------------------------------------------- partial derivatives (for the
# integrator's Newton matrix only; accuracy of the solution does not depend on them)
def friction_slope(params, v):
    """dF_fr/dv."""
    v = np.asarray(v, dtype=float)
    Fc, Fs, vs, ve = params["F_c0"], params["F_s0"], params["v_s"], params["v_eps"]
    e = np.exp(-(v / vs) ** 2)
    th = np.tanh(v / ve)
    return params["b"] + (Fs - Fc) * e * (-2.0 * v / vs ** 2) * th + (Fc + (Fs - Fc) * e) * (1.0 - th ** 2) / ve


def end_stop_slopes(params, x_pos, x_pos_dot):
    """(dF_stop/dx_pos, dF_stop/dx_pos_dot)."""
    x_pos = np.asarray(x_pos, dtype=float)
    x_pos_dot = np.asarray(x_pos_dot, dtype=float)
    k, c, L = params["k_stop"], params["c_stop"], stroke(params)
    active = ((x_pos < 0.0) & (k * (-x_pos) - c * x_pos_dot > 0.0)) | \
             ((x_pos > L) & (k * (x_pos - L) + c * x_pos_dot > 0.0))
    return np.where(active, -k, 0.0), np.where(active, -c, 0.0)


def pressure_rate_slopes(params, p_d, x_pos, x_pos_dot, u):
    """(d p_d_dot/d p_d, d p_d_dot/d x_pos, d p_d_dot/d x_pos_dot)."""
    g1, A = params["gamma1"], params["A_pn"]
    pp, pn = chamber_pressures(params, p_d)
    vp, vn = chamber_volumes(params, x_pos)
    V = valve_command(params, u)
    c = g1 * params["R_g"] * params["T_s"]
    d_pd = -g1 * A * (0.5 / vp - 0.5 / vn) * x_pos_dot
    d_x = -g1 * A * (-pp * A / vp ** 2 + pn * A / vn ** 2) * x_pos_dot
    d_xd = -g1 * A * (pp / vp + pn / vn)
    if valve.valve_model(params) == valve.PAPER:
        d_x = d_x + c * params["k_v"] * V * (-A / vp ** 2 + A / vn ** 2)
    elif np.count_nonzero(V):           # (valves closed: the flows and their slopes are 0)
        mdot_p, mdot_n, _ = valve.flows(params, pp, pn, V)
        dmp, dmn = valve.flow_slopes(params, pp, pn, V)       # d mdot_p/d p_p, d mdot_n/d p_n
        d_pd = d_pd + c * (0.5 * dmp / vp + 0.5 * dmn / vn)   # d p_p/d p_d = 1/2, d p_n/d p_d = -1/2
        d_x = d_x + c * (-A * mdot_p / vp ** 2 - A * mdot_n / vn ** 2)
    return d_pd, d_x, d_xd


# ----------------------------------------------------------------- hybrid model (docs/model.md s. 6-7)
def end_stop_switched(params, x_pos, x_pos_dot, lower, upper):
    """End-stop force with the contact flags of s. 7.2: each penalty acts only while its flag is
    set (the force switches at contact events, not inside a solver step)."""
    x_pos = np.asarray(x_pos, dtype=float)
    x_pos_dot = np.asarray(x_pos_dot, dtype=float)
    k, c, L = params["k_stop"], params["c_stop"], stroke(params)
    lo = np.where(lower, np.maximum(0.0, k * (-x_pos) - c * x_pos_dot), 0.0)
    hi = np.where(upper, -np.maximum(0.0, k * (x_pos - L) + c * x_pos_dot), 0.0)
    return lo + hi


def end_stop_switched_slopes(params, x_pos, x_pos_dot, lower, upper):
    """(dF_stop/dx_pos, dF_stop/dx_pos_dot) of end_stop_switched."""
    x_pos = np.asarray(x_pos, dtype=float)
    x_pos_dot = np.asarray(x_pos_dot, dtype=float)
    k, c, L = params["k_stop"], params["c_stop"], stroke(params)
    active = ((lower & (k * (-x_pos) - c * x_pos_dot > 0.0))
              | (upper & (k * (x_pos - L) + c * x_pos_dot > 0.0)))
    return np.where(active, -k, 0.0), np.where(active, -c, 0.0)


def applied_force(params, p_d, x_pos, d, d_dot, lower, upper):
    """F_app = A_pn p_d - F|_(x_pos_dot = 0) + F_stop|_(x_pos_dot = 0)  (s. 7.1): everything on
    the piston but friction, at zero piston velocity."""
    zero = np.zeros_like(np.asarray(x_pos, dtype=float))
    return (params["A_pn"] * p_d - rod_force(params, x_pos, zero, d, d_dot)
            + end_stop_switched(params, x_pos, zero, lower, upper))


def friction_slip(params, v, direction):
    """F_fr = b v + F_c0 dir in slip+ (dir = +1) / slip- (dir = -1) (eqs. 49-50, sign held by the mode)."""
    return params["b"] * v + params["F_c0"] * direction
