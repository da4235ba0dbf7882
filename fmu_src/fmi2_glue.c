/* FMI 2.0 glue of StewartPneumatic: instance lifecycle, call-sequence checks, logging, get/set
 * through the variable table generated from modelDescription.xml, and state handling. The
 * physics lives in physics.c and knows nothing of FMI. No global mutable state: everything an
 * instance needs is in its Instance struct. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_vars.h"
#include "physics.h"

/* ---- instance ---------------------------------------------------------------------------- */

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INIT = 1 << 1,
    MODE_EVENT = 1 << 2,
    MODE_CONT = 1 << 3,
    MODE_TERMINATED = 1 << 4,
    MODE_ERROR = 1 << 5
} Mode;
#define MODE_ANY (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT | MODE_TERMINATED | MODE_ERROR)
#define MODE_AFTER_INST (MODE_INIT | MODE_EVENT | MODE_CONT | MODE_TERMINATED | MODE_ERROR)

enum { LOG_EVENTS, LOG_WARNING, LOG_DISCARD, LOG_ERROR, LOG_FATAL, LOG_ALL, LOG_NCAT };
static const char *const LOG_NAMES[LOG_NCAT] = {"logEvents",      "logStatusWarning",
                                                "logStatusDiscard", "logStatusError",
                                                "logStatusFatal", "logAll"};

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    Mode mode;
    int log_on[LOG_NCAT];
    double time;

    SP_Params P;
    SP_IntParams IP;
    SP_Inputs in;
    SP_Modes M; /* discrete state of the hybrid model */
    SP_Geometry G;
    double x[SP_NSTATES];
    SP_FKCache fk;

    int init_valid; /* x holds the initial state of the current parameters and inputs */
    int ev_valid;   /* ev/ev_status are those of the current x and inputs */
    SP_Status ev_status;
    SP_Eval ev;
    SP_Msg ev_msg;

    int joint_excursion[SP_NLEGS], stop_excursion[SP_NLEGS];
} Instance;

static const char *mode_name(Mode m) {
    switch (m) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INIT: return "InitializationMode";
    case MODE_EVENT: return "EventMode";
    case MODE_CONT: return "ContinuousTimeMode";
    case MODE_TERMINATED: return "Terminated";
    default: return "Error";
    }
}

/* ---- logging ----------------------------------------------------------------------------- */

static void log_msg(Instance *S, fmi2Status status, int cat, const char *fmt, ...)
    SP_PRINTF(4, 5);

static void log_msg(Instance *S, fmi2Status status, int cat, const char *fmt, ...) {
    if (!S->logger || !(S->log_on[cat] || S->log_on[LOG_ALL])) return;
    char raw[512], buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    /* The logger's message is a format string: escape '%'. */
    size_t j = 0;
    for (size_t i = 0; raw[i] && j + 2 < sizeof buf; i++) {
        if (raw[i] == '%') buf[j++] = '%';
        buf[j++] = raw[i];
    }
    buf[j] = '\0';
    S->logger(S->env, S->name, status, LOG_NAMES[cat], buf);
}

static int status_cat(fmi2Status st) {
    switch (st) {
    case fmi2Warning: return LOG_WARNING;
    case fmi2Discard: return LOG_DISCARD;
    case fmi2Fatal: return LOG_FATAL;
    default: return LOG_ERROR;
    }
}

/* Logs a failed call and returns its status: the single error path of the glue. */
static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...)
    SP_PRINTF(4, 5);

static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...) {
    char buf[480];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_msg(S, st, status_cat(st), "%s: %s", fn, buf);
    return st;
}

/* Every entry point starts here: a NULL instance or a call outside the allowed modes is refused
 * with fmi2Error, and the instance is left as it was. */
#define BEGIN(fn, allowed)                                                                       \
    Instance *S = (Instance *)c;                                                                 \
    if (!S) return fmi2Error;                                                                    \
    if (!(S->mode & (allowed)))                                                                  \
        return fail(S, fmi2Error, fn, "illegal call sequence: not allowed in %s",                \
                    mode_name(S->mode));

/* ---- model state ------------------------------------------------------------------------- */

static void set_start_values(Instance *S) {
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        const SP_Var *v = &SP_VARS[k];
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->P + v->pos) = v->start;
        if (v->kind == SP_VK_IPARAM) *(int *)((char *)&S->IP + v->pos) = (int)v->start;
        if (v->kind == SP_VK_INPUT) *(double *)((char *)&S->in + v->pos) = v->start;
    }
    memset(S->x, 0, sizeof S->x);
    memset(&S->M, 0, sizeof S->M);
    S->fk.valid = 0;
    S->init_valid = 0;
    S->ev_valid = 0;
    memset(S->joint_excursion, 0, sizeof S->joint_excursion);
    memset(S->stop_excursion, 0, sizeof S->stop_excursion);
}

static const SP_Var *find_var(fmi2ValueReference vr) {
    size_t lo = 0, hi = SP_NUMBER_OF_VARIABLES;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (SP_VARS[mid].vr == vr) return &SP_VARS[mid];
        if (SP_VARS[mid].vr < vr) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

/* In initialization mode the states follow from the parameters (docs/model.md section 10). */
static fmi2Status ensure_initial(Instance *S, const char *fn) {
    if (S->mode != MODE_INIT || S->init_valid) return fmi2OK;
    SP_Msg msg;
    if (sp_check_params(&S->P, &msg) != SP_OK || sp_check_int_params(&S->IP, &msg) != SP_OK)
        return fail(S, fmi2Error, fn, "%s", msg.text);
    sp_geometry(&S->P, &S->G);
    S->fk.valid = 0;
    if (sp_initial_state(&S->P, &S->G, &S->in, S->x, &S->fk, &msg) != SP_OK)
        return fail(S, fmi2Error, fn, "%s", msg.text);
    sp_initial_modes(&S->P, &S->IP, S->x, &S->M);
    S->init_valid = 1;
    S->ev_valid = 0;
    return fmi2OK;
}

/* Evaluates derivatives and outputs at the current state and inputs, once per change. */
static fmi2Status ensure_eval(Instance *S, const char *fn) {
    fmi2Status st = ensure_initial(S, fn);
    if (st != fmi2OK) return st;
    if (!S->ev_valid) {
        S->ev_status = sp_eval(&S->P, &S->IP, &S->G, &S->M, &S->in, S->x, &S->fk, &S->ev, &S->ev_msg);
        S->ev_valid = 1;
    }
    if (S->ev_status != SP_OK) return fail(S, fmi2Discard, fn, "%s", S->ev_msg.text);
    return fmi2OK;
}

/* Warnings once per excursion beyond a joint-angle limit or into an end stop (accepted states). */
static void check_excursions(Instance *S) {
    if (!S->ev_valid || S->ev_status != SP_OK) return;
    const double stroke = S->P.d_max - S->P.d_min;
    for (int i = 0; i < SP_NLEGS; i++) {
        double tA = S->ev.out.theta_A[i], tB = S->ev.out.theta_B[i];
        int joint = tA > S->P.theta_A_max || tB > S->P.theta_B_max;
        if (joint && !S->joint_excursion[i])
            log_msg(S, fmi2Warning, LOG_WARNING,
                    "t = %g s: leg %d joint angle beyond its limit (theta_A = %.4g rad, theta_A_max = "
                    "%.4g rad; theta_B = %.4g rad, theta_B_max = %.4g rad)",
                    S->time, i + 1, tA, S->P.theta_A_max, tB, S->P.theta_B_max);
        S->joint_excursion[i] = joint;
        double xp = S->x[SP_IDX(i, SP_K_X_POS)];
        int stop = xp < 0 || xp > stroke;
        if (stop && !S->stop_excursion[i])
            log_msg(S, fmi2Warning, LOG_WARNING,
                    "t = %g s: leg %d piston at its %s end stop (x_pos = %.6g m, stroke = %.6g m)",
                    S->time, i + 1, xp < 0 ? "lower" : "upper", xp, stroke);
        S->stop_excursion[i] = stop;
    }
}

/* ---- common functions -------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "?";
    if (!instanceName || !*instanceName) {
        if (logger) logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: this FMU supports Model Exchange only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, SP_MODEL_GUID) != 0) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: GUID does not match this FMU's modelDescription.xml");
        return NULL;
    }
    Instance *S = (Instance *)calloc(1, sizeof(Instance));
    char *nm = S ? (char *)malloc(strlen(instanceName) + 1) : NULL;
    if (!S || !nm) {
        free(S);
        if (logger) logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(nm, instanceName);
    S->name = nm;
    S->logger = logger;
    S->env = env;
    S->mode = MODE_INSTANTIATED;
    for (int k = LOG_WARNING; k <= LOG_FATAL; k++) S->log_on[k] = 1;
    S->log_on[LOG_EVENTS] = loggingOn ? 1 : 0;
    set_start_values(S);
    return S;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *S = (Instance *)c;
    if (!S) return;
    free(S->name);
    free(S);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MODE_ANY)
    if (nCategories == 0) {
        for (int k = 0; k < LOG_NCAT; k++) S->log_on[k] = loggingOn ? 1 : 0;
        return fmi2OK;
    }
    if (!categories) return fail(S, fmi2Error, "fmi2SetDebugLogging", "categories is NULL");
    for (size_t j = 0; j < nCategories; j++) {
        int found = 0;
        for (int k = 0; k < LOG_NCAT; k++)
            if (categories[j] && strcmp(categories[j], LOG_NAMES[k]) == 0) {
                S->log_on[k] = loggingOn ? 1 : 0;
                found = 1;
            }
        if (!found)
            return fail(S, fmi2Error, "fmi2SetDebugLogging", "unknown log category \"%s\"",
                        categories[j] ? categories[j] : "(null)");
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", MODE_INSTANTIATED)
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime))
        return fail(S, fmi2Error, "fmi2SetupExperiment", "startTime is not finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(S, fmi2Error, "fmi2SetupExperiment", "stopTime %g is before startTime %g",
                    stopTime, startTime);
    S->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MODE_INSTANTIATED)
    S->mode = MODE_INIT;
    S->init_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MODE_INIT)
    /* On failure the instance stays in initialization mode: fix the parameter and try again, or
     * call fmi2Reset. */
    fmi2Status st = ensure_eval(S, "fmi2ExitInitializationMode");
    if (st != fmi2OK) return fmi2Error;
    S->mode = MODE_EVENT;
    log_msg(S, fmi2OK, LOG_EVENTS, "initialised at rest at pose0 (%g, %g, %g, %g, %g, %g)",
            S->P.pose0[0], S->P.pose0[1], S->P.pose0[2], S->P.pose0[3], S->P.pose0[4],
            S->P.pose0[5]);
    check_excursions(S);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MODE_EVENT | MODE_CONT)
    S->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MODE_ANY)
    S->mode = MODE_INSTANTIATED;
    S->time = 0.0;
    set_start_values(S);
    return fmi2OK;
}

/* ---- getters and setters ----------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN("fmi2GetReal", MODE_AFTER_INST)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2GetReal", "NULL argument");
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return fail(S, fmi2Error, "fmi2GetReal", "unknown value reference %u", vr[k]);
        fmi2Status st;
        switch (v->kind) {
        case SP_VK_PARAM: value[k] = *(const double *)((const char *)&S->P + v->pos); break;
        case SP_VK_INPUT: value[k] = *(const double *)((const char *)&S->in + v->pos); break;
        case SP_VK_STATE:
            if ((st = ensure_initial(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = S->x[v->pos];
            /* a stuck piston's velocity is exactly 0 (the state may carry solver rounding) */
            if (v->pos % 5 == SP_K_X_POS_DOT && S->IP.frictionModel == SP_FRICTION_STICK_SLIP &&
                S->M.slip[v->pos / 5] == 0)
                value[k] = 0.0;
            break;
        case SP_VK_DERIV:
            if ((st = ensure_eval(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = S->ev.dx[v->pos];
            break;
        case SP_VK_OUTPUT:
            if ((st = ensure_eval(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = *(const double *)((const char *)&S->ev.out + v->pos);
            break;
        default: return fail(S, fmi2Error, "fmi2GetReal", "%s is not a Real variable", v->name);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    BEGIN("fmi2SetReal", MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2SetReal", "NULL argument");
    /* Check everything first, so that a refused call changes nothing. */
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return fail(S, fmi2Error, "fmi2SetReal", "unknown value reference %u", vr[k]);
        if (v->kind == SP_VK_IPARAM || v->kind == SP_VK_STUCK)
            return fail(S, fmi2Error, "fmi2SetReal", "%s is not a Real variable", v->name);
        if (v->kind != SP_VK_PARAM && v->kind != SP_VK_INPUT)
            return fail(S, fmi2Error, "fmi2SetReal", "%s is calculated by the model and cannot be set",
                        v->name);
        if (v->kind == SP_VK_PARAM && !(S->mode & (MODE_INSTANTIATED | MODE_INIT)))
            return fail(S, fmi2Error, "fmi2SetReal",
                        "%s is a fixed parameter: it can only be set before initialization ends",
                        v->name);
        if (!isfinite(value[k]))
            return fail(S, fmi2Error, "fmi2SetReal", "value %g for %s is not finite; not applied",
                        value[k], v->name);
    }
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->P + v->pos) = value[k];
        else *(double *)((char *)&S->in + v->pos) = value[k];
    }
    if (nvr > 0) {
        S->ev_valid = 0;
        if (S->mode & (MODE_INSTANTIATED | MODE_INIT)) S->init_valid = 0;
    }
    return fmi2OK;
}

static const SP_Var *find_kind(Instance *S, const char *fn, fmi2ValueReference vr, SP_VarKind kind,
                               const char *type) {
    const SP_Var *v = find_var(vr);
    if (!v) fail(S, fmi2Error, fn, "unknown value reference %u", vr);
    else if (v->kind != kind) fail(S, fmi2Error, fn, "%s is not an %s variable of this kind", v->name, type);
    else return v;
    return NULL;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN("fmi2GetInteger", MODE_AFTER_INST)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2GetInteger", "NULL argument");
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_kind(S, "fmi2GetInteger", vr[k], SP_VK_IPARAM, "Integer");
        if (!v) return fmi2Error;
        value[k] = *(const int *)((const char *)&S->IP + v->pos);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN("fmi2SetInteger", MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2SetInteger", "NULL argument");
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_kind(S, "fmi2SetInteger", vr[k], SP_VK_IPARAM, "Integer parameter");
        if (!v) return fmi2Error;
        if (!(S->mode & (MODE_INSTANTIATED | MODE_INIT)))
            return fail(S, fmi2Error, "fmi2SetInteger",
                        "%s is a fixed parameter: it can only be set before initialization ends", v->name);
    }
    for (size_t k = 0; k < nvr; k++) *(int *)((char *)&S->IP + find_var(vr[k])->pos) = value[k];
    if (nvr > 0) {
        S->ev_valid = 0;
        S->init_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN("fmi2GetBoolean", MODE_AFTER_INST)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2GetBoolean", "NULL argument");
    fmi2Status st = ensure_initial(S, "fmi2GetBoolean");
    if (st != fmi2OK) return st;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_kind(S, "fmi2GetBoolean", vr[k], SP_VK_STUCK, "Boolean");
        if (!v) return fmi2Error;
        value[k] = (S->IP.frictionModel == SP_FRICTION_STICK_SLIP && S->M.slip[v->pos] == 0) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN("fmi2SetBoolean", MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT)
    (void)value;
    if (nvr == 0) return fmi2OK;
    const SP_Var *v = vr ? find_var(vr[0]) : NULL;
    if (!v) return fail(S, fmi2Error, "fmi2SetBoolean", "unknown value reference %u", vr ? vr[0] : 0u);
    return fail(S, fmi2Error, "fmi2SetBoolean", "%s is calculated by the model and cannot be set", v->name);
}

/* The model has no String variables. */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", MODE_AFTER_INST)
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(S, fmi2Error, "fmi2GetString", "unknown value reference %u", vr ? vr[0] : 0u);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT)
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(S, fmi2Error, "fmi2SetString", "unknown value reference %u", vr ? vr[0] : 0u);
}

/* ---- FMU state, directional derivatives: not offered by this version ---------------------- */

#define NOT_SUPPORTED(fn, what)                                                                   \
    Instance *S = (Instance *)c;                                                                 \
    if (!S) return fmi2Error;                                                                    \
    return fail(S, fmi2Error, fn, "%s is not supported by this FMU (see modelDescription.xml)", what);

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    NOT_SUPPORTED("fmi2GetFMUstate", "getting the FMU state")
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    NOT_SUPPORTED("fmi2SetFMUstate", "setting the FMU state")
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    NOT_SUPPORTED("fmi2FreeFMUstate", "freeing an FMU state")
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    NOT_SUPPORTED("fmi2SerializedFMUstateSize", "serializing the FMU state")
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    NOT_SUPPORTED("fmi2SerializeFMUstate", "serializing the FMU state")
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)s;
    (void)b;
    (void)n;
    NOT_SUPPORTED("fmi2DeSerializeFMUstate", "deserializing the FMU state")
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vu[], size_t nu,
                                        const fmi2ValueReference vk[], size_t nk,
                                        const fmi2Real dvk[], fmi2Real dvu[]) {
    (void)vu;
    (void)nu;
    (void)vk;
    (void)nk;
    (void)dvk;
    (void)dvu;
    NOT_SUPPORTED("fmi2GetDirectionalDerivative", "providing directional derivatives")
}

/* ---- Model Exchange ---------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    BEGIN("fmi2EnterEventMode", MODE_EVENT | MODE_CONT)
    S->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    BEGIN("fmi2NewDiscreteStates", MODE_EVENT)
    if (!info) return fail(S, fmi2Error, "fmi2NewDiscreteStates", "NULL argument");
    /* docs/model.md 7.4: the sweep iterates to a consistent set of modes itself. */
    SP_ModeChange ch[SP_MAX_CHANGES];
    int states_changed = 0;
    int n = sp_update_modes(&S->P, &S->IP, S->x, &S->M, ch, &states_changed);
    static const char *const KIND[] = {"sticks", "breaks away", "reverses without sticking",
                                       "touches its lower end stop", "leaves its lower end stop",
                                       "touches its upper end stop", "leaves its upper end stop"};
    for (int k = 0; k < n && k < SP_MAX_CHANGES; k++)
        log_msg(S, fmi2OK, LOG_EVENTS, "t = %.9g s: piston of leg %d %s (applied force %.6g N)", S->time,
                ch[k].leg + 1, KIND[ch[k].kind], ch[k].F_app);
    if (n > 0 || states_changed) S->ev_valid = 0;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    BEGIN("fmi2EnterContinuousTimeMode", MODE_EVENT)
    S->mode = MODE_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    BEGIN("fmi2CompletedIntegratorStep", MODE_CONT)
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation)
        return fail(S, fmi2Error, "fmi2CompletedIntegratorStep", "NULL argument");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    fmi2Status st = ensure_eval(S, "fmi2CompletedIntegratorStep");
    if (st != fmi2OK) return st;
    check_excursions(S);
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    BEGIN("fmi2SetTime", MODE_EVENT | MODE_CONT)
    if (!isfinite(time)) return fail(S, fmi2Error, "fmi2SetTime", "time is not finite");
    S->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    BEGIN("fmi2SetContinuousStates", MODE_CONT)
    if (nx != SP_NSTATES || !x)
        return fail(S, fmi2Error, "fmi2SetContinuousStates", "expected %d states, got %u",
                    SP_NSTATES, (unsigned)nx);
    for (size_t k = 0; k < nx; k++)
        if (isnan(x[k]))
            return fail(S, fmi2Error, "fmi2SetContinuousStates", "state %u is NaN; not applied",
                        (unsigned)k);
    memcpy(S->x, x, sizeof S->x);
    S->ev_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    BEGIN("fmi2GetDerivatives", MODE_AFTER_INST)
    if (nx != SP_NSTATES || !dx)
        return fail(S, fmi2Error, "fmi2GetDerivatives", "expected %d states, got %u", SP_NSTATES,
                    (unsigned)nx);
    fmi2Status st = ensure_eval(S, "fmi2GetDerivatives");
    if (st != fmi2OK) return st;
    memcpy(dx, S->ev.dx, sizeof S->ev.dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real ei[], size_t ni) {
    BEGIN("fmi2GetEventIndicators", MODE_AFTER_INST)
    if (ni != SP_NEVENTS || !ei)
        return fail(S, fmi2Error, "fmi2GetEventIndicators", "expected %d event indicators, got %u",
                    SP_NEVENTS, (unsigned)ni);
    fmi2Status st = ensure_eval(S, "fmi2GetEventIndicators");
    if (st != fmi2OK) return st;
    memcpy(ei, S->ev.z, sizeof S->ev.z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    BEGIN("fmi2GetContinuousStates", MODE_AFTER_INST)
    if (nx != SP_NSTATES || !x)
        return fail(S, fmi2Error, "fmi2GetContinuousStates", "expected %d states, got %u",
                    SP_NSTATES, (unsigned)nx);
    fmi2Status st = ensure_initial(S, "fmi2GetContinuousStates");
    if (st != fmi2OK) return st;
    memcpy(x, S->x, sizeof S->x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    BEGIN("fmi2GetNominalsOfContinuousStates", MODE_ANY)
    if (nx != SP_NSTATES || !x_nominal)
        return fail(S, fmi2Error, "fmi2GetNominalsOfContinuousStates", "expected %d states, got %u",
                    SP_NSTATES, (unsigned)nx);
    memcpy(x_nominal, SP_STATE_NOMINALS, sizeof SP_STATE_NOMINALS);
    return fmi2OK;
}

/* ---- Co-Simulation: not offered by this version (modelDescription has no CoSimulation) ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    NOT_SUPPORTED("fmi2SetRealInputDerivatives", "Co-Simulation")
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    NOT_SUPPORTED("fmi2GetRealOutputDerivatives", "Co-Simulation")
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePrior) {
    (void)t;
    (void)h;
    (void)noSetFMUStatePrior;
    NOT_SUPPORTED("fmi2DoStep", "Co-Simulation")
}
fmi2Status fmi2CancelStep(fmi2Component c) { NOT_SUPPORTED("fmi2CancelStep", "Co-Simulation") }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s;
    (void)v;
    NOT_SUPPORTED("fmi2GetStatus", "Co-Simulation")
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)s;
    (void)v;
    NOT_SUPPORTED("fmi2GetRealStatus", "Co-Simulation")
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s;
    (void)v;
    NOT_SUPPORTED("fmi2GetIntegerStatus", "Co-Simulation")
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)s;
    (void)v;
    NOT_SUPPORTED("fmi2GetBooleanStatus", "Co-Simulation")
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s;
    (void)v;
    NOT_SUPPORTED("fmi2GetStringStatus", "Co-Simulation")
}
