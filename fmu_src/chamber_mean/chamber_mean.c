/* The paper's chamber model (docs/model.md 8): the differential pressure p_d is the state, the
 * mean pressure p_m is held fixed (p_p = p_m + p_d / 2, p_n = p_m - p_d / 2) and p_d obeys eq. 53
 * minus eq. 54. The default FMU, StewartPneumatic, links this unit. */
#include <math.h>
#include <stdio.h>

#include "chamber.h"

void sp_chamber_pressures(const SP_Params *P, const double *xl, double *p_p, double *p_n, double *p_d) {
    *p_d = xl[SP_K_P_D];
    *p_p = P->p_m + *p_d / 2;
    *p_n = P->p_m - *p_d / 2;
}

void sp_chamber_rates(const SP_Params *P, double p_p, double p_n, double v_p, double v_n,
                      double x_pos_dot, double mdot_p, double mdot_n, double *dxl) {
    /* eq. 54 minus eq. 53 with the valve's mass flows (docs/model.md 8); with valveModel 1,
     * mdot_p = -mdot_n = k_v V and this is exactly the paper's (and eq. 61's) expression */
    dxl[SP_K_P_D] = -P->gamma1 * P->A_pn * (p_p / v_p + p_n / v_n) * x_pos_dot +
                    P->gamma1 * P->R_g * P->T_s * (mdot_p / v_p - mdot_n / v_n);
}

void sp_chamber_initial(const SP_Params *P, double p_d, double *xl) {
    (void)P;
    xl[SP_K_P_D] = p_d;
}

/* p_p + p_n = 2 p_m: either chamber holds at most 2 p_m inside the domain */
double sp_chamber_p_max(const SP_Params *P) { return 2 * P->p_m; }

void sp_chamber_floor_reason(const SP_Params *P, const SP_IntParams *IP, int leg, const double *xl,
                             char *text, size_t size) {
    (void)IP;
    double p_d = xl[SP_K_P_D];
    snprintf(text, size,
             "end of the model's domain: leg %d chamber pressure %s fell to %.4g Pa (p_floor = 0.01 "
             "p_atm; p_d = %.6g Pa). The load on this leg (about A_pn p_d = %.5g N) exceeds what the "
             "chambers can carry: the valve holds |F| <= A_pn (p_s - p_atm) = %.5g N, the closed "
             "chambers |F| < 2 A_pn p_m = %.5g N (docs/model.md 8.4). Reduce the payload or the "
             "external wrench, or raise p_s, p_m or A_pn",
             leg + 1, p_d > 0 ? "p_n" : "p_p", P->p_m - fabs(p_d) / 2, p_d, P->A_pn * p_d,
             P->A_pn * (P->p_s - P->p_atm), 2 * P->A_pn * P->p_m);
}
