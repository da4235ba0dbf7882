"""The valve (docs/model.md section 8): valveModel 1 = the paper's ideal flow source (eqs. 53-54
as printed), 2 = a 5/3 proportional valve with ISO 6358 orifices (8.1-8.2); the default sonic
parameter checks (8, 8.4). The default sonic conductance matching the paper's k_v at the home pose
(8.3) needs the legs and the initial state: valve_sizing.py, above this module.

Written from docs/model.md alone.  Vectorised over the legs; SI units.
"""
import warnings

import numpy as np

PAPER, PHYSICAL = 1, 2


def valve_model(params):
    vm = int(params.get("valveModel", PHYSICAL))
    if vm not in (PAPER, PHYSICAL):
        raise ValueError(f"valveModel must be 1 (paper) or 2 (physical), got {vm}")
    return vm


def check_params(params, warn_mean=True):
    """The checks of s. 8 at fmi2ExitInitializationMode (ValueError naming the parameter), and
    the 1 % warning of s. 8.4 when p_m is not the mean of p_s and p_atm (``warn_mean=False``:
    not given, as in the two-chamber model, s. 8.5, where p_m is only the initial mean).

    p_atm > 0 is checked for both valve models (z_dom, s. 7.3, divides by it); the others only
    for valveModel = 2, the only one that uses them."""
    vm = valve_model(params)
    p_atm = params["p_atm"]
    if not p_atm > 0.0:
        raise ValueError(f"p_atm = {p_atm!r} Pa must be > 0")
    if vm == PAPER:
        return
    p_s, p_m = params["p_s"], params["p_m"]
    if not p_s > p_atm:
        raise ValueError(f"p_s = {p_s!r} Pa must be > p_atm = {p_atm!r} Pa")
    if not params["C_v"] >= 0.0:
        raise ValueError(f"C_v = {params['C_v']!r} m3/(s.Pa) must be >= 0")
    b, rl = params["b_cr"], params["r_lam"]
    if not 0.0 <= b < 1.0:
        raise ValueError(f"b_cr = {b!r} must lie in [0, 1)")
    if not b < rl < 1.0:
        raise ValueError(f"r_lam = {rl!r} must lie in (b_cr, 1) = ({b!r}, 1)")
    for name in ("rho_0", "T_0"):
        if not params[name] > 0.0:
            raise ValueError(f"{name} = {params[name]!r} must be > 0")
    if not p_atm < p_m < p_s:
        raise ValueError(f"p_m = {p_m!r} Pa must lie in (p_atm, p_s) = ({p_atm!r}, {p_s!r}) Pa")
    mean = 0.5 * (p_s + p_atm)
    if warn_mean and abs(p_m - mean) > 0.01 * mean:
        warnings.warn(f"p_m = {p_m:.6g} Pa differs from (p_s + p_atm)/2 = {mean:.6g} Pa by more "
                      "than 1 %: a saturated valve drives a chamber beyond p_s or below p_atm "
                      "(docs/model.md 8.4)", RuntimeWarning, stacklevel=2)


# ----------------------------------------------------------------- 8.1 ISO 6358 orifice
def conductance_K(params):
    """K = C_v rho_0 sqrt(T_0 / T_s) [kg/(s.Pa)] (s. 8.1)."""
    return params["C_v"] * params["rho_0"] * np.sqrt(params["T_0"] / params["T_s"])


def _psi_lam(params):
    b, rl = params["b_cr"], params["r_lam"]
    return np.sqrt(1.0 - ((rl - b) / (1.0 - b)) ** 2)


def psi(params, r):
    """Flow function psi(r) of s. 8.1: 1 (choked, r <= b_cr), the subsonic ellipse, and the
    laminar line psi_lam (1 - r)/(1 - r_lam) for r >= r_lam."""
    r = np.asarray(r, dtype=float)
    b, rl = params["b_cr"], params["r_lam"]
    ell = np.sqrt(np.maximum(0.0, 1.0 - ((r - b) / (1.0 - b)) ** 2))
    lam = _psi_lam(params) * (1.0 - r) / (1.0 - rl)
    return np.where(r <= b, 1.0, np.where(r < rl, ell, lam))


def Phi(params, p_up, p_dn):
    """Phi(p_up, p_dn) = p_up psi(p_dn / p_up) for p_up >= p_dn > 0 (s. 8.1).  In the laminar
    region it is evaluated as psi_lam / (1 - r_lam) (p_up - p_dn) (the same number, without the
    cancellation of 1 - r)."""
    p_up = np.asarray(p_up, dtype=float)
    p_dn = np.asarray(p_dn, dtype=float)
    r = p_dn / p_up
    rl = params["r_lam"]
    lam = _psi_lam(params) / (1.0 - rl) * (p_up - p_dn)
    return np.where(r >= rl, lam, p_up * psi(params, np.minimum(r, rl)))


def orifice_flow(params, p1, p2):
    """Mass flow q(p1, p2) [kg/s] from port 1 to port 2 of an orifice of sonic conductance C_v
    (s. 8.1): K Phi(p1, p2) if p1 >= p2, else -K Phi(p2, p1) (reverse flow)."""
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    fwd = p1 >= p2
    up, dn = np.where(fwd, p1, p2), np.where(fwd, p2, p1)
    return conductance_K(params) * np.where(fwd, 1.0, -1.0) * Phi(params, up, dn)


def _dpsi(params, r):
    b, rl = params["b_cr"], params["r_lam"]
    with np.errstate(divide="ignore", invalid="ignore"):
        ell = -(r - b) / (1.0 - b) ** 2 / psi(params, r)
    return np.where(r <= b, 0.0, np.where(r < rl, ell, -_psi_lam(params) / (1.0 - rl)))


def orifice_flow_slopes(params, p1, p2):
    """(dq/dp1, dq/dp2) of orifice_flow (one-sided at the kinks; for the Newton matrix and the
    tests).  With Phi = p_up psi(r): dPhi/dp_up = psi - r psi', dPhi/dp_dn = psi'."""
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    fwd = p1 >= p2
    up, dn = np.where(fwd, p1, p2), np.where(fwd, p2, p1)
    r = dn / up
    dp = _dpsi(params, r)
    d_up = psi(params, r) - r * dp
    d_dn = dp
    K = conductance_K(params)
    return K * np.where(fwd, d_up, -d_dn), K * np.where(fwd, d_dn, -d_up)


# ----------------------------------------------------------------- 8.2 the 5/3 valve
def flows(params, p_p, p_n, V):
    """(mdot_p, mdot_n, mdot_s): mass flows into chambers p and n and the flow drawn from the
    supply, per leg, for the saturated command V (s. 8, 8.2).

    valveModel 1: mdot_p = k_v V, mdot_n = -k_v V, mdot_s = k_v |V|.
    valveModel 2: opening a = |V| / u_max; V >= 0: p from the supply, n to the exhaust,
    V < 0 the other way round; mdot_s is the supply path's flow (a q(p_s, p_p) or a q(p_s, p_n))."""
    V = np.asarray(V, dtype=float)
    if valve_model(params) == PAPER:
        kv = params["k_v"]
        return kv * V, -kv * V, kv * np.abs(V)
    a = np.abs(V) / params["u_max"]
    p_s, p_atm = params["p_s"], params["p_atm"]
    pos = V >= 0.0
    sup = a * orifice_flow(params, p_s, np.where(pos, p_p, p_n))        # supply -> charged chamber
    exh = a * orifice_flow(params, np.where(pos, p_n, p_p), p_atm)       # exhausted chamber -> atm
    mdot_p = np.where(pos, sup, -exh)
    mdot_n = np.where(pos, -exh, sup)
    return mdot_p, mdot_n, sup


def flow_slopes(params, p_p, p_n, V):
    """(d mdot_p / d p_p, d mdot_n / d p_n) of valveModel 2 (the flows of one chamber do not
    depend on the other chamber's pressure); zeros for valveModel 1."""
    V = np.asarray(V, dtype=float)
    if valve_model(params) == PAPER:
        z = np.zeros(np.broadcast(p_p, V).shape)
        return z, z
    a = np.abs(V) / params["u_max"]
    p_s, p_atm = params["p_s"], params["p_atm"]
    pos = V >= 0.0
    _, dsup_p = orifice_flow_slopes(params, p_s, p_p)      # charging p: d q(p_s, p_p)/d p_p
    dexh_p, _ = orifice_flow_slopes(params, p_p, p_atm)    # exhausting p: d q(p_p, p_atm)/d p_p
    _, dsup_n = orifice_flow_slopes(params, p_s, p_n)
    dexh_n, _ = orifice_flow_slopes(params, p_n, p_atm)
    return a * np.where(pos, dsup_p, -dexh_p), a * np.where(pos, -dexh_n, dsup_n)
