"""The default sonic conductance of the physical valve (docs/model.md 8.3): C_v for which the valve's
small-signal gain at the home pose equals the paper's k_v, and the input gains it compares.

Above valve.py, legs.py and model.py in the reference's layering (it needs the chambers of legs.py
and the initial equilibrium of model.py; neither of those imports it).  Written from docs/model.md
alone.  Vectorised over the legs; SI units.
"""
import numpy as np

from . import legs
from .model import initial_state
from .valve import Phi, conductance_K


def cv_for_kv_per_leg(params, x0):
    """C_v per leg (s. 8.3) for which the mean of the right and left input gains of p_d_dot at
    the rest state x0 equals the paper valve's gamma1 R_g T_s k_v (1/v_p0 + 1/v_n0):

        K   = 2 u_max k_v (1/v_p0 + 1/v_n0) / [ (Phi(p_s, p_p0) + Phi(p_p0, p_atm)) / v_p0
                                                + (Phi(p_n0, p_atm) + Phi(p_s, p_n0)) / v_n0 ]
        C_v = K / (rho_0 sqrt(T_0 / T_s))"""
    X = np.asarray(x0, dtype=float).reshape(-1, 5)
    pp, pn = legs.chamber_pressures(params, X[:, 0])
    vp, vn = legs.chamber_volumes(params, X[:, 1])
    p_s, p_atm = params["p_s"], params["p_atm"]
    den = ((Phi(params, p_s, pp) + Phi(params, pp, p_atm)) / vp
           + (Phi(params, pn, p_atm) + Phi(params, p_s, pn)) / vn)
    K = 2.0 * params["u_max"] * params["k_v"] * (1.0 / vp + 1.0 / vn) / den
    return K / (params["rho_0"] * np.sqrt(params["T_0"] / params["T_s"]))


def valve_cv_for_kv(params, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0)):
    """The sonic conductance C_v [m3/(s.Pa)] that gives the physical valve the paper's k_v
    small-signal gain at the home pose (s. 8.3: the initial equilibrium of s. 10 under gravity
    and the given external wrench).  The legs alike (the default geometry and a centred c.g.):
    their common value; legs that differ need different C_v, and the one parameter C_v gets the
    mean of the six per-leg values (docs/model.md 8.3)."""
    return float(np.mean(cv_for_kv_per_leg(params, initial_state(params, F_ext, M_ext))))


def input_gains(params, x0):
    """(right, left, paper) input gains d p_d_dot / d V per leg at the rest state x0 (s. 8.3):
    V -> 0+ and V -> 0- of the physical valve, and the paper valve's."""
    X = np.asarray(x0, dtype=float).reshape(-1, 5)
    pp, pn = legs.chamber_pressures(params, X[:, 0])
    vp, vn = legs.chamber_volumes(params, X[:, 1])
    p_s, p_atm = params["p_s"], params["p_atm"]
    c = params["gamma1"] * params["R_g"] * params["T_s"]
    K = conductance_K(params)
    um = params["u_max"]
    right = c * K / um * (Phi(params, p_s, pp) / vp + Phi(params, pn, p_atm) / vn)
    left = c * K / um * (Phi(params, pp, p_atm) / vp + Phi(params, p_s, pn) / vn)
    paper = c * params["k_v"] * (1.0 / vp + 1.0 / vn)
    return right, left, paper
