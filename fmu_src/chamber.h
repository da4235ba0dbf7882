/* The chamber model behind its seam (docs/model.md 8, 8.5): how a leg's pneumatic states give its
 * chamber pressures and how they evolve. Two units implement it, one per plant FMU:
 * chamber_mean/chamber_mean.c (the paper's p_d with the mean pressure fixed, the default FMU) and
 * chamber_two/chamber_two.c (p_p and p_n as states, StewartPneumaticTwoChamber). Everything else
 * (kinematics, dynamics, rod, friction, events, domain) is physics.c, the same for both. Plain C,
 * no FMI types. xl points at a leg's pneumatic states, x + SP_IDX(i, 0). */
#ifndef SP_CHAMBER_H
#define SP_CHAMBER_H

#include "physics.h"

/* The chamber pressures p_p, p_n [Pa] and the differential pressure p_d = p_p - p_n that drives
 * the piston (eq. 60); the default unit's p_d is its state itself, bit for bit. */
void sp_chamber_pressures(const SP_Params *P, const double *xl, double *p_p, double *p_n, double *p_d);

/* dxl: the pneumatic states' derivatives (eqs. 53-54) for chamber volumes v_p, v_n, piston
 * velocity x_pos_dot and the valve's mass flows into the chambers, mdot_p, mdot_n [kg/s]. */
void sp_chamber_rates(const SP_Params *P, double p_p, double p_n, double v_p, double v_n,
                      double x_pos_dot, double mdot_p, double mdot_n, double *dxl);

/* The pneumatic states of a leg at rest that carries the pressure difference p_d (section 10):
 * p_p = p_m + p_d / 2, p_n = p_m - p_d / 2. */
void sp_chamber_initial(const SP_Params *P, double p_d, double *xl);

/* The largest pressure a chamber holds in operation [Pa], for the air springs of the fastest time
 * scale (docs/model.md 12). */
double sp_chamber_p_max(const SP_Params *P);

/* The message for the end of the domain at chamber `which` (0: p_p, 1: p_n) of leg `leg` (0-based)
 * falling to p_floor (docs/model.md 11): the pressures, the load and what the user can change. */
void sp_chamber_floor_reason(const SP_Params *P, const SP_IntParams *IP, int leg, const double *xl,
                             char *text, size_t size);

#endif
