/* Embedded integrators for Co-Simulation (see integrator.h): SUNDIALS ARKODE (ERKStep,
 * ARKStep) and CVODE behind one sp_integrate. */
#include "integrator.h"
#include "linalg.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

/* internal step size, in units of the fastest time scale, below which a failure is terminal */
#define SP_H_COLLAPSE 1e-6
/* run_method's failures besides SUNDIALS' own flags */
#define RUN_SETUP (-100)    /* the method could not be created */
#define RUN_SETTINGS (-101) /* it rejected the solver settings */
#define RUN_RHS_END (-200)  /* the model cannot be evaluated even with the method's smallest steps */
#define RUN_BUDGET (-300)   /* the work budget is used up */
#define RUN_COLLAPSE (-400) /* the model failed and the step collapsed below h_collapse */

/* The explicit pair and the implicit table (ARKODE's built-in Butcher tables). */
#define SP_ERK_TABLE ARKODE_BOGACKI_SHAMPINE_4_2_3
#define SP_DIRK_TABLE ARKODE_ARK324L2SA_DIRK_4_2_3

/* The cached Jacobian is recomputed after this many implicit internal steps, whatever happens
 * (ARKODE asks for a new one by itself when Newton converges badly). */
#define SP_JAC_MAX_AGE 200

/* At-rest shortcut: a step is skipped (x unchanged) when no state would change by more than
 * SP_REST_FRAC of its error weight rtol |x_k| + atol_k over the step, to first order:
 * |dx_k| (t1 - t0) <= SP_REST_FRAC (rtol |x_k| + atol_k) for every k. With 1e-6 the skipped
 * change is a millionth of what the solver itself may get wrong in one step. */
#define SP_REST_FRAC 1e-6

/* auto: an explicit communication step that needs more model evaluations than
 * SP_AUTO_MAX_RHS << backoff is taken as stiffness-bound (its step held by stability, not
 * accuracy: a 1 ms step at the default parameters needs 4..30), and the next step is implicit.
 * The implicit method stays for SP_AUTO_HOLD communication steps, then explicit is tried again
 * (backoff = 0), unless an implicit step costs as many evaluations as the explicit step that
 * caused the switch: then implicit does not pay, explicit comes back at once and the threshold
 * doubles (backoff + 1, at most SP_AUTO_MAX_BACKOFF), so that the two do not alternate. */
#define SP_AUTO_MAX_RHS 60
#define SP_AUTO_HOLD 50
#define SP_AUTO_MAX_BACKOFF 6
/* auto, explicit active: the explicit method may use at most this share of a call's work budget;
 * beyond it the step is stiffness-bound beyond doubt, and the implicit method finishes it from
 * the last explicit step with the rest of the budget (the switch rule above then makes implicit
 * the method of the next steps). */
#define SP_AUTO_EXPLICIT_SHARE 0.5

struct SP_Integrator {
    SUNContext ctx;
    void *cvode, *erk, *ark; /* created on first use */
    N_Vector y, abstol, ele, ewt; /* ele, ewt: the last step's local error estimate and weights */
    SUNMatrix A_cv, A_ark;
    SUNLinearSolver LS_cv, LS_ark;
    const SP_ModelRef *m; /* the model of the current sp_integrate call */
    SP_Carry *carry;      /* and its carry */
    int jac_calls;        /* Jacobian requests in the current call */
    int J_saved;          /* J_backup holds the carry's J of t0 */
    double J_backup[SP_NSTATES * SP_NSTATES];
    SP_Eval ev;
    /* ev is rhs()'s evaluation at ev_x in the modes ev_modes (0: ev is something else) */
    int ev_x_valid;
    double ev_x[SP_NSTATES];
    SP_Modes ev_modes;
    SP_Status rhs_status;
    SP_Msg rhs_msg;
    int rhs_failed;      /* the right-hand side failed at least once in this call */
    int rhs_failed_step; /* ... in the current internal step */
    SP_Msg rhs_fail_msg; /* why, the last time */
    double h_fail;       /* the internal step size at the last failure or collapse */
    char sun_msg[256];
    SP_IntStats stats;
};

static int same_modes(const SP_Modes *a, const SP_Modes *b) {
    for (int i = 0; i < SP_NLEGS; i++)
        if (a->slip[i] != b->slip[i] || a->lower[i] != b->lower[i] || a->upper[i] != b->upper[i] ||
            a->joint_A[i] != b->joint_A[i] || a->joint_B[i] != b->joint_B[i])
            return 0;
    return 1;
}

static int rhs(realtype t, N_Vector y, N_Vector ydot, void *ud) {
    (void)t;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    /* the evaluation at this very state and modes is at hand (the method's first call at the
     * communication point after at_rest_now's, say): the same bits as a new one */
    if (I->ev_x_valid && memcmp(I->ev_x, NV_DATA_S(y), sizeof I->ev_x) == 0 && same_modes(&I->ev_modes, m->M)) {
        I->stats.rhs_reused++;
        memcpy(NV_DATA_S(ydot), I->ev.dx, sizeof I->ev.dx);
        return 0;
    }
    I->stats.rhs++;
    I->rhs_status = sp_eval_rhs(m->P, m->IP, m->G, m->M, m->in, NV_DATA_S(y), m->fk, &I->ev, &I->rhs_msg);
    I->ev_x_valid = I->rhs_status == SP_OK;
    if (I->ev_x_valid) {
        memcpy(I->ev_x, NV_DATA_S(y), sizeof I->ev_x);
        I->ev_modes = *m->M;
    }
    if (I->rhs_status != SP_OK) { /* recoverable: the method retries with a smaller step */
        I->rhs_failed = 1;
        I->rhs_failed_step = 1;
        I->rhs_fail_msg = I->rhs_msg;
        return 1;
    }
    memcpy(NV_DATA_S(ydot), I->ev.dx, sizeof I->ev.dx);
    return 0;
}

/* Are the leg lengths of x and y the same to a tenth of forward kinematics' tolerance? The joints'
 * cosines are functions of the pose alone, which forward kinematics solves to SP_FK_TOL on the leg
 * lengths (whatever the warm start puts inside it): a pose solved for leg lengths that close to x's
 * is as much x's as a new solve would be (an explicit step's last stage and its end point, say,
 * which differ in the last bits). */
static int same_legs(const double x[SP_NSTATES], const double y[SP_NSTATES]) {
    for (int i = 0; i < SP_NLEGS; i++)
        if (!(fabs(x[SP_IDX(i, SP_K_D)] - y[SP_IDX(i, SP_K_D)]) <= 0.1 * SP_FK_TOL)) return 0;
    return 1;
}

/* Root location (of a friction event, say) evaluates the indicators at states near the last
 * evaluation's: a joint's indicator then needs no pose of its own when it is farther from zero
 * than its cosine can move between the two states. The pose moves by (dp, dphi) = J^-1 (d_x - d_ev)
 * to first order (J's factors at the evaluation's pose are the warm start's memo), the leg vector
 * D_i by at most |dp| + r_B |dphi|, its unit vector s_i by twice that over d_i, c_A by as much and
 * c_B by |dphi| more; twice that (for the second-order rest, |dq|^2, negligible for the at most
 * 1e-4 m of leg length accepted here) bounds the change. 1 when every joint's indicator at the
 * evaluation is farther from zero than the bound: its value there has the sign it has at x, which
 * is all root finding uses of an indicator that does not change sign (it does not enter the
 * location of another's root), so the run is the one a pose solved at x would give. */
static int joints_far(const SP_Integrator *I, const SP_ModelRef *m, const double x[SP_NSTATES]) {
    const SP_FKMemo *memo = &m->fk->memo;
    if (!memo->valid || memcmp(memo->q, I->ev.out.pose, sizeof memo->q) != 0) return 0;
    double dq[6], dd = 0.0;
    for (int i = 0; i < SP_NLEGS; i++) {
        dq[i] = x[SP_IDX(i, SP_K_D)] - I->ev_x[SP_IDX(i, SP_K_D)];
        dd = fmax(dd, fabs(dq[i]));
    }
    if (!(dd <= 1e-4)) return 0;
    sp_lu6_solve(memo->LU, memo->piv, dq);
    const double dp = sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2]);
    const double dphi = sqrt(dq[3] * dq[3] + dq[4] * dq[4] + dq[5] * dq[5]);
    const double d_lo = m->P->d_min - SP_D_MARGIN * (m->P->d_max - m->P->d_min);
    const double bound = 2.0 * (2.0 * (dp + m->P->r_B * dphi) / d_lo + dphi) + 1e-12;
    if (!(bound < 1e-3)) return 0;
    const SP_JointKin *jk = &I->ev.jk;
    for (int i = 0; i < SP_NLEGS; i++)
        if (!(fabs(jk->c_A[i] - m->G->cos_max[0]) > bound && fabs(jk->c_B[i] - m->G->cos_max[1]) > bound)) return 0;
    return 1;
}

/* Event indicators (docs/model.md 7.3): the friction, end-stop and domain ones straight from the
 * state; the joints' (jointModel = stops) from the pose of the last evaluation if it was at this
 * very state (an explicit step's last stage is its end point), else from forward kinematics on a
 * copy of the warm start, so that the right-hand side's warm start stays as it was. */
static int roots(realtype t, N_Vector y, realtype *g, void *ud) {
    (void)t;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    const double *x = NV_DATA_S(y);
    I->stats.roots++;
    SP_JointKin jk;
    const SP_JointKin *pj = NULL;
    if (m->IP->jointModel == SP_JOINT_STOPS) {
        if (I->ev_x_valid && (same_legs(I->ev_x, x) || joints_far(I, m, x))) {
            pj = &I->ev.jk;
            I->stats.roots_reused++;
        } else {
            SP_FKCache fk = *m->fk;
            I->stats.roots_fk++;
            if (sp_joint_cosines(m->P, m->G, x, &fk, &jk, &I->rhs_msg) != SP_OK) {
                I->rhs_status = SP_DOMAIN;
                return -1;
            }
            pj = &jk;
        }
    }
    sp_indicators(m->P, m->IP, m->G, m->M, x, pj, g);
    if (sp_check_indicators(g, &I->rhs_msg) == SP_OK) return 0;
    I->rhs_status = SP_DOMAIN;
    return -1;
}

/* Jacobian for ARKStep's Newton iteration: the carried one at the first request of a
 * communication step (if it was computed in the same modes and is not too old), otherwise
 * forward differences of the right-hand side, column by column, with the increment
 * sqrt(eps) max(|y_j|, nominal_j), forward kinematics polished to rounding (SP_FKCache.tight)
 * so the quotients are not dominated by the FK tolerance. The new one is carried on. */
static int jac(realtype t, N_Vector y, N_Vector fy, SUNMatrix Jm, void *ud, N_Vector t1, N_Vector t2,
               N_Vector t3) {
    (void)t;
    (void)t1;
    (void)t2;
    (void)t3;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    SP_Carry *c = I->carry;
    double *J = SM_DATA_D(Jm);
    if (++I->jac_calls == 1 && c->jac_valid && c->jac_age < SP_JAC_MAX_AGE && same_modes(&c->jac_modes, m->M)) {
        memcpy(J, c->J, sizeof c->J);
        return 0;
    }
    I->stats.jacs++;
    I->ev_x_valid = 0; /* I->ev is overwritten below */
    double yp[SP_NSTATES];
    const double *y0 = NV_DATA_S(y), *f0 = NV_DATA_S(fy);
    memcpy(yp, y0, sizeof yp);
    SP_FKCache fk = *m->fk;
    fk.tight = 1;
    for (int j = 0; j < SP_NSTATES; j++) {
        double inc = sqrt(DBL_EPSILON) * fmax(fabs(y0[j]), m->nominal[j]);
        yp[j] = y0[j] + inc;
        inc = yp[j] - y0[j]; /* the increment actually represented */
        I->stats.rhs++;
        if (sp_eval_rhs(m->P, m->IP, m->G, m->M, m->in, yp, &fk, &I->ev, &I->rhs_msg) != SP_OK) {
            I->rhs_status = SP_DOMAIN;
            return 1; /* recoverable: ARKODE reduces the step */
        }
        for (int i = 0; i < SP_NSTATES; i++) J[j * SP_NSTATES + i] = (I->ev.dx[i] - f0[i]) / inc;
        yp[j] = y0[j];
    }
    if (!I->J_saved) {
        memcpy(I->J_backup, c->J, sizeof c->J);
        I->J_saved = 1;
    }
    memcpy(c->J, J, sizeof c->J);
    c->jac_valid = 1;
    c->jac_age = 0;
    c->jac_modes = *m->M;
    return 0;
}

/* SUNDIALS' messages go to the instance (and from there to the FMI logger), never to stderr. */
static void on_error(int code, const char *module, const char *function, char *msg, void *ud) {
    SP_Integrator *I = (SP_Integrator *)ud;
    snprintf(I->sun_msg, sizeof I->sun_msg, "%.180s (%.20s, %.30s, flag %d)", msg, module, function, code);
}

void sp_carry_init(SP_Carry *c) { memset(c, 0, sizeof *c); }

int sp_check_carry(int method, const SP_Carry *c, SP_Msg *msg) {
    SP_Msg why;
    if (!(method >= SP_CS_METHOD_MIN && method <= SP_CS_METHOD_MAX))
        snprintf(msg->text, sizeof msg->text, "cs.method %d is not one of %d..%d", method, SP_CS_METHOD_MIN,
                 SP_CS_METHOD_MAX);
    else if (!(c->h_next >= 0 && isfinite(c->h_next)))
        snprintf(msg->text, sizeof msg->text, "the carried step size %g is not finite and >= 0", c->h_next);
    else if (!(c->active == 0 || c->active == SP_CS_EXPLICIT || c->active == SP_CS_IMPLICIT))
        snprintf(msg->text, sizeof msg->text, "auto's active method %d is not 0, %d (explicit) or %d (implicit)",
                 c->active, SP_CS_EXPLICIT, SP_CS_IMPLICIT);
    else if (!(c->hold >= 0 && c->hold <= SP_AUTO_HOLD) || c->expl_rhs < 0 ||
             !(c->backoff >= 0 && c->backoff <= SP_AUTO_MAX_BACKOFF))
        snprintf(msg->text, sizeof msg->text,
                 "auto's state (hold %d, explicit evaluations %d, backoff %d) is out of range (0..%d, >= 0, 0..%d)",
                 c->hold, c->expl_rhs, c->backoff, SP_AUTO_HOLD, SP_AUTO_MAX_BACKOFF);
    else if (!(c->jac_valid == 0 || c->jac_valid == 1) || c->jac_age < 0)
        snprintf(msg->text, sizeof msg->text, "the cached Jacobian's flag %d or age %ld is invalid", c->jac_valid,
                 c->jac_age);
    else if (c->jac_valid && sp_check_modes(&c->jac_modes, &why) != 0)
        snprintf(msg->text, sizeof msg->text, "the modes of the cached Jacobian: %.400s", why.text);
    else {
        for (int k = 0; c->jac_valid && k < SP_NSTATES * SP_NSTATES; k++)
            if (!isfinite(c->J[k])) {
                snprintf(msg->text, sizeof msg->text, "the cached Jacobian's entry (%d, %d) = %g is not finite",
                         k % SP_NSTATES + 1, k / SP_NSTATES + 1, c->J[k]);
                return -1;
            }
        return 0;
    }
    return -1;
}

void sp_work_budget(const SP_Params *P, const SP_SolverParams *sp, double h, SP_WorkBudget *budget) {
    const double tau = sp_fastest_time_scale(P);
    double n = SP_MIN_STEPS_PER_CALL + SP_STEPS_PER_TAU * h / tau;
    if (sp->h_max > 0) n += h / sp->h_max;
    budget->max_steps = n < SP_MAX_STEPS_PER_CALL ? (long)ceil(n) : SP_MAX_STEPS_PER_CALL;
    budget->max_evals = SP_MAX_EVALS_PER_CALL;
    budget->h_collapse = SP_H_COLLAPSE * tau;
}

SP_Status sp_integrator_new(SP_Integrator **out, SP_Msg *msg) {
    SP_Integrator *I = (SP_Integrator *)calloc(1, sizeof *I);
    *out = NULL;
    if (!I) {
        snprintf(msg->text, sizeof msg->text, "out of memory");
        return SP_DOMAIN;
    }
    int ok = SUNContext_Create(NULL, &I->ctx) == 0;
    if (ok) {
        I->y = N_VNew_Serial(SP_NSTATES, I->ctx);
        I->abstol = N_VNew_Serial(SP_NSTATES, I->ctx);
        /* fused vector operations: a linear combination of the stages in one pass instead of a
         * chain of scale and axpy calls (the methods' vectors are clones of y and inherit it) */
        ok = I->y && I->abstol && N_VEnableFusedOps_Serial(I->y, SUNTRUE) == 0;
        I->ele = ok ? N_VClone(I->y) : NULL;
        I->ewt = ok ? N_VClone(I->y) : NULL;
        ok = ok && I->ele && I->ewt;
    }
    if (!ok) {
        snprintf(msg->text, sizeof msg->text, "could not set up SUNDIALS");
        sp_integrator_free(I);
        return SP_DOMAIN;
    }
    N_VConst(0.0, I->y);
    N_VConst(1.0, I->abstol);
    *out = I;
    return SP_OK;
}

/* The method objects, created on first use (an instance that never uses a method pays nothing
 * for it). Returns 0 on failure. */
static int ensure_cvode(SP_Integrator *I) {
    if (I->cvode) return 1;
    I->cvode = CVodeCreate(CV_BDF, I->ctx);
    int ok = I->cvode && CVodeInit(I->cvode, rhs, 0.0, I->y) == CV_SUCCESS &&
             CVodeSetUserData(I->cvode, I) == CV_SUCCESS &&
             CVodeSetErrHandlerFn(I->cvode, on_error, I) == CV_SUCCESS &&
             CVodeRootInit(I->cvode, SP_NEVENTS, roots) == CV_SUCCESS &&
             CVodeSetNoInactiveRootWarn(I->cvode) == CV_SUCCESS;
    if (ok) {
        I->A_cv = SUNDenseMatrix(SP_NSTATES, SP_NSTATES, I->ctx);
        I->LS_cv = I->A_cv ? SUNLinSol_Dense(I->y, I->A_cv, I->ctx) : NULL;
        ok = I->LS_cv && CVodeSetLinearSolver(I->cvode, I->LS_cv, I->A_cv) == CV_SUCCESS;
    }
    return ok;
}

static int ensure_erk(SP_Integrator *I) {
    if (I->erk) return 1;
    I->erk = ERKStepCreate(rhs, 0.0, I->y, I->ctx);
    return I->erk && ERKStepSetUserData(I->erk, I) == ARK_SUCCESS &&
           ERKStepSetErrHandlerFn(I->erk, on_error, I) == ARK_SUCCESS &&
           ERKStepSetTableNum(I->erk, SP_ERK_TABLE) == ARK_SUCCESS &&
           ERKStepRootInit(I->erk, SP_NEVENTS, roots) == ARK_SUCCESS &&
           ERKStepSetNoInactiveRootWarn(I->erk) == ARK_SUCCESS;
}

static int ensure_ark(SP_Integrator *I) {
    if (I->ark) return 1;
    I->ark = ARKStepCreate(NULL, rhs, 0.0, I->y, I->ctx);
    int ok = I->ark && ARKStepSetUserData(I->ark, I) == ARK_SUCCESS &&
             ARKStepSetErrHandlerFn(I->ark, on_error, I) == ARK_SUCCESS &&
             ARKStepSetTableNum(I->ark, SP_DIRK_TABLE, ARKODE_ERK_NONE) == ARK_SUCCESS &&
             ARKStepRootInit(I->ark, SP_NEVENTS, roots) == ARK_SUCCESS &&
             ARKStepSetNoInactiveRootWarn(I->ark) == ARK_SUCCESS;
    if (ok) {
        I->A_ark = SUNDenseMatrix(SP_NSTATES, SP_NSTATES, I->ctx);
        I->LS_ark = I->A_ark ? SUNLinSol_Dense(I->y, I->A_ark, I->ctx) : NULL;
        ok = I->LS_ark && ARKStepSetLinearSolver(I->ark, I->LS_ark, I->A_ark) == ARK_SUCCESS &&
             ARKStepSetJacFn(I->ark, jac) == ARK_SUCCESS;
    }
    return ok;
}

void sp_integrator_free(SP_Integrator *I) {
    if (!I) return;
    if (I->cvode) CVodeFree(&I->cvode);
    if (I->erk) ERKStepFree(&I->erk);
    if (I->ark) ARKStepFree(&I->ark);
    if (I->LS_cv) SUNLinSolFree(I->LS_cv);
    if (I->A_cv) SUNMatDestroy(I->A_cv);
    if (I->LS_ark) SUNLinSolFree(I->LS_ark);
    if (I->A_ark) SUNMatDestroy(I->A_ark);
    if (I->y) N_VDestroy(I->y);
    if (I->abstol) N_VDestroy(I->abstol);
    if (I->ele) N_VDestroy(I->ele);
    if (I->ewt) N_VDestroy(I->ewt);
    if (I->ctx) SUNContext_Free(&I->ctx);
    free(I);
}

void sp_integrator_stats(const SP_Integrator *I, SP_IntStats *s) { *s = I->stats; }

/* Is flag a failure of the model function (SUNDIALS' flags for it, CVODE's and ARKODE's)? */
static int rhs_failure(const SP_Integrator *I, int method, int flag) {
    if (flag >= 0 || I->rhs_status == SP_OK) return 0;
    if (method == SP_CS_BDF)
        return flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR || flag == CV_REPTD_RHSFUNC_ERR ||
               flag == CV_UNREC_RHSFUNC_ERR || flag == CV_RTFUNC_FAIL;
    return flag == ARK_RHSFUNC_FAIL || flag == ARK_FIRST_RHSFUNC_ERR || flag == ARK_REPTD_RHSFUNC_ERR ||
           flag == ARK_UNREC_RHSFUNC_ERR || flag == ARK_RTFUNC_FAIL;
}

/* One internal step of the method (ONE_STEP mode: CVODE and ARKODE return after every step,
 * at the stop time t1 or at a root); *h_cur: the step size it would try next, *h_last: the one
 * it took. CV_ROOT_RETURN == ARK_ROOT_RETURN == 2, CV_TSTOP_RETURN == ARK_TSTOP_RETURN == 1. */
static int one_step(SP_Integrator *I, int method, double t1, realtype *tr, realtype *h_cur, realtype *h_last) {
    int flag;
    if (method == SP_CS_BDF) {
        flag = CVode(I->cvode, t1, I->y, tr, CV_ONE_STEP);
        CVodeGetCurrentStep(I->cvode, h_cur);
        CVodeGetLastStep(I->cvode, h_last);
    } else if (method == SP_CS_EXPLICIT) {
        flag = ERKStepEvolve(I->erk, t1, I->y, tr, ARK_ONE_STEP);
        ERKStepGetCurrentStep(I->erk, h_cur);
        ERKStepGetLastStep(I->erk, h_last);
    } else {
        flag = ARKStepEvolve(I->ark, t1, I->y, tr, ARK_ONE_STEP);
        ARKStepGetCurrentStep(I->ark, h_cur);
        ARKStepGetLastStep(I->ark, h_last);
    }
    return flag;
}

/* The first step of the next communication step, from a step of size h_last just taken. What
 * ARKODE proposes after the last step of a communication step is clipped to what was left of it
 * (the stop time): carried as the next step's first step, that cut every next step in two, 0.23 +
 * 0.77 ms, 0.77 + 0.23 ms, ... where the method can often take it whole (4 model evaluations
 * instead of 7). So the proposal is made here from the largest step of the run, its local error
 * estimate and weights (ARKODE's), as eta = safety (bias dsm)^(-1/(p+2)), p the embedded order, at
 * most the growth factor, with ARKODE's default safety, bias and growth. The exponent is the
 * cautious one: the error estimate of the explicit pair grows as h^(p+1) only while h is well
 * inside the stability region of the 230 Hz piston modes; near its edge (about 1 ms) it grows
 * faster, and the asymptotic 1/(p+1) proposed 1 ms steps that failed the error test in the
 * default scenario's calm phases (measured: 9.2 model evaluations per step against 7.9 with
 * 1/(p+2), and 8.6 with the clipped proposal). Only the first step is chosen here; every step is
 * accepted or rejected, and every later one chosen, by ARKODE. last_step_error gives dsm right
 * after the step (ARKODE keeps only the last step's estimate), first_step_proposal the step size
 * once the run is over; 0 if unavailable. */
#define SP_H_SAFETY 0.96
#define SP_H_BIAS 1.5
#define SP_H_GROWTH 20.0
static double last_step_error(SP_Integrator *I, int method) {
    int ok = method == SP_CS_EXPLICIT
                 ? ERKStepGetEstLocalErrors(I->erk, I->ele) == ARK_SUCCESS &&
                       ERKStepGetErrWeights(I->erk, I->ewt) == ARK_SUCCESS
                 : ARKStepGetEstLocalErrors(I->ark, I->ele) == ARK_SUCCESS &&
                       ARKStepGetErrWeights(I->ark, I->ewt) == ARK_SUCCESS;
    return ok ? N_VWrmsNorm(I->ele, I->ewt) : -1.0;
}

static double first_step_proposal(double h, double dsm) {
    if (!(h > 0 && dsm >= 0)) return 0.0;
    const int p = 2; /* embedded order of both tables (SP_ERK_TABLE, SP_DIRK_TABLE: *_4_2_3) */
    double eta = SP_H_GROWTH;
    if (dsm > 0) eta = fmin(SP_H_GROWTH, SP_H_SAFETY * pow(SP_H_BIAS * dsm, -1.0 / (p + 2)));
    return isfinite(eta) && eta > 0 ? eta * h : 0.0;
}

/* Model evaluations so far (right-hand sides, Jacobian columns included, and root functions):
 * what the work budget's max_evals counts. */
static long evals_done(const SP_Integrator *I) { return I->stats.rhs + I->stats.roots; }

/* One integration run of a method from (t, y) towards t1, stopping at the first root, one
 * internal step at a time so that the work budget (at most `budget` steps, and evals_done(I)
 * below `evals_limit`) is counted here and a collapse of the step size is seen at once. Returns a RUN_* failure, another SUNDIALS
 * failure (< 0), 2 at a root, otherwise t1 reached; the time reached; *nst counts the internal
 * steps, *h_next the step size the method proposes next. I->h_fail: the step size at a failure. */
static int run_method(SP_Integrator *I, int method, const SP_SolverParams *sp, const SP_WorkBudget *wb,
                      double t, double t1, double h0, long budget, long evals_limit, double *tret, long *nst,
                      double *h_next) {
    int flag = 0;
    long n = 0;
    realtype tr = t, hc = 0.0, hl = 0.0;
    double best_h = 0.0, best_dsm = -1.0; /* the largest step of the run and its error estimate */
    double hmax = sp->h_max > 0 ? sp->h_max : 0.0;
    if (method == SP_CS_BDF) {
        if (!ensure_cvode(I)) return RUN_SETUP;
        if (CVodeReInit(I->cvode, t, I->y) != CV_SUCCESS ||
            CVodeSVtolerances(I->cvode, sp->rtol, I->abstol) != CV_SUCCESS ||
            CVodeSetMaxStep(I->cvode, hmax) != CV_SUCCESS || CVodeSetStopTime(I->cvode, t1) != CV_SUCCESS)
            return RUN_SETTINGS;
    } else if (method == SP_CS_EXPLICIT) {
        if (!ensure_erk(I)) return RUN_SETUP;
        if (ERKStepReInit(I->erk, rhs, t, I->y) != ARK_SUCCESS ||
            ERKStepSVtolerances(I->erk, sp->rtol, I->abstol) != ARK_SUCCESS ||
            ERKStepSetInitStep(I->erk, h0) != ARK_SUCCESS || ERKStepSetMaxStep(I->erk, hmax) != ARK_SUCCESS ||
            ERKStepSetStopTime(I->erk, t1) != ARK_SUCCESS)
            return RUN_SETTINGS;
    } else {
        if (!ensure_ark(I)) return RUN_SETUP;
        if (ARKStepReInit(I->ark, NULL, rhs, t, I->y) != ARK_SUCCESS ||
            ARKStepSVtolerances(I->ark, sp->rtol, I->abstol) != ARK_SUCCESS ||
            ARKStepSetInitStep(I->ark, h0) != ARK_SUCCESS || ARKStepSetMaxStep(I->ark, hmax) != ARK_SUCCESS ||
            ARKStepSetStopTime(I->ark, t1) != ARK_SUCCESS)
            return RUN_SETTINGS;
    }
    for (;;) {
        if (n >= budget || evals_done(I) >= evals_limit) {
            flag = RUN_BUDGET;
            break;
        }
        I->rhs_failed_step = 0;
        flag = one_step(I, method, t1, &tr, &hc, &hl);
        if (flag < 0) {
            I->h_fail = fabs((double)hc);
            if (rhs_failure(I, method, flag)) flag = RUN_RHS_END;
            break;
        }
        n++;
        if (method != SP_CS_BDF && fabs((double)hl) >= best_h) {
            best_h = fabs((double)hl);
            best_dsm = last_step_error(I, method);
        }
        if (I->rhs_failed_step && fabs((double)hl) < wb->h_collapse) {
            /* the model failed beyond tr and the step size collapsed: the trajectory runs into
             * the edge of the domain at tr, which no smaller communication step gets past */
            I->h_fail = fabs((double)hl);
            flag = RUN_COLLAPSE;
            break;
        }
        if (flag == CV_ROOT_RETURN || flag == CV_TSTOP_RETURN) break;
    }
    if (method == SP_CS_BDF) {
        long nl = 0, nje = 0;
        CVodeGetNumLinSolvSetups(I->cvode, &nl);
        CVodeGetNumJacEvals(I->cvode, &nje);
        I->stats.lin_setups += nl;
        I->stats.jacs += nje;
    } else if (method == SP_CS_IMPLICIT) {
        long nl = 0;
        ARKStepGetNumLinSolvSetups(I->ark, &nl);
        I->stats.lin_setups += nl;
        I->carry->jac_age += n;
    }
    if (flag == CV_TSTOP_RETURN && method != SP_CS_BDF) {
        double hp = first_step_proposal(best_h, best_dsm);
        if (hp > hc) hc = hp;
    }
    I->stats.steps += n;
    *nst = n;
    *tret = (double)tr;
    *h_next = (double)hc;
    return flag;
}

/* The at-rest shortcut (SP_REST_FRAC): 1 when nothing would move over the step. */
static int at_rest_now(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp, const SP_Eval *ev0,
                       const double x[SP_NSTATES], double h) {
    /* first the rows that need no evaluation: x_pos' = x_pos_dot (0 while stuck) and d' = d_dot */
    for (int i = 0; i < SP_NLEGS; i++) {
        int stuck = m->IP->frictionModel == SP_FRICTION_STICK_SLIP && m->M->slip[i] == 0;
        int kx = SP_IDX(i, SP_K_X_POS), kd = SP_IDX(i, SP_K_D);
        double vx = stuck ? 0.0 : x[SP_IDX(i, SP_K_X_POS_DOT)], vd = x[SP_IDX(i, SP_K_D_DOT)];
        if (!(fabs(vx) * h <= SP_REST_FRAC * (sp->rtol * fabs(x[kx]) + sp->atol * m->nominal[kx])) ||
            !(fabs(vd) * h <= SP_REST_FRAC * (sp->rtol * fabs(x[kd]) + sp->atol * m->nominal[kd])))
            return 0;
    }
    /* the evaluation at x: the caller's, or a new one; either is then the method's first */
    if (ev0) {
        I->ev = *ev0;
    } else {
        I->stats.rhs++;
        if (sp_eval_rhs(m->P, m->IP, m->G, m->M, m->in, x, m->fk, &I->ev, &I->rhs_msg) != SP_OK) return 0;
    }
    memcpy(I->ev_x, x, sizeof I->ev_x);
    I->ev_modes = *m->M;
    I->ev_x_valid = 1;
    for (int k = 0; k < SP_NSTATES; k++) {
        double w = sp->rtol * fabs(x[k]) + sp->atol * m->nominal[k];
        if (!(fabs(I->ev.dx[k]) * h <= SP_REST_FRAC * w)) return 0;
    }
    return 1;
}

SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       const SP_MethodParams *mp, SP_Carry *c, const SP_Eval *ev0,
                       double x[SP_NSTATES], double t0, double t1, SP_StepInfo *info, SP_Msg *msg) {
    double x0[SP_NSTATES];
    SP_Modes M0 = *m->M;
    SP_FKCache fk0 = *m->fk;
    memcpy(x0, x, sizeof x0);
    memset(info, 0, sizeof *info);
    I->m = m;
    I->carry = c;
    I->jac_calls = 0;
    I->J_saved = 0;
    I->sun_msg[0] = '\0';
    I->rhs_status = SP_OK;
    I->rhs_failed = 0;
    I->ev_x_valid = 0;
    I->stats.calls++;
    for (int k = 0; k < SP_NSTATES; k++) NV_Ith_S(I->abstol, k) = sp->atol * m->nominal[k];

    if (at_rest_now(I, m, sp, ev0, x, t1 - t0)) {
        info->at_rest = 1;
        I->stats.rest_shortcuts++;
        I->m = NULL;
        return SP_OK;
    }
    /* the carry of t0, restored on failure (J only if it was replaced: J_backup) */
    const double h_next0 = c->h_next;
    const int active0 = c->active, hold0 = c->hold, jac_valid0 = c->jac_valid, expl_rhs0 = c->expl_rhs,
              backoff0 = c->backoff;
    const long jac_age0 = c->jac_age;
    const SP_Modes jac_modes0 = c->jac_modes;

    int method = mp->method;
    if (method == SP_CS_AUTO) method = c->active == SP_CS_IMPLICIT ? SP_CS_IMPLICIT : SP_CS_EXPLICIT;
    const SP_WorkBudget *wb = &mp->budget;
    long rhs_before = I->stats.rhs;
    const long evals0 = evals_done(I);
    const long explicit_evals = (long)(SP_AUTO_EXPLICIT_SHARE * (double)wb->max_evals);
    int run = method; /* the method integrating now (explicit falls back to bdf or implicit, below) */
    const long explicit_budget = (long)(SP_AUTO_EXPLICIT_SHARE * (double)wb->max_steps);
    double t = t0, h_last = 0.0;
    double h0 = (c->h_next > 0 && c->h_next < t1 - t0) ? c->h_next : t1 - t0;
    SP_Status st = SP_OK;
    while (t < t1) {
        memcpy(NV_DATA_S(I->y), x, SP_NSTATES * sizeof(double));
        double tret = t;
        long nst = 0;
        if (h0 > t1 - t) h0 = t1 - t;
        const int auto_explicit = mp->method == SP_CS_AUTO && run == SP_CS_EXPLICIT;
        int flag = run_method(I, run, sp, wb, t, t1, h0,
                              (auto_explicit ? explicit_budget : wb->max_steps) - info->n_steps,
                              evals0 + (auto_explicit ? explicit_evals : wb->max_evals), &tret, &nst, &h_last);
        info->n_steps += nst;
        if (flag == RUN_BUDGET && auto_explicit) {
            /* explicit's share used up (SP_AUTO_EXPLICIT_SHARE): implicit goes on from the last
             * explicit step (an accepted step, no root before it), its initial step estimated */
            memcpy(x, NV_DATA_S(I->y), SP_NSTATES * sizeof(double));
            t = tret;
            run = SP_CS_IMPLICIT;
            h0 = 0.0;
            continue;
        }
        if (flag == RUN_RHS_END && run == SP_CS_EXPLICIT) {
            /* ERKStep cannot retry a step whose stage left the model's domain (a trial stage far
             * into a stiff end stop, say): CVODE redoes this stretch from its start (t, x: the
             * communication point or the last event), with its own step-size recovery and the
             * end-of-domain handling below */
            run = SP_CS_BDF;
            I->rhs_status = SP_OK;
            I->sun_msg[0] = '\0';
            continue;
        }
        if (flag == RUN_SETUP || flag == RUN_SETTINGS) {
            snprintf(msg->text, sizeof msg->text, "%s: %.260s",
                     flag == RUN_SETUP ? "could not set up the integrator" : "the integrator rejected the solver settings",
                     I->sun_msg[0] ? I->sun_msg : "invalid tolerance or step");
            st = SP_DOMAIN;
            break;
        }
        if (flag == RUN_BUDGET) {
            snprintf(msg->text, sizeof msg->text,
                     "work budget exhausted at t = %.12g s: %ld internal steps and %ld model evaluations (the "
                     "budget of this communication step: %ld and %ld) did not reach its end (a smaller step may)",
                     tret, info->n_steps, evals_done(I) - evals0, wb->max_steps, wb->max_evals);
            st = SP_DOMAIN;
            break;
        }
        if (flag == RUN_RHS_END) {
            /* the model cannot be evaluated even with the method's smallest steps: the trajectory
             * has left the model's domain (docs/model.md 11), which no smaller step cures */
            snprintf(msg->text, sizeof msg->text, "the model cannot be evaluated beyond t = %.9g s: %.200s", tret,
                     I->rhs_msg.text);
            st = SP_END;
            break;
        }
        if (flag == RUN_COLLAPSE) {
            snprintf(msg->text, sizeof msg->text,
                     "the trajectory leaves the model's domain at t = %.12g s (internal step collapsed to %.3g s): "
                     "%.200s", tret, I->h_fail, I->rhs_fail_msg.text);
            st = SP_END;
            break;
        }
        if (flag < 0) {
            /* the method gave up with a collapsed step: the trajectory ends there (docs/model.md
             * 11, 12), no smaller communication step cures it; otherwise one may */
            if (I->rhs_failed)
                snprintf(msg->text, sizeof msg->text, "integration failed at t = %.12g s (internal step %.3g s): "
                         "%.300s (%.120s)", tret, I->h_fail, I->rhs_fail_msg.text, I->sun_msg);
            else
                snprintf(msg->text, sizeof msg->text, "integration failed at t = %.12g s (internal step %.3g s): %.230s",
                         tret, I->h_fail, I->sun_msg[0] ? I->sun_msg : "unknown error");
            st = I->h_fail < wb->h_collapse ? SP_END : SP_DOMAIN;
            break;
        }
        memcpy(x, NV_DATA_S(I->y), SP_NSTATES * sizeof(double));
        t = (flag == 2) ? tret : t1;
        if (flag == 2 && sp_domain_indicator(m->P, x) <= SP_DOMAIN_END_TOL) {
            /* z_dom reached 0: the end of the model's domain (docs/model.md 7.3, 11) */
            SP_Msg reason;
            sp_domain_reason(m->P, m->IP, x, &reason);
            snprintf(msg->text, sizeof msg->text, "at t = %.9g s, %.460s", t, reason.text);
            st = SP_END;
            break;
        }
        if (flag == 2 && mp->stop_at_event) {
            /* the caller handles the event (Event Mode): stop at it, modes as before it */
            info->stopped_at_event = 1;
            info->t_end = t;
            break;
        }
        if (flag == 2) {
            if (++info->n_events > SP_MAX_EVENTS_PER_STEP) {
                snprintf(msg->text, sizeof msg->text,
                         "more than %d events in one communication step ending at t = %.9g s (a Zeno "
                         "cascade?)", SP_MAX_EVENTS_PER_STEP, t1);
                st = SP_END; /* a Zeno point: smaller steps only get closer to it */
                break;
            }
            SP_ModeChange ch[SP_MAX_CHANGES];
            int states_changed = 0;
            SP_JointKin jk; /* the joints at the event (a copy of the warm start, as in roots) */
            const SP_JointKin *pj = NULL;
            if (m->IP->jointModel == SP_JOINT_STOPS) {
                SP_FKCache fk = *m->fk;
                SP_Msg why;
                if (sp_joint_kin(m->P, m->G, x, &fk, &jk, &why) != SP_OK) {
                    snprintf(msg->text, sizeof msg->text, "at the event at t = %.9g s: %.400s", t, why.text);
                    st = SP_END; /* the event point itself is at the edge of the workspace */
                    break;
                }
                pj = &jk;
            }
            int n = sp_update_modes(m->P, m->IP, m->G, x, pj, m->M, ch, &states_changed);
            if (m->on_change)
                for (int k = 0; k < n && k < SP_MAX_CHANGES; k++) m->on_change(m->ctx, t, &ch[k]);
            if (h_last > 0) h0 = h_last;
        }
    }
    if (st != SP_OK) {
        memcpy(x, x0, sizeof x0);
        *m->M = M0;
        *m->fk = fk0;
        if (I->J_saved) memcpy(c->J, I->J_backup, sizeof c->J);
        c->h_next = h_next0;
        c->active = active0;
        c->hold = hold0;
        c->expl_rhs = expl_rhs0;
        c->backoff = backoff0;
        c->jac_valid = jac_valid0;
        c->jac_age = jac_age0;
        c->jac_modes = jac_modes0;
        I->m = NULL;
        return st;
    }
    /* the method's last evaluation, if it was at the end point in its modes (the last stage of
     * an accepted explicit or stiffly accurate step): the caller need not evaluate there again */
    if (I->ev_x_valid && memcmp(I->ev_x, x, sizeof I->ev_x) == 0 && same_modes(&I->ev_modes, m->M))
        info->ev_end = &I->ev;
    /* carried to the next communication step */
    c->h_next = run == SP_CS_BDF ? 0.0 : h_last;
    if (mp->method == SP_CS_AUTO) {
        long n_rhs = I->stats.rhs - rhs_before;
        if (method == SP_CS_EXPLICIT && n_rhs > ((long)SP_AUTO_MAX_RHS << c->backoff)) {
            c->active = SP_CS_IMPLICIT;
            c->hold = SP_AUTO_HOLD;
            c->expl_rhs = n_rhs > 1000000 ? 1000000 : (int)n_rhs;
            c->h_next = 0.0;
            I->stats.switches_to_implicit++;
            if (m->on_switch) m->on_switch(m->ctx, t1, SP_CS_IMPLICIT, n_rhs);
        } else if (method == SP_CS_IMPLICIT && (n_rhs >= c->expl_rhs || --c->hold <= 0)) {
            if (n_rhs >= c->expl_rhs) {
                if (c->backoff < SP_AUTO_MAX_BACKOFF) c->backoff++;
            } else {
                c->backoff = 0;
            }
            c->active = SP_CS_EXPLICIT;
            c->hold = 0;
            c->h_next = 0.0;
            I->stats.switches_to_explicit++;
            if (m->on_switch) m->on_switch(m->ctx, t1, SP_CS_EXPLICIT, n_rhs);
        }
    }
    I->m = NULL;
    return SP_OK;
}
