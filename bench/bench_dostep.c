/* Benchmark: wall time of one 1 ms fmi2DoStep (Co-Simulation, embedded CVODE), through the FMI
 * entry points, in two regimes:
 *   moving: valves driven by 3 Hz sines of 1.5 V with phase offsets (pistons slide, reverse and
 *           stick: stick-slip events inside the steps), default solver settings;
 *   at rest: u = 0 from the equilibrium (all pistons stuck).
 *   build/release/bench_dostep [steps]
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"
#include "bench_common.h"
#include "model_vars.h"

static int run(const char *label, long n, int moving) {
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, SP_MODEL_GUID, "", &cb, fmi2False, fmi2False);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0) != fmi2OK ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "initialisation failed\n");
        return 1;
    }
    const fmi2ValueReference u_vr[6] = {1, 2, 3, 4, 5, 6}, z_vr = 202;
    double h = 1e-3, t = 0, z = 0, t0 = now();
    for (long k = 0; k < n; k++) {
        if (moving) {
            double u[6];
            for (int i = 0; i < 6; i++) u[i] = 1.5 * sin(2 * 3.14159265358979 * 3.0 * t + i * 1.0471975512);
            fmi2SetReal(c, u_vr, 6, u);
        }
        if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) {
            fprintf(stderr, "fmi2DoStep failed at t = %g\n", t);
            return 1;
        }
        t += h;
        fmi2GetReal(c, &z_vr, 1, &z);
    }
    double dt = now() - t0;
    printf("fmi2DoStep(1 ms), %-8s: %7.1f us per step (%ld steps = %g s simulated, %.3f x real time; pose.z %.6f m)\n",
           label, 1e6 * dt / n, n, n * h, dt / (n * h), z);
    fmi2FreeInstance(c);
    return 0;
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 5000;
    return run("moving", n, 1) || run("at rest", n, 0);
}
