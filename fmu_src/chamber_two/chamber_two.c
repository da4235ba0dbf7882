/* The two-chamber model (docs/model.md 8.5): both chamber pressures are states, each obeying its
 * own adiabatic energy balance, eqs. 53-54 as printed, with the valve's mass flows; the mean
 * pressure is free. StewartPneumaticTwoChamber links this unit instead of chamber_mean.c. */
#include <stdio.h>

#include "chamber.h"

void sp_chamber_pressures(const SP_Params *P, const double *xl, double *p_p, double *p_n, double *p_d) {
    (void)P;
    *p_p = xl[SP_K_P_P];
    *p_n = xl[SP_K_P_N];
    *p_d = *p_p - *p_n; /* eq. 60 */
}

void sp_chamber_rates(const SP_Params *P, double p_p, double p_n, double v_p, double v_n,
                      double x_pos_dot, double mdot_p, double mdot_n, double *dxl) {
    const double RT = P->R_g * P->T_s;
    dxl[SP_K_P_P] = P->gamma1 / v_p * (RT * mdot_p - p_p * P->A_pn * x_pos_dot); /* eq. 53 */
    dxl[SP_K_P_N] = P->gamma1 / v_n * (RT * mdot_n + p_n * P->A_pn * x_pos_dot); /* eq. 54 */
}

void sp_chamber_initial(const SP_Params *P, double p_d, double *xl) {
    /* p_m is the initial mean pressure: at t = 0 both FMUs are in the same state */
    xl[SP_K_P_P] = P->p_m + p_d / 2;
    xl[SP_K_P_N] = P->p_m - p_d / 2;
}

/* a chamber is filled to p_s at most (beyond: transient overshoot, docs/model.md 8.4), and starts
 * at up to 2 p_m */
double sp_chamber_p_max(const SP_Params *P) { return P->p_s > 2 * P->p_m ? P->p_s : 2 * P->p_m; }

void sp_chamber_floor_reason(const SP_Params *P, const SP_IntParams *IP, int leg, const double *xl,
                             char *text, size_t size) {
    double p_p = xl[SP_K_P_P], p_n = xl[SP_K_P_N], p_d = p_p - p_n;
    int n = p_n < p_p; /* the emptied chamber */
    if (IP->valveModel == SP_VALVE_PAPER)
        snprintf(text, size,
                 "end of the model's domain: leg %d chamber pressure %s fell to %.4g Pa (p_floor = 0.01 "
                 "p_atm; p_p = %.6g Pa, p_n = %.6g Pa). valveModel = 1, the paper's ideal flow source, "
                 "draws k_v |V| from the exhausting chamber whatever its pressure, so a valve held open "
                 "empties it (docs/model.md 8); valveModel = 2, the physical valve, cannot. Use valveModel "
                 "= 2 or a smaller command",
                 leg + 1, n ? "p_n" : "p_p", n ? p_n : p_p, p_p, p_n);
    else
        snprintf(text, size,
                 "end of the model's domain: leg %d chamber pressure %s fell to %.4g Pa (p_floor = 0.01 "
                 "p_atm; p_p = %.6g Pa, p_n = %.6g Pa). The load on this leg (about A_pn (p_p - p_n) = "
                 "%.5g N) exceeds what the chambers can carry: the valve holds |F| <= A_pn (p_s - p_atm) "
                 "= %.5g N (docs/model.md 8.4, 8.5). Reduce the payload or the external wrench, or raise "
                 "p_s or A_pn",
                 leg + 1, n ? "p_n" : "p_p", n ? p_n : p_p, p_p, p_n, P->A_pn * p_d,
                 P->A_pn * (P->p_s - P->p_atm));
}
