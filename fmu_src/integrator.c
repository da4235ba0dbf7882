/* Embedded CVODE integrator for Co-Simulation (see integrator.h). */
#include "integrator.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#define SP_MAX_EVENTS_PER_STEP 10000 /* beyond this a communication step is a Zeno cascade */
/* internal step size, in units of the fastest time scale, below which a failure is terminal */
#define SP_H_COLLAPSE 1e-6

struct SP_Integrator {
    SUNContext ctx;
    void *cvode;
    N_Vector y, abstol;
    SUNMatrix A;
    SUNLinearSolver LS;
    const SP_ModelRef *m; /* the model of the current sp_integrate call */
    SP_Eval ev;
    SP_Status rhs_status;
    SP_Msg rhs_msg;
    int rhs_failed;      /* the right-hand side failed at least once in this call */
    int rhs_failed_step; /* ... in the current internal step */
    SP_Msg rhs_fail_msg; /* why, the last time */
    char cvode_msg[256];
};

static int rhs(realtype t, N_Vector y, N_Vector ydot, void *ud) {
    (void)t;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    I->rhs_status = sp_eval(m->P, m->IP, m->G, m->M, m->in, NV_DATA_S(y), m->fk, &I->ev, &I->rhs_msg);
    if (I->rhs_status != SP_OK) { /* recoverable: CVODE retries with a smaller step */
        I->rhs_failed = 1;
        I->rhs_failed_step = 1;
        I->rhs_fail_msg = I->rhs_msg;
        return 1;
    }
    memcpy(NV_DATA_S(ydot), I->ev.dx, sizeof I->ev.dx);
    return 0;
}

static int roots(realtype t, N_Vector y, realtype *g, void *ud) {
    (void)t;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    I->rhs_status = sp_eval(m->P, m->IP, m->G, m->M, m->in, NV_DATA_S(y), m->fk, &I->ev, &I->rhs_msg);
    if (I->rhs_status != SP_OK) return -1;
    memcpy(g, I->ev.z, sizeof I->ev.z);
    return 0;
}

/* CVODE's messages go to the instance (and from there to the FMI logger), never to stderr. */
static void on_error(int code, const char *module, const char *function, char *msg, void *ud) {
    SP_Integrator *I = (SP_Integrator *)ud;
    snprintf(I->cvode_msg, sizeof I->cvode_msg, "%.180s (%.20s, %.30s, flag %d)", msg, module, function, code);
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
        I->cvode = CVodeCreate(CV_BDF, I->ctx);
        ok = I->y && I->abstol && I->cvode;
    }
    if (ok) {
        N_VConst(0.0, I->y);
        N_VConst(1.0, I->abstol);
        ok = CVodeInit(I->cvode, rhs, 0.0, I->y) == CV_SUCCESS &&
             CVodeSetUserData(I->cvode, I) == CV_SUCCESS &&
             CVodeSetErrHandlerFn(I->cvode, on_error, I) == CV_SUCCESS &&
             CVodeRootInit(I->cvode, SP_NEVENTS, roots) == CV_SUCCESS &&
             CVodeSetNoInactiveRootWarn(I->cvode) == CV_SUCCESS;
    }
    if (ok) {
        I->A = SUNDenseMatrix(SP_NSTATES, SP_NSTATES, I->ctx);
        I->LS = I->A ? SUNLinSol_Dense(I->y, I->A, I->ctx) : NULL;
        ok = I->LS && CVodeSetLinearSolver(I->cvode, I->LS, I->A) == CV_SUCCESS;
    }
    if (!ok) {
        snprintf(msg->text, sizeof msg->text, "could not set up CVODE");
        sp_integrator_free(I);
        return SP_DOMAIN;
    }
    *out = I;
    return SP_OK;
}

void sp_integrator_free(SP_Integrator *I) {
    if (!I) return;
    if (I->cvode) CVodeFree(&I->cvode);
    if (I->LS) SUNLinSolFree(I->LS);
    if (I->A) SUNMatDestroy(I->A);
    if (I->y) N_VDestroy(I->y);
    if (I->abstol) N_VDestroy(I->abstol);
    if (I->ctx) SUNContext_Free(&I->ctx);
    free(I);
}

void sp_work_budget(const SP_Params *P, const SP_SolverParams *sp, double h, SP_WorkBudget *budget) {
    const double tau = sp_fastest_time_scale(P);
    double n = SP_MIN_STEPS_PER_CALL + SP_STEPS_PER_TAU * h / tau;
    if (sp->h_max > 0) n += h / sp->h_max;
    budget->max_steps = n < SP_MAX_STEPS_PER_CALL ? (long)ceil(n) : SP_MAX_STEPS_PER_CALL;
    budget->h_collapse = SP_H_COLLAPSE * tau;
}

SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       const SP_WorkBudget *budget, double x[SP_NSTATES], double t0, double t1,
                       SP_StepInfo *info, SP_Msg *msg) {
    double x0[SP_NSTATES];
    SP_Modes M0 = *m->M;
    SP_FKCache fk0 = *m->fk;
    memcpy(x0, x, sizeof x0);
    info->n_events = 0;
    info->n_steps = 0;
    info->terminal = 0;
    I->m = m;
    I->cvode_msg[0] = '\0';
    I->rhs_status = SP_OK;
    I->rhs_failed = 0;
    for (int k = 0; k < SP_NSTATES; k++) NV_Ith_S(I->abstol, k) = sp->atol * m->nominal[k];

    double t = t0;
    SP_Status st = SP_OK;
    /* One internal step per CVode call (CV_ONE_STEP), so that the budget is counted here and a
     * collapse of the step size is seen at once. */
    while (t < t1 && st == SP_OK) {
        memcpy(NV_DATA_S(I->y), x, SP_NSTATES * sizeof(double));
        if (CVodeReInit(I->cvode, t, I->y) != CV_SUCCESS ||
            CVodeSVtolerances(I->cvode, sp->rtol, I->abstol) != CV_SUCCESS ||
            CVodeSetMaxStep(I->cvode, sp->h_max > 0 ? sp->h_max : 0.0) != CV_SUCCESS ||
            CVodeSetStopTime(I->cvode, t1) != CV_SUCCESS) {
            snprintf(msg->text, sizeof msg->text, "CVODE rejected the solver settings: %.260s",
                     I->cvode_msg[0] ? I->cvode_msg : "invalid tolerance or step");
            st = SP_DOMAIN;
            break;
        }
        realtype tret = t;
        int flag = CV_SUCCESS;
        for (;;) {
            if (info->n_steps >= budget->max_steps) {
                snprintf(msg->text, sizeof msg->text,
                         "work budget exhausted at t = %.12g s: %ld internal steps, the budget of this "
                         "communication step, did not reach its end (a smaller step may)",
                         (double)tret, budget->max_steps);
                st = SP_DOMAIN;
                break;
            }
            I->rhs_failed_step = 0;
            flag = CVode(I->cvode, t1, I->y, &tret, CV_ONE_STEP);
            if (flag < 0) {
                realtype h_cur = 0;
                CVodeGetCurrentStep(I->cvode, &h_cur);
                /* the model cannot be evaluated even with CVODE's smallest steps, or CVODE gave up
                 * with a collapsed step: the trajectory has left the model's domain
                 * (docs/model.md 11, 12), which no smaller step cures */
                int rhs_end = I->rhs_status != SP_OK &&
                              (flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR || flag == CV_REPTD_RHSFUNC_ERR ||
                               flag == CV_UNREC_RHSFUNC_ERR || flag == CV_RTFUNC_FAIL);
                info->terminal = rhs_end || fabs((double)h_cur) < budget->h_collapse;
                if (rhs_end)
                    snprintf(msg->text, sizeof msg->text, "the model cannot be evaluated beyond t = %.9g s: %.200s",
                             (double)tret, I->rhs_msg.text);
                else if (I->rhs_failed)
                    snprintf(msg->text, sizeof msg->text, "CVODE failed at t = %.12g s (internal step %.3g s): "
                             "%.150s (%.80s)", (double)tret, (double)h_cur, I->rhs_fail_msg.text, I->cvode_msg);
                else
                    snprintf(msg->text, sizeof msg->text, "CVODE failed at t = %.12g s (internal step %.3g s): %.230s",
                             (double)tret, (double)h_cur, I->cvode_msg[0] ? I->cvode_msg : "unknown error");
                st = info->terminal ? SP_END : SP_DOMAIN;
                break;
            }
            info->n_steps++;
            realtype h_last = 0;
            CVodeGetLastStep(I->cvode, &h_last);
            if (I->rhs_failed_step && fabs((double)h_last) < budget->h_collapse) {
                /* the model failed beyond t and the step size collapsed: the trajectory runs
                 * into the edge of the domain at t, which no smaller communication step gets
                 * past */
                snprintf(msg->text, sizeof msg->text,
                         "the trajectory leaves the model's domain at t = %.12g s (internal step collapsed "
                         "to %.3g s): %.200s", (double)tret, (double)h_last, I->rhs_fail_msg.text);
                info->terminal = 1;
                st = SP_END;
                break;
            }
            if (flag == CV_ROOT_RETURN || flag == CV_TSTOP_RETURN) break;
        }
        if (st != SP_OK) break;
        memcpy(x, NV_DATA_S(I->y), SP_NSTATES * sizeof(double));
        t = (flag == CV_ROOT_RETURN) ? (double)tret : t1;
        if (flag == CV_ROOT_RETURN && sp_domain_indicator(m->P, x) <= SP_DOMAIN_END_TOL) {
            /* z_dom reached 0: the end of the model's domain (docs/model.md 7.3, 11) */
            SP_Msg reason;
            sp_domain_reason(m->P, x, &reason);
            snprintf(msg->text, sizeof msg->text, "at t = %.9g s, %.460s", t, reason.text);
            info->terminal = 1;
            st = SP_END;
            break;
        }
        if (flag == CV_ROOT_RETURN) {
            if (++info->n_events > SP_MAX_EVENTS_PER_STEP) {
                snprintf(msg->text, sizeof msg->text,
                         "more than %d events in one communication step ending at t = %.9g s (a Zeno "
                         "cascade?)", SP_MAX_EVENTS_PER_STEP, t1);
                info->terminal = 1; /* a Zeno point: smaller steps only get closer to it */
                st = SP_END;
                break;
            }
            SP_ModeChange ch[SP_MAX_CHANGES];
            int states_changed = 0;
            int n = sp_update_modes(m->P, m->IP, x, m->M, ch, &states_changed);
            if (m->on_change)
                for (int k = 0; k < n && k < SP_MAX_CHANGES; k++) m->on_change(m->ctx, t, &ch[k]);
        }
    }
    if (st != SP_OK) {
        memcpy(x, x0, sizeof x0);
        *m->M = M0;
        *m->fk = fk0;
    }
    I->m = NULL;
    return st;
}
