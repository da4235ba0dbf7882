/* Embedded integrator for Co-Simulation: SUNDIALS CVODE (BDF, Newton, dense linear solver) on
 * the physics of physics.c, with root finding on the event indicators and the mode sweep of
 * docs/model.md 7.4 at every root. Plain C, no FMI types; the SUNDIALS objects are private to
 * one SP_Integrator (one SUNContext each), so instances are independent.
 *
 * Every call of sp_integrate starts CVODE afresh (CVodeReInit) at t0 from x: the result of a
 * communication step depends only on (t0, x, modes, inputs, parameters, FK warm start), which is
 * what makes FMU-state rollback bit-for-bit without serialising CVODE's history. */
#ifndef SP_INTEGRATOR_H
#define SP_INTEGRATOR_H

#include "physics.h"

typedef struct SP_Integrator SP_Integrator;

/* Solver settings: tolerances and the largest internal step (0: unlimited). The absolute
 * tolerance of state k is atol * nominal[k]. */
typedef struct {
    double rtol, atol, h_max;
} SP_SolverParams;

/* Everything the right-hand side needs (the integrator does not own it). */
typedef struct {
    const SP_Params *P;
    const SP_IntParams *IP;
    const SP_Geometry *G;
    const SP_Inputs *in;
    SP_Modes *M;
    SP_FKCache *fk;
    const double *nominal; /* SP_NSTATES nominal values for the absolute tolerances */
    /* called for every mode change at an event (may be NULL) */
    void (*on_change)(void *ctx, double t, const SP_ModeChange *change);
    void *ctx;
} SP_ModelRef;

SP_Status sp_integrator_new(SP_Integrator **out, SP_Msg *msg);
void sp_integrator_free(SP_Integrator *I);

/* Integrates x from t0 to exactly t1, handling every state event inside. On failure x, the
 * modes and the FK warm start are those of t0 again, and msg says why. *n_events counts the
 * roots handled. SP_END: the trajectory reached the end of the model's domain (the domain indicator
 * reached 0, or the model could not be evaluated even with the smallest steps), which no smaller
 * communication step cures; any other failure may be cured by a smaller step. */
SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       double x[SP_NSTATES], double t0, double t1, int *n_events, SP_Msg *msg);

#endif
