/* The FMI glue's less travelled paths, linked statically so ASan/UBSan and valgrind see them:
 * directional derivatives, FMU state get/set/free, serialization round trip and bad buffers,
 * the call-sequence checks, for ME and CS instances. (The same behaviour is tested from fmpy in
 * tests/test_cosimulation.py and tests/test_fmu_bad_input.py; here the point is memory safety.) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "check.h"
#include "model_vars.h"

static int n_logged = 0;


static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e;
    (void)n;
    (void)s;
    (void)c;
    (void)m;
    n_logged++;
}

static fmi2Component make(fmi2Type type) {
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = fmi2Instantiate("glue", type, SP_MODEL_GUID, "", &cb, fmi2False, fmi2False);
    if (!c) return NULL;
    fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    return c;
}

static void test_me(void) {
    fmi2Component c = make(fmi2ModelExchange);
    CHECK(c != NULL, "instantiate ME");
    fmi2EventInfo info;
    fmi2NewDiscreteStates(c, &info);
    fmi2EnterContinuousTimeMode(c);
    /* directional derivative of all derivatives along one state and one input */
    fmi2ValueReference der[SP_NSTATES], known[2] = {103, 1}; /* leg[1].d, u[1] */
    for (int k = 0; k < SP_NSTATES; k++) der[k] = 105 + 10 * (k / 5) + k % 5;
    double seed[2] = {1.0, 0.5}, out[SP_NSTATES];
    CHECK(fmi2GetDirectionalDerivative(c, der, SP_NSTATES, known, 2, seed, out) == fmi2OK, "dirder");
    int finite = 1;
    for (int k = 0; k < SP_NSTATES; k++) finite &= isfinite(out[k]);
    CHECK(finite, "dirder not finite");
    CHECK(out[1] == 0.0, "der(x_pos) of a stuck piston is 0, got %g", out[1]);
    fmi2ValueReference bad = 300; /* a parameter is not a known */
    CHECK(fmi2GetDirectionalDerivative(c, der, 1, &bad, 1, seed, out) == fmi2Error, "parameter as known");
    /* FMU state: get, change, set back */
    fmi2FMUstate s = NULL;
    CHECK(fmi2GetFMUstate(c, &s) == fmi2OK && s, "get state");
    double x[SP_NSTATES], y[SP_NSTATES];
    fmi2GetContinuousStates(c, x, SP_NSTATES);
    memcpy(y, x, sizeof y);
    y[0] += 1e3;
    fmi2SetContinuousStates(c, y, SP_NSTATES);
    CHECK(fmi2SetFMUstate(c, s) == fmi2OK, "set state");
    fmi2GetContinuousStates(c, y, SP_NSTATES);
    CHECK(memcmp(x, y, sizeof x) == 0, "state not restored");
    CHECK(fmi2GetFMUstate(c, &s) == fmi2OK, "get state into an existing one");
    /* serialization round trip and damaged buffers */
    size_t n = 0;
    CHECK(fmi2SerializedFMUstateSize(c, s, &n) == fmi2OK && n > 100, "size %u", (unsigned)n);
    fmi2Byte *buf = (fmi2Byte *)malloc(n);
    CHECK(fmi2SerializeFMUstate(c, s, buf, n) == fmi2OK, "serialize");
    CHECK(fmi2SerializeFMUstate(c, s, buf, n - 1) == fmi2Error, "serialize into a short buffer");
    fmi2FMUstate t = NULL;
    CHECK(fmi2DeSerializeFMUstate(c, buf, n, &t) == fmi2OK && t, "deserialize");
    for (size_t cut = 0; cut < n; cut += 37) /* every truncation is refused */
        CHECK(fmi2DeSerializeFMUstate(c, buf, cut, &t) == fmi2Error, "truncated at %u accepted", (unsigned)cut);
    for (size_t k = 0; k < n; k += 53) { /* every single-byte corruption is refused */
        buf[k] ^= 0x5A;
        CHECK(fmi2DeSerializeFMUstate(c, buf, n, &t) == fmi2Error, "corruption at %u accepted", (unsigned)k);
        buf[k] ^= 0x5A;
    }
    CHECK(fmi2SetFMUstate(c, t) == fmi2OK, "set deserialized");
    int garbage = 42;
    CHECK(fmi2SetFMUstate(c, (fmi2FMUstate)&garbage) == fmi2Error, "foreign pointer accepted");
    fmi2FreeFMUstate(c, &s);
    fmi2FreeFMUstate(c, &t);
    CHECK(s == NULL && t == NULL, "free sets NULL");
    free(buf);
    /* call sequence: DoStep on an ME instance, a second ExitInitializationMode */
    CHECK(fmi2DoStep(c, 0, 1e-3, fmi2True) == fmi2Error, "DoStep on ME");
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error, "second ExitInitializationMode");
    CHECK(fmi2Reset(c) == fmi2OK, "reset");
    fmi2FreeInstance(c);
}

static void test_cs(void) {
    fmi2Component c = make(fmi2CoSimulation);
    CHECK(c != NULL, "instantiate CS");
    fmi2ValueReference u1 = 1, z = 202;
    double v = 2.0, zz;
    fmi2SetReal(c, &u1, 1, &v);
    double t = 0;
    for (int k = 0; k < 20; k++, t += 5e-3) CHECK(fmi2DoStep(c, t, 5e-3, fmi2True) == fmi2OK, "step %d", k);
    fmi2FMUstate s = NULL;
    fmi2GetFMUstate(c, &s);
    fmi2GetReal(c, &z, 1, &zz);
    double z1, z2;
    fmi2DoStep(c, t, 5e-3, fmi2True);
    fmi2GetReal(c, &z, 1, &z1);
    fmi2SetFMUstate(c, s);
    fmi2DoStep(c, t, 5e-3, fmi2True);
    fmi2GetReal(c, &z, 1, &z2);
    CHECK(z1 == z2, "rollback %.17g vs %.17g", z1, z2);
    fmi2FreeFMUstate(c, &s);
    CHECK(fmi2GetDerivatives(c, &zz, 1) == fmi2Error, "GetDerivatives on CS");
    fmi2Terminate(c);
    fmi2FreeInstance(c);
}

int main(void) {
    test_me();
    test_cs();
    CHECK(n_logged > 0, "nothing logged");
    return check_summary();
}
