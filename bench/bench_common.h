/* Shared by the C benchmark harnesses (bench_derivatives.c, bench_dostep.c: FMI 2.0;
 * bench_fmi3.c: FMI 3.0), so that both standards are measured by the same code: the clocks, the
 * FMI logger that prints what is not OK (the benchmarks instantiate with loggingOn = false), the
 * variable lookup, the derivative-call loop, and the 1 ms Co-Simulation step's methods,
 * scenarios, input sequences, timing loop and report line. Everything is static inline; the
 * including file includes fmi2Functions.h or fmi3Functions.h first (that picks the logger). */
#ifndef SP_BENCH_COMMON_H
#define SP_BENCH_COMMON_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "integrator.h"
#include "model_vars.h"

#ifdef fmi2Functions_h
static inline void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e;
    if (s != fmi2OK) fprintf(stderr, "[%s] %s: %s\n", n, c, m);
}
#endif
#ifdef fmi3Functions_h
static inline void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m) {
    (void)e;
    if (s != fmi3OK) fprintf(stderr, "[bench] %s: %s\n", c, m);
}
#endif

static inline double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* CPU time of this thread: excludes the time the thread waits for a core (a shared machine) */
static inline double cpu_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* The FMI 2.0 value reference of a variable (model_vars.h), or exit. */
static inline unsigned vr_of(const char *name) {
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++)
        if (strcmp(SP_VARS[k].name, name) == 0) return SP_VARS[k].vr;
    fprintf(stderr, "no variable %s\n", name);
    exit(1);
}

/* ---- the derivative call (bench_derivatives; bench_fmi3 derivatives) ---- */

/* n calls of eval (set the states x, get the derivatives dx; nonzero: failed) at states
 * perturbed around x0: a small, varying excursion of one leg length and one leg rate per call (a
 * solver's trial states). Returns the wall time of all calls, or -1 after a failure (reported);
 * *sink: a checksum of the derivatives. */
static inline double time_derivative_calls(int (*eval)(void *c, const double *x, double *dx), void *c,
                                           const double *x0, long n, double *sink) {
    double x[SP_NSTATES], dx[SP_NSTATES];
    *sink = 0;
    double t0 = now();
    for (long k = 0; k < n; k++) {
        for (int j = 0; j < SP_NSTATES; j++) x[j] = x0[j];
        double e = 1e-4 * (double)((k * 7919) % 1000) / 1000.0;
        x[SP_IDX(k % 6, SP_K_D)] += e;
        x[SP_IDX((k + 3) % 6, SP_K_D_DOT)] += 10 * e;
        if (eval(c, x, dx)) {
            fprintf(stderr, "evaluation failed at call %ld\n", k);
            return -1;
        }
        *sink += dx[SP_IDX(0, SP_K_D_DOT)];
    }
    return now() - t0;
}

/* ---- the 1 ms Co-Simulation step (bench_dostep; bench_fmi3 dostep|eventmode) ---- */

int sp_glue_cs_stats(void *c, SP_IntStats *s); /* fmu_src/model_plant.c, linked statically */

static const char *const METHODS[] = {"auto", "explicit", "implicit", "bdf"}; /* cs.method - 1 */
static const char *const SCENARIOS[] = {"moving", "rest", "smooth", "endstop", "stiff", "replay", "onstop",
                                        "stopmove"};
/* replay and the last two run only when named: onstop = rest with the base joints resting on
 * their stops (theta_A_max 1e-4 rad below the home pose's angle: docs/model.md 6.1), stopmove = the
 * moving case from there (its contacts made and broken) */
enum { SC_MOVING, SC_REST, SC_SMOOTH, SC_ENDSTOP, SC_STIFF, SC_REPLAY, SC_ONSTOP, SC_STOPMOVE };
#define SP_BENCH_THETA_A_ON_STOP 0.50522704 /* 0.50532704 rad at home, less 1e-4 */

/* The calls a harness makes on the instance of its run r, over its standard's API (nonzero:
 * failed). */
typedef struct {
    const char *step_name;                     /* in "... failed at t = " */
    int (*restart)(void *r);                   /* endstop: back to the equilibrium (reset, initialise) */
    void (*set_u)(void *r, const double *u);   /* the six valve voltages */
    int (*step)(void *r, double t, double h);  /* one communication step from t */
    double (*get_z)(void *r);                  /* pose.z */
} CsCalls;

static inline int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* replay: the default scenario's valve voltages, one row of six per 1 ms step, from the file
 * SP_REPLAY_FILE (bench/replay_inputs.py writes it), at most *n rows; *n: the rows read. NULL
 * when there is none. */
static inline double *read_replay(long *n) {
    const char *path = getenv("SP_REPLAY_FILE");
    FILE *f = path ? fopen(path, "r") : NULL;
    if (!f) {
        fprintf(stderr, "replay: set SP_REPLAY_FILE to the file of bench/replay_inputs.py\n");
        return NULL;
    }
    double *U = (double *)malloc((size_t)*n * 6 * sizeof(double));
    long rows = 0;
    while (U && rows < *n && fscanf(f, "%lf %lf %lf %lf %lf %lf", &U[6 * rows], &U[6 * rows + 1], &U[6 * rows + 2],
                                    &U[6 * rows + 3], &U[6 * rows + 4], &U[6 * rows + 5]) == 6)
        rows++;
    fclose(f);
    if (!U || rows == 0) {
        free(U);
        return NULL;
    }
    *n = rows;
    return U;
}

/* n steps of 1 ms of the scenario on the initialised instance c (of the harness's run r), each
 * timed from setting its inputs to reading pose.z:
 *   moving, smooth, stiff: valves driven by 3 Hz sines of 1.5 V with phase offsets;
 *   rest: no input set (u = 0);
 *   endstop: all valves at -3 V for 0.6 s, then closed for 0.6 s, from the equilibrium again
 *     every 1200 steps (a second push from the stop would drive a chamber pressure to zero with
 *     this valve model; untimed);
 *   replay: the rows of SP_REPLAY_FILE (n: at most as many as it has).
 * Prints the report line without its end ("<label><scenario> <method> ... switches i/e"): mean,
 * median, 99.9th percentile and largest single-step wall time, the mean CPU time of the thread,
 * the integrator's work per step; *steps: the steps run. Nonzero on a failure (reported). */
static inline int time_cs_steps(const CsCalls *f, void *r, void *c, const char *label, int method, int scenario,
                                long n, long *steps) {
    double h = 1e-3, t = 0, z = 0;
    double *U = NULL;
    if (scenario == SC_REPLAY && !(U = read_replay(&n))) return 1;
    double *dt = (double *)malloc((size_t)n * sizeof(double));
    if (!dt) return 1;
    SP_IntStats s0, s1;
    sp_glue_cs_stats(c, &s0);
    double total = 0, cpu0 = cpu_now();
    for (long k = 0; k < n; k++) {
        if (scenario == SC_ENDSTOP && k > 0 && k % 1200 == 0) {
            if (f->restart(r)) return 1;
            t = 0;
        }
        double t_start = now();
        double u[6];
        if (scenario == SC_MOVING || scenario == SC_SMOOTH || scenario == SC_STIFF || scenario == SC_STOPMOVE) {
            for (int i = 0; i < 6; i++) u[i] = 1.5 * sin(2 * 3.14159265358979 * 3.0 * t + i * 1.0471975512);
            f->set_u(r, u);
        } else if (scenario == SC_REPLAY) {
            f->set_u(r, U + 6 * k);
        } else if (scenario == SC_ENDSTOP) {
            for (int i = 0; i < 6; i++) u[i] = t < 0.6 - 1e-9 ? -3.0 : 0.0;
            f->set_u(r, u);
        }
        if (f->step(r, t, h)) {
            fprintf(stderr, "%s failed at t = %g\n", f->step_name, t);
            return 1;
        }
        z = f->get_z(r);
        dt[k] = now() - t_start;
        total += dt[k];
        t += h;
    }
    double total_cpu = cpu_now() - cpu0; /* two CPU-clock reads per run: a system call each */
    sp_glue_cs_stats(c, &s1);
    qsort(dt, (size_t)n, sizeof(double), cmp);
    long k999 = (long)floor(0.999 * (n - 1));
    printf("%s%-8s %-8s  %7.1f us per step (%ld steps = %g s simulated; pose.z %.6f m)  wall: median %6.1f  "
           "p99.9 %7.1f  max %7.1f us | CPU mean %6.1f us | per step: "
           "rhs %5.1f  roots %5.1f (their own FK %4.1f)  jac %5.2f  steps %5.2f  rest %4.2f  switches %ld/%ld",
           label, SCENARIOS[scenario], METHODS[method], 1e6 * total / n, n, n * h, z, 1e6 * dt[n / 2], 1e6 * dt[k999],
           1e6 * dt[n - 1], 1e6 * total_cpu / n,
           (double)(s1.rhs - s0.rhs) / n, (double)(s1.roots - s0.roots) / n, (double)(s1.roots_fk - s0.roots_fk) / n,
           (double)(s1.jacs - s0.jacs) / n, (double)(s1.steps - s0.steps) / n,
           (double)(s1.rest_shortcuts - s0.rest_shortcuts) / n, s1.switches_to_implicit - s0.switches_to_implicit,
           s1.switches_to_explicit - s0.switches_to_explicit);
    free(dt);
    free(U);
    *steps = n;
    return 0;
}

/* Is name in the comma-separated list (NULL, "" or "all": everything)? */
static inline int listed(const char *list, const char *name) {
    if (!list || !*list || strcmp(list, "all") == 0) return 1;
    size_t len = strlen(name);
    for (const char *p = list; (p = strstr(p, name)) != NULL; p += len)
        if ((p == list || p[-1] == ',') && (p[len] == ',' || p[len] == '\0')) return 1;
    return 0;
}

/* The command line [steps [methods [scenarios]]] (default 5000 steps, all methods, all
 * scenarios but replay, onstop and stopmove, which run only when named): run(method, scenario, steps, arg) for each;
 * stops at the first failure (1). */
static inline int for_each_run(int argc, char **argv, int (*run)(int method, int scenario, long n, int arg), int arg) {
    long n = argc > 0 ? atol(argv[0]) : 5000;
    const char *methods = argc > 1 ? argv[1] : NULL, *scenarios = argc > 2 ? argv[2] : NULL;
    if (n < 1) n = 1;
    for (int s = 0; s <= SC_STOPMOVE; s++)
        for (int m = 0; m < 4; m++)
            if ((s < SC_REPLAY || (scenarios && strstr(scenarios, SCENARIOS[s]))) && listed(scenarios, SCENARIOS[s]) &&
                listed(methods, METHODS[m]) && run(m, s, n, arg))
                return 1;
    return 0;
}

#endif
