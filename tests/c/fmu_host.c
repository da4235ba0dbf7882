/* A minimal FMI 2.0 importer, written for the cross-platform test (tests/test_win64.py): it loads
 * the FMU's binary the way Windows importers do (LoadLibrary/GetProcAddress; dlopen/dlsym on
 * Linux, so that the same program runs the linux64 binary for comparison), and runs
 *   ME     instantiate, initialise, then at a set of states and inputs: derivatives, event
 *          indicators, outputs, the Jacobian by directional derivatives at the initial state,
 *          FMU state get/set;
 *   CS     an input sequence replayed through fmi2DoStep (the default scenario's), outputs after
 *          every step; at step `mid` the FMU state is got, serialized and written to a file; at
 *          the end the run is rolled back to it and replayed; corrupted and truncated buffers;
 *   bad    input the glue must refuse (non-finite values, unknown references, calls out of
 *          sequence, a wrong GUID, a foreign FMU state pointer);
 *   resume (second mode) a serialized state read from a file (written by this or the other
 *          platform's binary) and the replay continued from step `mid`.
 * Every double is written and read as its IEEE-754 bit pattern in hex, so nothing depends on the
 * C runtime's decimal conversions (msvcrt's differ from glibc's).
 *
 *   fmu_host <binary> <case file> run <state file to write>  > out.txt
 *   fmu_host <binary> <case file> resume <state file to read> > out.txt
 *
 * The case file (written by the test from modelDescription.xml) is whitespace-separated:
 *   guid <guid> resource <uri> nx <n> nz <n>
 *   states <n> vr..  derivatives <n> vr..  inputs <n> vr..  outputs <n> vr..  booleans <n> vr..
 *   start <n> (vr hex)..     (Boolean outputs are written as 0.0/1.0 doubles, tag <tag>_bool)
 *   me <K> then K records of (inputs hex.. , nx relative offsets hex..)
 *   cs <N> h <hex> mid <k> then N records of inputs hex..
 *   bad <vr of a calculated output> <unknown vr> <K> then K records of (state index, hex value):
 *       states outside the physical domain, each set alone on the ME instance
 * Output lines: "<tag> <index> <hex>..." for numbers, "status <label> <int>" for return codes.
 * Exit code 0 when the program ran to the end (the comparison is the test's job), 2 on a
 * missing function or file. */
#define __USE_MINGW_ANSI_STDIO 1
#include <inttypes.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Lib;
static Lib lib_open(const char *p) { return LoadLibraryA(p); }
static void *lib_sym(Lib h, const char *n) { return (void *)GetProcAddress(h, n); }
static void lib_close(Lib h) { FreeLibrary(h); }
#else
#include <dlfcn.h>
typedef void *Lib;
static Lib lib_open(const char *p) { return dlopen(p, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(Lib h, const char *n) { return dlsym(h, n); }
static void lib_close(Lib h) { dlclose(h); }
#endif

#include "fmi2FunctionTypes.h"

#define F(name) fmi2##name##TYPE *name
typedef struct {
    F(Instantiate); F(FreeInstance); F(SetupExperiment); F(EnterInitializationMode);
    F(ExitInitializationMode); F(Terminate); F(Reset); F(GetReal); F(SetReal); F(GetBoolean);
    F(NewDiscreteStates); F(EnterContinuousTimeMode); F(EnterEventMode); F(SetTime);
    F(SetContinuousStates); F(GetContinuousStates); F(GetNominalsOfContinuousStates);
    F(GetDerivatives); F(GetEventIndicators); F(CompletedIntegratorStep); F(GetDirectionalDerivative);
    F(GetFMUstate); F(SetFMUstate); F(FreeFMUstate); F(SerializedFMUstateSize); F(SerializeFMUstate);
    F(DeSerializeFMUstate); F(DoStep);
} Api;
#undef F

static Api api;
static long n_logged = 0;

static void die(const char *msg, const char *arg) {
    fprintf(stderr, "fmu_host: %s %s\n", msg, arg ? arg : "");
    exit(2);
}

static void load(Lib h) {
#define L(name)                                                                   \
    do {                                                                          \
        api.name = (fmi2##name##TYPE *)lib_sym(h, "fmi2" #name);                  \
        if (!api.name) die("missing function", "fmi2" #name);                     \
    } while (0)
    L(Instantiate); L(FreeInstance); L(SetupExperiment); L(EnterInitializationMode);
    L(ExitInitializationMode); L(Terminate); L(Reset); L(GetReal); L(SetReal); L(GetBoolean);
    L(NewDiscreteStates); L(EnterContinuousTimeMode); L(EnterEventMode); L(SetTime);
    L(SetContinuousStates); L(GetContinuousStates); L(GetNominalsOfContinuousStates);
    L(GetDerivatives); L(GetEventIndicators); L(CompletedIntegratorStep); L(GetDirectionalDerivative);
    L(GetFMUstate); L(SetFMUstate); L(FreeFMUstate); L(SerializedFMUstateSize); L(SerializeFMUstate);
    L(DeSerializeFMUstate); L(DoStep);
#undef L
}

static void logger(fmi2ComponentEnvironment env, fmi2String inst, fmi2Status st, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env;
    (void)inst;
    n_logged++;
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%d %s] ", (int)st, cat ? cat : "");
    vfprintf(stderr, msg ? msg : "", ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *host_calloc(size_t n, size_t s) { return calloc(n, s); }
static void host_free(void *p) { free(p); }
static fmi2CallbackFunctions callbacks = {logger, host_calloc, host_free, NULL, NULL};

/* ---- case file ---- */
typedef struct {
    char guid[128], resource[1024];
    int nx, nz, n_states, n_der, n_in, n_out, n_bool, n_start;
    unsigned *states, *der, *in, *out, *bools, *start_vr;
    double *start_val;
    int me_k;
    double *me_in, *me_dx; /* me_k x n_in, me_k x nx */
    int cs_n, cs_mid;
    double cs_h, *cs_u; /* cs_n x n_in */
    unsigned bad_output, bad_unknown;
    int n_bad_x, *bad_x_index;
    double *bad_x_value;
} Case;

static FILE *cf;
static void expect(const char *word) {
    char buf[64];
    if (fscanf(cf, "%63s", buf) != 1 || strcmp(buf, word) != 0) die("case file: expected", word);
}
static int read_int(void) {
    int v;
    if (fscanf(cf, "%d", &v) != 1) die("case file: expected an integer", NULL);
    return v;
}
static double read_hex(void) {
    char buf[32];
    if (fscanf(cf, "%31s", buf) != 1) die("case file: expected a hex double", NULL);
    uint64_t u = strtoull(buf, NULL, 16);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}
static unsigned *read_vrs(const char *word, int *n) {
    expect(word);
    *n = read_int();
    unsigned *v = (unsigned *)calloc((size_t)*n + 1, sizeof *v);
    for (int i = 0; i < *n; i++) v[i] = (unsigned)read_int();
    return v;
}

static void read_case(const char *path, Case *c) {
    cf = fopen(path, "r");
    if (!cf) die("cannot open", path);
    expect("guid");
    if (fscanf(cf, "%127s", c->guid) != 1) die("case file: guid", NULL);
    expect("resource");
    if (fscanf(cf, "%1023s", c->resource) != 1) die("case file: resource", NULL);
    expect("nx");
    c->nx = read_int();
    expect("nz");
    c->nz = read_int();
    c->states = read_vrs("states", &c->n_states);
    c->der = read_vrs("derivatives", &c->n_der);
    c->in = read_vrs("inputs", &c->n_in);
    c->out = read_vrs("outputs", &c->n_out);
    c->bools = read_vrs("booleans", &c->n_bool);
    expect("start");
    c->n_start = read_int();
    c->start_vr = (unsigned *)calloc((size_t)c->n_start + 1, sizeof(unsigned));
    c->start_val = (double *)calloc((size_t)c->n_start + 1, sizeof(double));
    for (int i = 0; i < c->n_start; i++) {
        c->start_vr[i] = (unsigned)read_int();
        c->start_val[i] = read_hex();
    }
    expect("me");
    c->me_k = read_int();
    c->me_in = (double *)calloc((size_t)(c->me_k * c->n_in) + 1, sizeof(double));
    c->me_dx = (double *)calloc((size_t)(c->me_k * c->nx) + 1, sizeof(double));
    for (int k = 0; k < c->me_k; k++) {
        for (int i = 0; i < c->n_in; i++) c->me_in[k * c->n_in + i] = read_hex();
        for (int i = 0; i < c->nx; i++) c->me_dx[k * c->nx + i] = read_hex();
    }
    expect("cs");
    c->cs_n = read_int();
    expect("h");
    c->cs_h = read_hex();
    expect("mid");
    c->cs_mid = read_int();
    c->cs_u = (double *)calloc((size_t)(c->cs_n * c->n_in) + 1, sizeof(double));
    for (int k = 0; k < c->cs_n * c->n_in; k++) c->cs_u[k] = read_hex();
    expect("bad");
    c->bad_output = (unsigned)read_int();
    c->bad_unknown = (unsigned)read_int();
    c->n_bad_x = read_int();
    c->bad_x_index = (int *)calloc((size_t)c->n_bad_x + 1, sizeof(int));
    c->bad_x_value = (double *)calloc((size_t)c->n_bad_x + 1, sizeof(double));
    for (int i = 0; i < c->n_bad_x; i++) {
        c->bad_x_index[i] = read_int();
        c->bad_x_value[i] = read_hex();
        if (c->bad_x_index[i] < 0 || c->bad_x_index[i] >= c->nx) die("case file: bad state index", NULL);
    }
    fclose(cf);
    if (c->n_states != c->nx || c->n_der != c->nx) die("case file: state count mismatch", NULL);
}

/* ---- output ---- */
static void put(const char *tag, int idx, const double *v, int n) {
    printf("%s %d", tag, idx);
    for (int i = 0; i < n; i++) {
        uint64_t u;
        memcpy(&u, &v[i], sizeof u);
        printf(" %016" PRIx64, u);
    }
    printf("\n");
}
static void status(const char *label, int v) { printf("status %s %d\n", label, v); }

static fmi2Component make(const Case *c, fmi2Type type, int *ok) {
    fmi2Component m = api.Instantiate("host", type, c->guid, c->resource, &callbacks, fmi2False, fmi2False);
    if (!m) {
        *ok = 0;
        return NULL;
    }
    int s = api.SetupExperiment(m, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (c->n_start) s |= api.SetReal(m, c->start_vr, (size_t)c->n_start, c->start_val);
    s |= api.EnterInitializationMode(m);
    s |= api.ExitInitializationMode(m);
    *ok = s == fmi2OK;
    return m;
}

/* ---- ME ---- */
static void run_me(const Case *c) {
    int ok;
    fmi2Component m = make(c, fmi2ModelExchange, &ok);
    status("me_instantiate_init", m ? (ok ? 0 : 1) : -1);
    if (!m) return;
    fmi2EventInfo ei;
    memset(&ei, 0, sizeof ei);
    int guard = 0;
    do {
        status("me_new_discrete_states", api.NewDiscreteStates(m, &ei));
    } while (ei.newDiscreteStatesNeeded && ++guard < 10);
    status("me_enter_ct", api.EnterContinuousTimeMode(m));
    int nx = c->nx;
    double *x0 = (double *)calloc((size_t)nx, sizeof(double)), *nom = (double *)calloc((size_t)nx, sizeof(double));
    double *x = (double *)calloc((size_t)nx, sizeof(double)), *dx = (double *)calloc((size_t)nx, sizeof(double));
    double *z = (double *)calloc((size_t)c->nz + 1, sizeof(double)), *y = (double *)calloc((size_t)c->n_out, sizeof(double));
    status("me_get_x0", api.GetContinuousStates(m, x0, (size_t)nx));
    status("me_get_nominals", api.GetNominalsOfContinuousStates(m, nom, (size_t)nx));
    put("me_x0", 0, x0, nx);
    put("me_nominal", 0, nom, nx);
    /* Jacobian at the initial state: d(der)/d(x_j), one directional derivative per state */
    double *col = (double *)calloc((size_t)nx, sizeof(double)), one = 1.0;
    for (int j = 0; j < nx; j++) {
        int s = api.GetDirectionalDerivative(m, c->der, (size_t)nx, &c->states[j], 1, &one, col);
        status("me_dirder", s);
        put("me_jac", j, col, nx);
    }
    for (int k = 0; k < c->me_k; k++) {
        for (int i = 0; i < nx; i++) x[i] = x0[i] + c->me_dx[k * nx + i] * nom[i];
        status("me_set_time", api.SetTime(m, 1e-3 * k));
        status("me_set_inputs", api.SetReal(m, c->in, (size_t)c->n_in, &c->me_in[k * c->n_in]));
        status("me_set_x", api.SetContinuousStates(m, x, (size_t)nx));
        status("me_der", api.GetDerivatives(m, dx, (size_t)nx));
        status("me_ei", api.GetEventIndicators(m, z, (size_t)c->nz));
        status("me_out", api.GetReal(m, c->out, (size_t)c->n_out, y));
        put("me_der", k, dx, nx);
        put("me_ei", k, z, c->nz);
        put("me_y", k, y, c->n_out);
    }
    /* FMU state: get, change the states, set back: bit-identical states */
    fmi2FMUstate s = NULL;
    status("me_get_fmustate", api.GetFMUstate(m, &s));
    double *xa = (double *)calloc((size_t)nx, sizeof(double)), *xb = (double *)calloc((size_t)nx, sizeof(double));
    api.GetContinuousStates(m, xa, (size_t)nx);
    api.SetContinuousStates(m, x0, (size_t)nx);
    status("me_set_fmustate", api.SetFMUstate(m, s));
    api.GetContinuousStates(m, xb, (size_t)nx);
    status("me_fmustate_restored", memcmp(xa, xb, (size_t)nx * sizeof(double)) == 0);
    /* bad input: a non-finite state, states outside the domain (derivatives refused, then the
     * instance works again at a good state), a foreign FMU state */
    double nan = strtod("nan", NULL);
    memcpy(x, xa, (size_t)nx * sizeof(double));
    x[0] = nan;
    status("bad_me_nan_state", api.SetContinuousStates(m, x, (size_t)nx));
    for (int b = 0; b < c->n_bad_x; b++) {
        memcpy(x, xa, (size_t)nx * sizeof(double));
        x[c->bad_x_index[b]] = c->bad_x_value[b];
        status("bad_me_state_set", api.SetContinuousStates(m, x, (size_t)nx));
        status("bad_me_state_derivatives", api.GetDerivatives(m, dx, (size_t)nx));
        status("bad_me_state_outputs", api.GetReal(m, c->out, (size_t)c->n_out, y));
        api.SetContinuousStates(m, xa, (size_t)nx);
        status("bad_me_state_recovered", api.GetDerivatives(m, dx, (size_t)nx));
    }
    int garbage[16] = {42};
    status("bad_me_foreign_fmustate", api.SetFMUstate(m, (fmi2FMUstate)garbage));
    status("bad_me_dostep_on_me", api.DoStep(m, 0.0, 1e-3, fmi2True));
    status("bad_me_second_exit_init", api.ExitInitializationMode(m));
    api.FreeFMUstate(m, &s);
    status("me_free_fmustate_nulls", s == NULL);
    status("me_terminate", api.Terminate(m));
    api.FreeInstance(m);
    free(x0), free(nom), free(x), free(dx), free(z), free(y), free(col), free(xa), free(xb);
}

/* ---- bad input on a fresh CS instance ---- */
static void run_bad(const Case *c) {
    fmi2Component w = api.Instantiate("host", fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}",
                                      c->resource, &callbacks, fmi2False, fmi2False);
    status("bad_wrong_guid_refused", w == NULL);
    if (w) api.FreeInstance(w);
    fmi2Component m = api.Instantiate("host", fmi2CoSimulation, c->guid, c->resource, &callbacks, fmi2False, fmi2False);
    if (!m) {
        status("bad_instantiate", -1);
        return;
    }
    status("bad_exit_init_never_entered", api.ExitInitializationMode(m));
    api.SetupExperiment(m, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    api.EnterInitializationMode(m);
    api.ExitInitializationMode(m);
    double v = 0.0, nan = strtod("nan", NULL), inf = strtod("inf", NULL), before, after;
    api.GetReal(m, &c->in[0], 1, &before);
    status("bad_nan_input", api.SetReal(m, &c->in[0], 1, &nan));
    status("bad_inf_input", api.SetReal(m, &c->in[0], 1, &inf));
    api.GetReal(m, &c->in[0], 1, &after);
    status("bad_input_not_applied", memcmp(&before, &after, sizeof before) == 0);
    status("bad_unknown_vr_get", api.GetReal(m, &c->bad_unknown, 1, &v));
    status("bad_unknown_vr_set", api.SetReal(m, &c->bad_unknown, 1, &v));
    status("bad_set_calculated_output", api.SetReal(m, &c->bad_output, 1, &v));
    status("bad_negative_step", api.DoStep(m, 0.0, -1e-3, fmi2True));
    status("bad_wrong_communication_point", api.DoStep(m, 1.0, 1e-3, fmi2True));
    status("bad_get_derivatives_on_cs", api.GetDerivatives(m, &v, 1));
    status("bad_null_fmustate_out", api.GetFMUstate(m, NULL));
    status("bad_deserialize_null", api.DeSerializeFMUstate(m, NULL, 0, NULL));
    status("bad_reset", api.Reset(m));
    api.FreeInstance(m);
}

/* ---- CS ---- */
static int get_bools(const Case *c, fmi2Component m, double *yb) {
    fmi2Boolean b[64];
    int s = fmi2OK;
    for (int i0 = 0; i0 < c->n_bool; i0 += 64) {
        int n = c->n_bool - i0 < 64 ? c->n_bool - i0 : 64;
        s |= api.GetBoolean(m, &c->bools[i0], (size_t)n, b);
        for (int i = 0; i < n; i++) yb[i0 + i] = b[i] ? 1.0 : 0.0;
    }
    return s;
}

static void cs_steps(const Case *c, fmi2Component m, int k0, int k1, const char *tag, double *y) {
    char btag[64];
    snprintf(btag, sizeof btag, "%s_bool", tag);
    double *yb = (double *)calloc((size_t)c->n_bool + 1, sizeof(double));
    for (int k = k0; k < k1; k++) {
        int s = api.SetReal(m, c->in, (size_t)c->n_in, &c->cs_u[k * c->n_in]);
        s |= api.DoStep(m, k * c->cs_h, c->cs_h, fmi2True);
        s |= api.GetReal(m, c->out, (size_t)c->n_out, y);
        s |= get_bools(c, m, yb);
        if (s != fmi2OK) status(tag, s); /* only non-OK steps are listed */
        put(tag, k + 1, y, c->n_out);
        put(btag, k + 1, yb, c->n_bool);
    }
    free(yb);
}

static void run_cs(const Case *c, const char *state_path) {
    int ok;
    fmi2Component m = make(c, fmi2CoSimulation, &ok);
    status("cs_instantiate_init", m ? (ok ? 0 : 1) : -1);
    if (!m) return;
    double *y = (double *)calloc((size_t)c->n_out, sizeof(double));
    status("cs_get_y0", api.GetReal(m, c->out, (size_t)c->n_out, y));
    put("cs", 0, y, c->n_out);
    cs_steps(c, m, 0, c->cs_mid, "cs", y);
    /* the state at t = mid h: kept, serialized, written for the other platform */
    fmi2FMUstate s = NULL, t = NULL;
    size_t n = 0;
    status("cs_get_fmustate", api.GetFMUstate(m, &s));
    double *xs = (double *)calloc((size_t)c->nx, sizeof(double));
    status("cs_get_x_mid", api.GetReal(m, c->states, (size_t)c->nx, xs));
    put("cs_x_mid", c->cs_mid, xs, c->nx);
    free(xs);
    status("cs_serialized_size", api.SerializedFMUstateSize(m, s, &n));
    printf("serialized_size %u\n", (unsigned)n);
    fmi2Byte *buf = (fmi2Byte *)malloc(n ? n : 1);
    status("cs_serialize", api.SerializeFMUstate(m, s, buf, n));
    status("cs_serialize_short_buffer", api.SerializeFMUstate(m, s, buf, n ? n - 1 : 0));
    FILE *f = fopen(state_path, "wb");
    if (!f || fwrite(buf, 1, n, f) != n) die("cannot write", state_path);
    fclose(f);
    cs_steps(c, m, c->cs_mid, c->cs_n, "cs", y);
    /* roll back to the kept state and replay: must repeat the recorded steps bit for bit */
    double *y2 = (double *)calloc((size_t)c->n_out, sizeof(double));
    status("cs_set_fmustate", api.SetFMUstate(m, s));
    cs_steps(c, m, c->cs_mid, c->cs_n, "cs_rollback", y2);
    /* the serialized copy, deserialized and set: the same again */
    status("cs_deserialize", api.DeSerializeFMUstate(m, buf, n, &t));
    status("cs_set_deserialized", api.SetFMUstate(m, t));
    cs_steps(c, m, c->cs_mid, c->cs_n, "cs_deserialized", y2);
    /* damaged buffers: every truncation and every single-byte corruption refused */
    int accepted = 0, tried = 0;
    for (size_t cut = 0; cut < n; cut += 29, tried++)
        accepted += api.DeSerializeFMUstate(m, buf, cut, &t) != fmi2Error;
    for (size_t k = 0; k < n; k += 31, tried++) {
        buf[k] ^= 0x20;
        accepted += api.DeSerializeFMUstate(m, buf, n, &t) != fmi2Error;
        buf[k] ^= 0x20;
    }
    printf("damaged_buffers_tried %d\n", tried);
    status("cs_damaged_buffers_accepted", accepted);
    api.FreeFMUstate(m, &s);
    api.FreeFMUstate(m, &t);
    status("cs_terminate", api.Terminate(m));
    api.FreeInstance(m);
    free(y), free(y2), free(buf);
}

static void run_resume(const Case *c, const char *state_path) {
    FILE *f = fopen(state_path, "rb");
    if (!f) die("cannot open", state_path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    fmi2Byte *buf = (fmi2Byte *)malloc((size_t)n + 1);
    if (n <= 0 || fread(buf, 1, (size_t)n, f) != (size_t)n) die("cannot read", state_path);
    fclose(f);
    int ok;
    fmi2Component m = make(c, fmi2CoSimulation, &ok);
    status("resume_instantiate_init", m ? (ok ? 0 : 1) : -1);
    if (!m) return;
    fmi2FMUstate s = NULL;
    status("resume_deserialize", api.DeSerializeFMUstate(m, buf, (size_t)n, &s));
    status("resume_set_fmustate", api.SetFMUstate(m, s));
    double *xs = (double *)calloc((size_t)c->nx, sizeof(double));
    status("resume_get_x", api.GetReal(m, c->states, (size_t)c->nx, xs));
    put("resume_x", c->cs_mid, xs, c->nx);
    free(xs);
    double *y = (double *)calloc((size_t)c->n_out, sizeof(double));
    cs_steps(c, m, c->cs_mid, c->cs_n, "resume", y);
    api.FreeFMUstate(m, &s);
    api.Terminate(m);
    api.FreeInstance(m);
    free(y), free(buf);
}

int main(int argc, char **argv) {
    if (argc != 5 || (strcmp(argv[3], "run") && strcmp(argv[3], "resume"))) {
        fprintf(stderr, "usage: fmu_host <binary> <case file> run|resume <state file>\n");
        return 2;
    }
    Lib h = lib_open(argv[1]);
    if (!h) die("cannot load", argv[1]);
    load(h);
    static Case c;
    read_case(argv[2], &c);
    if (strcmp(argv[3], "run") == 0) {
        run_me(&c);
        run_bad(&c);
        run_cs(&c, argv[4]);
    } else {
        run_resume(&c, argv[4]);
    }
    printf("logged %ld\n", n_logged);
    printf("end\n");
    fflush(stdout);
    lib_close(h);
    return 0;
}
