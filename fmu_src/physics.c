/* Physics of the electro-pneumatic Stewart platform (docs/model.md). No FMI types here. */
#include "physics.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "chamber.h"
#include "linalg.h"

#define PI 3.14159265358979323846

static void set_msg(SP_Msg *msg, const char *fmt, ...) SP_PRINTF(2, 3);

static void set_msg(SP_Msg *msg, const char *fmt, ...) {
    if (!msg) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg->text, sizeof msg->text, fmt, ap);
    va_end(ap);
}

const char *const SP_STATE_NAMES[SP_NPL] = {SP_PNEU_NAMES, "x_pos", "x_pos_dot", "d", "d_dot"};

/* Index of the first non-finite of v[0..n-1], or -1. The common all-finite case is one
 * branch-free pass: v - v is +0 for a finite v and NaN otherwise, summed in four independent
 * lanes (the compiler vectorises them); an evaluation checks about 120 values, which one isfinite
 * branch per value made 6 % of it. */
static int first_nonfinite(const double *v, int n) {
    double a[4] = {0.0, 0.0, 0.0, 0.0};
    int k = 0;
    for (; k + 4 <= n; k += 4)
        for (int j = 0; j < 4; j++) a[j] += v[k + j] - v[k + j];
    for (; k < n; k++) a[0] += v[k] - v[k];
    if ((a[0] + a[1]) + (a[2] + a[3]) == 0.0) return -1;
    for (k = 0; k < n; k++)
        if (!isfinite(v[k])) return k;
    return -1;
}

/* ---- parameters ------------------------------------------------------------------------- */

SP_Status sp_check_params(const SP_Params *P, SP_Msg *msg) {
    /* Every field must be finite. */
    int bad = first_nonfinite((const double *)P, (int)(sizeof(SP_Params) / sizeof(double)));
    if (bad >= 0) {
        set_msg(msg, "a parameter is not finite (field %u of the parameter set)", (unsigned)bad);
        return SP_BAD_PARAM;
    }
#define REQUIRE(cond, name, why)                                                                 \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            set_msg(msg, "invalid parameter %s: %s", name, why);                                 \
            return SP_BAD_PARAM;                                                                 \
        }                                                                                        \
    } while (0)
    REQUIRE(P->r_A > 0, "r_A", "the base radius must be > 0");
    REQUIRE(P->r_B > 0, "r_B", "the platform radius must be > 0");
    REQUIRE(P->theta_A > 0 && P->theta_A < 2 * PI / 3, "theta_A",
            "the joint-pair separation must lie in (0, 2*pi/3) rad");
    REQUIRE(P->theta_B > 0 && P->theta_B < 2 * PI / 3, "theta_B",
            "the joint-pair separation must lie in (0, 2*pi/3) rad");
    REQUIRE(P->m > 0, "m", "the platform mass must be > 0");
    REQUIRE(P->I_xx > 0, "I_xx", "moments of inertia must be > 0");
    REQUIRE(P->I_yy > 0, "I_yy", "moments of inertia must be > 0");
    REQUIRE(P->I_zz > 0, "I_zz", "moments of inertia must be > 0");
    REQUIRE(P->I_xx + P->I_yy >= P->I_zz && P->I_yy + P->I_zz >= P->I_xx &&
                P->I_zz + P->I_xx >= P->I_yy,
            "I_xx", "principal moments of inertia must satisfy the triangle inequality");
    REQUIRE(P->g >= 0, "g", "the gravitational acceleration must be >= 0");
    REQUIRE(P->A_pn > 0, "A_pn", "the piston area must be > 0");
    REQUIRE(P->M_p > 0, "M_p", "the piston mass must be > 0");
    REQUIRE(P->d_min > 0, "d_min", "the minimum leg length must be > 0");
    REQUIRE(P->d_max > P->d_min, "d_max", "d_max must be greater than d_min");
    REQUIRE(P->V_0p > 0, "V_0p", "the dead volume must be > 0");
    REQUIRE(P->V_0n > 0, "V_0n", "the dead volume must be > 0");
    REQUIRE(P->p_m > 0, "p_m", "the mean chamber pressure must be > 0");
    REQUIRE(P->gamma1 >= 1, "gamma1", "the ratio of specific heats must be >= 1");
    REQUIRE(P->R_g > 0, "R_g", "the gas constant must be > 0");
    REQUIRE(P->T_s > 0, "T_s", "the temperature must be > 0 K");
    REQUIRE(P->k_v >= 0, "k_v", "the valve gain must be >= 0");
    REQUIRE(P->u_max > 0, "u_max", "the valve saturation must be > 0");
    REQUIRE(P->p_atm > 0, "p_atm", "the ambient (exhaust) pressure must be > 0 (absolute)");
    REQUIRE(P->p_s > P->p_atm, "p_s", "the supply pressure must be greater than p_atm");
    REQUIRE(P->p_m > P->p_atm && P->p_m < P->p_s, "p_m",
            "the mean chamber pressure must lie between p_atm and p_s (docs/model.md 8.4)");
    REQUIRE(P->C_v >= 0, "C_v", "the sonic conductance must be >= 0");
    REQUIRE(P->b_cr >= 0 && P->b_cr < 1, "b_cr", "the critical pressure ratio must lie in [0, 1)");
    REQUIRE(P->r_lam > P->b_cr && P->r_lam < 1, "r_lam",
            "the start of the laminar region must lie in (b_cr, 1)");
    REQUIRE(P->rho_0 > 0, "rho_0", "the reference density must be > 0");
    REQUIRE(P->T_0 > 0, "T_0", "the reference temperature must be > 0 K");
    REQUIRE(P->b >= 0, "b", "the viscous friction coefficient must be >= 0");
    REQUIRE(P->F_c0 >= 0, "F_c0", "the Coulomb friction force must be >= 0");
    REQUIRE(P->F_s0 >= P->F_c0, "F_s0", "the static friction force must be >= F_c0");
    REQUIRE(P->v_s > 0, "v_s", "the Stribeck velocity must be > 0");
    REQUIRE(P->v_eps > 0, "v_eps", "the friction regularisation velocity must be > 0");
    REQUIRE(P->k_rod >= 0, "k_rod", "the rod stiffness must be >= 0 (0: pistons decoupled from the platform)");
    REQUIRE(P->c_rod >= 0, "c_rod", "the rod damping must be >= 0");
    REQUIRE(P->k_stop > 0, "k_stop", "the end-stop stiffness must be > 0");
    REQUIRE(P->c_stop >= 0, "c_stop", "the end-stop damping must be >= 0");
    REQUIRE(P->theta_A_max > 0 && P->theta_A_max < PI, "theta_A_max", "must lie in (0, pi) rad");
    REQUIRE(P->theta_B_max > 0 && P->theta_B_max < PI, "theta_B_max", "must lie in (0, pi) rad");
    REQUIRE(P->k_joint >= 0, "k_joint", "the joint-stop stiffness must be >= 0");
    REQUIRE(P->c_joint >= 0, "c_joint", "the joint-stop damping must be >= 0");
    REQUIRE(fabs(P->pose0[4]) < PI / 2, "pose0.beta",
            "the pitch angle must lie in (-pi/2, pi/2) (Euler-angle singularity)");
#undef REQUIRE
    /* The fastest time scale must be one that the integrators carry within a call's work
     * budget (docs/model.md 12): k_rod = 1e308 passed every check above and made each 1 ms
     * Co-Simulation step spend its whole budget (fuzz finding, tests/fuzz/regressions/). */
    const char *which = "";
    const double tau = sp_time_scale(P, &which);
    if (!(tau >= SP_TAU_MIN)) {
        set_msg(msg, "invalid parameters: the fastest time scale of the model, %s, is %.3g s, below the %g s "
                "that the integrators carry (the defaults give 2.47e-4 s)", which, tau, SP_TAU_MIN);
        return SP_BAD_PARAM;
    }
    return SP_OK;
}

/* ---- kinematics ------------------------------------------------------------------------- */

void sp_geometry(const SP_Params *P, SP_Geometry *G) {
    /* eqs. 2-8: i = 1..6, odd legs at i*pi/3 - theta/2, even legs theta further on. */
    for (int i = 0; i < SP_NLEGS; i++) {
        int n = i + 1;
        double lam = (n % 2) ? n * PI / 3 - P->theta_A / 2 : (n - 1) * PI / 3 + P->theta_A / 2;
        double phi = (n % 2) ? n * PI / 3 - P->theta_B / 2 : (n - 1) * PI / 3 + P->theta_B / 2;
        G->a[i][0] = P->r_A * cos(lam);
        G->a[i][1] = P->r_A * sin(lam);
        G->a[i][2] = 0.0;
        G->b[i][0] = P->r_B * cos(phi);
        G->b[i][1] = P->r_B * sin(phi);
        G->b[i][2] = 0.0;
    }
    G->cos_max[0] = cos(P->theta_A_max);
    G->cos_max[1] = cos(P->theta_B_max);
}

void sp_rotation(double alpha, double beta, double gamma, double R[3][3]) {
    /* eq. 15: R = Rz(alpha) Ry(beta) Rx(gamma) */
    double ca = cos(alpha), sa = sin(alpha), cb = cos(beta), sb = sin(beta), cg = cos(gamma),
           sg = sin(gamma);
    R[0][0] = ca * cb;
    R[0][1] = ca * sb * sg - sa * cg;
    R[0][2] = ca * sb * cg + sa * sg;
    R[1][0] = sa * cb;
    R[1][1] = sa * sb * sg + ca * cg;
    R[1][2] = sa * sb * cg - ca * sg;
    R[2][0] = -sb;
    R[2][1] = cb * sg;
    R[2][2] = cb * cg;
}

void sp_ik(const SP_Geometry *G, const double pose[6], SP_Kin *K) {
    sp_rotation(pose[3], pose[4], pose[5], K->R);
    for (int i = 0; i < SP_NLEGS; i++) {
        double D[3];
        sp_matvec3(K->R, G->b[i], K->Rb[i]);
        for (int c = 0; c < 3; c++) D[c] = pose[c] + K->Rb[i][c] - G->a[i][c]; /* eq. 12 */
        K->d[i] = sqrt(sp_dot(D, D));                                           /* eq. 13 */
        for (int c = 0; c < 3; c++) K->s[i][c] = D[c] / K->d[i];                /* eq. 10 */
        double m[3];
        sp_cross(K->Rb[i], K->s[i], m); /* eq. 25 */
        for (int c = 0; c < 3; c++) {
            K->J[i][c] = K->s[i][c];
            K->J[i][3 + c] = m[c];
        }
    }
}

/* omega = T_w [alpha_dot, beta_dot, gamma_dot] (docs/model.md section 3). */
static void euler_rate_matrix(double alpha, double beta, double T[3][3]) {
    double ca = cos(alpha), sa = sin(alpha), cb = cos(beta), sb = sin(beta);
    T[0][0] = 0;
    T[0][1] = -sa;
    T[0][2] = ca * cb;
    T[1][0] = 0;
    T[1][1] = ca;
    T[1][2] = sa * cb;
    T[2][0] = 1;
    T[2][1] = 0;
    T[2][2] = -sb;
}

/* T_w^-1 by cofactors; 0 if T_w is (near) singular (cos(beta) = 0: det T_w = -cos(beta)). */
static int invert3(const double T[3][3], double Ti[3][3]) {
    double c00 = T[1][1] * T[2][2] - T[1][2] * T[2][1], c01 = T[1][2] * T[2][0] - T[1][0] * T[2][2],
           c02 = T[1][0] * T[2][1] - T[1][1] * T[2][0];
    double det = T[0][0] * c00 + T[0][1] * c01 + T[0][2] * c02;
    if (!(fabs(det) > 1e-6)) return 0;
    double k = 1.0 / det;
    Ti[0][0] = c00 * k;
    Ti[1][0] = c01 * k;
    Ti[2][0] = c02 * k;
    Ti[0][1] = (T[0][2] * T[2][1] - T[0][1] * T[2][2]) * k;
    Ti[1][1] = (T[0][0] * T[2][2] - T[0][2] * T[2][0]) * k;
    Ti[2][1] = (T[0][1] * T[2][0] - T[0][0] * T[2][1]) * k;
    Ti[0][2] = (T[0][1] * T[1][2] - T[0][2] * T[1][1]) * k;
    Ti[1][2] = (T[0][2] * T[1][0] - T[0][0] * T[1][2]) * k;
    Ti[2][2] = (T[0][0] * T[1][1] - T[0][1] * T[1][0]) * k;
    return 1;
}

void sp_fk_memo_set(SP_FKMemo *memo, const double q[6], const SP_Kin *K, const double LU[6][6], const int piv[6]) {
    double Tw[3][3];
    euler_rate_matrix(q[3], q[4], Tw);
    memo->valid = invert3(Tw, memo->Tw_inv);
    if (!memo->valid) return;
    memcpy(memo->q, q, sizeof memo->q);
    memcpy(memo->d, K->d, sizeof memo->d);
    memcpy(memo->LU, LU, sizeof memo->LU);
    memcpy(memo->piv, piv, sizeof memo->piv);
}

static void memo_build(SP_FKMemo *memo, const double q[6], const SP_Kin *K) {
    double LU[6][6];
    int piv[6];
    memcpy(LU, K->J, sizeof LU);
    memo->valid = 0;
    if (sp_lu6(LU, piv, 1e-12) == 0) sp_fk_memo_set(memo, q, K, LU, piv);
}

/* eq. 16 solved on the leg lengths: q <- q - J_q^-1 (IK(q) - d), J_q = J diag(I, T_w). Newton
 * (J_q at every iterate), or with a memo, chord iterations on J_q at the warm start while they
 * contract by at least 4 per iteration (then Newton from where they are). */
static SP_Status fk_solve(const SP_Geometry *G, const double d[SP_NLEGS], const double guess[6],
                          double pose[6], SP_Kin *K, int *iterations, int tight, SP_FKMemo *memo, SP_Msg *msg) {
    double q[6], best_q[6], best = INFINITY, prev = INFINITY;
    SP_Kin best_K;
    memcpy(q, guess, sizeof q);
    double worst = 0.0;
    int worst_leg = 0, extra = 0, chord = 0, k_at_q = 0;
    if (memo) {
        int same = memo->valid;
        for (int k = 0; k < 6 && same; k++) same = memcmp(&memo->q[k], &guess[k], sizeof(double)) == 0;
        if (!same) {
            sp_ik(G, q, K);
            k_at_q = 1;
            memo_build(memo, q, K);
        }
        chord = memo->valid;
    }
    for (int it = 0; it <= SP_FK_MAXIT; it++) {
        double r[6];
        if (it == 0 && chord && !k_at_q) {
            for (int i = 0; i < SP_NLEGS; i++) r[i] = memo->d[i] - d[i]; /* IK(guess) is in the memo */
        } else {
            if (!k_at_q) sp_ik(G, q, K);
            k_at_q = 1;
            for (int i = 0; i < SP_NLEGS; i++) r[i] = K->d[i] - d[i];
        }
        worst = 0.0;
        for (int i = 0; i < SP_NLEGS; i++)
            if (!(fabs(r[i]) <= worst)) {
                worst = fabs(r[i]);
                worst_leg = i;
            }
        if (worst <= SP_FK_TOL && !k_at_q) {
            sp_ik(G, q, K); /* the warm start itself: its kinematics for the caller */
            k_at_q = 1;
        }
        if (tight && worst <= SP_FK_TOL) {
            /* polish: further steps while they halve the residual (at most 3) */
            int improved = worst < 0.5 * best;
            if (worst < best) {
                best = worst;
                memcpy(best_q, q, sizeof q);
                best_K = *K;
            }
            if (worst == 0.0 || !improved || ++extra > 3) {
                *K = best_K;
                memcpy(pose, best_q, sizeof q);
                if (iterations) *iterations = it;
                return SP_OK;
            }
        } else if (worst <= SP_FK_TOL) {
            memcpy(pose, q, sizeof q);
            if (iterations) *iterations = it;
            return SP_OK;
        }
        if (it == SP_FK_MAXIT) break;
        if (chord && it > 0 && !(worst <= 0.25 * prev)) chord = 0; /* too slow: Newton from here */
        prev = worst;
        if (chord) {
            sp_lu6_solve(memo->LU, memo->piv, r);
            double ang[3];
            for (int a = 0; a < 3; a++)
                ang[a] = memo->Tw_inv[a][0] * r[3] + memo->Tw_inv[a][1] * r[4] + memo->Tw_inv[a][2] * r[5];
            memcpy(r + 3, ang, sizeof ang);
        } else {
            if (!k_at_q) sp_ik(G, q, K);
            double Tw[3][3], Jq[6][6];
            int piv[6];
            euler_rate_matrix(q[3], q[4], Tw);
            for (int i = 0; i < 6; i++) {
                for (int c = 0; c < 3; c++) Jq[i][c] = K->J[i][c];
                for (int c = 0; c < 3; c++)
                    Jq[i][3 + c] = K->J[i][3] * Tw[0][c] + K->J[i][4] * Tw[1][c] + K->J[i][5] * Tw[2][c];
            }
            if (sp_lu6(Jq, piv, 1e-12) != 0) {
                set_msg(msg, "forward kinematics failed: singular Jacobian at pose (%g, %g, %g, %g, %g, %g)",
                        q[0], q[1], q[2], q[3], q[4], q[5]);
                return SP_SINGULAR;
            }
            sp_lu6_solve(Jq, piv, r);
        }
        for (int k = 0; k < 6; k++) q[k] -= r[k];
        k_at_q = 0;
        int finite = 1;
        for (int k = 0; k < 6; k++) finite &= isfinite(q[k]);
        if (!finite) break;
    }
    set_msg(msg,
            "forward kinematics did not converge: leg lengths (%.6g, %.6g, %.6g, %.6g, %.6g, %.6g) m "
            "are not reachable (largest residual %.3g m on leg %d)",
            d[0], d[1], d[2], d[3], d[4], d[5], worst, worst_leg + 1);
    return SP_FK_FAIL;
}

SP_Status sp_fk(const SP_Geometry *G, const double d[SP_NLEGS], const double guess[6],
                double pose[6], SP_Kin *K, int *iterations, int tight, SP_Msg *msg) {
    return fk_solve(G, d, guess, pose, K, iterations, tight, NULL, msg);
}

SP_Status sp_fk_memo(const SP_Geometry *G, const double d[SP_NLEGS], const double guess[6],
                     double pose[6], SP_Kin *K, int *iterations, int tight, SP_FKMemo *memo, SP_Msg *msg) {
    return fk_solve(G, d, guess, pose, K, iterations, tight, memo, msg);
}

static double clamp1(double c) { return c > 1 ? 1 : (c < -1 ? -1 : c); }

void sp_joint_angles(const SP_Kin *K, double theta_A[SP_NLEGS], double theta_B[SP_NLEGS]) {
    /* eqs. 5, 9 with n_A = e_z of the base and n_B = e_z of the platform (docs/model.md s. 4). */
    for (int i = 0; i < SP_NLEGS; i++) {
        theta_A[i] = acos(clamp1(K->s[i][2]));
        double nB = K->R[0][2] * K->s[i][0] + K->R[1][2] * K->s[i][1] + K->R[2][2] * K->s[i][2];
        theta_B[i] = acos(clamp1(nB));
    }
}

/* ---- legs ------------------------------------------------------------------------------- */

double sp_friction_smooth(const SP_Params *P, double v) {
    /* eqs. 48-52, regularised: b v + (F_c0 + (F_s0 - F_c0) exp(-(v/v_s)^2)) tanh(v/v_eps) */
    double w = v / P->v_s;
    return P->b * v + (P->F_c0 + (P->F_s0 - P->F_c0) * exp(-w * w)) * tanh(v / P->v_eps);
}

double sp_end_stop(const SP_Params *P, int lower, int upper, double x_pos, double x_pos_dot) {
    /* Penalty contact, compressive only, active while its contact flag is set (7.2). */
    double stroke = P->d_max - P->d_min, F = 0.0;
    if (lower) {
        double f = P->k_stop * (-x_pos) - P->c_stop * x_pos_dot;
        if (f > 0) F += f;
    }
    if (upper) {
        double f = P->k_stop * (x_pos - stroke) + P->c_stop * x_pos_dot;
        if (f > 0) F -= f;
    }
    return F;
}

/* ---- hybrid model: stick-slip and contact modes (docs/model.md section 7) --------------- */

SP_Status sp_check_int_params(const SP_IntParams *IP, SP_Msg *msg) {
    if (IP->frictionModel != SP_FRICTION_SMOOTH && IP->frictionModel != SP_FRICTION_STICK_SLIP) {
        set_msg(msg, "invalid parameter frictionModel: %d is not 1 (smooth) or 2 (stick-slip)",
                IP->frictionModel);
        return SP_BAD_PARAM;
    }
    if (IP->valveModel != SP_VALVE_PAPER && IP->valveModel != SP_VALVE_PHYSICAL) {
        set_msg(msg, "invalid parameter valveModel: %d is not 1 (paper) or 2 (physical)",
                IP->valveModel);
        return SP_BAD_PARAM;
    }
    if (IP->jointModel != SP_JOINT_FREE && IP->jointModel != SP_JOINT_STOPS) {
        set_msg(msg, "invalid parameter jointModel: %d is not 1 (free) or 2 (stops)", IP->jointModel);
        return SP_BAD_PARAM;
    }
    return SP_OK;
}

/* ---- valve (docs/model.md 8.1-8.2; replaces the ideal source k_v u of eqs. 53-54) --------- */

/* Phi(p_up, p_dn) = p_up psi(p_dn / p_up), p_up >= p_dn > 0 (8.1). */
static double orifice_phi(const SP_Params *P, double p_up, double p_dn) {
    double r = p_dn / p_up, b = P->b_cr;
    if (r <= b) return p_up; /* choked */
    if (r < P->r_lam) {      /* subsonic ellipse */
        double e = (r - b) / (1 - b);
        return p_up * sqrt(1 - e * e);
    }
    double e = (P->r_lam - b) / (1 - b); /* laminar: linear in the pressure drop */
    return sqrt(1 - e * e) / (1 - P->r_lam) * (p_up - p_dn);
}

double sp_orifice_flow(const SP_Params *P, double p_1, double p_2) {
    double K = P->C_v * P->rho_0 * sqrt(P->T_0 / P->T_s);
    return p_1 >= p_2 ? K * orifice_phi(P, p_1, p_2) : -K * orifice_phi(P, p_2, p_1);
}

void sp_valve_flows(const SP_Params *P, const SP_IntParams *IP, double u, double p_p, double p_n,
                    double *mdot_p, double *mdot_n, double *mdot_s) {
    double V = u > P->u_max ? P->u_max : (u < -P->u_max ? -P->u_max : u);
    if (IP->valveModel == SP_VALVE_PAPER) { /* eqs. 53-54 as printed */
        *mdot_p = P->k_v * V;
        *mdot_n = -P->k_v * V;
        *mdot_s = P->k_v * fabs(V);
        return;
    }
    double a = fabs(V) / P->u_max; /* opening of the 5/3 valve, closed centre */
    if (V >= 0) {
        *mdot_s = a * sp_orifice_flow(P, P->p_s, p_p);
        *mdot_p = *mdot_s;
        *mdot_n = -a * sp_orifice_flow(P, p_n, P->p_atm);
    } else {
        *mdot_s = a * sp_orifice_flow(P, P->p_s, p_n);
        *mdot_n = *mdot_s;
        *mdot_p = -a * sp_orifice_flow(P, p_p, P->p_atm);
    }
}

/* ---- domain of the model (docs/model.md 7.3, 11) --------------------------------------- */

#define SP_P_FLOOR_FRACTION 0.01 /* p_floor = 1 % of p_atm */

/* The smaller of a and b, NaN if either is (unlike fmin, which drops a NaN: a non-finite
 * indicator must show); inline, the indicators call it 24 times. */
static inline double min_nan(double a, double b) { return (a < b || a != a) ? a : b; }

/* z_dom of one leg: which = 0 chamber pressure, 1 leg length */
static double leg_domain(const SP_Params *P, const double x[SP_NSTATES], int i, int *which) {
    double stroke = P->d_max - P->d_min, d = x[SP_IDX(i, SP_K_D)], p_p, p_n, p_d;
    sp_chamber_pressures(P, x + SP_IDX(i, 0), &p_p, &p_n, &p_d);
    double p_min = min_nan(p_p, p_n);
    double zp = (p_min - SP_P_FLOOR_FRACTION * P->p_atm) / P->p_atm;
    double zd = min_nan(d - (P->d_min - SP_D_MARGIN * stroke), (P->d_max + SP_D_MARGIN * stroke) - d) / stroke;
    *which = zd < zp;
    return min_nan(zp, zd);
}

double sp_domain_indicator(const SP_Params *P, const double x[SP_NSTATES]) {
    double z = INFINITY;
    int which;
    for (int i = 0; i < SP_NLEGS; i++) z = min_nan(z, leg_domain(P, x, i, &which));
    return z;
}

void sp_domain_reason(const SP_Params *P, const SP_IntParams *IP, const double x[SP_NSTATES], SP_Msg *msg) {
    int leg = 0, which = 0;
    double z = INFINITY;
    for (int i = 0; i < SP_NLEGS; i++) {
        int w;
        double zi = leg_domain(P, x, i, &w);
        if (zi < z) z = zi, leg = i, which = w;
    }
    double d = x[SP_IDX(leg, SP_K_D)];
    double stroke = P->d_max - P->d_min;
    if (which == 0)
        sp_chamber_floor_reason(P, IP, leg, x + SP_IDX(leg, 0), msg->text, sizeof msg->text);
    else
        set_msg(msg,
                "end of the model's domain: leg %d length d = %.6g m reached the edge of its physical "
                "range [%.6g, %.6g] m (the rod is deformed by %.4g m beyond the stroke). Reduce the "
                "load or raise k_rod",
                leg + 1, d, P->d_min - SP_D_MARGIN * stroke, P->d_max + SP_D_MARGIN * stroke,
                d < P->d_min ? P->d_min - d : d - P->d_max);
}

int sp_envelope_warning(const SP_Params *P, const SP_IntParams *IP, const double x[SP_NSTATES],
                        SP_Msg *msg) {
    if (IP->valveModel != SP_VALVE_PHYSICAL) return 0;
    double mean = (P->p_s + P->p_atm) / 2;
    /* with a free mean pressure (two-chamber unit) each chamber settles at its source pressure,
     * whatever p_m is (docs/model.md 8.5) */
    if (SP_CHAMBER_FIXED_MEAN && fabs(P->p_m - mean) > 0.01 * mean) {
        set_msg(msg,
                "p_m = %.6g Pa is not the mean of p_s and p_atm (%.6g Pa): with a saturated valve the "
                "chamber pressures cannot reach p_s and p_atm together (docs/model.md 8.4)",
                P->p_m, mean);
        return 1;
    }
    for (int i = 0; i < SP_NLEGS; i++) {
        double p_p, p_n, p_d;
        sp_chamber_pressures(P, x + SP_IDX(i, 0), &p_p, &p_n, &p_d);
        if (fabs(p_d) > P->p_s - P->p_atm) {
            set_msg(msg,
                    "leg %d needs p_d = %.6g Pa to hold its load at pose0, beyond what the valve can "
                    "hold (p_s - p_atm = %.6g Pa): outside the envelope of docs/model.md 8.4",
                    i + 1, p_d, P->p_s - P->p_atm);
            return 1;
        }
    }
    return 0;
}

double sp_applied_force(const SP_Params *P, const SP_Modes *M, int i, const double x[SP_NSTATES]) {
    /* everything on the piston but friction, at x_pos_dot = 0 (7.1) */
    double p_p, p_n, p_d, xp = x[SP_IDX(i, SP_K_X_POS)];
    double d = x[SP_IDX(i, SP_K_D)], dd = x[SP_IDX(i, SP_K_D_DOT)];
    sp_chamber_pressures(P, x + SP_IDX(i, 0), &p_p, &p_n, &p_d);
    return P->A_pn * p_d - P->k_rod * (P->d_min + xp - d) + P->c_rod * dd +
           sp_end_stop(P, M->lower[i], M->upper[i], xp, 0.0);
}

/* decide(F_app) at zero velocity: 0 (stuck) below the breakaway force, else the slip direction */
static int decide(const SP_Params *P, double F_app) {
    if (fabs(F_app) < P->F_s0) return 0;
    return F_app > 0 ? 1 : -1;
}

static void record(SP_ModeChange *changes, int n, int leg, SP_EventKind kind, double F_app) {
    if (n < SP_MAX_CHANGES) {
        changes[n].leg = leg;
        changes[n].kind = kind;
        changes[n].F_app = F_app;
    }
}

/* Step 3 of docs/model.md 7.4 for one joint: its contact flag from its cosine c (below cos_max:
 * beyond the limit) and, at exactly the limit, its rate (c_dot < 0: the angle grows). 1 if the
 * flag changed. */
static int joint_flag(int *flag, double c, double c_dot, double cos_max) {
    if (!*flag && (c < cos_max || (c == cos_max && c_dot < 0))) {
        *flag = 1;
        return 1;
    }
    if (*flag && (c > cos_max || (c == cos_max && c_dot > 0))) {
        *flag = 0;
        return 1;
    }
    return 0;
}

int sp_update_modes(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, double x[SP_NSTATES],
                    const SP_JointKin *jk, SP_Modes *M, SP_ModeChange changes[SP_MAX_CHANGES],
                    int *states_changed) {
    const double stroke = P->d_max - P->d_min;
    int n = 0;
    /* 3. the joints' flags (jointModel = stops): they depend on the pose alone, change no state and
     * no applied force, so they are decided once, before the sweeps */
    if (IP->jointModel == SP_JOINT_STOPS && jk) {
        for (int i = 0; i < SP_NLEGS; i++) { /* without the rates a tie changes nothing */
            const double cAd = jk->has_rates ? jk->c_A_dot[i] : 0.0, cBd = jk->has_rates ? jk->c_B_dot[i] : 0.0;
            if (joint_flag(&M->joint_A[i], jk->c_A[i], cAd, G->cos_max[0]))
                record(changes, n++, i, M->joint_A[i] ? SP_EV_JOINT_A_ON : SP_EV_JOINT_A_OFF, acos(fmin(1.0, fmax(-1.0, jk->c_A[i]))));
            if (joint_flag(&M->joint_B[i], jk->c_B[i], cBd, G->cos_max[1]))
                record(changes, n++, i, M->joint_B[i] ? SP_EV_JOINT_B_ON : SP_EV_JOINT_B_OFF, acos(fmin(1.0, fmax(-1.0, jk->c_B[i]))));
        }
    }
    for (int sweep = 0; sweep < 10; sweep++) {
        int changed = 0;
        for (int i = 0; i < SP_NLEGS; i++) {
            double xp = x[SP_IDX(i, SP_K_X_POS)], v = x[SP_IDX(i, SP_K_X_POS_DOT)];
            /* 1. contact flags; at exactly the stop position the velocity decides */
            if (!M->lower[i] && (xp < 0 || (xp == 0 && v < 0))) {
                M->lower[i] = 1;
                record(changes, n++, i, SP_EV_LOWER_ON, 0.0);
                changed = 1;
            } else if (M->lower[i] && (xp > 0 || (xp == 0 && v > 0))) {
                M->lower[i] = 0;
                record(changes, n++, i, SP_EV_LOWER_OFF, 0.0);
                changed = 1;
            }
            if (!M->upper[i] && (xp > stroke || (xp == stroke && v > 0))) {
                M->upper[i] = 1;
                record(changes, n++, i, SP_EV_UPPER_ON, 0.0);
                changed = 1;
            } else if (M->upper[i] && (xp < stroke || (xp == stroke && v < 0))) {
                M->upper[i] = 0;
                record(changes, n++, i, SP_EV_UPPER_OFF, 0.0);
                changed = 1;
            }
            if (IP->frictionModel != SP_FRICTION_STICK_SLIP) continue;
            /* 2. friction modes */
            double F_app = sp_applied_force(P, M, i, x);
            if (M->slip[i] == 0) {
                int s = decide(P, F_app);
                if (s != 0) { /* breakaway at F_s0 */
                    M->slip[i] = s;
                    record(changes, n++, i, SP_EV_BREAKAWAY, F_app);
                    changed = 1;
                }
            } else if (M->slip[i] * v <= 0) { /* the velocity reached zero */
                if (v != 0) {
                    x[SP_IDX(i, SP_K_X_POS_DOT)] = 0.0;
                    *states_changed = 1;
                }
                int s = decide(P, F_app);
                if (s != M->slip[i]) {
                    record(changes, n++, i, s == 0 ? SP_EV_STICK : SP_EV_REVERSAL, F_app);
                    M->slip[i] = s;
                    changed = 1;
                }
            }
        }
        if (!changed) break;
    }
    return n;
}

void sp_initial_modes(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, double x[SP_NSTATES],
                      const SP_JointKin *jk, SP_Modes *M) {
    SP_ModeChange changes[SP_MAX_CHANGES];
    int states_changed = 0;
    memset(M, 0, sizeof *M); /* stuck, no contact */
    for (int i = 0; i < SP_NLEGS; i++) {
        double v = x[SP_IDX(i, SP_K_X_POS_DOT)];
        if (v != 0) M->slip[i] = v > 0 ? 1 : -1;
    }
    sp_update_modes(P, IP, G, x, jk, M, changes, &states_changed);
}

/* ---- joint stops (docs/model.md 6.1) ----------------------------------------------------- */

/* The joints' cosines at the kinematics K (the indicators need only these). */
static void joint_cosines_of(const SP_Kin *K, SP_JointKin *jk) {
    const double nB[3] = {K->R[0][2], K->R[1][2], K->R[2][2]}; /* n_B = R e_z */
    for (int i = 0; i < SP_NLEGS; i++) {
        jk->c_A[i] = K->s[i][2];
        jk->c_B[i] = sp_dot(K->s[i], nB);
    }
    jk->has_rates = 0;
}

/* ... and their rates at the twist t = (v, omega) and leg lengths d. */
static void joint_rates_of(const SP_Kin *K, const double d[SP_NLEGS], const double t[6], SP_JointKin *jk) {
    const double *v = t, *w = t + 3;
    const double nB[3] = {K->R[0][2], K->R[1][2], K->R[2][2]};
    double wnB[3];
    sp_cross(w, nB, wnB);
    for (int i = 0; i < SP_NLEGS; i++) {
        const double *s = K->s[i];
        double wRb[3], u[3], s_dot[3];
        sp_cross(w, K->Rb[i], wRb);
        for (int c = 0; c < 3; c++) u[c] = v[c] + wRb[c]; /* the velocity of B_i */
        const double su = sp_dot(s, u);
        for (int c = 0; c < 3; c++) s_dot[c] = (u[c] - su * s[c]) / d[i];
        jk->c_A_dot[i] = s_dot[2];
        jk->c_B_dot[i] = sp_dot(s_dot, nB) + sp_dot(s, wnB);
    }
    jk->has_rates = 1;
}

static void joint_kin_of(const SP_Kin *K, const double d[SP_NLEGS], const double t[6], SP_JointKin *jk) {
    joint_cosines_of(K, jk);
    joint_rates_of(K, d, t, jk);
}

SP_Status sp_joint_cosines(const SP_Params *P, const SP_Geometry *G, const double x[SP_NSTATES], SP_FKCache *cache,
                           SP_JointKin *jk, SP_Msg *msg) {
    double d[SP_NLEGS], pose[6];
    int it = 0;
    for (int i = 0; i < SP_NLEGS; i++) d[i] = x[SP_IDX(i, SP_K_D)];
    SP_Kin K;
    SP_Status st = sp_fk_memo(G, d, cache->valid ? cache->pose : P->pose0, pose, &K, &it, cache->tight, &cache->memo, msg);
    if (st != SP_OK) return st;
    memcpy(cache->pose, pose, sizeof pose);
    cache->valid = 1;
    joint_cosines_of(&K, jk);
    return SP_OK;
}

SP_Status sp_joint_kin(const SP_Params *P, const SP_Geometry *G, const double x[SP_NSTATES], SP_FKCache *cache,
                       SP_JointKin *jk, SP_Msg *msg) {
    double d[SP_NLEGS], t[6], pose[6], LU[6][6];
    int piv[6], it = 0;
    for (int i = 0; i < SP_NLEGS; i++) {
        d[i] = x[SP_IDX(i, SP_K_D)];
        t[i] = x[SP_IDX(i, SP_K_D_DOT)];
    }
    SP_Kin K;
    SP_Status st = sp_fk_memo(G, d, cache->valid ? cache->pose : P->pose0, pose, &K, &it, cache->tight, &cache->memo, msg);
    if (st != SP_OK) return st;
    memcpy(cache->pose, pose, sizeof pose);
    cache->valid = 1;
    memcpy(LU, K.J, sizeof LU);
    if (sp_lu6(LU, piv, 1e-12) != 0) {
        set_msg(msg, "the Jacobian is singular at pose (%g, %g, %g, %g, %g, %g)", pose[0], pose[1], pose[2], pose[3],
                pose[4], pose[5]);
        return SP_SINGULAR;
    }
    sp_fk_memo_set(&cache->memo, pose, &K, LU, piv);
    sp_lu6_solve(LU, piv, t); /* t = J^-1 d_dot (eq. 25) */
    joint_kin_of(&K, d, t, jk);
    return SP_OK;
}

/* One joint's stop: tau = max(0, k e + c e_dot), e = acos(c_J) - theta_max, and its moment on the
 * leg tau (s x n) / |s x n| into Mv. Returns tau (0 if |s x n| = 0: the leg on the joint's axis,
 * which a contact at theta_max in (0, pi) cannot be). */
static double joint_stop(const SP_Params *P, const double s[3], const double n[3], double c, double c_dot,
                         double theta_max, double Mv[3]) {
    double e_ax[3];
    sp_cross(s, n, e_ax);
    const double sn = sqrt(sp_dot(e_ax, e_ax)); /* sin(theta) */
    if (!(sn > 0)) return 0.0;
    const double e = acos(c > 1 ? 1 : (c < -1 ? -1 : c)) - theta_max, e_dot = -c_dot / sn;
    const double tau = fmax(0.0, P->k_joint * e + P->c_joint * e_dot);
    for (int k = 0; k < 3; k++) Mv[k] += tau * e_ax[k] / sn;
    return tau;
}

void sp_joint_stops(const SP_Params *P, const SP_IntParams *IP, const SP_Modes *M, const SP_Kin *K,
                    const double d[SP_NLEGS], const SP_JointKin *jk, double W[6], double M_A[SP_NLEGS],
                    double M_B[SP_NLEGS]) {
    static const double nA[3] = {0.0, 0.0, 1.0};
    const double nB[3] = {K->R[0][2], K->R[1][2], K->R[2][2]};
    for (int i = 0; i < SP_NLEGS; i++) {
        M_A[i] = M_B[i] = 0.0;
        if (IP->jointModel != SP_JOINT_STOPS || !(M->joint_A[i] || M->joint_B[i])) continue;
        double MA[3] = {0, 0, 0}, MB[3] = {0, 0, 0}, Ml[3], f[3], m[3];
        if (M->joint_A[i]) M_A[i] = joint_stop(P, K->s[i], nA, jk->c_A[i], jk->c_A_dot[i], P->theta_A_max, MA);
        if (M->joint_B[i]) M_B[i] = joint_stop(P, K->s[i], nB, jk->c_B[i], jk->c_B_dot[i], P->theta_B_max, MB);
        /* the massless leg balances M = M_A + M_B by (D x M) / d^2 from the platform at B_i: the
         * platform gets f = (M x s) / d there and the couple -M_B */
        for (int c = 0; c < 3; c++) Ml[c] = MA[c] + MB[c];
        sp_cross(Ml, K->s[i], f);
        for (int c = 0; c < 3; c++) f[c] /= d[i];
        sp_cross(K->Rb[i], f, m);
        for (int c = 0; c < 3; c++) {
            W[c] += f[c];
            W[3 + c] += m[c] - MB[c];
        }
    }
}

/* ---- platform --------------------------------------------------------------------------- */

/* Wrench of gravity and the external load at the reference point: W = [F; M], base frame. */
static void load_wrench(const SP_Params *P, const SP_Inputs *in, const double R[3][3], double W[6],
                        double r_c[3]) {
    sp_matvec3(R, P->c_B, r_c);
    double Fg[3] = {0.0, 0.0, -P->m * P->g}, Mg[3];
    sp_cross(r_c, Fg, Mg);
    for (int c = 0; c < 3; c++) {
        W[c] = Fg[c] + in->F_ext[c];
        W[3 + c] = Mg[c] + in->M_ext[c];
    }
}

SP_Status sp_initial_state(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, const SP_Inputs *in,
                           double x[SP_NSTATES], SP_FKCache *cache, SP_Msg *msg) {
    /* docs/model.md section 10: at rest at pose0, static equilibrium with u = 0. */
    SP_Kin K;
    sp_ik(G, P->pose0, &K);
    double W[6], r_c[3], JT[6][6], F[6];
    int piv[6];
    load_wrench(P, in, K.R, W, r_c);
    if (IP->jointModel == SP_JOINT_STOPS) { /* + the stops of the joints pose0 puts beyond their limits, at rest */
        SP_JointKin jk;
        SP_Modes M0;
        const double t0[6] = {0, 0, 0, 0, 0, 0};
        double M_A[SP_NLEGS], M_B[SP_NLEGS];
        memset(&M0, 0, sizeof M0);
        joint_kin_of(&K, K.d, t0, &jk);
        for (int i = 0; i < SP_NLEGS; i++) {
            M0.joint_A[i] = jk.c_A[i] < G->cos_max[0];
            M0.joint_B[i] = jk.c_B[i] < G->cos_max[1];
        }
        sp_joint_stops(P, IP, &M0, &K, K.d, &jk, W, M_A, M_B);
    }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) JT[r][c] = K.J[c][r];
    if (sp_lu6(JT, piv, 1e-12) != 0) {
        set_msg(msg, "pose0 is unreachable: the Jacobian is singular there");
        return SP_UNREACHABLE;
    }
    for (int k = 0; k < 6; k++) F[k] = -W[k];
    sp_lu6_solve(JT, piv, F); /* J^T F + W = 0 */
    double stroke = P->d_max - P->d_min;
    for (int i = 0; i < SP_NLEGS; i++) {
        /* k_rod = 0 decouples pistons and platform (for the paper's separate models, eqs. 59 and
         * 61): the pistons then sit at d - d_min with the pressure that would carry the load */
        double xp = K.d[i] - P->d_min + (P->k_rod > 0 ? F[i] / P->k_rod : 0.0);
        if (!(xp >= 0.0 && xp <= stroke)) {
            set_msg(msg,
                    "pose0 is unreachable: leg %d needs length %.6g m (piston at %.6g m under a rod "
                    "force of %.6g N), outside the stroke [%.6g, %.6g] m",
                    i + 1, K.d[i], xp, F[i], P->d_min, P->d_max);
            return SP_UNREACHABLE;
        }
        double p_d = F[i] / P->A_pn;
        if (!(P->p_m + p_d / 2 > 0 && P->p_m - p_d / 2 > 0)) {
            set_msg(msg,
                    "pose0 is unreachable: leg %d needs a pressure difference of %.6g Pa to hold a rod "
                    "force of %.6g N, beyond +-2 p_m = %.6g Pa",
                    i + 1, p_d, F[i], 2 * P->p_m);
            return SP_UNREACHABLE;
        }
        sp_chamber_initial(P, p_d, x + SP_IDX(i, 0));
        x[SP_IDX(i, SP_K_X_POS)] = xp;
        x[SP_IDX(i, SP_K_X_POS_DOT)] = 0.0;
        x[SP_IDX(i, SP_K_D)] = K.d[i];
        x[SP_IDX(i, SP_K_D_DOT)] = 0.0;
    }
    if (cache) {
        memcpy(cache->pose, P->pose0, sizeof cache->pose);
        cache->valid = 1;
    }
    return SP_OK;
}

void sp_indicators(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, const SP_Modes *M,
                   const double x[SP_NSTATES], const SP_JointKin *jk, double z[SP_NEVENTS]) {
    /* event indicators (7.3), positive while the mode holds: the friction, end-stop and domain
     * ones are functions of the state and the modes only (the applied force needs no kinematics);
     * the joints' need the pose, which the caller has (jk) */
    double *zj = z + SP_EV_JOINT0;
    if (IP->jointModel != SP_JOINT_STOPS || !jk) {
        /* free joints: no events; the stops without their kinematics: not computable (NaN, which
         * sp_check_indicators reports) */
        const double v = IP->jointModel != SP_JOINT_STOPS ? 1.0 : NAN;
        for (int k = 0; k < 2 * SP_NLEGS; k++) zj[k] = v;
    } else {
        for (int i = 0; i < SP_NLEGS; i++) { /* + beyond the limit in contact, - out of it */
            const double a = jk->c_A[i] - G->cos_max[0], b = jk->c_B[i] - G->cos_max[1];
            zj[2 * i] = M->joint_A[i] ? -a : a;
            zj[2 * i + 1] = M->joint_B[i] ? -b : b;
        }
    }
    const double stroke = P->d_max - P->d_min;
    for (int i = 0; i < SP_NLEGS; i++) {
        double xp = x[SP_IDX(i, SP_K_X_POS)];
        if (IP->frictionModel != SP_FRICTION_STICK_SLIP) z[3 * i] = 1.0;
        else if (M->slip[i] == 0) z[3 * i] = P->F_s0 - fabs(sp_applied_force(P, M, i, x));
        else z[3 * i] = M->slip[i] * x[SP_IDX(i, SP_K_X_POS_DOT)];
        z[3 * i + 1] = M->lower[i] ? -xp : xp;
        z[3 * i + 2] = M->upper[i] ? xp - stroke : stroke - xp;
    }
    z[SP_EV_DOMAIN] = sp_domain_indicator(P, x);
}

SP_Status sp_check_indicators(const double z[SP_NEVENTS], SP_Msg *msg) {
    int bad = first_nonfinite(z, SP_NEVENTS);
    if (bad < 0) return SP_OK;
    set_msg(msg, "event indicator %d is not finite", bad + 1);
    return SP_DOMAIN;
}

/* full = 0: without the event indicators and the joint angles (sp_eval_rhs) */
static SP_Status eval(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                      const SP_Modes *M, const SP_Inputs *in, const double x[SP_NSTATES],
                      SP_FKCache *cache, SP_Eval *ev, SP_Msg *msg, int full) {
    const double stroke = P->d_max - P->d_min;
    double d[SP_NLEGS], d_dot[SP_NLEGS];
    int bad = first_nonfinite(x, SP_NSTATES);
    if (bad >= 0) {
        set_msg(msg, "state leg[%d].%s is not finite", bad / SP_NPL + 1, SP_STATE_NAMES[bad % SP_NPL]);
        return SP_DOMAIN;
    }
    for (int i = 0; i < SP_NLEGS; i++) {
        d[i] = x[SP_IDX(i, SP_K_D)];
        d_dot[i] = x[SP_IDX(i, SP_K_D_DOT)];
        if (d[i] < P->d_min - SP_D_MARGIN * stroke || d[i] > P->d_max + SP_D_MARGIN * stroke) {
            set_msg(msg, "leg[%d].d = %.6g m is outside the physical range [%.6g, %.6g] m", i + 1,
                    d[i], P->d_min - SP_D_MARGIN * stroke, P->d_max + SP_D_MARGIN * stroke);
            return SP_DOMAIN;
        }
    }

    /* Pose by forward kinematics (eq. 16), warm-started from the last converged pose. */
    SP_Kin K;
    double pose[6];
    SP_Status st = sp_fk_memo(G, d, cache->valid ? cache->pose : P->pose0, pose, &K,
                              &ev->fk_iterations, cache->tight, &cache->memo, msg);
    if (st != SP_OK) return st;
    memcpy(cache->pose, pose, sizeof pose);
    cache->valid = 1;

    /* Twist from the leg rates: t = J^-1 d_dot (eq. 25). */
    double LU[6][6], t[6];
    int piv[6];
    memcpy(LU, K.J, sizeof LU);
    if (sp_lu6(LU, piv, 1e-12) != 0) {
        set_msg(msg, "the Jacobian is singular at pose (%g, %g, %g, %g, %g, %g)", pose[0], pose[1],
                pose[2], pose[3], pose[4], pose[5]);
        return SP_SINGULAR;
    }
    sp_fk_memo_set(&cache->memo, pose, &K, LU, piv); /* the next warm start's chord matrix */
    memcpy(t, d_dot, sizeof t);
    sp_lu6_solve(LU, piv, t);
    const double *v = t, *w = t + 3;
    /* the joints' cosines (the indicators), and their rates where a stop's damper needs them (6.1) */
    int joint_contact = 0;
    joint_cosines_of(&K, &ev->jk);
    if (IP->jointModel == SP_JOINT_STOPS) {
        for (int i = 0; i < SP_NLEGS; i++) joint_contact |= M->joint_A[i] | M->joint_B[i];
        if (joint_contact) joint_rates_of(&K, d, t, &ev->jk);
    }

    /* Legs: pneumatics (eqs. 53-54, 60), rod force, friction (eqs. 48-52), piston (eq. 55). */
    double mdot_supply = 0.0;
    for (int i = 0; i < SP_NLEGS; i++) {
        int stick_slip = IP->frictionModel == SP_FRICTION_STICK_SLIP;
        int stuck = stick_slip && M->slip[i] == 0;
        /* A stuck piston's velocity is 0 by the mode's constraint (7.1); the state may carry
         * rounding (~1e-33) from the solver's linear algebra, which is not physics. */
        double p_p, p_n, p_d, xp = x[SP_IDX(i, SP_K_X_POS)],
               xpd = stuck ? 0.0 : x[SP_IDX(i, SP_K_X_POS_DOT)];
        sp_chamber_pressures(P, x + SP_IDX(i, 0), &p_p, &p_n, &p_d); /* the chamber unit (chamber.h) */
        double v_p = P->V_0p + P->A_pn * xp, v_n = P->V_0n + P->A_pn * (stroke - xp);
        /* The domain ends where a chamber pressure reaches p_floor > 0 (z_dom, docs/model.md 11);
         * between there and -p_atm the equations are evaluated as their continuous extension
         * (the orifice sees a non-positive chamber as choked inflow), so that a solver's trial
         * step that overshoots the event is not refused. Beyond -p_atm: refused. */
        if (!(p_p > -P->p_atm && p_n > -P->p_atm)) {
            set_msg(msg, "leg %d: chamber pressure %s = %.6g Pa is far beyond the end of the model's "
                    "domain (p_d = %.6g Pa; the domain ends at p_floor = 0.01 p_atm)",
                    i + 1, p_p > -P->p_atm ? "p_n" : "p_p", p_p > -P->p_atm ? p_n : p_p, p_d);
            return SP_DOMAIN;
        }
        if (!(v_p > 0 && v_n > 0)) {
            set_msg(msg, "leg %d: chamber volume %s is not positive (x_pos = %.6g m)", i + 1,
                    v_p > 0 ? "v_n" : "v_p", xp);
            return SP_DOMAIN;
        }
        double mdot_p, mdot_n, mdot_s;
        sp_valve_flows(P, IP, in->u[i], p_p, p_n, &mdot_p, &mdot_n, &mdot_s);
        double F = P->k_rod * (P->d_min + xp - d[i]) + P->c_rod * (xpd - d_dot[i]);
        double Fstop = sp_end_stop(P, M->lower[i], M->upper[i], xp, xpd);
        ev->F_app[i] = sp_applied_force(P, M, i, x);
        /* eqs. 53-54 as the chamber unit integrates them (p_d: their difference; p_p, p_n) */
        sp_chamber_rates(P, p_p, p_n, v_p, v_n, xpd, mdot_p, mdot_n, ev->dx + SP_IDX(i, 0));
        ev->out.mdot_p[i] = mdot_p;
        ev->out.mdot_n[i] = mdot_n;
        mdot_supply += mdot_s;
        ev->dx[SP_IDX(i, SP_K_X_POS)] = xpd;
        if (stuck) {
            ev->x_pos_ddot[i] = 0.0; /* stuck: friction balances the applied force (eq. 51) */
            ev->out.F_fr[i] = ev->F_app[i];
        } else {
            double Ffr = stick_slip ? P->b * xpd + P->F_c0 * M->slip[i] /* eqs. 49-50 */
                                    : sp_friction_smooth(P, xpd);
            ev->x_pos_ddot[i] = (P->A_pn * p_d - Ffr - F + Fstop) / P->M_p;
            ev->out.F_fr[i] = Ffr;
        }
        ev->dx[SP_IDX(i, SP_K_X_POS_DOT)] = ev->x_pos_ddot[i];
        ev->dx[SP_IDX(i, SP_K_D)] = d_dot[i];
        ev->out.F[i] = F;
        ev->out.p_p[i] = p_p;
        ev->out.p_n[i] = p_n;
        ev->out.p_d[i] = p_d;
    }

    ev->out.mdot_supply = mdot_supply;

    /* Platform: Newton-Euler about the reference point (docs/model.md section 5). */
    double W[6], r_c[3];
    load_wrench(P, in, K.R, W, r_c);
    for (int i = 0; i < SP_NLEGS; i++) /* + J^T F (eq. 42) */
        for (int c = 0; c < 6; c++) W[c] += K.J[i][c] * ev->out.F[i];
    /* + the joint stops' wrench (6.1; nothing out of contact) */
    if (joint_contact) {
        sp_joint_stops(P, IP, M, &K, d, &ev->jk, W, ev->out.M_A, ev->out.M_B);
    } else {
        memset(ev->out.M_A, 0, sizeof ev->out.M_A);
        memset(ev->out.M_B, 0, sizeof ev->out.M_B);
    }
    /* The mass matrix [[m I, -m [r_c]x], [m [r_c]x, I_c - m [r_c]x^2]] (I_c = R I R^T about the
     * c.g.) has the Schur complement I_c, so the accelerations follow in closed form:
     * w_dot = I_c^-1 (b_M - r_c x b_F) with I_c^-1 = R I^-1 R^T, and v_dot = b_F / m + r_c x w_dot
     * (no factorisation: the matrix is never singular for m, I_xx, I_yy, I_zz > 0). */
    const double Ib[3] = {P->I_xx, P->I_yy, P->I_zz};
    double Ic[3][3];
    for (int r = 0; r < 3; r++) /* I_c = R I R^T */
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (int k = 0; k < 3; k++) s += K.R[r][k] * Ib[k] * K.R[c][k];
            Ic[r][c] = s;
        }
    double Icw[3], wIcw[3], wr[3], wwr[3], rwwr[3];
    sp_matvec3(Ic, w, Icw);
    sp_cross(w, Icw, wIcw);
    sp_cross(w, r_c, wr);
    sp_cross(w, wr, wwr);
    sp_cross(r_c, wwr, rwwr);
    double bF[3], bM[3], rbF[3], q[3], acc[6];
    for (int c = 0; c < 3; c++) {
        bF[c] = W[c] - P->m * wwr[c];
        bM[c] = W[3 + c] - wIcw[c] - P->m * rwwr[c];
    }
    sp_cross(r_c, bF, rbF);
    for (int k = 0; k < 3; k++) /* q = I^-1 R^T (b_M - r_c x b_F) */
        q[k] = (K.R[0][k] * (bM[0] - rbF[0]) + K.R[1][k] * (bM[1] - rbF[1]) + K.R[2][k] * (bM[2] - rbF[2])) / Ib[k];
    sp_matvec3(K.R, q, acc + 3);
    double rw[3];
    sp_cross(r_c, acc + 3, rw);
    for (int c = 0; c < 3; c++) acc[c] = bF[c] / P->m + rw[c];
    const double *vdot = acc, *wdot = acc + 3;

    /* Leg accelerations: d_ddot_i = s_i.(v_dot + w_dot x Rb_i + w x (w x Rb_i)) + (|u_i|^2 - d_dot_i^2)/d_i */
    for (int i = 0; i < SP_NLEGS; i++) {
        double wRb[3], wwRb[3], wdRb[3], ui[3], ai[3];
        sp_cross(w, K.Rb[i], wRb);
        sp_cross(w, wRb, wwRb);
        sp_cross(wdot, K.Rb[i], wdRb);
        for (int c = 0; c < 3; c++) {
            ui[c] = v[c] + wRb[c];
            ai[c] = vdot[c] + wdRb[c] + wwRb[c];
        }
        ev->dx[SP_IDX(i, SP_K_D_DOT)] =
            sp_dot(K.s[i], ai) + (sp_dot(ui, ui) - d_dot[i] * d_dot[i]) / d[i];
    }

    if (full) sp_indicators(P, IP, G, M, x, &ev->jk, ev->z);
    memcpy(ev->out.pose, pose, sizeof pose);
    memcpy(ev->out.vel, v, 3 * sizeof(double));
    memcpy(ev->out.omega, w, 3 * sizeof(double));
    if (full) sp_joint_angles(&K, ev->out.theta_A, ev->out.theta_B);
    if ((bad = first_nonfinite(ev->dx, SP_NSTATES)) >= 0) {
        set_msg(msg, "the derivative of leg[%d].%s is not finite", bad / SP_NPL + 1, SP_STATE_NAMES[bad % SP_NPL]);
        return SP_DOMAIN;
    }
    /* outputs and event indicators too: a result that overflows is not returned as valid */
    if ((bad = first_nonfinite((const double *)&ev->out, (int)(sizeof ev->out / sizeof(double)))) >= 0) {
        set_msg(msg, "an output is not finite (field %d of the outputs)", bad);
        return SP_DOMAIN;
    }
    return full ? sp_check_indicators(ev->z, msg) : SP_OK;
}

SP_Status sp_eval(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                  const SP_Modes *M, const SP_Inputs *in, const double x[SP_NSTATES],
                  SP_FKCache *cache, SP_Eval *ev, SP_Msg *msg) {
    return eval(P, IP, G, M, in, x, cache, ev, msg, 1);
}

SP_Status sp_eval_complete(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                          const SP_Modes *M, const double x[SP_NSTATES], SP_Eval *ev, SP_Msg *msg) {
    SP_Kin K;
    sp_ik(G, ev->out.pose, &K); /* the pose's kinematics, as forward kinematics returned them */
    sp_joint_angles(&K, ev->out.theta_A, ev->out.theta_B);
    sp_indicators(P, IP, G, M, x, &ev->jk, ev->z);
    return sp_check_indicators(ev->z, msg);
}

SP_Status sp_eval_rhs(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                      const SP_Modes *M, const SP_Inputs *in, const double x[SP_NSTATES],
                      SP_FKCache *cache, SP_Eval *ev, SP_Msg *msg) {
    return eval(P, IP, G, M, in, x, cache, ev, msg, 0);
}

int sp_check_modes(const SP_Modes *M, SP_Msg *msg) {
    for (int i = 0; i < SP_NLEGS; i++) {
        if (!(M->slip[i] >= -1 && M->slip[i] <= 1)) {
            set_msg(msg, "piston mode of leg %d is %d, not -1, 0 or +1", i + 1, M->slip[i]);
            return -1;
        }
        if (!(M->lower[i] == 0 || M->lower[i] == 1) || !(M->upper[i] == 0 || M->upper[i] == 1)) {
            set_msg(msg, "end-stop contact flags of leg %d are %d, %d, not 0 or 1", i + 1, M->lower[i], M->upper[i]);
            return -1;
        }
        if (!(M->joint_A[i] == 0 || M->joint_A[i] == 1) || !(M->joint_B[i] == 0 || M->joint_B[i] == 1)) {
            set_msg(msg, "joint-stop contact flags of leg %d are %d, %d, not 0 or 1", i + 1, M->joint_A[i], M->joint_B[i]);
            return -1;
        }
    }
    return 0;
}

/* ---- time scales ------------------------------------------------------------------------ */

double sp_time_scale(const SP_Params *P, const char **which) {
    /* Piston (mass M_p): rod spring, end-stop spring and the two air springs in parallel. The
     * air spring of a chamber is gamma1 A_pn^2 p / v (eqs. 53-54 linearised in x_pos), with p
     * at most the chamber unit's sp_chamber_p_max (2 p_m for the fixed mean, where p_p + p_n =
     * 2 p_m, both > 0) and v >= V_0 inside the stroke. */
    const double k_air = P->gamma1 * P->A_pn * P->A_pn * sp_chamber_p_max(P) * (1 / P->V_0p + 1 / P->V_0n);
    const double k_piston = P->k_rod + P->k_stop + k_air;
    double tau = sqrt(P->M_p / k_piston);
    const char *w = "the piston on its springs, sqrt(M_p / (k_rod + k_stop + k_air)) with the air springs "
                    "k_air from gamma1, A_pn, p_m, V_0p and V_0n";
    /* damping time of the piston (viscous friction, rod and end-stop dampers) */
    const double c = P->b + P->c_rod + P->c_stop;
    if (c > 0 && P->M_p / c < tau) {
        tau = P->M_p / c;
        w = "the piston's damping time, M_p / (b + c_rod + c_stop)";
    }
    /* platform on the six rods: translation (mass m) and rotation (smallest moment of inertia
     * over r_B^2, the lever of the rods) */
    if (P->k_rod > 0) {
        double I_min = fmin(P->I_xx, fmin(P->I_yy, P->I_zz));
        double m_eff = fmin(P->m, I_min / (P->r_B * P->r_B));
        double t_pl = sqrt(m_eff / (SP_NLEGS * P->k_rod));
        if (t_pl < tau) {
            tau = t_pl;
            w = "the platform on the rods, sqrt(min(m, min(I_xx, I_yy, I_zz) / r_B^2) / (6 k_rod))";
        }
    }
    /* platform on the joint stops (6.1): each stop is a transverse spring k_joint / d^2 (and damper
     * c_joint / d^2) at its joint, d at least d_lo; twelve of them, the platform's m_eff as above */
    if (P->k_joint > 0 || P->c_joint > 0) {
        const double d_lo = P->d_min - SP_D_MARGIN * (P->d_max - P->d_min);
        double I_min = fmin(P->I_xx, fmin(P->I_yy, P->I_zz));
        double m_eff = fmin(P->m, I_min / (P->r_B * P->r_B));
        double k_t = 2 * SP_NLEGS * P->k_joint / (d_lo * d_lo), c_t = 2 * SP_NLEGS * P->c_joint / (d_lo * d_lo);
        if (k_t > 0 && sqrt(m_eff / k_t) < tau) {
            tau = sqrt(m_eff / k_t);
            w = "the platform on the twelve joint stops, sqrt(m_eff / (12 k_joint / d_lo^2))";
        }
        if (c_t > 0 && m_eff / c_t < tau) {
            tau = m_eff / c_t;
            w = "the platform's damping time on the joint stops, m_eff / (12 c_joint / d_lo^2)";
        }
    }
    if (which) *which = w;
    return tau;
}

double sp_fastest_time_scale(const SP_Params *P) { return sp_time_scale(P, NULL); }
