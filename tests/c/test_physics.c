/* Unit tests of the C physics on its own (no FMI), run under ASan+UBSan in CI
 * (tests/test_c_units.py). Parameters come from the generated table, i.e. modelDescription.xml. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "linalg.h"
#include "check.h"
#include "model_vars.h"
#include "physics.h"

#define PI 3.14159265358979323846


/* The tests of the core model use the smooth friction law, no contact and the paper valve (its
 * closed-form p_d equation); the physical valve has tests of its own. */
static const SP_IntParams SMOOTH = {SP_FRICTION_SMOOTH, SP_VALVE_PAPER, SP_JOINT_STOPS};
static const SP_IntParams STICK_SLIP = {SP_FRICTION_STICK_SLIP, SP_VALVE_PAPER, SP_JOINT_STOPS};
static const SP_Modes NO_MODES = {{0}, {0}, {0}, {0}, {0}};


static void defaults(SP_Params *P, SP_Inputs *in) {
    memset(P, 0, sizeof *P);
    memset(in, 0, sizeof *in);
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        if (SP_VARS[k].kind == SP_VK_PARAM) *(double *)((char *)P + SP_VARS[k].pos) = SP_VARS[k].start;
        if (SP_VARS[k].kind == SP_VK_INPUT) *(double *)((char *)in + SP_VARS[k].pos) = SP_VARS[k].start;
    }
}

static unsigned long long rng = 88172645463325252ULL;
static double urand(double lo, double hi) { /* xorshift64, deterministic */
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return lo + (hi - lo) * (double)(rng >> 11) / 9007199254740992.0;
}

static void random_pose(double q[6]) {
    q[0] = urand(-0.08, 0.08);
    q[1] = urand(-0.08, 0.08);
    q[2] = urand(0.55, 0.68);
    q[3] = urand(-0.15, 0.15);
    q[4] = urand(-0.15, 0.15);
    q[5] = urand(-0.15, 0.15);
}

static void test_geometry(const SP_Params *P) {
    SP_Geometry G;
    SP_Kin K;
    sp_geometry(P, &G);
    sp_ik(&G, P->pose0, &K);
    /* Leg 1 by hand: a_1 at 60 - 10 = 50 deg on r_A, b_1 at 60 - 50 = 10 deg on r_B, z = 0.6. */
    double dx = 0.3 * cos(10 * PI / 180) - 0.5 * cos(50 * PI / 180);
    double dy = 0.3 * sin(10 * PI / 180) - 0.5 * sin(50 * PI / 180);
    double d1 = sqrt(dx * dx + dy * dy + 0.36);
    /* 1e-14 m: a few ulps of a 0.69 m length. */
    CHECK(fabs(K.d[0] - d1) < 1e-14, "leg 1 length %.17g vs %.17g", K.d[0], d1);
    /* At the symmetric home pose all six legs have the same length (three-fold symmetry plus
     * mirror symmetry of each pair). */
    for (int i = 1; i < 6; i++) CHECK(fabs(K.d[i] - K.d[0]) < 1e-14, "leg %d length %.17g", i + 1, K.d[i]);
    /* R orthonormal with det +1 at a random pose. */
    double R[3][3];
    sp_rotation(0.3, -0.2, 0.5, R);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (int k = 0; k < 3; k++) s += R[k][r] * R[k][c];
            CHECK(fabs(s - (r == c)) < 1e-15, "R^T R [%d][%d] = %.17g", r, c, s);
        }
}

static void test_jacobian(const SP_Params *P) {
    /* d_dot = J t: compare with central differences of IK along a twist. Moving the pose by
     * h v and rotating by exp(h [w]) changes d by h J t + O(h^2); central differences cancel
     * the h^2 term, leaving O(h^2) = 1e-12 relative: 1e-8 absolute is a safe bound. */
    SP_Geometry G;
    sp_geometry(P, &G);
    for (int trial = 0; trial < 20; trial++) {
        double q[6], t[6];
        random_pose(q);
        for (int k = 0; k < 6; k++) t[k] = urand(-1, 1);
        SP_Kin K;
        sp_ik(&G, q, &K);
        double h = 1e-6, dplus[6], dminus[6];
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            /* p + s h v; R' = Rot(s h w) R, implemented on the joint vectors directly */
            double th = h * sqrt(t[3] * t[3] + t[4] * t[4] + t[5] * t[5]);
            double ax[3] = {t[3], t[4], t[5]}, n = sqrt(sp_dot(ax, ax));
            for (int c = 0; c < 3; c++) ax[c] /= n;
            for (int i = 0; i < 6; i++) {
                double r[3], kxr[3], out[3], D[3];
                memcpy(r, K.Rb[i], sizeof r);
                sp_cross(ax, r, kxr);
                double kr = sp_dot(ax, r), a = sgn * th;
                for (int c = 0; c < 3; c++) /* Rodrigues */
                    out[c] = r[c] * cos(a) + kxr[c] * sin(a) + ax[c] * kr * (1 - cos(a));
                for (int c = 0; c < 3; c++) D[c] = q[c] + sgn * h * t[c] + out[c] - G.a[i][c];
                (sgn > 0 ? dplus : dminus)[i] = sqrt(sp_dot(D, D));
            }
        }
        for (int i = 0; i < 6; i++) {
            double fd = (dplus[i] - dminus[i]) / (2 * h), jt = 0;
            for (int k = 0; k < 6; k++) jt += K.J[i][k] * t[k];
            CHECK(fabs(fd - jt) < 1e-8, "trial %d leg %d: J t = %.12g, central difference %.12g", trial,
                  i + 1, jt, fd);
        }
    }
}

static void test_fk(const SP_Params *P) {
    SP_Geometry G;
    SP_Kin K;
    SP_Msg msg;
    sp_geometry(P, &G);
    for (int trial = 0; trial < 200; trial++) {
        double q[6], got[6];
        int it = 0;
        random_pose(q);
        sp_ik(&G, q, &K);
        double d[6];
        memcpy(d, K.d, sizeof d);
        SP_Status st = sp_fk(&G, d, P->pose0, got, &K, &it, 0, &msg);
        CHECK(st == SP_OK, "trial %d: FK failed: %s", trial, msg.text);
        /* Converged to 1e-12 m on the legs; cond(J) ~ 6 maps that to well below 1e-10 on the
         * pose (m and rad). */
        for (int k = 0; k < 6; k++)
            CHECK(fabs(got[k] - q[k]) < 1e-10, "trial %d coordinate %d: %.15g vs %.15g", trial, k, got[k], q[k]);
        for (int i = 0; i < 6; i++) CHECK(fabs(K.d[i] - d[i]) <= SP_FK_TOL, "leg residual %g", K.d[i] - d[i]);
        /* tight: polished to rounding (a few ulps of a 0.7 m length, 1e-15 m) */
        st = sp_fk(&G, d, P->pose0, got, &K, &it, 1, &msg);
        CHECK(st == SP_OK, "trial %d: tight FK failed: %s", trial, msg.text);
        for (int i = 0; i < 6; i++) CHECK(fabs(K.d[i] - d[i]) <= 1e-15, "tight leg residual %g", K.d[i] - d[i]);
    }
    /* Unreachable leg lengths: an error with a message, never a pose. */
    double bad[6] = {0.3, 1.4, 0.3, 1.4, 0.3, 1.4}, pose[6];
    msg.text[0] = 0;
    SP_Status st = sp_fk(&G, bad, P->pose0, pose, &K, NULL, 0, &msg);
    CHECK(st == SP_FK_FAIL || st == SP_SINGULAR, "unreachable lengths accepted (status %d)", st);
    CHECK(strstr(msg.text, "forward kinematics") != NULL, "message: %s", msg.text);
}

/* sp_cond1_6: exact on matrices whose inverse is known (diagonal, a scaled permutation, the
 * identity), infinite on a singular one, and invariant under scaling the whole matrix. */
static void test_cond1(void) {
    double D[6][6] = {{0}}, P6[6][6] = {{0}}, Z[6][6] = {{0}};
    for (int i = 0; i < 6; i++) {
        D[i][i] = (double)(i + 1);       /* ||D||_1 = 6, ||D^-1||_1 = 1 */
        P6[i][(i + 1) % 6] = 2.0;        /* 2 x a cyclic permutation: ||P||_1 = 2, ||P^-1||_1 = 0.5 */
    }
    CHECK(fabs(sp_cond1_6((const double(*)[6])D) - 6.0) < 1e-14, "cond1(diag(1..6)) = %.17g", sp_cond1_6((const double(*)[6])D));
    CHECK(fabs(sp_cond1_6((const double(*)[6])P6) - 1.0) < 1e-15, "cond1(2 P) = %.17g", sp_cond1_6((const double(*)[6])P6));
    for (int c = 0; c < 6; c++) Z[0][c] = Z[1][c] = 1.0; /* two equal rows, the rest zero */
    CHECK(isinf(sp_cond1_6((const double(*)[6])Z)), "a singular matrix has cond1 %g", sp_cond1_6((const double(*)[6])Z));
    double A[6][6], B[6][6];
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < 6; c++) {
            A[r][c] = (r == c ? 4.0 : 0.0) + 1.0 / (1.0 + r + 2.0 * c);
            B[r][c] = 1e3 * A[r][c];
        }
    double ca = sp_cond1_6((const double(*)[6])A), cb = sp_cond1_6((const double(*)[6])B);
    CHECK(ca >= 1.0 && fabs(cb / ca - 1.0) < 1e-13, "cond1 %.17g, scaled %.17g", ca, cb);
}

static void test_friction_and_stops(const SP_Params *P) {
    CHECK(sp_friction_smooth(P, 0.0) == 0.0, "F_fr(0) != 0");
    for (double v = 1e-4; v < 1.0; v *= 3)
        CHECK(sp_friction_smooth(P, -v) == -sp_friction_smooth(P, v), "friction not odd at %g", v);
    /* Far beyond v_s the Stribeck term has decayed and tanh = 1: F = b v + F_c0 (1e-9 N:
     * exp(-(0.5/0.01)^2) underflows and 1 - tanh(500) is below rounding). */
    CHECK(fabs(sp_friction_smooth(P, 0.5) - (P->b * 0.5 + P->F_c0)) < 1e-9, "sliding friction");
    /* Near v_eps..v_s the force reaches close to F_s0 (breakaway peak): between F_c0 and F_s0 + b v. */
    double peak = 0;
    for (double v = 1e-4; v < 0.05; v += 1e-5) {
        double f = sp_friction_smooth(P, v);
        if (f > peak) peak = f;
    }
    CHECK(peak > 0.95 * P->F_s0 && peak < P->F_s0 + P->b * 0.05, "friction peak %g", peak);
    double stroke = P->d_max - P->d_min;
    CHECK(sp_end_stop(P, 0, 0, 0.1, 0.0) == 0.0, "end stop inside the stroke");
    CHECK(fabs(sp_end_stop(P, 1, 0, -1e-4, 0.0) - P->k_stop * 1e-4) < 1e-9, "lower end stop");
    CHECK(fabs(sp_end_stop(P, 0, 1, stroke + 1e-4, 0.0) + P->k_stop * 1e-4) < 1e-9, "upper end stop");
    /* Compressive only: a piston leaving the lower stop fast is not pulled back. */
    CHECK(sp_end_stop(P, 1, 0, -1e-6, 10.0) == 0.0, "end stop pulls");
}

static void test_equilibrium(SP_Params P, SP_Inputs in, const char *label) {
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    SP_Eval ev;
    double x[SP_NSTATES];
    sp_geometry(&P, &G);
    SP_Status st = sp_initial_state(&P, &SMOOTH, &G, &in, x, &cache, &msg);
    CHECK(st == SP_OK, "%s: initial state: %s", label, msg.text);
    if (st != SP_OK) return;
    st = sp_eval(&P, &SMOOTH, &G, &NO_MODES, &in, x, &cache, &ev, &msg);
    CHECK(st == SP_OK, "%s: eval: %s", label, msg.text);
    /* At rest: velocities are exactly 0; accelerations are rounding of forces ~1e3 N over
     * masses ~1 kg (1e-9 m/s^2), pressure rates exactly 0 with u = 0 and x_pos_dot = 0. */
    for (int k = 0; k < SP_NSTATES; k++)
        CHECK(fabs(ev.dx[k]) < 1e-8, "%s: der state %d = %g", label, k, ev.dx[k]);
    for (int k = 0; k < 6; k++)
        CHECK(fabs(ev.out.pose[k] - P.pose0[k]) < 1e-10, "%s: pose %d = %.15g", label, k, ev.out.pose[k]);
}

static void test_pneumatics_eq61(SP_Params P, SP_Inputs in) {
    /* p_d_dot = (a - b) x_pos_dot + (c - d) V at the chamber state (eq. 61), with saturation. */
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    SP_Eval ev;
    double x[SP_NSTATES];
    sp_geometry(&P, &G);
    sp_initial_state(&P, &SMOOTH, &G, &in, x, &cache, &msg);
    x[SP_IDX(2, SP_K_X_POS_DOT)] = 0.05;
    x[SP_IDX(2, SP_K_P_D)] = 1.5e5;
    in.u[2] = 14.0; /* saturates at u_max */
    SP_Status st = sp_eval(&P, &SMOOTH, &G, &NO_MODES, &in, x, &cache, &ev, &msg);
    CHECK(st == SP_OK, "eval: %s", msg.text);
    double xp = x[SP_IDX(2, SP_K_X_POS)], stroke = P.d_max - P.d_min;
    double p_p = P.p_m + 0.75e5, p_n = P.p_m - 0.75e5;
    double v_p = P.V_0p + P.A_pn * xp, v_n = P.V_0n + P.A_pn * (stroke - xp);
    double a = -P.gamma1 * P.A_pn * p_p / v_p, b = P.gamma1 * P.A_pn * p_n / v_n;
    double c = P.k_v * P.gamma1 * P.R_g * P.T_s / v_p, d = -P.k_v * P.gamma1 * P.R_g * P.T_s / v_n;
    double want = (a - b) * 0.05 + (c - d) * P.u_max;
    /* relative 1e-13: the two are the same arithmetic in a different order */
    CHECK(fabs(ev.dx[SP_IDX(2, SP_K_P_D)] - want) < 1e-13 * fabs(want), "p_d_dot %.17g vs eq. 61 %.17g",
          ev.dx[SP_IDX(2, SP_K_P_D)], want);
}

static void test_params(SP_Params P) {
    SP_Msg msg;
    CHECK(sp_check_params(&P, &msg) == SP_OK, "defaults rejected: %s", msg.text);
    SP_Params Q = P;
    Q.m = -1;
    CHECK(sp_check_params(&Q, &msg) == SP_BAD_PARAM && strstr(msg.text, "parameter m:"), "m: %s", msg.text);
    Q = P;
    Q.d_max = Q.d_min;
    CHECK(sp_check_params(&Q, &msg) == SP_BAD_PARAM && strstr(msg.text, "d_max"), "d_max: %s", msg.text);
    Q = P;
    Q.V_0n = 0;
    CHECK(sp_check_params(&Q, &msg) == SP_BAD_PARAM && strstr(msg.text, "V_0n"), "V_0n: %s", msg.text);
    Q = P;
    Q.p_m = NAN;
    CHECK(sp_check_params(&Q, &msg) == SP_BAD_PARAM, "NaN p_m accepted");
}

static void test_domain(SP_Params P, SP_Inputs in) {
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    SP_Eval ev;
    double x[SP_NSTATES];
    sp_geometry(&P, &G);
    sp_initial_state(&P, &SMOOTH, &G, &in, x, &cache, &msg);
    double y[SP_NSTATES];
    memcpy(y, x, sizeof y);
    y[SP_IDX(3, SP_K_P_D)] = 2.5 * P.p_m; /* p_n < 0 */
    CHECK(sp_eval(&P, &SMOOTH, &G, &NO_MODES, &in, y, &cache, &ev, &msg) == SP_DOMAIN && strstr(msg.text, "leg 4"), "%s", msg.text);
    memcpy(y, x, sizeof y);
    y[SP_IDX(1, SP_K_D)] = P.d_max + 0.2;
    CHECK(sp_eval(&P, &SMOOTH, &G, &NO_MODES, &in, y, &cache, &ev, &msg) == SP_DOMAIN && strstr(msg.text, "leg[2].d"), "%s", msg.text);
    /* pose0 unreachable: far above the workspace */
    SP_Params Q = P;
    Q.pose0[2] = 1.2;
    CHECK(sp_initial_state(&Q, &SMOOTH, &G, &in, x, &cache, &msg) == SP_UNREACHABLE && strstr(msg.text, "leg 1"), "%s", msg.text);
}

static void test_stick_slip(SP_Params P, SP_Inputs in) {
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    SP_Eval ev;
    SP_Modes M;
    SP_ModeChange ch[SP_MAX_CHANGES];
    double x[SP_NSTATES];
    int changed = 0;
    sp_geometry(&P, &G);
    sp_initial_state(&P, &SMOOTH, &G, &in, x, &cache, &msg);
    SP_JointKin jk;
    SP_FKCache c0 = cache;
    CHECK(sp_joint_kin(&P, &G, x, &c0, &jk, &msg) == SP_OK, "%s", msg.text);
    sp_initial_modes(&P, &STICK_SLIP, &G, x, &jk, &M);
    for (int i = 0; i < 6; i++)
        CHECK(M.slip[i] == 0 && !M.lower[i] && !M.upper[i], "leg %d not stuck at equilibrium", i + 1);
    /* stuck: x_pos_ddot exactly 0, indicator F_s0 - |F_app| with F_app = A dp */
    x[SP_IDX(1, SP_K_P_D)] += 1e4; /* +12.6 N on piston 2 */
    CHECK(sp_eval(&P, &STICK_SLIP, &G, &M, &in, x, &cache, &ev, &msg) == SP_OK, "%s", msg.text);
    CHECK(ev.dx[SP_IDX(1, SP_K_X_POS_DOT)] == 0.0 && ev.dx[SP_IDX(1, SP_K_X_POS)] == 0.0, "stuck piston moves");
    /* F_app = A dp up to the rounding of the equilibrium forces ~1e2 N (1e-10 N) */
    CHECK(fabs(ev.F_app[1] - P.A_pn * 1e4) < 1e-9, "F_app %.12g vs %.12g", ev.F_app[1], P.A_pn * 1e4);
    CHECK(fabs(ev.z[3] - (P.F_s0 - P.A_pn * 1e4)) < 1e-9, "stuck indicator %g", ev.z[3]);
    CHECK(sp_update_modes(&P, &STICK_SLIP, &G, x, &jk, &M, ch, &changed) == 0, "mode change below F_s0");
    /* breakaway: beyond F_s0 (30 N = 23.9 kPa) it slips in the force's direction */
    x[SP_IDX(1, SP_K_P_D)] -= 1e4 + 3e4;
    int n = sp_update_modes(&P, &STICK_SLIP, &G, x, &jk, &M, ch, &changed);
    CHECK(n == 1 && ch[0].kind == SP_EV_BREAKAWAY && M.slip[1] == -1 && !changed, "breakaway: n %d slip %d", n, M.slip[1]);
    /* slipping: Coulomb + viscous friction with the mode's sign */
    x[SP_IDX(1, SP_K_X_POS_DOT)] = -0.01;
    CHECK(sp_eval(&P, &STICK_SLIP, &G, &M, &in, x, &cache, &ev, &msg) == SP_OK, "%s", msg.text);
    double F = P.k_rod * (P.d_min + x[SP_IDX(1, SP_K_X_POS)] - x[SP_IDX(1, SP_K_D)]) + P.c_rod * (-0.01 - x[SP_IDX(1, SP_K_D_DOT)]);
    double want = (P.A_pn * x[SP_IDX(1, SP_K_P_D)] - (P.b * -0.01 - P.F_c0) - F) / P.M_p;
    CHECK(fabs(ev.dx[SP_IDX(1, SP_K_X_POS_DOT)] - want) < 1e-9 * fabs(want), "slip acceleration %g vs %g",
          ev.dx[SP_IDX(1, SP_K_X_POS_DOT)], want);
    CHECK(fabs(ev.z[3] - 0.01) < 1e-15, "slip indicator %g", ev.z[3]);
    /* the velocity crosses zero with a small applied force: it sticks, x_pos_dot := 0 */
    x[SP_IDX(1, SP_K_P_D)] += 3e4; /* back near equilibrium: |F_app| < F_s0 */
    x[SP_IDX(1, SP_K_X_POS_DOT)] = 1e-12;
    changed = 0;
    n = sp_update_modes(&P, &STICK_SLIP, &G, x, &jk, &M, ch, &changed);
    CHECK(n == 1 && ch[0].kind == SP_EV_STICK && M.slip[1] == 0 && changed && x[SP_IDX(1, SP_K_X_POS_DOT)] == 0.0,
          "stick: n %d slip %d changed %d", n, M.slip[1], changed);
    /* a reversal with a large force passes through zero velocity without sticking */
    M.slip[1] = 1;
    x[SP_IDX(1, SP_K_X_POS_DOT)] = -1e-12;
    x[SP_IDX(1, SP_K_P_D)] -= 5e4; /* F_app about -63 N */
    n = sp_update_modes(&P, &STICK_SLIP, &G, x, &jk, &M, ch, &changed);
    CHECK(n == 1 && ch[0].kind == SP_EV_REVERSAL && M.slip[1] == -1, "reversal: n %d slip %d", n, M.slip[1]);
    /* contact flags: entering below 0, leaving above; velocity decides at exactly 0 */
    x[SP_IDX(4, SP_K_X_POS)] = -1e-9;
    n = sp_update_modes(&P, &SMOOTH, &G, x, &jk, &M, ch, &changed);
    CHECK(M.lower[4] && n == 1 && ch[0].kind == SP_EV_LOWER_ON, "lower contact on");
    x[SP_IDX(4, SP_K_X_POS)] = 0.0;
    x[SP_IDX(4, SP_K_X_POS_DOT)] = 0.1;
    n = sp_update_modes(&P, &SMOOTH, &G, x, &jk, &M, ch, &changed);
    CHECK(!M.lower[4] && n == 1 && ch[0].kind == SP_EV_LOWER_OFF, "lower contact off");
    x[SP_IDX(4, SP_K_X_POS)] = P.d_max - P.d_min + 1e-9;
    n = sp_update_modes(&P, &SMOOTH, &G, x, &jk, &M, ch, &changed);
    CHECK(M.upper[4] && n == 1 && ch[0].kind == SP_EV_UPPER_ON, "upper contact on");
    /* the end-stop force acts only with the flag set: without it, a penetrating piston feels none */
    SP_Modes none = M;
    none.upper[4] = 0;
    CHECK(sp_applied_force(&P, &M, 4, x) < sp_applied_force(&P, &none, 4, x) - P.k_stop * 0.9e-9,
          "end stop force not applied with the flag");
}

/* sp_indicators (root finding, no kinematics) and sp_eval_rhs (integrators, no joint angles
 * and no indicators) give exactly what sp_eval gives, and sp_eval_rhs + sp_eval_complete all of
 * it, at random states near the equilibrium in random modes, for both friction models and both
 * valves. */
static void test_indicators_and_rhs_eval(SP_Params P, SP_Inputs in) {
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    double x0[SP_NSTATES];
    sp_geometry(&P, &G);
    CHECK(sp_initial_state(&P, &SMOOTH, &G, &in, x0, &cache, &msg) == SP_OK, "%s", msg.text);
    const SP_IntParams IPS[4] = {{SP_FRICTION_SMOOTH, SP_VALVE_PAPER, SP_JOINT_STOPS},
                                 {SP_FRICTION_STICK_SLIP, SP_VALVE_PAPER, SP_JOINT_FREE},
                                 {SP_FRICTION_SMOOTH, SP_VALVE_PHYSICAL, SP_JOINT_FREE},
                                 {SP_FRICTION_STICK_SLIP, SP_VALVE_PHYSICAL, SP_JOINT_STOPS}};
    for (int trial = 0; trial < 200; trial++) {
        const SP_IntParams *IP = &IPS[trial % 4];
        double x[SP_NSTATES];
        SP_Modes M;
        for (int i = 0; i < SP_NLEGS; i++) {
            M.slip[i] = (int)urand(0, 3) - 1;
            M.lower[i] = urand(0, 1) < 0.2;
            M.upper[i] = urand(0, 1) < 0.2;
            M.joint_A[i] = urand(0, 1) < 0.3; /* in contact at a pose inside the limit: the clamp */
            M.joint_B[i] = urand(0, 1) < 0.3;
            in.u[i] = urand(-3, 3);
        }
        for (int k = 0; k < SP_NSTATES; k++) {
            double scale = (k % 5 == SP_K_P_D) ? 1e4 : (k % 5 == SP_K_X_POS_DOT || k % 5 == SP_K_D_DOT) ? 0.05 : 1e-3;
            x[k] = x0[k] + urand(-scale, scale);
        }
        SP_FKCache c1 = cache, c2 = cache;
        SP_Eval e1, e2;
        double z[SP_NEVENTS];
        SP_Status s1 = sp_eval(&P, IP, &G, &M, &in, x, &c1, &e1, &msg);
        SP_Status s2 = sp_eval_rhs(&P, IP, &G, &M, &in, x, &c2, &e2, &msg);
        sp_indicators(&P, IP, &G, &M, x, &e1.jk, z);
        CHECK(s1 == SP_OK && s2 == SP_OK, "trial %d: eval %d / %d: %s", trial, s1, s2, msg.text);
        CHECK(memcmp(z, e1.z, sizeof z) == 0, "trial %d: sp_indicators differs from sp_eval's z", trial);
        CHECK(memcmp(e1.dx, e2.dx, sizeof e1.dx) == 0 && memcmp(e1.out.pose, e2.out.pose, sizeof e1.out.pose) == 0 &&
                  memcmp(e1.out.F, e2.out.F, sizeof e1.out.F) == 0 && memcmp(e1.F_app, e2.F_app, sizeof e1.F_app) == 0,
              "trial %d: sp_eval_rhs differs from sp_eval", trial);
        CHECK(sp_eval_complete(&P, IP, &G, &M, x, &e2, &msg) == SP_OK, "trial %d: %s", trial, msg.text);
        CHECK(memcmp(e1.z, e2.z, sizeof e1.z) == 0 && memcmp(e1.out.theta_A, e2.out.theta_A, sizeof e1.out.theta_A) == 0 &&
                  memcmp(e1.out.theta_B, e2.out.theta_B, sizeof e1.out.theta_B) == 0 &&
                  memcmp(&e1.out, &e2.out, sizeof e1.out) == 0,
              "trial %d: sp_eval_rhs + sp_eval_complete differs from sp_eval", trial);
    }
}

/* A non-finite state is refused with its name, wherever it is in x (the check is one pass over
 * blocks of four and a tail), and a non-finite input that reaches a derivative is refused. */
static void test_nonfinite_refused(SP_Params P, SP_Inputs in) {
    SP_Geometry G;
    SP_FKCache cache = {0};
    SP_Msg msg;
    SP_Modes M = {{1, 1, 1, 1, 1, 1}, {0}, {0}, {0}, {0}};
    SP_Eval ev;
    double x0[SP_NSTATES];
    sp_geometry(&P, &G);
    CHECK(sp_initial_state(&P, &SMOOTH, &G, &in, x0, &cache, &msg) == SP_OK, "%s", msg.text);
    const SP_IntParams IP = {SP_FRICTION_STICK_SLIP, SP_VALVE_PHYSICAL, SP_JOINT_STOPS};
    static const char *const NAMES[5] = {"p_d", "x_pos", "x_pos_dot", "d", "d_dot"};
    const double bad[3] = {NAN, INFINITY, -INFINITY};
    for (int k = 0; k < SP_NSTATES; k++) {
        double x[SP_NSTATES];
        memcpy(x, x0, sizeof x);
        x[k] = bad[k % 3];
        SP_FKCache c = cache;
        char want[64];
        snprintf(want, sizeof want, "state leg[%d].%s is not finite", k / 5 + 1, NAMES[k % 5]);
        CHECK(sp_eval(&P, &IP, &G, &M, &in, x, &c, &ev, &msg) == SP_DOMAIN && strstr(msg.text, want),
              "state %d: %s", k, msg.text);
    }
    SP_FKCache c = cache;
    in.F_ext[2] = INFINITY;
    CHECK(sp_eval(&P, &IP, &G, &M, &in, x0, &c, &ev, &msg) == SP_DOMAIN && strstr(msg.text, "is not finite"),
          "infinite force: %s", msg.text);
}

/* The ISO 6358 orifice and the 5/3 valve (docs/model.md 8.1-8.2). */
static void test_valve(const SP_Params *P) {
    const SP_IntParams PHYS = {SP_FRICTION_STICK_SLIP, SP_VALVE_PHYSICAL, SP_JOINT_STOPS};
    double K = P->C_v * P->rho_0 * sqrt(P->T_0 / P->T_s), p1 = 6e5;
    /* choked at and below b_cr: K p_up, independent of the downstream pressure (exact) */
    CHECK(sp_orifice_flow(P, p1, 0.1 * p1) == K * p1, "choked flow");
    CHECK(sp_orifice_flow(P, p1, P->b_cr * p1) == K * p1, "choked at b_cr");
    /* continuous at b_cr and r_lam: a step of 1e-9 in the ratio moves the flow by at most the
     * slope (<= 60 K p1 per unit ratio in the laminar region) times 1e-9, plus rounding */
    for (int k = 0; k < 2; k++) {
        double r = k == 0 ? P->b_cr : P->r_lam;
        double lo = sp_orifice_flow(P, p1, (r - 1e-9) * p1), hi = sp_orifice_flow(P, p1, (r + 1e-9) * p1);
        CHECK(fabs(hi - lo) < 1e-7 * K * p1, "continuous at ratio %g: %.3e vs %.3e", r, lo, hi);
    }
    /* zero at zero drop, odd under reversal (exactly, by construction), linear near zero drop */
    CHECK(sp_orifice_flow(P, p1, p1) == 0.0, "no flow at zero pressure drop");
    for (double r = 0.05; r < 1.0; r += 0.0371) {
        double q = sp_orifice_flow(P, p1, r * p1), q_rev = sp_orifice_flow(P, r * p1, p1);
        CHECK(q == -q_rev && q > 0, "odd symmetry at ratio %g", r);
    }
    double q1 = sp_orifice_flow(P, p1, p1 - 10), q2 = sp_orifice_flow(P, p1, p1 - 20);
    CHECK(fabs(q2 - 2 * q1) < 1e-12 * fabs(q2), "laminar: linear in the drop");
    /* the valve: closed centre, directions, saturation, supply flow */
    double mp, mn, ms, pp = 4.4e5, pn = 3.6e5;
    sp_valve_flows(P, &PHYS, 0.0, pp, pn, &mp, &mn, &ms);
    CHECK(mp == 0 && mn == 0 && ms == 0, "closed at u = 0");
    sp_valve_flows(P, &PHYS, 0.5 * P->u_max, pp, pn, &mp, &mn, &ms);
    CHECK(mp == 0.5 * sp_orifice_flow(P, P->p_s, pp) && mn == -0.5 * sp_orifice_flow(P, pn, P->p_atm) && ms == mp,
          "u > 0: p fed from the supply, n exhausts");
    sp_valve_flows(P, &PHYS, -2 * P->u_max, pp, pn, &mp, &mn, &ms);
    CHECK(mn == sp_orifice_flow(P, P->p_s, pn) && mp == -sp_orifice_flow(P, pp, P->p_atm) && ms == mn,
          "u < -u_max: saturated, n fed, p exhausts");
    sp_valve_flows(P, &PHYS, P->u_max, P->p_s, P->p_atm, &mp, &mn, &ms);
    CHECK(mp == 0 && mn == 0, "no flow at the saturation pressures");
    sp_valve_flows(P, &PHYS, P->u_max, P->p_s + 1e4, P->p_atm - 1e4, &mp, &mn, &ms);
    CHECK(mp < 0 && mn > 0 && ms < 0, "reverse flows beyond the saturation pressures");
}

/* The joint stops (docs/model.md 6.1) at a pose where every joint is beyond its limit (the limits
 * set below the home pose's joint angles, about 0.5 rad): the wrench sp_joint_stops adds is minus
 * the gradient of the stops' potential V = sum 1/2 k_joint e^2, by central differences of V over
 * a translation and a rotation of the platform (p, R perturbed directly, no Euler angles); its
 * forces have no axial part; the damper's moment follows the angle's rate; the initial state at
 * such a pose0 is an equilibrium held partly by the stops; indicators and flags follow the angles. */
static double stop_potential(const SP_Params *P, const SP_Geometry *G, const double p[3], const double R[3][3]) {
    double V = 0.0;
    for (int i = 0; i < SP_NLEGS; i++) {
        double Rb[3], D[3];
        sp_matvec3(R, G->b[i], Rb);
        for (int c = 0; c < 3; c++) D[c] = p[c] + Rb[c] - G->a[i][c];
        double d = sqrt(sp_dot(D, D));
        double cA = D[2] / d, cB = (R[0][2] * D[0] + R[1][2] * D[1] + R[2][2] * D[2]) / d;
        double eA = acos(cA) - P->theta_A_max, eB = acos(cB) - P->theta_B_max;
        if (eA > 0) V += 0.5 * P->k_joint * eA * eA;
        if (eB > 0) V += 0.5 * P->k_joint * eB * eB;
    }
    return V;
}

static void rotate_about(const double R[3][3], int axis, double ang, double out[3][3]) {
    /* out = Rot(axis, ang) R, a rotation about a base axis */
    double Q[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    int a = (axis + 1) % 3, b = (axis + 2) % 3;
    Q[a][a] = cos(ang), Q[a][b] = -sin(ang), Q[b][a] = sin(ang), Q[b][b] = cos(ang);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) out[r][c] = Q[r][0] * R[0][c] + Q[r][1] * R[1][c] + Q[r][2] * R[2][c];
}

static void test_joint_stops(SP_Params P, SP_Inputs in) {
    const SP_IntParams IP = {SP_FRICTION_SMOOTH, SP_VALVE_PHYSICAL, SP_JOINT_STOPS};
    P.theta_A_max = 0.40;
    P.theta_B_max = 0.45;
    SP_Geometry G;
    sp_geometry(&P, &G);
    const double pose[6] = {0.004, -0.003, 0.6, 0.01, 0.02, -0.015};
    SP_Kin K;
    sp_ik(&G, pose, &K);
    SP_JointKin jk;
    SP_Modes M;
    memset(&M, 0, sizeof M);
    double W[6] = {0, 0, 0, 0, 0, 0}, M_A[6], M_B[6];
    double x[SP_NSTATES]; /* a state at the pose, at rest */
    memset(x, 0, sizeof x);
    for (int i = 0; i < SP_NLEGS; i++) x[SP_IDX(i, SP_K_D)] = K.d[i];
    SP_FKCache cache = {0};
    memcpy(cache.pose, pose, sizeof cache.pose);
    cache.valid = 1;
    SP_Msg msg;
    CHECK(sp_joint_kin(&P, &G, x, &cache, &jk, &msg) == SP_OK, "%s", msg.text);
    SP_ModeChange ch[SP_MAX_CHANGES];
    int changed = 0;
    int n = sp_update_modes(&P, &IP, &G, x, &jk, &M, ch, &changed);
    int all = 1;
    for (int i = 0; i < SP_NLEGS; i++) all &= M.joint_A[i] && M.joint_B[i];
    CHECK(all && n == 12 && !changed, "every joint beyond its limit is in contact (%d changes)", n);
    CHECK(ch[0].kind == SP_EV_JOINT_A_ON && ch[1].kind == SP_EV_JOINT_B_ON, "the changes are the joints'");
    double z[SP_NEVENTS];
    sp_indicators(&P, &IP, &G, &M, x, &jk, z);
    for (int i = 0; i < SP_NLEGS; i++)
        CHECK(z[SP_EV_JOINT0 + 2 * i] > 0 && z[SP_EV_JOINT0 + 2 * i + 1] > 0, "leg %d: contact indicators positive", i + 1);
    sp_joint_stops(&P, &IP, &M, &K, K.d, &jk, W, M_A, M_B);
    /* -grad V by central differences, steps of 1e-6 m and 1e-6 rad: V is smooth here (every joint
     * at least 0.05 rad beyond its limit), the truncation error is ~ h^2 V''' ~ 1e-7 of the force and
     * the rounding ~ eps V / h ~ 1e-9 of it: bound 1e-6 of the largest component */
    const double h = 1e-6, p0[3] = {pose[0], pose[1], pose[2]};
    double g[6], scale = 0;
    for (int k = 0; k < 3; k++) {
        double pp[3] = {p0[0], p0[1], p0[2]}, pm[3] = {p0[0], p0[1], p0[2]};
        pp[k] += h, pm[k] -= h;
        g[k] = -(stop_potential(&P, &G, pp, K.R) - stop_potential(&P, &G, pm, K.R)) / (2 * h);
        double Rp[3][3], Rm[3][3];
        rotate_about(K.R, k, h, Rp);
        rotate_about(K.R, k, -h, Rm);
        g[3 + k] = -(stop_potential(&P, &G, p0, Rp) - stop_potential(&P, &G, p0, Rm)) / (2 * h);
    }
    for (int k = 0; k < 6; k++) scale = fmax(scale, fabs(g[k]));
    CHECK(scale > 1e3, "the stops push (|grad V| = %g)", scale);
    for (int k = 0; k < 6; k++)
        CHECK(fabs(W[k] - g[k]) <= 1e-6 * scale, "stop wrench %d: %.12g vs -dV %.12g", k, W[k], g[k]);
    for (int i = 0; i < SP_NLEGS; i++) {
        double eA = acos(jk.c_A[i]) - P.theta_A_max;
        CHECK(fabs(M_A[i] - P.k_joint * eA) <= 1e-9 * M_A[i], "leg %d: tau_A = k e at rest", i + 1);
    }
    /* one joint alone: its force on the platform has no axial part */
    SP_Modes one;
    memset(&one, 0, sizeof one);
    one.joint_A[2] = 1;
    double W1[6] = {0, 0, 0, 0, 0, 0};
    sp_joint_stops(&P, &IP, &one, &K, K.d, &jk, W1, M_A, M_B);
    CHECK(fabs(sp_dot(W1, K.s[2])) <= 1e-12 * sqrt(sp_dot(W1, W1)) && sp_dot(W1, W1) > 0, "axial part of the force");
    /* the damper: with a rate the moment grows by c_joint e_dot */
    jk.c_A_dot[2] = -0.1; /* the angle grows at 0.1 / sin(theta) rad/s */
    double W2[6] = {0, 0, 0, 0, 0, 0}, MA2[6], MB2[6];
    sp_joint_stops(&P, &IP, &one, &K, K.d, &jk, W2, MA2, MB2);
    double sn = sqrt(1 - jk.c_A[2] * jk.c_A[2]);
    CHECK(fabs(MA2[2] - M_A[2] - P.c_joint * 0.1 / sn) <= 1e-9 * MA2[2], "damper: %g vs %g", MA2[2] - M_A[2],
          P.c_joint * 0.1 / sn);
    /* jointModel = free: no wrench, indicators 1 */
    const SP_IntParams FREE = {SP_FRICTION_SMOOTH, SP_VALVE_PHYSICAL, SP_JOINT_FREE};
    double W3[6] = {0, 0, 0, 0, 0, 0};
    sp_joint_stops(&P, &FREE, &M, &K, K.d, &jk, W3, MA2, MB2);
    sp_indicators(&P, &FREE, &G, &M, x, NULL, z);
    CHECK(W3[0] == 0 && W3[5] == 0 && MA2[0] == 0 && z[SP_EV_JOINT0] == 1.0 && z[SP_NEVENTS - 1] == 1.0, "free joints");
    /* the joint indicators need the kinematics: NULL with the stops is not finite, and refused */
    sp_indicators(&P, &IP, &G, &M, x, NULL, z);
    CHECK(sp_check_indicators(z, &msg) == SP_DOMAIN, "joint indicators without kinematics");
    /* pose0 beyond the limits: the initial state is an equilibrium held partly by the stops (the
     * limits 2e-4 rad below the pose's smallest angles: stop moments ~100 N.m, which the chambers
     * can balance; 0.05 rad would need 30 kN.m) */
    static const double home[6] = {0, 0, 0.6, 0, 0, 0}; /* every leg's angles alike by symmetry */
    memcpy(P.pose0, home, sizeof P.pose0);
    sp_ik(&G, home, &K);
    double minA = 10, minB = 10;
    for (int i = 0; i < SP_NLEGS; i++) {
        double nB = K.R[0][2] * K.s[i][0] + K.R[1][2] * K.s[i][1] + K.R[2][2] * K.s[i][2];
        minA = fmin(minA, acos(K.s[i][2])), minB = fmin(minB, acos(nB));
    }
    P.theta_A_max = minA - 2e-4;
    P.theta_B_max = minB - 2e-4;
    sp_geometry(&P, &G);
    double x0[SP_NSTATES];
    SP_FKCache c0 = {0};
    CHECK(sp_initial_state(&P, &IP, &G, &in, x0, &c0, &msg) == SP_OK, "%s", msg.text);
    SP_FKCache c1 = c0;
    CHECK(sp_joint_kin(&P, &G, x0, &c1, &jk, &msg) == SP_OK, "%s", msg.text);
    sp_initial_modes(&P, &IP, &G, x0, &jk, &M);
    SP_Eval ev;
    CHECK(sp_eval(&P, &IP, &G, &M, &in, x0, &c0, &ev, &msg) == SP_OK, "%s", msg.text);
    double worst = 0;
    for (int k = 0; k < SP_NSTATES; k++) worst = fmax(worst, fabs(ev.dx[k]));
    /* the rounding of forces ~1e3 N on the pistons' 1 kg and the platform's 50 kg: ~1e-9 */
    CHECK(worst < 1e-8, "at rest on the stops: largest derivative %g", worst);
    CHECK(ev.out.M_A[0] > 0 && ev.out.M_B[0] > 0, "the stops carry at rest");
}

int main(void) {
    SP_Params P;
    SP_Inputs in;
    defaults(&P, &in);
    test_params(P);
    test_geometry(&P);
    test_jacobian(&P);
    test_fk(&P);
    test_cond1();
    test_friction_and_stops(&P);
    test_equilibrium(P, in, "home");
    {
        SP_Params Q = P;
        SP_Inputs j = in;
        Q.pose0[0] = 0.03;
        Q.pose0[3] = 0.1;
        Q.pose0[4] = -0.08;
        Q.pose0[5] = 0.12;
        Q.c_B[0] = 0.02;
        Q.c_B[2] = 0.05;
        j.F_ext[0] = 30;
        j.M_ext[2] = 5;
        test_equilibrium(Q, j, "tilted, offset c.g., external wrench");
    }
    test_pneumatics_eq61(P, in);
    test_domain(P, in);
    test_valve(&P);
    test_stick_slip(P, in);
    test_indicators_and_rhs_eval(P, in);
    test_nonfinite_refused(P, in);
    test_joint_stops(P, in);
    return check_summary();
}
