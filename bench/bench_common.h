/* Shared by the C benchmark harnesses: a monotonic clock and an FMI logger that prints what is
 * not fmi2OK (the benchmarks instantiate with loggingOn = false). */
#ifndef SP_BENCH_COMMON_H
#define SP_BENCH_COMMON_H

#include <stdio.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e;
    if (s != fmi2OK) fprintf(stderr, "[%s] %s: %s\n", n, c, m);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

#endif
