/* Discrete-time leg controller of the StewartPneumatic platform: the default scenario's per-leg
 * PID with leg-rate feed-forward (examples/default_scenario.py, class Gains and LegPID), as plain
 * C functions of plain structs with no FMI types. The leg references come from the plant's own
 * inverse kinematics (fmu_src/physics.c: sp_geometry, sp_ik), compiled into the controller. */
#ifndef CT_CONTROLLER_H
#define CT_CONTROLLER_H

#include "physics.h"

/* Every field is a Real parameter of controller_src/modelDescription.xml with the same name; the
 * generated variable table refers to them by offsetof and checks the count. */
typedef struct {
    double Ts;                          /* sample time [s] */
    double Kp, Ki, Kd, Tf, Kff, Tt;     /* PID + feed-forward gains (tunable) */
    double u_max;                       /* output saturation [V] */
    double r_A, r_B, theta_A, theta_B;  /* geometry as the plant's (eqs. 2-8) */
    double d_min, d_max;                /* leg length range as the plant's */
} CT_Params;

typedef struct {
    double ref[6];            /* reference pose x, y, z, alpha, beta, gamma */
    double ref_dot[6];        /* its rate (Euler-angle rates) */
    double d_meas[SP_NLEGS];  /* measured leg lengths */
} CT_Inputs;

typedef struct {
    double u[SP_NLEGS];       /* valve voltages of the last sample */
    double d_ref[SP_NLEGS];   /* leg references of the last sample */
} CT_Outputs;

/* Controller memory between samples. */
typedef struct {
    double i_term[SP_NLEGS];  /* integral (with back-calculation anti-windup) */
    double d_term[SP_NLEGS];  /* filtered derivative of the measurement */
    double y_prev[SP_NLEGS];  /* previous accepted measurement */
    int have_prev[SP_NLEGS];  /* y_prev is valid (0 at the start and after a rejected sample) */
    int meas_bad[SP_NLEGS];   /* the last sample rejected this leg's measurement */
    int ref_clipped[SP_NLEGS];/* the last sample clipped this leg's reference to the stroke */
} CT_State;

/* Changes of a leg's condition at a sample, for the log (one bit per leg). */
typedef struct {
    unsigned meas_bad_on, meas_bad_off, clip_on, clip_off;
} CT_Changes;

SP_Status ct_check_params(const CT_Params *P, SP_Msg *msg);
void ct_geometry(const CT_Params *P, SP_Geometry *G);
void ct_reset(CT_State *st);
/* Leg references d_ref (clipped to [d_min, d_max]; clipped[i] set where clipping happened) and
 * their rates d_ref_dot = J diag(I, T_w) q_dot (docs/model.md section 3) of a reference pose. */
void ct_leg_references(const CT_Params *P, const SP_Geometry *G, const double ref[6],
                       const double ref_dot[6], double d_ref[SP_NLEGS], double d_ref_dot[SP_NLEGS],
                       int clipped[SP_NLEGS]);
/* A measurement is plausible when finite and within the plant's physical range of leg lengths
 * ([d_min, d_max] widened by SP_D_MARGIN of the stroke, as the plant itself accepts). */
int ct_measurement_ok(const CT_Params *P, double d);
/* One sample: reads in, updates st, writes out. */
void ct_sample(const CT_Params *P, const SP_Geometry *G, const CT_Inputs *in, CT_State *st,
               CT_Outputs *out, CT_Changes *ch);

#endif
