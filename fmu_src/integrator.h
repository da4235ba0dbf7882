/* Embedded integrators for Co-Simulation, all from SUNDIALS, on the physics of physics.c, with
 * root finding on the event indicators and the mode sweep of docs/model.md 7.4 at every root.
 * Plain C, no FMI types; the SUNDIALS objects are private to one SP_Integrator (one SUNContext
 * each), so instances are independent.
 *
 * Methods (cs.method, chosen per instance):
 *   SP_CS_EXPLICIT  ARKODE ERKStep, the Bogacki-Shampine 3(2) pair (adaptive explicit RK);
 *   SP_CS_IMPLICIT  ARKODE ARKStep, the ESDIRK ARK324L2SA_DIRK_4_2_3 (L-stable, order 3), Newton
 *                   with a dense linear solver and a difference-quotient Jacobian kept across
 *                   communication steps (SP_Carry.J);
 *   SP_CS_BDF       CVODE (BDF, Newton, dense; the Jacobian by CVODE's own difference quotients):
 *                   the accuracy reference;
 *   SP_CS_AUTO      explicit, switching to implicit while the explicit method is stiffness-bound
 *                   (the rule in integrator.c, "auto").
 *
 * Every call of sp_integrate starts the method afresh at t0 from x (ReInit): the result of a
 * communication step depends only on (t0, x, modes, inputs, parameters, FK warm start) and on
 * the SP_Carry it is given, which the caller keeps in its FMU state. That is what makes
 * FMU-state rollback and serialization bit for bit without serialising SUNDIALS' history. */
#ifndef SP_INTEGRATOR_H
#define SP_INTEGRATOR_H

#include "physics.h"

typedef struct SP_Integrator SP_Integrator;

/* Solver settings: tolerances and the largest internal step (0: unlimited). The absolute
 * tolerance of state k is atol * nominal[k]. */
typedef struct {
    double rtol, atol, h_max;
} SP_SolverParams;

/* Values of the cs.method enumeration (modelDescription.xml). */
typedef enum { SP_CS_AUTO = 1, SP_CS_EXPLICIT = 2, SP_CS_IMPLICIT = 3, SP_CS_BDF = 4 } SP_CSMethod;
#define SP_CS_METHOD_MIN 1
#define SP_CS_METHOD_MAX 4

/* The work bound of one call of sp_integrate, computed in one place (sp_work_budget) and honoured
 * by every method: at most max_steps internal steps over the whole call (all the restarts at
 * events and the explicit method's fallback to CVODE included). h_collapse is the internal step
 * size below which a failure means that the trajectory itself ends (it runs into the edge of the
 * model's domain or blows up), so that no smaller communication step can carry it further. */
typedef struct {
    long max_steps;
    long max_evals; /* model evaluations (right-hand sides, Jacobian columns included, and root functions) */
    double h_collapse;
} SP_WorkBudget;

#define SP_MAX_EVENTS_PER_STEP 10000 /* beyond this a communication step is a Zeno cascade */

/* Method choice, the bound on a call's work, and whether a call returns at the first state
 * event (FMI 3.0 Co-Simulation in Event Mode) instead of handling it inside. */
typedef struct {
    int method;
    SP_WorkBudget budget;
    int stop_at_event;
} SP_MethodParams;

/* What one call of sp_integrate did: the roots handled, the internal steps taken (against the
 * budget), and at_rest: the step took the at-rest shortcut (x and the modes are then unchanged,
 * bit for bit). */
typedef struct {
    int n_events;
    long n_steps;
    int at_rest;
    /* not NULL: the integrator's evaluation (sp_eval_rhs: all but the joint angles and the event
     * indicators, which sp_eval_complete adds) at the end
     * point x, in the final modes, with the instance's FK cache as it is now: bit for bit what
     * evaluating there again would give. Valid until the next call with this integrator. */
    const SP_Eval *ev_end;
    /* stop_at_event: the call stopped at the state event at t_end < t1, x there in the modes
     * before the event (sp_update_modes not applied) */
    int stopped_at_event;
    double t_end;
} SP_StepInfo;

/* What one communication step hands to the next: part of the FMU state (copied by
 * fmi2GetFMUstate, serialized field by field). No pointers. */
typedef struct {
    double h_next;  /* explicit/implicit: the step size the method proposed at the end of the
                       last communication step (0: none; the first step is then the whole step) */
    int active;     /* auto: the method of the next step (SP_CS_EXPLICIT or SP_CS_IMPLICIT) */
    int hold;       /* auto, implicit active: communication steps before explicit is tried again */
    int expl_rhs;   /* auto: model evaluations of the explicit step that caused the switch */
    int backoff;    /* auto: the switch threshold is SP_AUTO_MAX_RHS << backoff (0..SP_AUTO_MAX_BACKOFF) */
    int jac_valid;  /* J is a Jacobian of the right-hand side in the modes jac_modes */
    long jac_age;   /* internal implicit steps taken since J was computed */
    SP_Modes jac_modes;
    double J[SP_NSTATES * SP_NSTATES]; /* column-major (SUNDIALS dense layout) */
} SP_Carry;

/* Resets a carry to "nothing carried" (at initialisation and reset). */
void sp_carry_init(SP_Carry *c);
/* Could c have been handed on by sp_integrate under cs.method = method? Checks the method, the
 * auto state, the carried step and the cached Jacobian with its modes; 0 if so, else -1 and msg
 * names the first field that fails. */
int sp_check_carry(int method, const SP_Carry *c, SP_Msg *msg);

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
    /* called when auto switches method at the end of a step (may be NULL); to: SP_CS_* */
    void (*on_switch)(void *ctx, double t, int to, long rhs_evals);
} SP_ModelRef;

/* Cumulative work counters of an integrator (diagnostics for benchmarks; not model state).
 * rhs: model evaluations; rhs_reused: right-hand-side calls answered with the evaluation at hand
 * at the same state and modes (not counted in rhs); roots_reused, roots_fk: root-function calls
 * whose joint indicators (jointModel = stops) came from the evaluation at hand, and from a forward
 * kinematics of their own. */
typedef struct {
    long calls, rest_shortcuts, rhs, rhs_reused, roots, jacs, steps, lin_setups, switches_to_implicit,
        switches_to_explicit, roots_reused, roots_fk;
} SP_IntStats;

SP_Status sp_integrator_new(SP_Integrator **out, SP_Msg *msg);
void sp_integrator_free(SP_Integrator *I);
void sp_integrator_stats(const SP_Integrator *I, SP_IntStats *s);

/* Budget: SP_STEPS_PER_TAU internal steps per fastest time scale of the model over the
 * communication step h (sp_fastest_time_scale), plus h / h_max where h_max bounds the step, plus
 * SP_MIN_STEPS_PER_CALL for the start and the restarts at events, capped at
 * SP_MAX_STEPS_PER_CALL (docs/model.md, "Work bound"). */
#define SP_STEPS_PER_TAU 10.0
#define SP_MIN_STEPS_PER_CALL 500
#define SP_MAX_STEPS_PER_CALL 5000
/* ... and at most SP_MAX_EVALS_PER_CALL model evaluations: an internal step's cost varies from
 * 3 evaluations (explicit) to 40 and more (implicit with a new Jacobian), so the step count alone
 * let a call spend 600 ms (5000 CVODE steps with 170 000 evaluations and 345 000 root-function
 * calls, k_rod = 1e308). Measured in the release build at 1.1-3.2 us per evaluation (the most in
 * steps with a new Jacobian every few steps, whose perturbed states cost forward-kinematics
 * iterations), this bounds a call to about 65 ms; the most a 1 ms step of the tests and
 * benchmarks needs is far below it (docs/model.md 12). */
#define SP_MAX_EVALS_PER_CALL 20000
void sp_work_budget(const SP_Params *P, const SP_SolverParams *sp, double h, SP_WorkBudget *budget);

/* Integrates x from t0 to exactly t1 (or to the first state event, mp->stop_at_event), handling
 * every state event inside, with the method of mp
 * and the carry c (updated for the next step), within mp's work budget. ev0, if not NULL, is an
 * evaluation of the model at (x, modes, inputs) with the current FK warm start (saves one
 * evaluation). On failure x, the modes, the FK warm start and the carry are those of t0 again,
 * and msg says why. SP_END: the trajectory reached the end of the model's
 * domain (the domain indicator reached 0, the model could not be evaluated even with the
 * smallest steps, the internal step collapsed, SP_WorkBudget.h_collapse, or a Zeno cascade),
 * which no smaller communication step cures; any other failure (SP_DOMAIN, e.g. the budget ran
 * out) may be cured by a smaller step. */
SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       const SP_MethodParams *mp, SP_Carry *c, const SP_Eval *ev0,
                       double x[SP_NSTATES], double t0, double t1, SP_StepInfo *info, SP_Msg *msg);

#endif
