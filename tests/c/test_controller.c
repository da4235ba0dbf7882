/* The controller FMU's glue and algorithm linked statically, so ASan/UBSan and valgrind see every
 * path: instantiation errors, parameters, bad input, sampling over many steps, FMU state,
 * serialization refusal, the call sequence. (The behaviour is tested from fmpy in
 * tests/test_system.py; here the point is memory safety and undefined behaviour.) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "ct_vars.h"
#include "fmi2Functions.h"
#include "fmi_common.h"

static int n_logged = 0;

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e;
    (void)n;
    (void)s;
    (void)c;
    (void)m;
    n_logged++;
}

static fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};

static unsigned vr_of(const char *name) {
    for (size_t k = 0; k < CT_NUMBER_OF_VARIABLES; k++)
        if (strcmp(CT_VARS[k].name, name) == 0) return CT_VARS[k].vr;
    return 99999u;
}

static void test_instantiate_errors(void) {
    CHECK(fmi2Instantiate("x", fmi2ModelExchange, CT_MODEL_GUID, "", &cb, 0, 0) == NULL, "ME refused");
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{nope}", "", &cb, 0, 0) == NULL, "GUID refused");
    CHECK(fmi2Instantiate(NULL, fmi2CoSimulation, CT_MODEL_GUID, "", &cb, 0, 0) == NULL, "no name refused");
    CHECK(fmi2Instantiate("", fmi2CoSimulation, CT_MODEL_GUID, NULL, NULL, 0, 0) == NULL, "empty name, no callbacks");
    fmi2FreeInstance(NULL);
}

static void test_run(void) {
    fmi2Component c = fmi2Instantiate("ctl", fmi2CoSimulation, CT_MODEL_GUID, "", &cb, 0, 1);
    CHECK(c != NULL, "instantiate");
    if (!c) return;
    CHECK(fmi2DoStep(c, 0, 1e-3, 1) == fmi2Error, "step before init");
    fmi2ValueReference ts = vr_of("Ts"), kp = vr_of("Kp"), dm3 = vr_of("d_meas[3]"), u1 = vr_of("u[1]");
    double bad = 0.0, nan_ = NAN;
    CHECK(fmi2SetupExperiment(c, 0, 0, 0, 0, 0) == fmi2OK, "setup");
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK, "enter init");
    CHECK(fmi2SetReal(c, &ts, 1, &bad) == fmi2OK, "Ts = 0 accepted until exit");
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error, "Ts = 0 refused at exit");
    double ts_ok = 1e-3;
    fmi2SetReal(c, &ts, 1, &ts_ok);
    double dref[SP_NLEGS];
    fmi2ValueReference dref_vr[SP_NLEGS];
    for (int i = 0; i < SP_NLEGS; i++) {
        char nm[16];
        snprintf(nm, sizeof nm, "d_ref[%d]", i + 1);
        dref_vr[i] = vr_of(nm);
    }
    CHECK(fmi2GetReal(c, dref_vr, SP_NLEGS, dref) == fmi2OK && fabs(dref[0] - 0.6857015874739584) < 1e-12,
          "d_ref calculated in init mode: %g", dref[0]);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK, "exit init");
    CHECK(fmi2SetReal(c, &ts, 1, &ts_ok) == fmi2Error, "fixed parameter after init");
    CHECK(fmi2SetReal(c, &dm3, 1, &nan_) == fmi2Error, "NaN input");
    CHECK(fmi2SetReal(c, &u1, 1, &ts_ok) == fmi2Error, "output set");
    double kp_new = 25.0;
    CHECK(fmi2SetReal(c, &kp, 1, &kp_new) == fmi2OK, "tunable after init");
    /* 3000 samples with a moving reference, an implausible measurement in between, and a state
     * snapshot taken, re-taken into the same buffer and restored */
    fmi2ValueReference in_vr[18];
    for (int k = 0; k < 18; k++) in_vr[k] = (fmi2ValueReference)(k + 1);
    fmi2FMUstate s = NULL;
    double t = 0;
    for (int k = 0; k < 3000; k++) {
        double in[18] = {0, 0, 0.6 + 0.03 * sin(k * 1e-3 * 3.14159), 0, 0, 0.05 * sin(k * 1e-3),
                         0, 0, 0.03 * 3.14159 * cos(k * 1e-3 * 3.14159), 0, 0, 0.05 * cos(k * 1e-3)};
        for (int i = 0; i < SP_NLEGS; i++) in[12 + i] = 0.68 + 0.001 * i;
        if (k >= 1000 && k < 1010) in[12 + 2] = 0.0; /* rejected: valve 3 closed */
        if (k >= 2000 && k < 2010) in[2] = 5.0;      /* unreachable: clipped */
        CHECK(fmi2SetReal(c, in_vr, 18, in) == fmi2OK, "inputs");
        if (k == 1500) CHECK(fmi2GetFMUstate(c, &s) == fmi2OK && s, "get state");
        CHECK(fmi2DoStep(c, t, 1e-3, 0) == fmi2OK, "step %d", k);
        t += 1e-3;
    }
    CHECK(fmi2GetFMUstate(c, &s) == fmi2OK, "get state into the same buffer");
    fmi2FMUstate s2 = NULL;
    CHECK(fmi2GetFMUstate(c, &s2) == fmi2OK, "second state");
    CHECK(fmi2SetFMUstate(c, s2) == fmi2OK, "set state");
    /* serialization (fmi/fmi_common.h's envelope): the round trip into a second instance
     * continues bit for bit; damaged and forged buffers are refused */
    size_t sz = 0;
    CHECK(fmi2SerializedFMUstateSize(c, s2, &sz) == fmi2OK && sz > 32, "serialized size %u", (unsigned)sz);
    unsigned char *buf = (unsigned char *)malloc(sz), *dmg = (unsigned char *)malloc(sz);
    CHECK(buf && dmg && fmi2SerializeFMUstate(c, s2, (fmi2Byte *)buf, sz) == fmi2OK, "serialize");
    CHECK(fmi2SerializeFMUstate(c, s2, (fmi2Byte *)buf, sz - 1) == fmi2Error, "buffer too small");
    fmi2Component c2 = fmi2Instantiate("ctl2", fmi2CoSimulation, CT_MODEL_GUID, NULL, &cb, fmi2False, fmi2False);
    CHECK(c2 && fmi2EnterInitializationMode(c2) == fmi2OK && fmi2ExitInitializationMode(c2) == fmi2OK, "second instance");
    fmi2FMUstate d = NULL;
    CHECK(fmi2DeSerializeFMUstate(c2, (const fmi2Byte *)buf, sz, &d) == fmi2OK && d, "deserialize");
    CHECK(fmi2SetFMUstate(c2, d) == fmi2OK, "set deserialized state");
    for (int k = 0; k < 200; k++) {
        double tk = t + k * 1e-3, meas[SP_NLEGS];
        for (int i = 0; i < SP_NLEGS; i++) meas[i] = 0.68 + 0.002 * sin(tk * (i + 1));
        CHECK(fmi2SetReal(c, in_vr + 12, SP_NLEGS, meas) == fmi2OK && fmi2SetReal(c2, in_vr + 12, SP_NLEGS, meas) == fmi2OK,
              "inputs of both");
        CHECK(fmi2DoStep(c, tk, 1e-3, 0) == fmi2OK && fmi2DoStep(c2, tk, 1e-3, 0) == fmi2OK, "step both %d", k);
    }
    t += 200 * 1e-3;
    double u_a[SP_NLEGS], u_b[SP_NLEGS];
    fmi2ValueReference u_vr[SP_NLEGS];
    for (int i = 0; i < SP_NLEGS; i++) {
        char nm[16];
        snprintf(nm, sizeof nm, "u[%d]", i + 1);
        u_vr[i] = vr_of(nm);
    }
    CHECK(fmi2GetReal(c, u_vr, SP_NLEGS, u_a) == fmi2OK && fmi2GetReal(c2, u_vr, SP_NLEGS, u_b) == fmi2OK, "outputs");
    CHECK(memcmp(u_a, u_b, sizeof u_a) == 0, "the deserialized state continues bit for bit (u[1] %.17g vs %.17g)",
          u_a[0], u_b[0]);
    int refused = 0, tried = 0;
    for (size_t k = 0; k < sz; k += 7) { /* every 7th single-byte corruption */
        memcpy(dmg, buf, sz);
        dmg[k] ^= 0x5a;
        fmi2FMUstate x = NULL;
        tried++;
        refused += fmi2DeSerializeFMUstate(c2, (const fmi2Byte *)dmg, sz, &x) == fmi2Error && x == NULL;
        if (x) fmi2FreeFMUstate(c2, &x);
    }
    CHECK(refused == tried, "corrupted buffers refused: %d of %d", refused, tried);
    fmi2FMUstate x = NULL;
    CHECK(fmi2DeSerializeFMUstate(c2, (const fmi2Byte *)buf, sz - 8, &x) == fmi2Error && !x, "truncated buffer refused");
    /* forged fields with the checksum re-sealed: refused by the field checks, not the checksum */
    const struct { size_t off; double f64; int i32; int is_int; const char *what; } forged[] = {
        {32, 0, 99, 1, "mode word"}, {52, 0.5, 0, 0, "sample count"}, {36, NAN, 0, 0, "time"}};
    for (size_t j = 0; j < sizeof forged / sizeof forged[0]; j++) {
        memcpy(dmg, buf, sz);
        if (forged[j].is_int) {
            unsigned v = (unsigned)forged[j].i32;
            for (int q = 0; q < 4; q++) dmg[forged[j].off + (size_t)q] = (unsigned char)(v >> (8 * q));
        } else {
            unsigned long long v;
            memcpy(&v, &forged[j].f64, 8);
            for (int q = 0; q < 8; q++) dmg[forged[j].off + (size_t)q] = (unsigned char)(v >> (8 * q));
        }
        unsigned h = fc_fnv1a(dmg, sz - 4);
        for (int q = 0; q < 4; q++) dmg[sz - 4 + (size_t)q] = (unsigned char)(h >> (8 * q));
        x = NULL;
        CHECK(fmi2DeSerializeFMUstate(c2, (const fmi2Byte *)dmg, sz, &x) == fmi2Error && !x, "forged %s refused",
              forged[j].what);
    }
    CHECK(fmi2FreeFMUstate(c2, &d) == fmi2OK, "free deserialized state");
    fmi2FreeInstance(c2);
    free(buf);
    free(dmg);
    CHECK(fmi2FreeFMUstate(c, &s2) == fmi2OK && s2 == NULL, "free state");
    CHECK(fmi2FreeFMUstate(c, &s) == fmi2OK, "free state 2");
    fmi2Real last = -1;
    CHECK(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &last) == fmi2OK && fabs(last - 3.2) < 1e-9, "last time %g", last);
    CHECK(fmi2DoStep(c, 1.0, 1e-3, 0) == fmi2Error, "wrong time");
    CHECK(fmi2DoStep(c, t, 1e7, 0) == fmi2Error, "too many samples");
    CHECK(fmi2Terminate(c) == fmi2OK, "terminate");
    CHECK(fmi2DoStep(c, t, 1e-3, 0) == fmi2Error, "step after terminate");
    CHECK(fmi2Reset(c) == fmi2OK, "reset");
    CHECK(fmi2SetupExperiment(c, 0, 0, 0, 0, 0) == fmi2OK && fmi2EnterInitializationMode(c) == fmi2OK &&
              fmi2ExitInitializationMode(c) == fmi2OK, "re-initialise after reset");
    fmi2FreeInstance(c);
}

int main(void) {
    test_instantiate_errors();
    test_run();
    CHECK(n_logged > 10, "messages logged: %d", n_logged);
    return check_summary();
}
