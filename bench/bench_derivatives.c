#define _POSIX_C_SOURCE 199309L
/* Benchmark: wall time per fmi2SetContinuousStates + fmi2GetDerivatives pair, through the FMI
 * entry points, at states perturbed around the equilibrium (so every call does real forward
 * kinematics: a warm-started Newton solve, the 6x6 Jacobian and mass-matrix factorisations).
 *   build/release/bench_derivatives [calls]
 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"
#include "bench_common.h"
#include "model_vars.h"

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 200000;
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = fmi2Instantiate("bench", fmi2ModelExchange, SP_MODEL_GUID, "", &cb, fmi2False, fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0) != fmi2OK ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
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
    printf("fmi2SetContinuousStates+fmi2GetDerivatives: %.0f ns per call (%ld calls, checksum %.6g)\n",
           1e9 * dt / n, n, sink);
    fmi2FreeInstance(c);
    return 0;
}
