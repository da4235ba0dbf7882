/* The leg controller: see controller.h and examples/default_scenario.py (module docstring). */
#include "controller.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const double PI = 3.14159265358979323846;

static void set_msg(SP_Msg *msg, const char *fmt, ...) SP_PRINTF(2, 3);
static void set_msg(SP_Msg *msg, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg->text, sizeof msg->text, fmt, ap);
    va_end(ap);
}

SP_Status ct_check_params(const CT_Params *P, SP_Msg *msg) {
    const double *v = (const double *)P;
    for (size_t k = 0; k < sizeof(CT_Params) / sizeof(double); k++)
        if (!isfinite(v[k])) {
            set_msg(msg, "a parameter is not finite (field %u of the parameter set)", (unsigned)k);
            return SP_BAD_PARAM;
        }
#define REQUIRE(cond, name, why)                                                                 \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            set_msg(msg, "invalid parameter %s: %s", name, why);                                 \
            return SP_BAD_PARAM;                                                                 \
        }                                                                                        \
    } while (0)
    REQUIRE(P->Ts > 0, "Ts", "the sample time must be > 0");
    REQUIRE(P->Kp >= 0, "Kp", "the proportional gain must be >= 0");
    REQUIRE(P->Ki >= 0, "Ki", "the integral gain must be >= 0");
    REQUIRE(P->Kd >= 0, "Kd", "the derivative gain must be >= 0");
    REQUIRE(P->Tf >= 0, "Tf", "the derivative filter time constant must be >= 0");
    REQUIRE(P->Tf + P->Ts > 0, "Tf", "Tf + Ts must be > 0");
    REQUIRE(P->Kff >= 0, "Kff", "the feed-forward gain must be >= 0");
    REQUIRE(P->Tt > 0, "Tt", "the anti-windup time constant must be > 0");
    REQUIRE(P->u_max > 0, "u_max", "the output saturation must be > 0");
    /* geometry: the same conditions as the plant's sp_check_params */
    REQUIRE(P->r_A > 0, "r_A", "the base radius must be > 0");
    REQUIRE(P->r_B > 0, "r_B", "the platform radius must be > 0");
    REQUIRE(P->theta_A > 0 && P->theta_A < 2 * PI / 3, "theta_A",
            "the joint-pair separation must lie in (0, 2*pi/3) rad");
    REQUIRE(P->theta_B > 0 && P->theta_B < 2 * PI / 3, "theta_B",
            "the joint-pair separation must lie in (0, 2*pi/3) rad");
    REQUIRE(P->d_min > 0, "d_min", "the minimum leg length must be > 0");
    REQUIRE(P->d_max > P->d_min, "d_max", "d_max must be greater than d_min");
#undef REQUIRE
    return SP_OK;
}

void ct_geometry(const CT_Params *P, SP_Geometry *G) {
    /* sp_geometry reads the four geometry fields of the plant's parameter set only */
    SP_Params sp;
    memset(&sp, 0, sizeof sp);
    sp.r_A = P->r_A;
    sp.r_B = P->r_B;
    sp.theta_A = P->theta_A;
    sp.theta_B = P->theta_B;
    sp_geometry(&sp, G);
}

void ct_reset(CT_State *st) { memset(st, 0, sizeof *st); }

void ct_leg_references(const CT_Params *P, const SP_Geometry *G, const double ref[6],
                       const double ref_dot[6], double d_ref[SP_NLEGS], double d_ref_dot[SP_NLEGS],
                       int clipped[SP_NLEGS]) {
    SP_Kin K;
    sp_ik(G, ref, &K); /* eqs. 10-15, 25 */
    /* omega = T_w [alpha_dot, beta_dot, gamma_dot] for R = Rz(alpha) Ry(beta) Rx(gamma) */
    const double ca = cos(ref[3]), sa = sin(ref[3]), cb = cos(ref[4]), sb = sin(ref[4]);
    const double w[3] = {-sa * ref_dot[4] + ca * cb * ref_dot[5],
                         ca * ref_dot[4] + sa * cb * ref_dot[5],
                         ref_dot[3] - sb * ref_dot[5]};
    for (int i = 0; i < SP_NLEGS; i++) {
        /* d_dot = s_i . v + ((R b_i) x s_i) . omega (the Jacobian rows, eq. 25) */
        d_ref_dot[i] = K.J[i][0] * ref_dot[0] + K.J[i][1] * ref_dot[1] + K.J[i][2] * ref_dot[2] +
                       K.J[i][3] * w[0] + K.J[i][4] * w[1] + K.J[i][5] * w[2];
        d_ref[i] = K.d[i];
        clipped[i] = 0;
        if (d_ref[i] < P->d_min || d_ref[i] > P->d_max) {
            d_ref[i] = d_ref[i] < P->d_min ? P->d_min : P->d_max;
            d_ref_dot[i] = 0.0;
            clipped[i] = 1;
        }
    }
}

int ct_measurement_ok(const CT_Params *P, double d) {
    const double margin = SP_D_MARGIN * (P->d_max - P->d_min);
    return isfinite(d) && d >= P->d_min - margin && d <= P->d_max + margin;
}

void ct_sample(const CT_Params *P, const SP_Geometry *G, const CT_Inputs *in, CT_State *st,
               CT_Outputs *out, CT_Changes *ch) {
    double d_ref_dot[SP_NLEGS];
    int clipped[SP_NLEGS];
    memset(ch, 0, sizeof *ch);
    ct_leg_references(P, G, in->ref, in->ref_dot, out->d_ref, d_ref_dot, clipped);
    for (int i = 0; i < SP_NLEGS; i++) {
        const unsigned bit = 1u << i;
        if (clipped[i] && !st->ref_clipped[i]) ch->clip_on |= bit;
        if (!clipped[i] && st->ref_clipped[i]) ch->clip_off |= bit;
        st->ref_clipped[i] = clipped[i];
        const double y = in->d_meas[i];
        if (!ct_measurement_ok(P, y)) {
            /* fail safe: valve closed, derivative restarted at the next plausible sample */
            if (!st->meas_bad[i]) ch->meas_bad_on |= bit;
            st->meas_bad[i] = 1;
            st->have_prev[i] = 0;
            st->d_term[i] = 0.0;
            out->u[i] = 0.0;
            continue;
        }
        if (st->meas_bad[i]) ch->meas_bad_off |= bit;
        st->meas_bad[i] = 0;
        if (!st->have_prev[i]) { /* no derivative kick at the first sample */
            st->y_prev[i] = y;
            st->have_prev[i] = 1;
        }
        const double e = out->d_ref[i] - y;
        /* derivative on the measurement, Kd s / (1 + Tf s) by backward Euler */
        st->d_term[i] = (P->Tf * st->d_term[i] - P->Kd * (y - st->y_prev[i])) / (P->Tf + P->Ts);
        st->y_prev[i] = y;
        const double v = P->Kp * e + st->i_term[i] + st->d_term[i] + (P->Kff + P->Kd) * d_ref_dot[i];
        const double u = v > P->u_max ? P->u_max : (v < -P->u_max ? -P->u_max : v);
        /* integral with back-calculation anti-windup, updated after the output */
        st->i_term[i] += P->Ts * (P->Ki * e + (u - v) / P->Tt);
        out->u[i] = u;
    }
}
