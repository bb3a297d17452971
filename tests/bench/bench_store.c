/* bench_store.c — the store's figures: sustained inserts of full sample rows through
 * the writer thread, and the downsampled-columns query of a one-hour run.
 *
 * Inserts: rows with every column set (no NULLs) pushed as fast as the writer takes
 * them (push_wait), timed from the first push to the end of finish (all committed),
 * on a file in build/ (the project's filesystem). Query: a 900,000-row run (one hour
 * at 250 steps/s), max_points=2000, for 1 and 8 fields, warm and after a reopen, and
 * the plain scan it avoids. Each figure is the median of several runs.
 * Usage: bench_store [rows_for_insert]   (default 1,000,000) */
#include "store.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static char err[256];

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void full_row(sample_t *s, int64_t i)
{
    double *v = (double *)s;
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        v[c] = sin((double)i * 1e-3 + c) * (c + 1);
    s->t_s = (double)i / 250.0;
}

static int64_t new_run(store_t *st)
{
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250, .duration_s = 3600};
    int64_t id = 0;
    if (store_experiment_create(st, &spec, &id, err, sizeof err)) {
        fprintf(stderr, "bench_store: %s\n", err);
        exit(1);
    }
    return id;
}

static double last_writer_rate; /* rows per CPU-second of the writer thread */

/* Writes n full rows into a new run; returns rows per second, end to end. */
static double insert_run(store_t *st, int64_t n, int64_t *id_out)
{
    int64_t id = new_run(st);
    store_writer_t *w;
    if (store_writer_start(st, id, 0, &w, err, sizeof err)) {
        fprintf(stderr, "bench_store: %s\n", err);
        exit(1);
    }
    sample_t s;
    double t0 = now_s();
    for (int64_t i = 0; i < n; i++) {
        full_row(&s, i);
        if (store_writer_push_wait(w, &s) != STORE_OK)
            break;
    }
    store_writer_stats_t stats;
    int rc = store_writer_finish(w, &stats, err, sizeof err);
    double dt = now_s() - t0;
    if (rc || stats.committed != (uint64_t)n) {
        fprintf(stderr, "bench_store: writer: %s (%llu committed)\n", rc ? err : "short",
                (unsigned long long)stats.committed);
        exit(1);
    }
    if (id_out)
        *id_out = id;
    last_writer_rate = stats.writer_cpu_s > 0 ? (double)n / stats.writer_cpu_s : 0;
    return (double)n / dt;
}

static double query_ms(store_t *st, int64_t id, const char *fields, int64_t max_points,
                       int64_t *points)
{
    json_t *o = NULL;
    double t0 = now_s();
    if (store_samples_columns(st, id, fields, max_points, &o, err, sizeof err)) {
        fprintf(stderr, "bench_store: columns: %s\n", err);
        exit(1);
    }
    double ms = (now_s() - t0) * 1e3;
    *points = json_integer_value(json_object_get(o, "points"));
    json_decref(o);
    return ms;
}

static double scan_ms(store_t *st, int64_t id)
{
    store_cursor_t *c;
    sample_t s;
    double t0 = now_s(), acc = 0;
    if (store_samples_open(st, id, &c, err, sizeof err))
        exit(1);
    while (store_samples_next(c, &s, err, sizeof err) == 1)
        acc += s.alt_m;
    store_samples_close(c);
    if (acc == 12345.678)
        puts("");
    return (now_s() - t0) * 1e3;
}

int main(int argc, char **argv)
{
    int64_t n_insert = argc > 1 ? atoll(argv[1]) : 1000000;
    char dir[] = "build/bench-store-XXXXXX", path[64];
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/bench.db", dir);
    store_t *st;
    if (store_open(&st, path, err, sizeof err)) {
        fprintf(stderr, "bench_store: %s\n", err);
        return 1;
    }

    double rates[3], cpu[3], wcpu[3];
    for (int r = 0; r < 3; r++) {
        double c0 = cpu_s();
        rates[r] = insert_run(st, n_insert, NULL);
        cpu[r] = (double)n_insert / (cpu_s() - c0);
        wcpu[r] = last_writer_rate;
    }
    double med = median(rates, 3), med_cpu = median(cpu, 3), med_w = median(wcpu, 3);
    double loadavg[1] = {0};
    getloadavg(loadavg, 1);
    printf("store insert: %.0f rows/s median of 3 (%lld full rows each; %d REAL columns "
           "+ key + experiment_id, %zu bytes of values per row; best %.0f; %.0f rows per "
           "CPU-second of the process; load average %.2f)\n",
           med, (long long)n_insert, SAMPLE_NCOLS, sizeof(sample_t), rates[2], med_cpu,
           loadavg[0]);
    printf("store insert: the writer thread alone commits %.0f rows per CPU-second (the "
           "rate it sustains on a core of its own)\n", med_w);

    int64_t id = 0;
    double rate = insert_run(st, 900000, &id);
    printf("store insert: 900000-row run written at %.0f rows/s\n", rate);

    const char *one = "alt_m";
    const char *eight = "roll_rad,pitch_rad,yaw_rad,alt_m,pwm1_us,pwm2_us,pwm3_us,pwm4_us";
    int64_t points = 0;
    double q1[11], q8[11];
    for (int r = 0; r < 11; r++) {
        q1[r] = query_ms(st, id, one, 2000, &points);
        q8[r] = query_ms(st, id, eight, 2000, &points);
    }
    printf("store downsample: 900000 rows -> max_points=2000 (%lld points): 1 field %.1f ms, "
           "8 fields %.1f ms (median of 11, warm)\n",
           (long long)points, median(q1, 11), median(q8, 11));
    store_close(st);
    if (store_open(&st, path, err, sizeof err))
        return 1;
    double cold = query_ms(st, id, eight, 2000, &points);
    printf("store downsample: first query after reopen (OS cache warm): 8 fields %.1f ms\n",
           cold);
    double scan[3];
    for (int r = 0; r < 3; r++)
        scan[r] = scan_ms(st, id);
    printf("store scan: reading all 900000 rows takes %.0f ms (median of 3): what the "
           "block summary avoids\n", median(scan, 3));
    store_close(st);

    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return 0;
}
