/* test_live_store_since.c — store_samples_since (the live view of a run another
 * process writes) thins a look's rows to min/max buckets: a one-row spike anywhere
 * among them reaches the points, at most max_rows of them, the newest row's t_s last;
 * next_seq moves past what was read; bad inputs are refused with the rows intact. */
#include "check.h"
#include "store.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[64];
static char err[256];

static int64_t create_with_rows(store_t *st, int64_t n, int64_t spike_at)
{
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250, .duration_s = 4};
    int64_t id = -1;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == STORE_OK, "create: %s", err);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 0, &w, err, sizeof err) == 0, "writer: %s", err);
    if (!w)
        return id;
    sample_t s;
    for (int64_t i = 0; i < n; i++) {
        memset(&s, 0, sizeof s);
        s.t_s = (double)i / 250.0;
        s.alt_m = 1.0 + 0.01 * sin((double)i * 0.05);
        s.pwm1_us = i == spike_at ? 1900.0 : 1500.0;
        s.roll_rad = i == spike_at + 1 ? -0.5 : 0.0;
        store_writer_push_wait(w, &s);
    }
    CHECK(store_writer_finish(w, NULL, err, sizeof err) == 0, "finish: %s", err);
    return id;
}

static double col_max(json_t *col, double sign)
{
    double best = -INFINITY;
    size_t i;
    json_t *v;
    json_array_foreach(col, i, v)
        if (json_is_number(v) && sign * json_number_value(v) > best)
            best = sign * json_number_value(v);
    return sign * best;
}

static void spike_survives(store_t *st, int64_t spike_at, int64_t from)
{
    int64_t id = create_with_rows(st, 1000, spike_at);
    json_t *o = NULL;
    int64_t next = -1;
    int rc = store_samples_since(st, id, "pwm1_us,roll_rad,alt_m", from, 200, &o, &next, err,
                                 sizeof err);
    CHECK(rc == STORE_OK && o, "since %lld: %s", (long long)from, err);
    if (!o)
        return;
    json_t *cols = json_object_get(o, "columns");
    json_t *t = json_object_get(cols, "t_s");
    size_t np = json_array_size(t);
    CHECK(json_integer_value(json_object_get(o, "rows")) == 1000 - from && next == 1000,
          "rows %lld, next %lld", (long long)json_integer_value(json_object_get(o, "rows")),
          (long long)next);
    CHECK(np <= 200 && np >= 100, "%zu points for %lld rows, max 200", np, (long long)(1000 - from));
    CHECK(col_max(json_object_get(cols, "pwm1_us"), 1) == 1900.0,
          "the spike at row %lld reaches the points (max %g)", (long long)spike_at,
          col_max(json_object_get(cols, "pwm1_us"), 1));
    CHECK(col_max(json_object_get(cols, "roll_rad"), -1) == -0.5, "the dip after it too");
    CHECK(json_real_value(json_array_get(t, np - 1)) == 999.0 / 250.0 &&
              json_real_value(json_array_get(t, 0)) == (double)from / 250.0,
          "first and last t_s are the first and newest rows'");
    json_decref(o);
}

static void few_rows_as_they_are(store_t *st)
{
    int64_t id = create_with_rows(st, 50, 7);
    json_t *o = NULL;
    int64_t next = -1;
    CHECK(store_samples_since(st, id, "pwm1_us", 10, 200, &o, &next, err, sizeof err) == 0,
          "since: %s", err);
    json_t *p = o ? json_object_get(json_object_get(o, "columns"), "pwm1_us") : NULL;
    CHECK(json_array_size(p) == 40 && next == 50, "40 rows as they are (%zu), next %lld",
          json_array_size(p), (long long)next);
    json_decref(o);
    o = NULL;
    CHECK(store_samples_since(st, id, "pwm1_us", 50, 200, &o, &next, err, sizeof err) == 0 &&
              next == 50 && json_integer_value(json_object_get(o, "rows")) == 0,
          "nothing new: 0 rows, next stays");
    json_decref(o);
    o = NULL;
    CHECK(store_samples_since(st, id, "pwm1_us", 0, 1, &o, &next, err, sizeof err) ==
                  STORE_BAD_INPUT && !o && strstr(err, "max_rows"),
          "max_rows 1 refused: %s", err);
    CHECK(store_samples_since(st, id, "nope", 0, 200, &o, &next, err, sizeof err) ==
              STORE_BAD_INPUT && !o, "an unknown field refused");
    json_t *all = NULL;
    CHECK(store_samples_columns(st, id, "pwm1_us", 0, &all, err, sizeof err) == 0 &&
              json_integer_value(json_object_get(all, "rows")) == 50,
          "the rows stay intact");
    json_decref(all);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-since-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    char path[128];
    snprintf(path, sizeof path, "%s/t.db", dir);
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (st) {
        /* a spike at every place of a bucket (1000 rows: 100 buckets of 10; a plain
         * stride of 5 missed 4 places in 5), then at places across 900 rows read from
         * row 100 (buckets of 9) */
        for (int64_t at = 500; at < 510; at++)
            spike_survives(st, at, 0);
        for (int64_t at = 0; at < 998; at += 97)
            spike_survives(st, at < 100 ? 100 + at : at, 100);
        few_rows_as_they_are(st);
        store_close(st);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
