/* The C tests' one assertion macro: counts, prints a failure with its place, never aborts;
 * main() ends with check_summary(), whose last line ("N passed, M failed") CI reads. */
#ifndef SP_TEST_CHECK_H
#define SP_TEST_CHECK_H

#include <stdio.h>

static int n_failed = 0, n_passed = 0;

#define CHECK(cond, ...)                                                                          \
    do {                                                                                          \
        if (cond) n_passed++;                                                                     \
        else {                                                                                    \
            n_failed++;                                                                           \
            printf("FAIL %s:%d: ", __FILE__, __LINE__);                                           \
            printf(__VA_ARGS__);                                                                  \
            printf("\n");                                                                         \
        }                                                                                         \
    } while (0)

static int check_summary(void) {
    printf("%d passed, %d failed\n", n_passed, n_failed);
    return n_failed ? 1 : 0;
}

#endif
