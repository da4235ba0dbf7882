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

/* The work bound of one call of sp_integrate, computed in one place (sp_work_budget) and honoured
 * by every integration method: at most max_steps internal steps over the whole call (all the
 * restarts at events included). h_collapse is the internal step size below which a failure
 * means that the trajectory itself ends (it runs into the edge of the model's domain or blows
 * up), so that no smaller communication step can carry it further. */
typedef struct {
    long max_steps;
    double h_collapse;
} SP_WorkBudget;

/* What one call of sp_integrate did. terminal: it failed in a way no smaller communication step
 * can cure (see SP_WorkBudget). */
typedef struct {
    int n_events;
    long n_steps;
    int terminal;
} SP_StepInfo;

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

/* Budget: SP_STEPS_PER_TAU internal steps per fastest time scale of the model over the
 * communication step h (sp_fastest_time_scale), plus h / h_max where h_max bounds the step, plus
 * SP_MIN_STEPS_PER_CALL for the start and the restarts at events, capped at
 * SP_MAX_STEPS_PER_CALL (docs/model.md, "Work bound"). */
#define SP_STEPS_PER_TAU 10.0
#define SP_MIN_STEPS_PER_CALL 500
#define SP_MAX_STEPS_PER_CALL 5000
void sp_work_budget(const SP_Params *P, const SP_SolverParams *sp, double h, SP_WorkBudget *budget);

/* Integrates x from t0 to exactly t1, handling every state event inside, within the work
 * budget. On failure x, the modes and the FK warm start are those of t0 again, and msg says
 * why. SP_END (and info->terminal): the trajectory reached the end of the model's domain (the
 * domain indicator reached 0, the model could not be evaluated even with the smallest steps,
 * or the internal step collapsed, SP_WorkBudget.h_collapse), which no smaller communication step
 * cures; any other failure (SP_DOMAIN, e.g. the budget ran out) may be cured by a smaller step. */
SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       const SP_WorkBudget *budget, double x[SP_NSTATES], double t0, double t1,
                       SP_StepInfo *info, SP_Msg *msg);

#endif
