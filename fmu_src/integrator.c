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
    char cvode_msg[256];
};

static int rhs(realtype t, N_Vector y, N_Vector ydot, void *ud) {
    (void)t;
    SP_Integrator *I = (SP_Integrator *)ud;
    const SP_ModelRef *m = I->m;
    I->rhs_status = sp_eval(m->P, m->IP, m->G, m->M, m->in, NV_DATA_S(y), m->fk, &I->ev, &I->rhs_msg);
    if (I->rhs_status != SP_OK) return 1; /* recoverable: CVODE retries with a smaller step */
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
             CVodeSetNoInactiveRootWarn(I->cvode) == CV_SUCCESS &&
             CVodeSetMaxNumSteps(I->cvode, 200000) == CV_SUCCESS;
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

SP_Status sp_integrate(SP_Integrator *I, const SP_ModelRef *m, const SP_SolverParams *sp,
                       double x[SP_NSTATES], double t0, double t1, int *n_events, SP_Msg *msg) {
    double x0[SP_NSTATES];
    SP_Modes M0 = *m->M;
    SP_FKCache fk0 = *m->fk;
    memcpy(x0, x, sizeof x0);
    *n_events = 0;
    I->m = m;
    I->cvode_msg[0] = '\0';
    I->rhs_status = SP_OK;
    for (int k = 0; k < SP_NSTATES; k++) NV_Ith_S(I->abstol, k) = sp->atol * m->nominal[k];

    double t = t0;
    SP_Status st = SP_OK;
    while (t < t1) {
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
        int flag = CVode(I->cvode, t1, I->y, &tret, CV_NORMAL);
        if (flag < 0 && I->rhs_status != SP_OK &&
            (flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR || flag == CV_REPTD_RHSFUNC_ERR ||
             flag == CV_UNREC_RHSFUNC_ERR || flag == CV_RTFUNC_FAIL)) {
            /* the model cannot be evaluated even with CVODE's smallest steps: the trajectory has
             * left the model's domain (docs/model.md 11), which no smaller step cures */
            snprintf(msg->text, sizeof msg->text, "the model cannot be evaluated beyond t = %.9g s: %.200s",
                     (double)tret, I->rhs_msg.text);
            st = SP_END;
            break;
        }
        if (flag < 0) {
            if (I->rhs_status != SP_OK)
                snprintf(msg->text, sizeof msg->text, "CVODE failed at t = %.9g s: %.160s (%.100s)", (double)tret,
                         I->rhs_msg.text, I->cvode_msg);
            else
                snprintf(msg->text, sizeof msg->text, "CVODE failed at t = %.9g s: %.260s", (double)tret,
                         I->cvode_msg[0] ? I->cvode_msg : "unknown error");
            st = SP_DOMAIN;
            break;
        }
        memcpy(x, NV_DATA_S(I->y), SP_NSTATES * sizeof(double));
        t = (flag == CV_ROOT_RETURN) ? (double)tret : t1;
        if (flag == CV_ROOT_RETURN && sp_domain_indicator(m->P, x) <= SP_DOMAIN_END_TOL) {
            /* z_dom reached 0: the end of the model's domain (docs/model.md 7.3, 11) */
            SP_Msg reason;
            sp_domain_reason(m->P, x, &reason);
            snprintf(msg->text, sizeof msg->text, "at t = %.9g s, %.460s", t, reason.text);
            st = SP_END;
            break;
        }
        if (flag == CV_ROOT_RETURN) {
            if (++*n_events > SP_MAX_EVENTS_PER_STEP) {
                snprintf(msg->text, sizeof msg->text,
                         "more than %d events in one communication step ending at t = %.9g s (a Zeno "
                         "cascade?)", SP_MAX_EVENTS_PER_STEP, t1);
                st = SP_DOMAIN;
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
