/* check.h — the tiny assertion kit every C test uses.
 *
 * Each CHECK counts one assertion; a failure prints where and why and the test goes
 * on, so one run shows every broken assertion. check_summary() prints the line that
 * tests/run-tests adds up ("N passed, N failed") and gives the exit status. Header
 * only, so a test is one file. */
#ifndef HILBENCH_CHECK_H
#define HILBENCH_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_passed_count;
static int check_failed_count;

#define CHECK(cond, ...)                                                      \
    do {                                                                      \
        if (cond) {                                                           \
            check_passed_count++;                                             \
        } else {                                                              \
            check_failed_count++;                                             \
            fprintf(stdout, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);   \
            fprintf(stdout, __VA_ARGS__);                                     \
            fputc('\n', stdout);                                              \
            fflush(stdout);                                                   \
        }                                                                     \
    } while (0)

/* |got - want| <= tol, with NaN always failing. */
#define CHECK_NEAR(got, want, tol, what)                                      \
    do {                                                                      \
        double check_g_ = (got), check_w_ = (want), check_t_ = (tol);         \
        CHECK(fabs(check_g_ - check_w_) <= check_t_,                          \
              "%s: got %.17g, want %.17g (tol %.3g, off by %.3g)", (what),    \
              check_g_, check_w_, check_t_, fabs(check_g_ - check_w_));       \
    } while (0)

static inline int check_summary(void)
{
    printf("%d passed, %d failed\n", check_passed_count, check_failed_count);
    return check_failed_count ? 1 : 0;
}

#endif
