/* Benchmark: cost of one 1 ms fmi2DoStep (Co-Simulation), through the FMI entry points, per
 * integration method (cs.method) and scenario:
 *   moving:   valves driven by 3 Hz sines of 1.5 V with phase offsets (pistons slide, reverse and
 *             stick: stick-slip events inside the steps), default parameters;
 *   rest:     u = 0 from the equilibrium (all pistons stuck);
 *   smooth:   the moving case with the smooth friction model (frictionModel = 1, no friction
 *             events; stiff at v = 0);
 *   endstop:  all valves at -3 V for 0.6 s, then closed for 0.6 s, from the equilibrium again
 *             every 1.2 s (pistons run into their lower end stops, bounce and stick);
 *   stiff:    the smooth case with v_eps = 1e-5 m/s (100x stiffer at v = 0), where auto pays;
 *   onstop:   rest with the base joints resting on their stops (theta_A_max 1e-4 rad below the
 *             home pose's angle, docs/model.md 6.1); stopmove: the moving case from there (contacts
 *             made and broken); both run only when named;
 *   replay:   the default scenario's valve voltages, one row of six per 1 ms step, from the file
 *             SP_REPLAY_FILE (bench/replay_inputs.py writes it from examples/default_scenario.py's
 *             closed loop): its median, 99.9th percentile and worst single step are what a
 *             real-time user of that scenario budgets for. Not in the default list.
 * For each: mean, median, 99.9th percentile and largest single-step wall time, the mean CPU time
 * of the thread (which leaves out the time a loaded machine makes it wait for a core, not the
 * slowdown of sharing caches and cores), and the work per
 * step from the integrator's counters (right-hand-side evaluations including those of
 * difference-quotient Jacobians, root-function evaluations, Jacobian evaluations, internal steps,
 * at-rest shortcuts).
 *   build/release/bench_dostep [steps [methods [scenarios]]]
 *   e.g. bench_dostep 5000 auto,bdf moving,rest        (default: 5000, all methods, all scenarios)
 * Wall times on a shared machine are noisy: run it several times (min/median of the runs), or use
 * `valgrind --tool=callgrind` for load-independent instruction counts (bench/step_instructions.py). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>

#include "fmi2Functions.h"
#include "bench_common.h"

static const fmi2ValueReference method_vr = 353, friction_vr = 341, v_eps_vr = 328, u_vr[6] = {1, 2, 3, 4, 5, 6},
                                z_vr = 202, theta_A_max_vr = 333;

typedef struct {
    fmi2Component c;
    fmi2Integer method; /* cs.method */
} Run;

/* ---- bench_common.h's calls, over FMI 2.0 ---- */
static int restart(void *r) { /* the parameters of endstop: cs.method alone */
    const Run *run = (const Run *)r;
    return fmi2Reset(run->c) != fmi2OK || fmi2SetupExperiment(run->c, fmi2False, 0, 0, fmi2False, 0) != fmi2OK ||
           fmi2SetInteger(run->c, &method_vr, 1, &run->method) != fmi2OK ||
           fmi2EnterInitializationMode(run->c) != fmi2OK || fmi2ExitInitializationMode(run->c) != fmi2OK;
}
static void set_u(void *r, const double *u) { fmi2SetReal(((const Run *)r)->c, u_vr, 6, u); }
static int step(void *r, double t, double h) { return fmi2DoStep(((const Run *)r)->c, t, h, fmi2True) != fmi2OK; }
static double get_z(void *r) {
    double z = 0;
    fmi2GetReal(((const Run *)r)->c, &z_vr, 1, &z);
    return z;
}
static const CsCalls calls = {"fmi2DoStep", restart, set_u, step, get_z};

static int run(int method, int scenario, long n, int unused) {
    (void)unused;
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = fmi2Instantiate("bench", fmi2CoSimulation, SP_MODEL_GUID, "", &cb, fmi2False, fmi2False);
    Run r = {c, method + 1};
    fmi2Integer fm = 1;
    const fmi2Real v_eps_stiff = 1e-5, theta_on_stop = SP_BENCH_THETA_A_ON_STOP;
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0, fmi2False, 0) != fmi2OK ||
        fmi2SetInteger(c, &method_vr, 1, &r.method) != fmi2OK ||
        ((scenario == SC_SMOOTH || scenario == SC_STIFF) && fmi2SetInteger(c, &friction_vr, 1, &fm) != fmi2OK) ||
        (scenario == SC_STIFF && fmi2SetReal(c, &v_eps_vr, 1, &v_eps_stiff) != fmi2OK) ||
        ((scenario == SC_ONSTOP || scenario == SC_STOPMOVE) && fmi2SetReal(c, &theta_A_max_vr, 1, &theta_on_stop) != fmi2OK) ||
        fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "initialisation failed\n");
        return 1;
    }
    long steps;
    if (time_cs_steps(&calls, &r, c, "", method, scenario, n, &steps)) return 1;
    printf("\n");
    fmi2FreeInstance(c);
    return 0;
}

int main(int argc, char **argv) { return for_each_run(argc - 1, argv + 1, run, 0); }
