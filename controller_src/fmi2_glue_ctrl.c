/* FMI 2.0 Co-Simulation glue of StewartController: instance lifecycle, call-sequence checks,
 * logging, get/set through the variable table generated from modelDescription.xml, sample
 * scheduling and FMU state. The algorithm lives in controller.c and knows nothing of FMI. No
 * global mutable state: everything an instance needs is in its Instance struct.
 *
 * Timing: samples are at t_k = t_start + k Ts. fmi2DoStep(t, h) executes every sample with
 * t <= t_k < t + h, each reading the inputs held over the step (canInterpolateInputs = false);
 * the outputs after the step are those of the last sample. With h = Ts a sample's output becomes
 * visible at the end of its step, i.e. from t_k + Ts on: one sample of computation delay, and no
 * direct feedthrough from an input to an output (ModelStructure: dependencies=""). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "controller.h"
#include "ct_vars.h"
#include "fmi2Functions.h"
#include "fmi_common.h"

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INIT = 1 << 1,
    MODE_STEP = 1 << 2, /* step complete, between fmi2DoStep calls */
    MODE_TERMINATED = 1 << 3,
    MODE_ERROR = 1 << 4
} Mode;
#define MODE_ANY (MODE_INSTANTIATED | MODE_INIT | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MODE_AFTER_INST (MODE_INIT | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MODE_SETTABLE (MODE_INSTANTIATED | MODE_INIT | MODE_STEP)

/* log categories, message escaping and the serialized-state envelope: fmi/fmi_common.h, shared
 * with the plant's glue */

/* A communication step may hold at most this many samples (a bad step size must not hang the
 * host: 1e7 samples are ~10 s of CPU). */
#define CT_MAX_SAMPLES_PER_STEP 10000000.0

/* Everything that makes up the FMU state (fmi2GetFMUstate copies it whole). No pointers. */
typedef struct {
    Mode mode;
    double time, t_start;
    double n_samples; /* samples done since t_start (a double: exact up to 2^53) */
    CT_Params P;
    CT_Inputs in;
    CT_Outputs out;
    CT_State ctl;
    SP_Geometry G;
} State;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int log_on[FC_LOG_NCAT];
    State st;
} Instance;

static const char *mode_name(Mode m) {
    switch (m) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INIT: return "InitializationMode";
    case MODE_STEP: return "StepComplete";
    case MODE_TERMINATED: return "Terminated";
    default: return "Error";
    }
}

/* ---- logging ----------------------------------------------------------------------------- */

static void log_msg(Instance *S, fmi2Status status, int cat, const char *fmt, ...) SP_PRINTF(4, 5);
static void log_msg(Instance *S, fmi2Status status, int cat, const char *fmt, ...) {
    if (!S->logger || !fc_log_enabled(S->log_on, cat)) return;
    char raw[512], buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    fc_escape_percent(raw, buf, sizeof buf); /* the logger's message is a format string */
    S->logger(S->env, S->name, status, FC_LOG_NAMES[cat], buf);
}

static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...) SP_PRINTF(4, 5);
static fmi2Status fail(Instance *S, fmi2Status st, const char *fn, const char *fmt, ...) {
    char buf[480];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log_msg(S, st, fc_status_category((int)st), "%s: %s", fn, buf);
    return st;
}

#define BEGIN(fn, allowed)                                                                       \
    Instance *S = (Instance *)c;                                                                 \
    if (!S) return fmi2Error;                                                                    \
    if (!(S->st.mode & (allowed)))                                                               \
        return fail(S, fmi2Error, fn, "illegal call sequence: not allowed in %s",                \
                    mode_name(S->st.mode));

/* ---- variables --------------------------------------------------------------------------- */

static double *field(State *st, const CT_Var *v) {
    switch (v->kind) {
    case CT_VK_PARAM:
    case CT_VK_TPARAM: return (double *)((char *)&st->P + v->pos);
    case CT_VK_INPUT: return (double *)((char *)&st->in + v->pos);
    default: return (double *)((char *)&st->out + v->pos);
    }
}

static void set_start_values(Instance *S) {
    memset(&S->st.out, 0, sizeof S->st.out);
    for (size_t k = 0; k < CT_NUMBER_OF_VARIABLES; k++)
        if (CT_VARS[k].kind != CT_VK_OUTPUT) *field(&S->st, &CT_VARS[k]) = CT_VARS[k].start;
    ct_reset(&S->st.ctl);
    S->st.n_samples = 0;
}

static const CT_Var *find_var(fmi2ValueReference vr) {
    size_t lo = 0, hi = CT_NUMBER_OF_VARIABLES;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (CT_VARS[mid].vr == vr) return &CT_VARS[mid];
        if (CT_VARS[mid].vr < vr) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

/* Outputs before the first sample: u = 0 (start), d_ref from the current reference. */
static void initial_outputs(Instance *S) {
    double d_ref_dot[SP_NLEGS];
    int clipped[SP_NLEGS];
    ct_geometry(&S->st.P, &S->st.G);
    ct_leg_references(&S->st.P, &S->st.G, S->st.in.ref, S->st.in.ref_dot, S->st.out.d_ref, d_ref_dot, clipped);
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
    if (fmuType != fmi2CoSimulation) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: StewartController is a Co-Simulation FMU only (fmuType must be fmi2CoSimulation)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, CT_MODEL_GUID) != 0) {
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
    S->st.mode = MODE_INSTANTIATED;
    fc_log_init(S->log_on, loggingOn);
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
    (void)toleranceDefined; /* a discrete controller has no tolerance */
    (void)tolerance;
    if (!isfinite(startTime)) return fail(S, fmi2Error, "fmi2SetupExperiment", "startTime is not finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(S, fmi2Error, "fmi2SetupExperiment", "stopTime %g is before startTime %g", stopTime, startTime);
    S->st.time = startTime;
    S->st.t_start = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MODE_INSTANTIATED)
    S->st.mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MODE_INIT)
    SP_Msg msg;
    if (ct_check_params(&S->st.P, &msg) != SP_OK)
        return fail(S, fmi2Error, "fmi2ExitInitializationMode", "%s", msg.text);
    initial_outputs(S);
    ct_reset(&S->st.ctl);
    S->st.n_samples = 0;
    S->st.t_start = S->st.time;
    S->st.mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MODE_STEP)
    S->st.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MODE_ANY)
    S->st.mode = MODE_INSTANTIATED;
    S->st.time = 0;
    S->st.t_start = 0;
    set_start_values(S);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN("fmi2GetReal", MODE_ANY)
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, "fmi2GetReal", "NULL argument");
    if (S->st.mode & (MODE_INSTANTIATED | MODE_INIT)) { /* d_ref is calculated from the inputs */
        SP_Msg msg;
        for (size_t k = 0; k < nvr; k++) {
            const CT_Var *v = find_var(vr[k]);
            if (v && v->kind == CT_VK_OUTPUT && v->pos >= offsetof(CT_Outputs, d_ref)) {
                if (ct_check_params(&S->st.P, &msg) != SP_OK)
                    return fail(S, fmi2Error, "fmi2GetReal", "d_ref needs valid parameters: %s", msg.text);
                initial_outputs(S);
                break;
            }
        }
    }
    for (size_t k = 0; k < nvr; k++) {
        const CT_Var *v = find_var(vr[k]);
        if (!v) return fail(S, fmi2Error, "fmi2GetReal", "unknown value reference %u", vr[k]);
        value[k] = *field(&S->st, v);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    BEGIN("fmi2SetReal", MODE_SETTABLE)
    const char *fn = "fmi2SetReal";
    if (nvr > 0 && (!vr || !value)) return fail(S, fmi2Error, fn, "NULL argument");
    /* check all first, then apply: a refused call changes nothing */
    for (size_t k = 0; k < nvr; k++) {
        const CT_Var *v = find_var(vr[k]);
        if (!v) return fail(S, fmi2Error, fn, "unknown value reference %u", vr[k]);
        if (v->kind == CT_VK_OUTPUT) return fail(S, fmi2Error, fn, "%s is an output and cannot be set", v->name);
        if (v->kind == CT_VK_PARAM && S->st.mode == MODE_STEP)
            return fail(S, fmi2Error, fn, "%s is a fixed parameter: it cannot be set after initialization", v->name);
        if (!isfinite(value[k])) return fail(S, fmi2Error, fn, "value %g for %s is not finite; not applied", value[k], v->name);
    }
    CT_Params old = S->st.P;
    for (size_t k = 0; k < nvr; k++) *field(&S->st, find_var(vr[k])) = value[k];
    if (S->st.mode == MODE_STEP) { /* tunable parameters take effect at once: check them now */
        SP_Msg msg;
        if (ct_check_params(&S->st.P, &msg) != SP_OK) {
            S->st.P = old;
            return fail(S, fmi2Error, fn, "%s; not applied", msg.text);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN("fmi2GetInteger", MODE_ANY)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2GetInteger", "the controller has no Integer variables") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN("fmi2SetInteger", MODE_SETTABLE)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2SetInteger", "the controller has no Integer variables") : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN("fmi2GetBoolean", MODE_ANY)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2GetBoolean", "the controller has no Boolean variables") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN("fmi2SetBoolean", MODE_SETTABLE)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2SetBoolean", "the controller has no Boolean variables") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", MODE_ANY)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2GetString", "the controller has no String variables") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", MODE_SETTABLE)
    (void)vr;
    (void)value;
    return nvr ? fail(S, fmi2Error, "fmi2SetString", "the controller has no String variables") : fmi2OK;
}

/* ---- FMU state ---------------------------------------------------------------------------
 * fmi2GetFMUstate copies the whole State (no pointers) into a tagged snapshot; serialization
 * writes it field by field in the project's envelope (fmi/fmi_common.h: "SCFS", version, length,
 * interface, sizes, fields, FNV-1a checksum). A state, set or deserialized, is refused unless
 * every field passes the checks a setter or initialisation would apply (check_state); the
 * geometry is derived, recomputed from the parameters. */

#define FMUSTATE_MAGIC 0x53434653u /* "SCFS" */
#define FMUSTATE_VERSION 1u

typedef struct {
    unsigned magic;
    State st;
} Snapshot;

static Snapshot *as_snapshot(fmi2FMUstate p) {
    Snapshot *s = (Snapshot *)p;
    return (s && s->magic == FMUSTATE_MAGIC) ? s : NULL;
}

#define N_PARAMS (sizeof(CT_Params) / sizeof(double))
#define N_INPUTS (sizeof(CT_Inputs) / sizeof(double))
#define N_OUTPUTS (sizeof(CT_Outputs) / sizeof(double))
static const unsigned SIZES[4] = {(unsigned)N_PARAMS, (unsigned)N_INPUTS, (unsigned)N_OUTPUTS, SP_NLEGS};
static const char *const SIZE_NAMES[4] = {"Real parameters", "inputs", "outputs", "legs"};

static const FC_Format FORMAT = {"StewartController", FMUSTATE_MAGIC, FMUSTATE_VERSION, 4, SIZES, SIZE_NAMES};

static int all_finite(const double *v, size_t n) {
    for (size_t k = 0; k < n; k++)
        if (!isfinite(v[k])) return 0;
    return 1;
}

static int is_flag(int v) { return v == 0 || v == 1; }

/* Is st a state an instance can be in? Logs the first field that fails, under fn. */
static fmi2Status check_state(Instance *S, const State *st, const char *fn) {
    const int m = (int)st->mode;
    if (!(m == MODE_INSTANTIATED || m == MODE_INIT || m == MODE_STEP || m == MODE_TERMINATED))
        return fail(S, fmi2Error, fn, "FMU state refused: mode word %d is not a mode of this FMU", m);
    if (!isfinite(st->time) || !isfinite(st->t_start))
        return fail(S, fmi2Error, fn, "FMU state refused: time %g or start time %g is not finite", st->time, st->t_start);
    if (!(st->n_samples >= 0 && st->n_samples <= 9007199254740992.0 && st->n_samples == floor(st->n_samples)))
        return fail(S, fmi2Error, fn, "FMU state refused: sample count %g is not a whole number >= 0", st->n_samples);
    for (size_t k = 0; k < CT_NUMBER_OF_VARIABLES; k++) {
        const CT_Var *v = &CT_VARS[k];
        double value = *(const double *)((const char *)(v->kind == CT_VK_INPUT    ? (const void *)&st->in
                                                        : v->kind == CT_VK_OUTPUT ? (const void *)&st->out
                                                                                  : (const void *)&st->P) +
                                         v->pos);
        if (!isfinite(value))
            return fail(S, fmi2Error, fn, "FMU state refused: value %g for %s is not finite", value, v->name);
    }
    SP_Msg msg; /* past initialisation the parameters passed fmi2ExitInitializationMode's checks */
    if ((m == MODE_STEP || m == MODE_TERMINATED) && ct_check_params(&st->P, &msg) != SP_OK)
        return fail(S, fmi2Error, fn, "FMU state refused: %s", msg.text);
    if (!all_finite(st->ctl.i_term, SP_NLEGS) || !all_finite(st->ctl.d_term, SP_NLEGS) ||
        !all_finite(st->ctl.y_prev, SP_NLEGS))
        return fail(S, fmi2Error, fn, "FMU state refused: the controller memory is not finite");
    for (int i = 0; i < SP_NLEGS; i++)
        if (!is_flag(st->ctl.have_prev[i]) || !is_flag(st->ctl.meas_bad[i]) || !is_flag(st->ctl.ref_clipped[i]))
            return fail(S, fmi2Error, fn, "FMU state refused: flags of leg %d are %d, %d, %d, not 0 or 1", i + 1,
                        st->ctl.have_prev[i], st->ctl.meas_bad[i], st->ctl.ref_clipped[i]);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", MODE_ANY)
    if (!FMUstate) return fail(S, fmi2Error, "fmi2GetFMUstate", "NULL argument");
    Snapshot *snap = *FMUstate ? as_snapshot(*FMUstate) : (Snapshot *)calloc(1, sizeof(Snapshot));
    if (!snap) return fail(S, fmi2Error, "fmi2GetFMUstate", "*FMUstate is neither NULL nor a state of this FMU");
    snap->magic = FMUSTATE_MAGIC;
    snap->st = S->st;
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", MODE_ANY)
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap) return fail(S, fmi2Error, "fmi2SetFMUstate", "not a state of this FMU");
    if (check_state(S, &snap->st, "fmi2SetFMUstate") != fmi2OK) return fmi2Error;
    S->st = snap->st;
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

/* The fields, in format order; the same function writes (dir = 0) and reads (dir = 1). */
static void fields(FC_Bytes *b, void *p, int dir) {
    State *st = (State *)p;
    int mode = (int)st->mode;
    fc_i32(b, &mode, dir);
    st->mode = (Mode)mode;
    fc_f64(b, &st->time, dir);
    fc_f64(b, &st->t_start, dir);
    fc_f64(b, &st->n_samples, dir);
    fc_f64s(b, (double *)&st->P, N_PARAMS, dir);
    fc_f64s(b, (double *)&st->in, N_INPUTS, dir);
    fc_f64s(b, (double *)&st->out, N_OUTPUTS, dir);
    for (int i = 0; i < SP_NLEGS; i++) {
        fc_f64(b, &st->ctl.i_term[i], dir);
        fc_f64(b, &st->ctl.d_term[i], dir);
        fc_f64(b, &st->ctl.y_prev[i], dir);
        fc_i32(b, &st->ctl.have_prev[i], dir);
        fc_i32(b, &st->ctl.meas_bad[i], dir);
        fc_i32(b, &st->ctl.ref_clipped[i], dir);
    }
}

static size_t serialize(const State *st, unsigned char *buf, size_t cap) {
    State copy = *st;
    return fc_serialize(&FORMAT, (int)fmi2CoSimulation, fields, &copy, buf, cap);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", MODE_ANY)
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap || !size) return fail(S, fmi2Error, "fmi2SerializedFMUstateSize", "not a state of this FMU");
    *size = serialize(&snap->st, NULL, 0);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", MODE_ANY)
    Snapshot *snap = as_snapshot(FMUstate);
    if (!snap || !serializedState) return fail(S, fmi2Error, "fmi2SerializeFMUstate", "not a state of this FMU");
    size_t need = serialize(&snap->st, NULL, 0);
    if (size < need)
        return fail(S, fmi2Error, "fmi2SerializeFMUstate", "buffer of %u bytes is too small (%u needed)",
                    (unsigned)size, (unsigned)need);
    serialize(&snap->st, (unsigned char *)serializedState, size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", MODE_ANY)
    const char *fn = "fmi2DeSerializeFMUstate";
    if (!serializedState || !FMUstate) return fail(S, fmi2Error, fn, "NULL argument");
    if (*FMUstate && !as_snapshot(*FMUstate))
        return fail(S, fmi2Error, fn, "*FMUstate is neither NULL nor a state of this FMU");
    FC_Bytes b;
    char why[300];
    if (fc_open_serialized(&FORMAT, (int)fmi2CoSimulation, (const unsigned char *)serializedState, size, &b, why,
                           sizeof why))
        return fail(S, fmi2Error, fn, "%s", why);
    State st = S->st;
    fields(&b, &st, 1);
    if (fc_close_serialized(&b, size, why, sizeof why)) return fail(S, fmi2Error, fn, "%s", why);
    if (check_state(S, &st, fn) != fmi2OK) return fmi2Error;
    ct_geometry(&st.P, &st.G); /* derived */
    Snapshot *snap = *FMUstate ? as_snapshot(*FMUstate) : (Snapshot *)calloc(1, sizeof(Snapshot));
    if (!snap) return fail(S, fmi2Error, fn, "out of memory");
    snap->magic = FMUSTATE_MAGIC;
    snap->st = st;
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN("fmi2GetDirectionalDerivative", MODE_ANY)
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail(S, fmi2Error, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative = false)");
}

/* ---- Co-Simulation ------------------------------------------------------------------------ */

static void log_changes(Instance *S, double t, const CT_Changes *ch) {
    for (int i = 0; i < SP_NLEGS; i++) {
        const unsigned bit = 1u << i;
        if (ch->meas_bad_on & bit)
            log_msg(S, fmi2Warning, FC_LOG_WARNING,
                    "t = %.6g s: d_meas[%d] = %g m is not a plausible leg length; valve %d closed (u = 0) until it is",
                    t, i + 1, S->st.in.d_meas[i], i + 1);
        if (ch->meas_bad_off & bit)
            log_msg(S, fmi2OK, FC_LOG_EVENTS, "t = %.6g s: d_meas[%d] plausible again; leg %d controlled", t, i + 1, i + 1);
        if (ch->clip_on & bit)
            log_msg(S, fmi2Warning, FC_LOG_WARNING,
                    "t = %.6g s: the reference pose needs leg %d outside [d_min, d_max]; reference clipped to the stroke",
                    t, i + 1);
        if (ch->clip_off & bit)
            log_msg(S, fmi2OK, FC_LOG_EVENTS, "t = %.6g s: leg %d reference inside the stroke again", t, i + 1);
    }
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN("fmi2DoStep", MODE_STEP)
    (void)noSetFMUStatePriorToCurrentPoint;
    const char *fn = "fmi2DoStep";
    if (!(h > 0) || !isfinite(h)) return fail(S, fmi2Error, fn, "communicationStepSize %g must be > 0", h);
    if (!(fabs(t - S->st.time) <= 1e-9 * (1.0 + fabs(t))))
        return fail(S, fmi2Error, fn, "currentCommunicationPoint %.17g is not the FMU's time %.17g", t, S->st.time);
    const double Ts = S->st.P.Ts;
    /* sample k fires in the step that holds t_k, with a tolerance of 1e-9 Ts for the rounding of
     * the master's time grid */
    const double t_end = t + h - 1e-9 * Ts;
    const double n_last = floor((t_end - S->st.t_start) / Ts); /* index of the last sample < t_end */
    if (n_last - S->st.n_samples + 1 > CT_MAX_SAMPLES_PER_STEP)
        return fail(S, fmi2Error, fn, "communicationStepSize %g s spans %.0f samples of Ts = %g s; at most %.0f per step",
                    h, n_last - S->st.n_samples + 1, Ts, CT_MAX_SAMPLES_PER_STEP);
    while (S->st.n_samples <= n_last) {
        CT_Changes ch;
        ct_sample(&S->st.P, &S->st.G, &S->st.in, &S->st.ctl, &S->st.out, &ch);
        if (ch.meas_bad_on | ch.meas_bad_off | ch.clip_on | ch.clip_off)
            log_changes(S, S->st.t_start + S->st.n_samples * Ts, &ch);
        S->st.n_samples += 1;
    }
    S->st.time = t + h;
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
    return fail(S, fmi2Error, "fmi2SetRealInputDerivatives", "inputs are sampled, not interpolated (canInterpolateInputs = false)");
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
    *value = fmi2OK;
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
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN("fmi2GetStringStatus", MODE_AFTER_INST)
    (void)s;
    (void)value;
    return fmi2Discard;
}
