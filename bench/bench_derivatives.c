#define _POSIX_C_SOURCE 199309L
/* Benchmark: wall time per fmi2SetContinuousStates + fmi2GetDerivatives pair, through the FMI
 * entry points, at states perturbed around the equilibrium (so every call does real forward
 * kinematics: a warm-started Newton solve, the 6x6 Jacobian and mass-matrix factorisations),
 * with every valve at 3 V (so the valve's flow law runs in every leg).
 *   build/release/bench_derivatives [calls] [valveModel: 1 paper, 2 physical (default)]
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "bench_common.h"
#include "model_vars.h"

static fmi2ValueReference vr_of(const char *name) {
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++)
        if (strcmp(SP_VARS[k].name, name) == 0) return SP_VARS[k].vr;
    fprintf(stderr, "no variable %s\n", name);
    exit(1);
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 200000;
    fmi2Integer valve = argc > 2 ? atoi(argv[2]) : 2;
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = fmi2Instantiate("bench", fmi2ModelExchange, SP_MODEL_GUID, "", &cb, fmi2False, fmi2False);
    fmi2ValueReference vr_valve = vr_of("valveModel");
    fmi2ValueReference vr_u[6];
    const fmi2Real u[6] = {3, 3, 3, 3, 3, 3};
    char name[16];
    for (int i = 0; i < 6; i++) {
        snprintf(name, sizeof name, "u[%d]", i + 1);
        vr_u[i] = vr_of(name);
    }
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0) != fmi2OK ||
        fmi2SetInteger(c, &vr_valve, 1, &valve) != fmi2OK ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK ||
        fmi2SetReal(c, vr_u, 6, u) != fmi2OK) {
        fprintf(stderr, "initialisation failed\n");
        return 1;
    }
    fmi2EventInfo info;
    fmi2NewDiscreteStates(c, &info);
    fmi2EnterContinuousTimeMode(c);
    double x0[SP_NSTATES], x[SP_NSTATES], dx[SP_NSTATES], sink = 0;
    fmi2GetContinuousStates(c, x0, SP_NSTATES);
    double t0 = now();
    for (long k = 0; k < n; k++) {
        for (int j = 0; j < SP_NSTATES; j++) x[j] = x0[j];
        /* a small, varying excursion of leg lengths and rates (a solver's trial states) */
        double e = 1e-4 * (double)((k * 7919) % 1000) / 1000.0;
        x[SP_IDX(k % 6, SP_K_D)] += e;
        x[SP_IDX((k + 3) % 6, SP_K_D_DOT)] += 10 * e;
        if (fmi2SetContinuousStates(c, x, SP_NSTATES) != fmi2OK || fmi2GetDerivatives(c, dx, SP_NSTATES) != fmi2OK) {
            fprintf(stderr, "evaluation failed at call %ld\n", k);
            return 1;
        }
        sink += dx[SP_IDX(0, SP_K_D_DOT)];
    }
    double dt = now() - t0;
    printf("valveModel %d: fmi2SetContinuousStates+fmi2GetDerivatives: %.0f ns per call (%ld calls, checksum %.6g)\n",
           (int)valve, 1e9 * dt / n, n, sink);
    fmi2FreeInstance(c);
    return 0;
}
