"""The seed paper's analytic state-space models (shared/seed-paper.txt s. 4.1-4.3, eqs. 56-70),
evaluated at an operating point -- as a check of the FMU's linearisation, not as the product
(docs/state_space.md).

* eq61(params, p_d, x_pos): the per-leg pneumatic model, eq. 61, with a, b, c, d at the point.
  With the rod decoupled (k_rod = c_rod = 0) it is exactly the (p_d, x_pos, x_pos_dot) block of
  the linearisation at rest (x_pos_dot = 0, u = 0); the paper's F_fr / M_p is the viscous
  coefficient b / M_p (the only part of the friction with a non-zero derivative while sliding).
* mechanical_block(params, pose, F_ext, M_ext): eq. 59 linearised correctly at a static
  equilibrium: M* dd_ddot = -(k_rod I + K) dd - c_rod dd_dot + k_rod dx_pos + c_rod dx_pos_dot
  + dQ_ext*, with the joint-space mass M* (eq. 45) and the stiffness K = d(G* - Q_ext*)/dd
  from geometry and gravity (G* = J_q^-T G, eq. 47), both from the independent Python reference
  (reference/, read-only) -- the printed eq. 59 has no stiffness at all (G(q) appears as an
  input) and the sign slip -M^-1 F_p (erratum E3).
* eq70(params, p_d, x_pos, pose): the paper's integrated model, eqs. 62-70, as printed or with
  its coupling made consistent (+M*^-1 M_p x4); see docs/state_space.md for why it differs from
  the linearisation.

``params`` is a dict of parameter values by modelDescription name (LinearModel.parameters or
reference.load_params()).
"""
import numpy as np

N_LEGS = 6


def _stroke(params):
    return params["d_max"] - params["d_min"]


def pneumatic_coefficients(params, p_d, x_pos):
    """a, b, c, d of eq. 61 (arrays over the legs) at differential pressure p_d, piston position
    x_pos (chamber pressures p_p,n = p_m +- p_d/2, volumes v_p = V_0p + A x_pos,
    v_n = V_0n + A (stroke - x_pos)):

        a = -gamma1 A_pn p_p / v_p,   b = gamma1 A_pn p_n / v_n,
        c = k_v gamma1 R_g T_s / v_p, d = -k_v gamma1 R_g T_s / v_n."""
    p_d = np.asarray(p_d, float)
    x_pos = np.asarray(x_pos, float)
    g1, A = params["gamma1"], params["A_pn"]
    pp, pn = params["p_m"] + 0.5 * p_d, params["p_m"] - 0.5 * p_d
    vp = params["V_0p"] + A * x_pos
    vn = params["V_0n"] + A * (_stroke(params) - x_pos)
    K = params["k_v"] * g1 * params["R_g"] * params["T_s"]
    return dict(a=-g1 * A * pp / vp, b=g1 * A * pn / vn, c=K / vp, d=-K / vn,
                p_p=pp, p_n=pn, v_p=vp, v_n=vn)


def eq61(params, p_d, x_pos):
    """Eq. 61 for one leg (scalars p_d, x_pos): (A3, B3, C3, coefficients) with state
    (p_d, x_pos, x_pos_dot), input V, output y_pos = x_pos; F_fr / M_p = b / M_p."""
    co = pneumatic_coefficients(params, p_d, x_pos)
    a, b, c, d = (float(co[k]) for k in "abcd")
    A_pn, Mp = params["A_pn"], params["M_p"]
    A3 = np.array([[0.0, 0.0, a - b],
                   [0.0, 0.0, 1.0],
                   [A_pn / Mp, 0.0, -params["b"] / Mp]])
    B3 = np.array([[c - d], [0.0], [0.0]])
    C3 = np.array([[0.0, 1.0, 0.0]])
    return A3, B3, C3, {k: float(v) for k, v in co.items()}


def _reference():
    try:
        import reference
    except ImportError as e:  # the package sits next to stewartpneumatic in the repository
        raise ImportError("paper_models.mechanical_block/eq70 use the Python reference (reference/) "
                          "of the repository; run from the repository root") from e
    return reference


def joint_space_at(params, pose, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), h=1e-5):
    """M* (eq. 45), G* (eq. 47), Q_ext*, J_q and the stiffness K = d(G* - Q_ext*)/dd at rest
    at pose (central differences in the leg lengths with step h [m] through the reference's
    forward kinematics, which is converged to rounding), and dQ_ext*/d(F_ext, M_ext)."""
    ref = _reference()
    q0 = np.asarray(pose, float)
    zero = np.zeros(N_LEGS)
    js = ref.joint_space(params, q0, zero, F_ext, M_ext)
    d0, _, _ = ref.ik(params, q0)

    def net(d):
        q = ref.fk(params, d, q0)
        j = ref.joint_space(params, q, zero, F_ext, M_ext)
        return j["G_star"] - j["Q_ext_star"]

    K = np.empty((N_LEGS, N_LEGS))
    for k in range(N_LEGS):
        e = np.zeros(N_LEGS)
        e[k] = h
        K[:, k] = (net(d0 + e) - net(d0 - e)) / (2 * h)
    W = np.empty((N_LEGS, 6))                 # Q_ext* is linear in the wrench
    for k in range(6):
        w = np.zeros(6)
        w[k] = 1.0
        W[:, k] = ref.joint_space(params, q0, zero, w[:3], w[3:])["Q_ext_star"]
    return dict(M_star=js["M_star"], G_star=js["G_star"], Q_ext_star=js["Q_ext_star"], J_q=js["J_q"],
                K=K, dQ_dwrench=W, d=d0)


def mechanical_block(params, pose, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0)):
    """The linearised eq. 59 (platform in joint space, coupled to the pistons by the rod) at a
    static equilibrium: returns dict with
        rows: 6 x 30 matrix d(d_ddot)/d(state) in the FMU's state order (docs/model.md s. 9),
        B_wrench: 6 x 6 d(d_ddot)/d(F_ext, M_ext),
        and M_star, K, J_q.
    d_ddot = M*^-1 (k_rod (dx_pos - dd) + c_rod (dx_pos_dot - dd_dot) - K dd + dQ_ext*)."""
    js = joint_space_at(params, pose, F_ext, M_ext)
    Mi = np.linalg.inv(js["M_star"])
    k, c = params["k_rod"], params["c_rod"]
    rows = np.zeros((N_LEGS, N_LEGS, 5))        # rows[i, j, field]
    rows[:, :, 1] = Mi * k                       # x_pos
    rows[:, :, 2] = Mi * c                       # x_pos_dot
    rows[:, :, 3] = -Mi @ (k * np.eye(N_LEGS) + js["K"])   # d
    rows[:, :, 4] = -Mi * c                      # d_dot (C* d_dot is quadratic: no term at rest)
    return dict(rows=rows.reshape(N_LEGS, 5 * N_LEGS), B_wrench=Mi @ js["dQ_dwrench"], **js)


def eq70(params, p_d, x_pos, pose, as_printed=False):
    """The paper's integrated model (eqs. 62-70) at the operating point, legs stacked:
    state [x1 = p_d (6), x2 = x_pos (6), x3 = x_pos_dot (6), x4 = x_pos_ddot (6), x5 = d (6),
    x6 = d_dot (6)], input V (6 valve voltages), output y = x5 (eq. 70).

    Row blocks as eqs. 65 and 70: x4_dot from eq. 64; x6_dot = -M*^-1 (C + F_fr) x6 + coupling
    x4, with C = C*(d_dot = 0) = 0 at rest and F_fr = b (viscous, joint space, as the paper
    puts friction on d_dot); G(q) of eq. 68 is dropped as eq. 70 does.  Coupling block (x6, x4):
    as_printed=True: -M*^-1 (eq. 70 as printed; dimensionally inconsistent: 1/kg times m/s^2),
    False: +M*^-1 M_p (eq. 68 with F_p = M_p x4 of eq. 66, the model the paper means).
    Returns (A, B, C, state_names)."""
    co = pneumatic_coefficients(params, p_d, x_pos)
    amb, cmd = co["a"] - co["b"], co["c"] - co["d"]
    A_pn, Mp, bf = params["A_pn"], params["M_p"], params["b"]
    js = joint_space_at(params, pose)
    Mi = np.linalg.inv(js["M_star"])
    I6, Z = np.eye(N_LEGS), np.zeros((N_LEGS, N_LEGS))
    D = np.diag
    A = np.block([
        [Z, Z, D(amb), Z, Z, Z],
        [Z, Z, I6, Z, Z, Z],
        [A_pn / Mp * I6, Z, -bf / Mp * I6, Z, Z, Z],
        [-bf * A_pn / Mp ** 2 * I6, Z, D(A_pn / Mp * amb) + (bf / Mp) ** 2 * I6, Z, Z, Z],
        [Z, Z, Z, Z, Z, I6],
        [Z, Z, Z, (-Mi if as_printed else Mp * Mi), Z, -Mi * bf],
    ])
    B = np.vstack([D(cmd), Z, Z, D(A_pn / Mp * cmd), Z, Z])
    C = np.hstack([Z, Z, Z, Z, I6, Z])
    names = [f"x{k}[{i}]" for k in range(1, 7) for i in range(1, N_LEGS + 1)]
    return A, B, C, names
