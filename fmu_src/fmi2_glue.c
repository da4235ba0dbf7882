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
#include "fmi_common.h"
#include "integrator.h"
#include "model_vars.h"
#include "physics.h"

/* ---- instance ---------------------------------------------------------------------------- */

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INIT = 1 << 1,
    MODE_EVENT = 1 << 2,
    MODE_CONT = 1 << 3,
    MODE_TERMINATED = 1 << 4,
    MODE_ERROR = 1 << 5,
    MODE_STEP = 1 << 6 /* Co-Simulation: step complete, between fmi2DoStep calls */
} Mode;
#define MODE_ANY (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MODE_AFTER_INST (MODE_INIT | MODE_EVENT | MODE_CONT | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MODE_SETTABLE (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT | MODE_STEP)
/* the modes an instance of each interface can be in */
#define MODES_ME (MODE_INSTANTIATED | MODE_INIT | MODE_EVENT | MODE_CONT | MODE_TERMINATED)
#define MODES_CS (MODE_INSTANTIATED | MODE_INIT | MODE_STEP | MODE_TERMINATED)

/* log categories, message escaping and the serialized-state envelope: fmi/fmi_common.h */

/* Everything that makes up the FMU state (fmi2GetFMUstate copies it whole; serialization writes
 * it field by field). No pointers in here. */
typedef struct {
    Mode mode;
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
    SP_SolverParams solver; /* Co-Simulation: solver settings (tunable) */
    int cs_method;          /* Co-Simulation: cs.method (SP_CSMethod, tunable) */
    SP_Carry carry;         /* Co-Simulation: what a step hands to the next (integrator.h) */
} State;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    fmi2Type type;
    int log_on[FC_LOG_NCAT];
    SP_Integrator *integ; /* Co-Simulation only */
    /* Co-Simulation: the trajectory reached the end of the model's domain (docs/model.md 11);
     * fmi2Terminated is true until the state is set back (fmi2SetFMUstate) or reset */
    int terminated;
    State st;
} Instance;

static const char *mode_name(Mode m) {
    switch (m) {
    case MODE_STEP: return "StepComplete";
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
    if (!S->logger || !fc_log_enabled(S->log_on, cat)) return;
    char raw[1200], buf[2400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    fc_escape_percent(raw, buf, sizeof buf); /* the logger's message is a format string */
    S->logger(S->env, S->name, status, FC_LOG_NAMES[cat], buf);
}

/* Logs a failed call and returns its status: the single error path of the glue. */
static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...)
    SP_PRINTF(4, 5);

static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_msg(S, st, fc_status_category((int)st), "%s: %s", fn, buf);
    return st;
}

/* The checks of a value a user sets, shared by the setters and the validation of an FMU state:
 * 0 if value may be the value of v, otherwise msg says why. */
static int check_real_value(const SP_Var *v, double value, SP_Msg *msg) {
    if (!isfinite(value)) {
        snprintf(msg->text, sizeof msg->text, "value %g for %s is not finite; not applied", value, v->name);
        return -1;
    }
    if (v->kind == SP_VK_SPARAM && (v->pos == offsetof(SP_SolverParams, h_max) ? !(value >= 0)
                                                                                : !(value > 0 && value < 1))) {
        snprintf(msg->text, sizeof msg->text, "invalid parameter %s: %g is out of range; not applied", v->name,
                 value);
        return -1;
    }
    return 0;
}

/* Continuous states, as fmi2SetContinuousStates accepts them: finite. */
static int check_states(const double x[SP_NSTATES], SP_Msg *msg) {
    static const char *const Q[5] = {"p_d", "x_pos", "x_pos_dot", "d", "d_dot"};
    for (int k = 0; k < SP_NSTATES; k++)
        if (!isfinite(x[k])) {
            snprintf(msg->text, sizeof msg->text, "state leg[%d].%s = %g is not finite; not applied", k / 5 + 1,
                     Q[k % 5], x[k]);
            return -1;
        }
    return 0;
}

/* Every entry point starts here: a NULL instance or a call outside the allowed modes is refused
 * with fmi2Error, and the instance is left as it was. */
#define BEGIN(fn, allowed)                                                                       \
    Instance *S = (Instance *)c;                                                                 \
    if (!S) return fmi2Error;                                                                    \
    if (!(S->st.mode & (allowed)))                                                                  \
        return fail(S, fmi2Error, fn, "illegal call sequence: not allowed in %s",                \
                    mode_name(S->st.mode));

/* ---- model state ------------------------------------------------------------------------- */

static void set_start_values(Instance *S) {
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        const SP_Var *v = &SP_VARS[k];
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->st.P + v->pos) = v->start;
        if (v->kind == SP_VK_IPARAM) *(int *)((char *)&S->st.IP + v->pos) = (int)v->start;
        if (v->kind == SP_VK_SPARAM) *(double *)((char *)&S->st.solver + v->pos) = v->start;
        if (v->kind == SP_VK_INPUT) *(double *)((char *)&S->st.in + v->pos) = v->start;
        if (v->kind == SP_VK_CSMETHOD) S->st.cs_method = (int)v->start;
    }
    sp_carry_init(&S->st.carry);
    memset(S->st.x, 0, sizeof S->st.x);
    memset(&S->st.M, 0, sizeof S->st.M);
    S->st.fk.valid = 0;
    S->st.init_valid = 0;
    S->st.ev_valid = 0;
    memset(S->st.joint_excursion, 0, sizeof S->st.joint_excursion);
    memset(S->st.stop_excursion, 0, sizeof S->st.stop_excursion);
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
    if (S->st.mode != MODE_INIT || S->st.init_valid) return fmi2OK;
    SP_Msg msg;
    if (sp_check_params(&S->st.P, &msg) != SP_OK || sp_check_int_params(&S->st.IP, &msg) != SP_OK)
        return fail(S, fmi2Error, fn, "%s", msg.text);
    sp_geometry(&S->st.P, &S->st.G);
    S->st.fk.valid = 0;
    if (sp_initial_state(&S->st.P, &S->st.G, &S->st.in, S->st.x, &S->st.fk, &msg) != SP_OK)
        return fail(S, fmi2Error, fn, "%s", msg.text);
    sp_initial_modes(&S->st.P, &S->st.IP, S->st.x, &S->st.M);
    S->st.init_valid = 1;
    S->st.ev_valid = 0;
    return fmi2OK;
}

/* Evaluates derivatives and outputs at the current state and inputs, once per change. */
static fmi2Status ensure_eval(Instance *S, const char *fn) {
    fmi2Status st = ensure_initial(S, fn);
    if (st != fmi2OK) return st;
    if (!S->st.ev_valid) {
        S->st.ev_status = sp_eval(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, &S->st.in, S->st.x, &S->st.fk, &S->st.ev, &S->st.ev_msg);
        S->st.ev_valid = 1;
    }
    if (S->st.ev_status != SP_OK) return fail(S, fmi2Discard, fn, "%s", S->st.ev_msg.text);
    return fmi2OK;
}

/* Warnings once per excursion beyond a joint-angle limit or into an end stop (accepted states). */
static void check_excursions(Instance *S) {
    if (!S->st.ev_valid || S->st.ev_status != SP_OK) return;
    const double stroke = S->st.P.d_max - S->st.P.d_min;
    for (int i = 0; i < SP_NLEGS; i++) {
        double tA = S->st.ev.out.theta_A[i], tB = S->st.ev.out.theta_B[i];
        int joint = tA > S->st.P.theta_A_max || tB > S->st.P.theta_B_max;
        if (joint && !S->st.joint_excursion[i])
            log_msg(S, fmi2Warning, FC_LOG_WARNING,
                    "t = %g s: leg %d joint angle beyond its limit (theta_A = %.4g rad, theta_A_max = "
                    "%.4g rad; theta_B = %.4g rad, theta_B_max = %.4g rad)",
                    S->st.time, i + 1, tA, S->st.P.theta_A_max, tB, S->st.P.theta_B_max);
        S->st.joint_excursion[i] = joint;
        double xp = S->st.x[SP_IDX(i, SP_K_X_POS)];
        int stop = xp < 0 || xp > stroke;
        if (stop && !S->st.stop_excursion[i])
            log_msg(S, fmi2Warning, FC_LOG_WARNING,
                    "t = %g s: leg %d piston at its %s end stop (x_pos = %.6g m, stroke = %.6g m)",
                    S->st.time, i + 1, xp < 0 ? "lower" : "upper", xp, stroke);
        S->st.stop_excursion[i] = stop;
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
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        if (logger) logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: unknown fmuType");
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
    S->type = fmuType;
    if (fmuType == fmi2CoSimulation) {
        SP_Msg msg;
        if (sp_integrator_new(&S->integ, &msg) != SP_OK) {
            if (logger) logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: could not set up the integrator");
            free(nm);
            free(S);
            return NULL;
        }
    }
    S->logger = logger;
    S->env = env;
    S->st.mode = MODE_INSTANTIATED;
    fc_log_init(S->log_on, loggingOn);
    set_start_values(S);
    return S;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *S = (Instance *)c;
    if (!S) return;
    sp_integrator_free(S->integ);
    free(S->name);
    free(S);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MODE_ANY)
    if (nCategories > 0 && !categories) return fail(S, fmi2Error, "fmi2SetDebugLogging", "categories is NULL");
    int bad = fc_log_set(S->log_on, loggingOn, nCategories, categories);
    if (bad >= 0)
        return fail(S, fmi2Error, "fmi2SetDebugLogging", "unknown log category \"%s\"",
                    categories[bad] ? categories[bad] : "(null)");
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", MODE_INSTANTIATED)
    /* Co-Simulation: the master's tolerance becomes the embedded solver's (cs.rtol and cs.atol
     * set afterwards still override it) */
    if (toleranceDefined && S->type == fmi2CoSimulation) {
        if (!(tolerance > 0 && tolerance < 1))
            return fail(S, fmi2Error, "fmi2SetupExperiment", "tolerance %g must lie in (0, 1)", tolerance);
        S->st.solver.rtol = tolerance;
        S->st.solver.atol = tolerance;
    }
    if (!isfinite(startTime))
        return fail(S, fmi2Error, "fmi2SetupExperiment", "startTime is not finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(S, fmi2Error, "fmi2SetupExperiment", "stopTime %g is before startTime %g",
                    stopTime, startTime);
    S->st.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MODE_INSTANTIATED)
    S->st.mode = MODE_INIT;
    S->st.init_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MODE_INIT)
    /* On failure the instance stays in initialization mode: fix the parameter and try again, or
     * call fmi2Reset. */
    fmi2Status st = ensure_eval(S, "fmi2ExitInitializationMode");
    if (st != fmi2OK) return fmi2Error;
    S->st.mode = S->type == fmi2CoSimulation ? MODE_STEP : MODE_EVENT;
    SP_Msg warn;
    if (sp_envelope_warning(&S->st.P, &S->st.IP, S->st.x, &warn))
        log_msg(S, fmi2Warning, FC_LOG_WARNING, "fmi2ExitInitializationMode: %s", warn.text);
    log_msg(S, fmi2OK, FC_LOG_EVENTS, "initialised at rest at pose0 (%g, %g, %g, %g, %g, %g)",
            S->st.P.pose0[0], S->st.P.pose0[1], S->st.P.pose0[2], S->st.P.pose0[3], S->st.P.pose0[4],
            S->st.P.pose0[5]);
    check_excursions(S);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MODE_EVENT | MODE_CONT | MODE_STEP)
    S->st.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MODE_ANY)
    S->st.mode = MODE_INSTANTIATED;
    S->st.time = 0.0;
    S->terminated = 0;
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
        case SP_VK_PARAM: value[k] = *(const double *)((const char *)&S->st.P + v->pos); break;
        case SP_VK_INPUT: value[k] = *(const double *)((const char *)&S->st.in + v->pos); break;
        case SP_VK_SPARAM: value[k] = *(const double *)((const char *)&S->st.solver + v->pos); break;
        case SP_VK_STATE:
            if ((st = ensure_initial(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = S->st.x[v->pos];
            /* a stuck piston's velocity is exactly 0 (the state may carry solver rounding) */
            if (v->pos % 5 == SP_K_X_POS_DOT && S->st.IP.frictionModel == SP_FRICTION_STICK_SLIP &&
                S->st.M.slip[v->pos / 5] == 0)
                value[k] = 0.0;
            break;
        case SP_VK_DERIV:
            if ((st = ensure_eval(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = S->st.ev.dx[v->pos];
            break;
        case SP_VK_OUTPUT:
            if ((st = ensure_eval(S, "fmi2GetReal")) != fmi2OK) return st;
            value[k] = *(const double *)((const char *)&S->st.ev.out + v->pos);
            break;
        default: return fail(S, fmi2Error, "fmi2GetReal", "%s is not a Real variable", v->name);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    BEGIN("fmi2SetReal", MODE_SETTABLE)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2SetReal", "NULL argument");
    /* Check everything first, so that a refused call changes nothing. */
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return fail(S, fmi2Error, "fmi2SetReal", "unknown value reference %u", vr[k]);
        if (v->kind == SP_VK_IPARAM || v->kind == SP_VK_STUCK)
            return fail(S, fmi2Error, "fmi2SetReal", "%s is not a Real variable", v->name);
        if (v->kind != SP_VK_PARAM && v->kind != SP_VK_INPUT && v->kind != SP_VK_SPARAM)
            return fail(S, fmi2Error, "fmi2SetReal", "%s is calculated by the model and cannot be set",
                        v->name);
        if (v->kind == SP_VK_PARAM && !(S->st.mode & (MODE_INSTANTIATED | MODE_INIT)))
            return fail(S, fmi2Error, "fmi2SetReal",
                        "%s is a fixed parameter: it can only be set before initialization ends",
                        v->name);
        SP_Msg msg;
        if (check_real_value(v, value[k], &msg) != 0) return fail(S, fmi2Error, "fmi2SetReal", "%s", msg.text);
    }
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->st.P + v->pos) = value[k];
        else if (v->kind == SP_VK_SPARAM) *(double *)((char *)&S->st.solver + v->pos) = value[k];
        else *(double *)((char *)&S->st.in + v->pos) = value[k];
    }
    if (nvr > 0) {
        S->st.ev_valid = 0;
        if (S->st.mode & (MODE_INSTANTIATED | MODE_INIT)) S->st.init_valid = 0;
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
        const SP_Var *v = find_var(vr[k]);
        if (v && v->kind == SP_VK_CSMETHOD) {
            value[k] = S->st.cs_method;
            continue;
        }
        v = find_kind(S, "fmi2GetInteger", vr[k], SP_VK_IPARAM, "Integer");
        if (!v) return fmi2Error;
        value[k] = *(const int *)((const char *)&S->st.IP + v->pos);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN("fmi2SetInteger", MODE_SETTABLE)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2SetInteger", "NULL argument");
    int n_fixed = 0;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v && v->kind == SP_VK_CSMETHOD) { /* tunable: also between communication steps */
            if (!(value[k] >= SP_CS_METHOD_MIN && value[k] <= SP_CS_METHOD_MAX))
                return fail(S, fmi2Error, "fmi2SetInteger",
                            "invalid parameter cs.method: %d is not 1 (auto), 2 (explicit), 3 (implicit) or 4 (bdf); not applied",
                            value[k]);
            continue;
        }
        n_fixed++;
        v = find_kind(S, "fmi2SetInteger", vr[k], SP_VK_IPARAM, "Integer parameter");
        if (!v) return fmi2Error;
        if (!(S->st.mode & (MODE_INSTANTIATED | MODE_INIT)))
            return fail(S, fmi2Error, "fmi2SetInteger",
                        "%s is a fixed parameter: it can only be set before initialization ends", v->name);
    }
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v->kind == SP_VK_CSMETHOD) S->st.cs_method = value[k];
        else *(int *)((char *)&S->st.IP + v->pos) = value[k];
    }
    if (n_fixed > 0) {
        S->st.ev_valid = 0;
        S->st.init_valid = 0;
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
        value[k] = (S->st.IP.frictionModel == SP_FRICTION_STICK_SLIP && S->st.M.slip[v->pos] == 0) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN("fmi2SetBoolean", MODE_SETTABLE)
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
    BEGIN("fmi2SetString", MODE_SETTABLE)
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(S, fmi2Error, "fmi2SetString", "unknown value reference %u", vr ? vr[0] : 0u);
}

/* ---- FMU state ---------------------------------------------------------------------------
 * fmi2GetFMUstate copies the whole State (it has no pointers) and records the interface it
 * belongs to. At a communication point the CS solver holds nothing else (CVODE restarts from x
 * at every fmi2DoStep), so a restored state reproduces the following steps bit for bit.
 * Serialization writes the fields one by one in an explicit, versioned little-endian format:
 *   "SPFS" | u32 version | u32 length of the whole buffer | i32 fmuType
 *   | u32 sizes: Real parameters, Integer parameters, inputs, states, legs, solver parameters
 *   | fields (below) | u32 FNV-1a checksum of everything before it
 * A state, set or deserialized, is refused unless every field passes the checks a setter or
 * initialisation applies to it (check_state): the checksum only guards against accidents. */

#define FMUSTATE_MAGIC 0x53504653u /* "SPFS" */
/* version 2: valveModel; version 3 (issue 9): + cs.method and the Co-Simulation integrator's
 * carry; version 3 (issue 13): + the interface and the sizes, fields checked; version 4: both.
 * Older buffers are refused with a message naming both versions. */
#define FMUSTATE_VERSION 4u

typedef struct {
    unsigned magic;
    fmi2Type type;
    State st;
} Snapshot;


static Snapshot *as_snapshot(fmi2FMUstate p) {
    Snapshot *s = (Snapshot *)p;
    return (s && s->magic == FMUSTATE_MAGIC) ? s : NULL;
}

static int is_flag(int v) { return v == 0 || v == 1; }

/* Is st a state that an instance of S's interface can be in? Every field is checked as if a
 * user had set it: the setters' checks for the Real variables and the states, initialisation's
 * parameter checks once initialisation is behind (or cached), and the domains of the discrete
 * fields. Logs the first field that fails, under fn. */
static fmi2Status check_state(Instance *S, const State *st, const char *fn) {
    SP_Msg msg;
    const int modes = S->type == fmi2CoSimulation ? MODES_CS : MODES_ME;
    const int m = (int)st->mode;
    if (!(m == MODE_INSTANTIATED || m == MODE_INIT || m == MODE_EVENT || m == MODE_CONT || m == MODE_STEP ||
          m == MODE_TERMINATED) || !(m & modes))
        return fail(S, fmi2Error, fn, "FMU state refused: mode word %d is not a mode of a %s instance", m,
                    fc_interface_name((int)S->type));
    if (!isfinite(st->time)) return fail(S, fmi2Error, fn, "FMU state refused: time %g is not finite", st->time);
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        const SP_Var *v = &SP_VARS[k];
        const double *val = v->kind == SP_VK_PARAM    ? (const double *)((const char *)&st->P + v->pos)
                            : v->kind == SP_VK_INPUT  ? (const double *)((const char *)&st->in + v->pos)
                            : v->kind == SP_VK_SPARAM ? (const double *)((const char *)&st->solver + v->pos)
                                                      : NULL;
        if (val && check_real_value(v, *val, &msg) != 0)
            return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    }
    /* past initialisation the parameters passed fmi2ExitInitializationMode's checks (whatever the
     * initialisation flag says); in initialization mode they did if the states were computed */
    const int initialised = m != MODE_INSTANTIATED && m != MODE_INIT;
    if ((initialised || st->init_valid) &&
        (sp_check_params(&st->P, &msg) != SP_OK || sp_check_int_params(&st->IP, &msg) != SP_OK))
        return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    if (!is_flag(st->init_valid) || (m == MODE_INSTANTIATED && st->init_valid) || (initialised && !st->init_valid))
        return fail(S, fmi2Error, fn, "FMU state refused: initialisation flag %d does not fit mode %s",
                    st->init_valid, mode_name(st->mode));
    if (sp_check_modes(&st->M, &msg) != 0) return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    for (int i = 0; i < SP_NLEGS; i++) {
        if (!is_flag(st->joint_excursion[i]) || !is_flag(st->stop_excursion[i]))
            return fail(S, fmi2Error, fn, "FMU state refused: warning flags of leg %d are %d, %d, not 0 or 1", i + 1,
                        st->joint_excursion[i], st->stop_excursion[i]);
    }
    if (check_states(st->x, &msg) != 0) return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    if (!is_flag(st->fk.valid) || st->fk.tight != 0)
        return fail(S, fmi2Error, fn, "FMU state refused: forward-kinematics warm-start flags %d, %d are invalid",
                    st->fk.valid, st->fk.tight);
    for (int k = 0; k < 6 && st->fk.valid; k++)
        if (!isfinite(st->fk.pose[k]))
            return fail(S, fmi2Error, fn, "FMU state refused: forward-kinematics warm start pose[%d] = %g is not finite",
                        k, st->fk.pose[k]);
    /* the Co-Simulation method and its carry (also kept, unused, by a Model Exchange instance) */
    if (sp_check_carry(st->cs_method, &st->carry, &msg) != 0)
        return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", MODE_ANY)
    if (!FMUstate) return fail(S, fmi2Error, "fmi2GetFMUstate", "NULL argument");
    Snapshot *snap = *FMUstate ? as_snapshot(*FMUstate) : (Snapshot *)calloc(1, sizeof(Snapshot));
    if (!snap) return fail(S, fmi2Error, "fmi2GetFMUstate", "*FMUstate is neither NULL nor a state of this FMU");
    snap->magic = FMUSTATE_MAGIC;
    snap->type = S->type;
    snap->st = S->st;
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", MODE_ANY)
    const char *fn = "fmi2SetFMUstate";
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap) return fail(S, fmi2Error, fn, "not a state of this FMU");
    if (snap->type != S->type)
        return fail(S, fmi2Error, fn, "FMU state refused: it is the state of a %s instance, this one is %s",
                    fc_interface_name((int)snap->type), fc_interface_name((int)S->type));
    if (check_state(S, &snap->st, fn) != fmi2OK) return fmi2Error;
    S->st = snap->st;
    S->terminated = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", MODE_ANY)
    if (!FMUstate || !*FMUstate) return fmi2OK;
    Snapshot *snap = as_snapshot(*FMUstate);
    if (!snap) return fail(S, fmi2Error, "fmi2FreeFMUstate", "not a state of this FMU");
    snap->magic = 0;
    free(snap);
    *FMUstate = NULL;
    return fmi2OK;
}

#define N_PARAM_DOUBLES (sizeof(SP_Params) / sizeof(double))
#define N_INT_PARAMS (sizeof(SP_IntParams) / sizeof(int))
#define N_INPUTS (sizeof(SP_Inputs) / sizeof(double))
#define N_SOLVER_DOUBLES (sizeof(SP_SolverParams) / sizeof(double))
/* the sizes in the header, in this order */
static const unsigned SIZES[6] = {(unsigned)N_PARAM_DOUBLES, (unsigned)N_INT_PARAMS, (unsigned)N_INPUTS,
                                  SP_NSTATES, SP_NLEGS, (unsigned)N_SOLVER_DOUBLES};
static const char *const SIZE_NAMES[6] = {"Real parameters", "Integer parameters", "inputs",
                                          "states", "legs", "solver parameters"};

/* The fields, in format order; the same function writes (dir = 0) and reads (dir = 1). */
static void fields(FC_Bytes *b, State *st, int dir) {
#define F64(v) fc_f64(b, &(v), dir)
#define I32(v) fc_i32(b, &(v), dir)
    int mode = (int)st->mode;
    I32(mode);
    st->mode = (Mode)mode;
    F64(st->time);
    fc_f64s(b, (double *)&st->P, N_PARAM_DOUBLES, dir);
    int *pip = (int *)&st->IP;
    for (size_t k = 0; k < N_INT_PARAMS; k++) I32(pip[k]);
    fc_f64s(b, (double *)&st->in, N_INPUTS, dir);
    for (int i = 0; i < SP_NLEGS; i++) {
        I32(st->M.slip[i]);
        I32(st->M.lower[i]);
        I32(st->M.upper[i]);
        I32(st->joint_excursion[i]);
        I32(st->stop_excursion[i]);
    }
    fc_f64s(b, st->x, SP_NSTATES, dir);
    fc_f64s(b, st->fk.pose, 6, dir);
    I32(st->fk.valid);
    I32(st->init_valid);
    fc_f64s(b, (double *)&st->solver, N_SOLVER_DOUBLES, dir);
    /* the Co-Simulation method and what a step hands to the next */
    I32(st->cs_method);
    F64(st->carry.h_next);
    I32(st->carry.active);
    I32(st->carry.hold);
    I32(st->carry.expl_rhs);
    I32(st->carry.backoff);
    I32(st->carry.jac_valid);
    int jac_age = (int)st->carry.jac_age;
    I32(jac_age);
    st->carry.jac_age = jac_age;
    for (int i = 0; i < SP_NLEGS; i++) {
        I32(st->carry.jac_modes.slip[i]);
        I32(st->carry.jac_modes.lower[i]);
        I32(st->carry.jac_modes.upper[i]);
    }
    if (st->carry.jac_valid == 1) /* the cached Jacobian, only if there is one */
        fc_f64s(b, st->carry.J, SP_NSTATES * SP_NSTATES, dir);
#undef F64
#undef I32
}

static void state_fields(FC_Bytes *b, void *st, int dir) { fields(b, (State *)st, dir); }

static const FC_Format FORMAT = {"StewartPneumatic", FMUSTATE_MAGIC, FMUSTATE_VERSION, 6, SIZES, SIZE_NAMES};

static size_t serialize(fmi2Type type, const State *st, unsigned char *buf, size_t cap) {
    State copy = *st;
    return fc_serialize(&FORMAT, (int)type, state_fields, &copy, buf, cap);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", MODE_ANY)
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap || !size) return fail(S, fmi2Error, "fmi2SerializedFMUstateSize", "not a state of this FMU");
    *size = serialize(snap->type, &snap->st, NULL, 0);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", MODE_ANY)
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap || !serializedState) return fail(S, fmi2Error, "fmi2SerializeFMUstate", "not a state of this FMU");
    size_t need = serialize(snap->type, &snap->st, NULL, 0);
    if (size < need)
        return fail(S, fmi2Error, "fmi2SerializeFMUstate", "buffer of %u bytes is too small (%u needed)",
                    (unsigned)size, (unsigned)need);
    serialize(snap->type, &snap->st, (unsigned char *)serializedState, size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", MODE_ANY)
    const char *fn = "fmi2DeSerializeFMUstate";
    if (!serializedState || !FMUstate) return fail(S, fmi2Error, fn, "NULL argument");
    if (*FMUstate && !as_snapshot(*FMUstate))
        return fail(S, fmi2Error, fn, "*FMUstate is neither NULL nor a state of this FMU");
    FC_Bytes b;
    char why[300];
    if (fc_open_serialized(&FORMAT, (int)S->type, (const unsigned char *)serializedState, size, &b, why, sizeof why))
        return fail(S, fmi2Error, fn, "%s", why);
    State st = S->st; /* derived fields (ev, G) are recomputed below */
    fields(&b, &st, 1);
    if (fc_close_serialized(&b, size, why, sizeof why)) return fail(S, fmi2Error, fn, "%s", why);
    st.fk.tight = 0;
    st.fk.memo.valid = 0; /* not serialized: rebuilt from the pose when needed */
    if (check_state(S, &st, fn) != fmi2OK) return fmi2Error;
    /* in initialization mode the states follow from the parameters and inputs: recompute them
     * (the same values) rather than trust the buffer's */
    if (st.mode == MODE_INIT) st.init_valid = 0;
    sp_geometry(&st.P, &st.G);
    st.ev_valid = 0;
    Snapshot *snap = *FMUstate ? as_snapshot(*FMUstate) : (Snapshot *)calloc(1, sizeof(Snapshot));
    if (!snap) return fail(S, fmi2Error, fn, "out of memory");
    snap->magic = FMUSTATE_MAGIC;
    snap->type = S->type;
    snap->st = st;
    *FMUstate = snap;
    return fmi2OK;
}

/* ---- directional derivatives -------------------------------------------------------------
 * Central differences of the physics along the seed direction, in the current discrete modes
 * (no events), with the step scaled by the knowns' nominal values: with scale = max_k |dv_k| /
 * nominal_k, the knowns move by h dv_k / scale, h = 1e-6, so every known moves by at most 1e-6
 * of its nominal, and the quotient is multiplied by scale (the derivative is linear in the seed;
 * a result that overflows is refused with fmi2Discard). Forward kinematics converges
 * to rounding in these evaluations (SP_FKCache.tight), so the quotients are smooth functions of
 * the knowns: truncation error O(h^2) ~ 1e-12 and rounding error ~ eps / 1e-6 ~ 1e-10,
 * relative to the nominal scales. Knowns: states and inputs; unknowns: derivatives, Real
 * outputs and states. */

static fmi2Status eval_at(Instance *S, const double x[SP_NSTATES], const SP_Inputs *in, SP_FKCache *fk,
                          SP_Eval *ev, const char *fn) {
    SP_Msg msg;
    if (sp_eval(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, in, x, fk, ev, &msg) != SP_OK)
        return fail(S, fmi2Discard, fn, "the model cannot be evaluated at the perturbed point: %s", msg.text);
    return fmi2OK;
}

static double unknown_value(const SP_Var *v, const double x[SP_NSTATES], const SP_Eval *ev) {
    if (v->kind == SP_VK_DERIV) return ev->dx[v->pos];
    if (v->kind == SP_VK_STATE) return x[v->pos];
    return *(const double *)((const char *)&ev->out + v->pos);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN("fmi2GetDirectionalDerivative", MODE_INIT | MODE_EVENT | MODE_CONT | MODE_STEP | MODE_TERMINATED)
    const char *fn = "fmi2GetDirectionalDerivative";
    if ((nUnknown && (!vUnknown_ref || !dvUnknown)) || (nKnown && (!vKnown_ref || !dvKnown)))
        return fail(S, fmi2Error, fn, "NULL argument");
    fmi2Status st = ensure_eval(S, fn);
    if (st != fmi2OK) return st;
    double dx[SP_NSTATES] = {0}, scale = 0.0;
    SP_Inputs du;
    memset(&du, 0, sizeof du);
    for (size_t k = 0; k < nKnown; k++) {
        const SP_Var *v = find_var(vKnown_ref[k]);
        if (!v) return fail(S, fmi2Error, fn, "unknown value reference %u", vKnown_ref[k]);
        if (!isfinite(dvKnown[k])) return fail(S, fmi2Error, fn, "seed for %s is not finite", v->name);
        if (v->kind == SP_VK_STATE) dx[v->pos] += dvKnown[k];
        else if (v->kind == SP_VK_INPUT) *(double *)((char *)&du + v->pos) += dvKnown[k];
        else return fail(S, fmi2Error, fn, "%s is not a known (a state or an input)", v->name);
        double r = fabs(dvKnown[k]) / v->nominal;
        if (r > scale) scale = r;
    }
    for (size_t k = 0; k < nUnknown; k++) {
        const SP_Var *v = find_var(vUnknown_ref[k]);
        if (!v) return fail(S, fmi2Error, fn, "unknown value reference %u", vUnknown_ref[k]);
        if (v->kind != SP_VK_DERIV && v->kind != SP_VK_OUTPUT && v->kind != SP_VK_STATE)
            return fail(S, fmi2Error, fn, "%s is not an unknown (a derivative, a Real output or a state)", v->name);
    }
    int seed_ok = isfinite(scale);
    for (int k = 0; k < SP_NSTATES; k++) seed_ok &= isfinite(dx[k]);
    for (size_t k = 0; k < sizeof(SP_Inputs) / sizeof(double); k++) seed_ok &= isfinite(((const double *)&du)[k]);
    if (!seed_ok) /* e.g. 1e308 twice for the same known */
        return fail(S, fmi2Discard, fn, "the seed overflows (its sum per known or its size relative to the "
                    "nominal values is not finite)");
    if (scale == 0.0) { /* zero seed: zero derivative */
        for (size_t k = 0; k < nUnknown; k++) dvUnknown[k] = 0.0;
        return fmi2OK;
    }
    const double h = 1e-6;
    double xp[SP_NSTATES], xm[SP_NSTATES];
    SP_Inputs ip = S->st.in, im = S->st.in;
    const double *pu = (const double *)&du;
    double *pp = (double *)&ip, *pm = (double *)&im;
    for (size_t k = 0; k < sizeof(SP_Inputs) / sizeof(double); k++) {
        pp[k] += h * (pu[k] / scale);
        pm[k] -= h * (pu[k] / scale);
    }
    for (int k = 0; k < SP_NSTATES; k++) {
        xp[k] = S->st.x[k] + h * (dx[k] / scale);
        xm[k] = S->st.x[k] - h * (dx[k] / scale);
    }
    SP_FKCache fk = S->st.fk; /* warm start from the current pose, converged to rounding */
    fk.tight = 1;
    SP_Eval *evp = (SP_Eval *)malloc(2 * sizeof(SP_Eval));
    if (!evp) return fail(S, fmi2Error, fn, "out of memory");
    SP_Eval *evm = evp + 1;
    SP_FKCache fk2 = fk;
    st = eval_at(S, xp, &ip, &fk, evp, fn);
    if (st == fmi2OK) st = eval_at(S, xm, &im, &fk2, evm, fn);
    for (size_t k = 0; k < nUnknown && st == fmi2OK; k++) {
        const SP_Var *v = find_var(vUnknown_ref[k]); /* checked above */
        double d = (unknown_value(v, xp, evp) - unknown_value(v, xm, evm)) / (2 * h) * scale;
        if (!isfinite(d))
            st = fail(S, fmi2Discard, fn, "the directional derivative of %s is not finite (it overflows for "
                      "this seed)", v->name);
        else
            dvUnknown[k] = d;
    }
    free(evp);
    return st;
}

/* Logs one mode change of the hybrid model (logEvents). */
static void log_change(void *ctx, double t, const SP_ModeChange *ch) {
    static const char *const KIND[] = {"sticks", "breaks away", "reverses without sticking",
                                       "touches its lower end stop", "leaves its lower end stop",
                                       "touches its upper end stop", "leaves its upper end stop"};
    log_msg((Instance *)ctx, fmi2OK, FC_LOG_EVENTS, "t = %.9g s: piston of leg %d %s (applied force %.6g N)", t,
            ch->leg + 1, KIND[ch->kind], ch->F_app);
}

/* Logs a switch of method under cs.method = auto (logEvents). */
static void log_switch(void *ctx, double t, int to, long rhs_evals) {
    log_msg((Instance *)ctx, fmi2OK, FC_LOG_EVENTS,
            to == SP_CS_IMPLICIT
                ? "t = %.9g s: cs.method auto switches to implicit (the explicit step needed %ld model evaluations)"
                : "t = %.9g s: cs.method auto switches back to explicit (after %ld model evaluations in the last implicit step)",
            t, rhs_evals);
}

/* ---- Model Exchange ---------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    BEGIN("fmi2EnterEventMode", MODE_EVENT | MODE_CONT)
    S->st.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    BEGIN("fmi2NewDiscreteStates", MODE_EVENT)
    if (!info) return fail(S, fmi2Error, "fmi2NewDiscreteStates", "NULL argument");
    /* docs/model.md 7.4: the sweep iterates to a consistent set of modes itself. */
    SP_ModeChange ch[SP_MAX_CHANGES];
    int states_changed = 0;
    int n = sp_update_modes(&S->st.P, &S->st.IP, S->st.x, &S->st.M, ch, &states_changed);
    for (int k = 0; k < n && k < SP_MAX_CHANGES; k++) log_change(S, S->st.time, &ch[k]);
    if (n > 0 || states_changed) S->st.ev_valid = 0;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    if (sp_domain_indicator(&S->st.P, S->st.x) <= SP_DOMAIN_END_TOL) {
        /* the state event of z_dom: the end of the model's domain (docs/model.md 11) */
        SP_Msg why;
        sp_domain_reason(&S->st.P, S->st.x, &why);
        log_msg(S, fmi2Warning, FC_LOG_WARNING, "fmi2NewDiscreteStates: t = %.9g s: %s; the FMU requests "
                "the end of the simulation (terminateSimulation)", S->st.time, why.text);
        info->terminateSimulation = fmi2True;
    }
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    BEGIN("fmi2EnterContinuousTimeMode", MODE_EVENT)
    S->st.mode = MODE_CONT;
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
    S->st.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    BEGIN("fmi2SetContinuousStates", MODE_CONT)
    if (nx != SP_NSTATES || !x)
        return fail(S, fmi2Error, "fmi2SetContinuousStates", "expected %d states, got %u",
                    SP_NSTATES, (unsigned)nx);
    SP_Msg msg;
    if (check_states(x, &msg) != 0) return fail(S, fmi2Error, "fmi2SetContinuousStates", "%s", msg.text);
    memcpy(S->st.x, x, sizeof S->st.x);
    S->st.ev_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    BEGIN("fmi2GetDerivatives", MODE_AFTER_INST)
    if (nx != SP_NSTATES || !dx)
        return fail(S, fmi2Error, "fmi2GetDerivatives", "expected %d states, got %u", SP_NSTATES,
                    (unsigned)nx);
    fmi2Status st = ensure_eval(S, "fmi2GetDerivatives");
    if (st != fmi2OK) return st;
    memcpy(dx, S->st.ev.dx, sizeof S->st.ev.dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real ei[], size_t ni) {
    BEGIN("fmi2GetEventIndicators", MODE_AFTER_INST)
    if (ni != SP_NEVENTS || !ei)
        return fail(S, fmi2Error, "fmi2GetEventIndicators", "expected %d event indicators, got %u",
                    SP_NEVENTS, (unsigned)ni);
    fmi2Status st = ensure_eval(S, "fmi2GetEventIndicators");
    if (st != fmi2OK) return st;
    memcpy(ei, S->st.ev.z, sizeof S->st.ev.z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    BEGIN("fmi2GetContinuousStates", MODE_AFTER_INST)
    if (nx != SP_NSTATES || !x)
        return fail(S, fmi2Error, "fmi2GetContinuousStates", "expected %d states, got %u",
                    SP_NSTATES, (unsigned)nx);
    fmi2Status st = ensure_initial(S, "fmi2GetContinuousStates");
    if (st != fmi2OK) return st;
    memcpy(x, S->st.x, sizeof S->st.x);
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

/* ---- Co-Simulation --------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN("fmi2DoStep", MODE_STEP)
    (void)noSetFMUStatePriorToCurrentPoint;
    const char *fn = "fmi2DoStep";
    if (!S->integ) /* cannot happen: only a Co-Simulation instance reaches StepComplete */
        return fail(S, fmi2Error, fn, "not a Co-Simulation instance");
    if (!(h > 0) || !isfinite(h)) return fail(S, fmi2Error, fn, "communicationStepSize %g must be > 0", h);
    if (!(fabs(t - S->st.time) <= 1e-9 * (1.0 + fabs(t))))
        return fail(S, fmi2Error, fn, "currentCommunicationPoint %.17g is not the FMU's time %.17g", t, S->st.time);
    if (!(isfinite(t + h) && t + h > S->st.time))
        return fail(S, fmi2Error, fn, "communicationStepSize %g does not advance the time %.17g", h, S->st.time);
    SP_ModelRef m = {&S->st.P, &S->st.IP, &S->st.G, &S->st.in, &S->st.M, &S->st.fk, SP_STATE_NOMINALS,
                     log_change, S, log_switch};
    if (S->terminated)
        return fail(S, fmi2Discard, fn, "the simulation ended at t = %.9g s (the end of the model's domain, "
                    "logged then; fmi2Terminated is true): call fmi2Terminate, or set an earlier FMU state", S->st.time);
    SP_Msg msg;
    SP_StepInfo info;
    SP_MethodParams mp = {S->st.cs_method, {0, 0, 0.0}};
    sp_work_budget(&S->st.P, &S->st.solver, t + h - S->st.time, &mp.budget);
    const SP_Eval *ev0 = (S->st.ev_valid && S->st.ev_status == SP_OK) ? &S->st.ev : NULL;
    const State before = S->st;
    SP_Status ist = sp_integrate(S->integ, &m, &S->st.solver, &mp, &S->st.carry, ev0, S->st.x, S->st.time, t + h,
                                 &info, &msg);
    if (ist == SP_END) {
        S->terminated = 1; /* no smaller step cures it: a master must stop (docs/model.md 11, 12) */
        return fail(S, fmi2Discard, fn, "the simulation ends at t = %.9g s, the last successful time "
                    "(fmi2Terminated is true): %s", S->st.time, msg.text);
    }
    if (ist != SP_OK)
        return fail(S, fmi2Discard, fn, "step from t = %.9g s by %g s not done, the FMU stays at t = %.9g s: %s",
                    S->st.time, h, S->st.time, msg.text);
    S->st.time = t + h;
    /* at rest nothing changed: a valid evaluation stays valid (same x, modes, inputs); else the
     * integrator's last evaluation if it was at the end point (the same bits as a new one) */
    if (!info.at_rest) {
        S->st.ev_valid = 0;
        if (info.ev_end) {
            S->st.ev = *info.ev_end;
            /* a non-finite indicator: ensure_eval evaluates again and reports it */
            S->st.ev_valid = sp_eval_complete(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, S->st.x, &S->st.ev,
                                              &S->st.ev_msg) == SP_OK;
            S->st.ev_status = SP_OK;
        }
    }
    fmi2Status st = ensure_eval(S, fn);
    if (st != fmi2OK) { /* the end point cannot be evaluated: stay at the start of the step */
        S->st = before;
        return st;
    }
    check_excursions(S);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN("fmi2CancelStep", MODE_STEP)
    return fail(S, fmi2Error, "fmi2CancelStep", "fmi2DoStep is synchronous: there is no step to cancel");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN("fmi2SetRealInputDerivatives", MODE_SETTABLE)
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(S, fmi2Error, "fmi2SetRealInputDerivatives", "inputs are held over a step (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN("fmi2GetRealOutputDerivatives", MODE_AFTER_INST)
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(S, fmi2Error, "fmi2GetRealOutputDerivatives", "output derivatives are not provided (MaxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN("fmi2GetStatus", MODE_AFTER_INST)
    if (!value) return fail(S, fmi2Error, "fmi2GetStatus", "NULL argument");
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = fmi2OK; /* fmi2DoStep is synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", MODE_AFTER_INST)
    if (!value) return fail(S, fmi2Error, "fmi2GetRealStatus", "NULL argument");
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = S->st.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN("fmi2GetIntegerStatus", MODE_AFTER_INST)
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", MODE_AFTER_INST)
    if (!value) return fail(S, fmi2Error, "fmi2GetBooleanStatus", "NULL argument");
    if (s != fmi2Terminated) return fmi2Discard;
    *value = S->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN("fmi2GetStringStatus", MODE_AFTER_INST)
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* Work counters of a Co-Simulation instance's integrator, for the benchmarks (bench/): not an
 * FMI function and not exported from the FMU (hidden visibility); 0 on success. */
int sp_glue_cs_stats(fmi2Component c, SP_IntStats *s);
int sp_glue_cs_stats(fmi2Component c, SP_IntStats *s) {
    Instance *S = (Instance *)c;
    if (!S || !S->integ || !s) return 1;
    sp_integrator_stats(S->integ, s);
    return 0;
}
