/* bench_timer.c — the machine's own real-time floor, for the HIL jitter figures.
 *
 * The stepping thread's wake-up with nothing else in it: a SCHED_FIFO thread (the
 * stepping thread's priority), memory locked, at 100 Hz, sleeping with
 * clock_nanosleep(TIMER_ABSTIME) to MARGIN before each release and spinning the rest,
 * as server/hil_loop.c does (with its 150 µs floor margin, and with its 2 ms ceiling).
 * It reports the timer's lateness and the jitter at the release (p50, p99, max) and
 * how many releases were late by more than 1 ms and by a whole period (10 ms: what
 * the HIL runner counts as a deadline miss). Each margin runs twice: on the idle
 * machine and beside one busy SCHED_OTHER thread (a compile, a browser, wrk: an
 * ordinary load). Whatever it shows, no stepping loop on this machine can do better;
 * on a VM, stalls here are the host's (its vCPU not scheduled), not the program's.
 *
 * Usage: bench_timer [SECONDS]   (default 30 per case) */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#define PERIOD_NS 10000000LL

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

typedef struct job {
    int64_t margin_ns;
    long n;
    int64_t *late_ns, *jitter_ns;
} job_t;

static void *stepper(void *arg)
{
    job_t *j = arg;
    int64_t release = now_ns() + PERIOD_NS;
    for (long i = 0; i < j->n; i++) {
        int64_t early = release - j->margin_ns;
        struct timespec ts = { .tv_sec = early / 1000000000LL, .tv_nsec = early % 1000000000LL };
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        j->late_ns[i] = now_ns() - early;
        while (now_ns() < release) {
        }
        j->jitter_ns[i] = now_ns() - release;
        release += PERIOD_NS;
        if (now_ns() > release) /* a stall past the next release: skip it, as the runner does */
            release += (now_ns() - release) / PERIOD_NS * PERIOD_NS + PERIOD_NS;
    }
    return NULL;
}

static atomic_bool busy_stop;

static void *busy(void *arg)
{
    (void)arg;
    volatile uint64_t x = 0;
    while (!atomic_load_explicit(&busy_stop, memory_order_relaxed))
        x++;
    return NULL;
}

static void report(const char *what, int64_t *v, long n, const char *tail)
{
    qsort(v, (size_t)n, sizeof *v, cmp_i64);
    printf("%s p50 %7.1f p99 %7.1f max %8.1f us%s", what, v[n / 2] / 1e3, v[n * 99 / 100] / 1e3,
           v[n - 1] / 1e3, tail);
}

static int run_case(int64_t margin_ns, int seconds, int with_busy, int *fifo_out)
{
    job_t j = { margin_ns, (long)seconds * 100, NULL, NULL };
    j.late_ns = calloc((size_t)j.n, sizeof(int64_t));
    j.jitter_ns = calloc((size_t)j.n, sizeof(int64_t));
    if (!j.late_ns || !j.jitter_ns)
        return -1;
    pthread_t b = 0;
    atomic_store(&busy_stop, false);
    if (with_busy && pthread_create(&b, NULL, busy, NULL) != 0)
        return -1;
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
    struct sched_param sp = { .sched_priority = sched_get_priority_min(SCHED_FIFO) + 40 };
    pthread_attr_setschedparam(&attr, &sp);
    pthread_t t;
    *fifo_out = pthread_create(&t, &attr, stepper, &j) == 0;
    if (!*fifo_out && pthread_create(&t, NULL, stepper, &j) != 0)
        return -1;
    pthread_join(t, NULL);
    if (with_busy) {
        atomic_store(&busy_stop, true);
        pthread_join(b, NULL);
    }
    long over_1ms = 0, over_period = 0;
    for (long i = 0; i < j.n; i++) {
        over_1ms += j.jitter_ns[i] > 1000000;
        over_period += j.jitter_ns[i] >= PERIOD_NS;
    }
    printf("margin %4lld us, %-18s", (long long)(margin_ns / 1000),
           with_busy ? "one busy thread:" : "idle:");
    report(" timer late", j.late_ns, j.n, ";");
    char tail[96];
    snprintf(tail, sizeof tail, "; %ld releases > 1 ms late, %ld a period or more\n", over_1ms,
             over_period);
    report(" jitter", j.jitter_ns, j.n, tail);
    free(j.late_ns);
    free(j.jitter_ns);
    return 0;
}

int main(int argc, char **argv)
{
    int seconds = argc > 1 ? atoi(argv[1]) : 30;
    if (seconds < 1 || seconds > 3600) {
        fprintf(stderr, "usage: bench_timer [SECONDS 1..3600]\n");
        return 2;
    }
    int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0, fifo = 0;
    printf("timer floor: %d s at 100 Hz per case, SCHED_FIFO sleep-then-spin as the stepping thread\n",
           seconds);
    const int64_t margins[] = { 150000, 2000000 };
    for (int m = 0; m < 2; m++)
        for (int b = 0; b < 2; b++)
            if (run_case(margins[m], seconds, b, &fifo) != 0) {
                fprintf(stderr, "bench_timer: %s\n", strerror(errno));
                return 1;
            }
    printf("sched_fifo %s, mlockall %s\n", fifo ? "yes" : "no (not permitted)",
           locked ? "yes" : "no (not permitted)");
    return 0;
}
