/* test_store.c — the store's round trips: experiments, events, samples through the
 * writer (NaN <-> NULL, exact doubles), CSV text, list filters, sort and paging,
 * delete, queue place, downsampling that keeps extremes, and bad inputs. */
#include "check.h"
#include "store.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[64];
static char err[256];

static store_t *open_fresh(const char *name)
{
    char path[128];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    store_t *st = NULL;
    int rc = store_open(&st, path, err, sizeof err);
    CHECK(rc == STORE_OK, "open %s: %s", path, err);
    return st;
}

static int64_t create(store_t *st, const char *scenario, const char *board, uint64_t seed)
{
    json_t *params = json_pack("{s:f, s:s}", "roll_deg", 10.0, "note", "it's \"quoted\"");
    store_experiment_spec_t spec = {.scenario = scenario, .airframe = "x525",
                                    .board = board, .mode = "lockstep", .rate_hz = 250,
                                    .duration_s = 2.5, .seed = seed, .props_off = true,
                                    .params = params};
    int64_t id = -1;
    int rc = store_experiment_create(st, &spec, &id, err, sizeof err);
    CHECK(rc == STORE_OK && id > 0, "create: %s", err);
    json_decref(params);
    return id;
}

/* A row whose every column differs and includes awkward doubles. */
static void make_row(sample_t *s, int64_t i)
{
    double *v = (double *)s;
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        v[c] = (double)i * 0.1 + c * (1.0 / 3.0) + 1e-300 * c;
    s->t_s = (double)i / 250.0;
    s->alt_m = sin((double)i * 0.01);
    if (i % 7 == 0)
        s->est_roll_rad = NAN;
    if (i == 3) {
        s->x_m = DBL_MIN;
        s->y_m = -DBL_MAX;
        s->z_m = -0.0;
        s->vx_ms = 5e-324; /* smallest subnormal */
    }
}

/* Bit-exact, except that SQLite keeps an integral REAL as an integer in its records,
 * so -0.0 comes back as +0.0 (the one value that does not round-trip). */
static bool same_double(double a, double b)
{
    if (isnan(a) || isnan(b))
        return isnan(a) && isnan(b);
    if (a == 0.0 && b == 0.0)
        return true;
    return memcmp(&a, &b, sizeof a) == 0;
}

static void test_experiment_round_trip(store_t *st)
{
    int64_t id = create(st, "step-roll", "none", UINT64_C(18446744073709551615));
    json_t *o = NULL;
    CHECK(store_experiment_get(st, id, &o, err, sizeof err) == STORE_OK, "get: %s", err);
    CHECK(strcmp(json_string_value(json_object_get(o, "status")), "queued") == 0, "queued");
    CHECK(strcmp(json_string_value(json_object_get(o, "scenario")), "step-roll") == 0, "scn");
    CHECK(strcmp(json_string_value(json_object_get(o, "airframe")), "x525") == 0, "af");
    CHECK(json_real_value(json_object_get(o, "rate_hz")) == 250.0, "rate");
    CHECK(json_is_true(json_object_get(o, "props_off")), "props_off");
    CHECK((uint64_t)json_integer_value(json_object_get(o, "seed")) == UINT64_MAX,
          "seed round trip as 64 bits");
    json_t *params = json_object_get(o, "params");
    CHECK(json_real_value(json_object_get(params, "roll_deg")) == 10.0, "params");
    CHECK(strcmp(json_string_value(json_object_get(params, "note")), "it's \"quoted\"") == 0,
          "param text");
    CHECK(json_is_null(json_object_get(o, "started_at")), "not started");
    CHECK(json_is_string(json_object_get(o, "created_at")), "created_at");
    CHECK(json_is_object(json_object_get(o, "metrics")), "metrics object");
    json_decref(o);

    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) == 0,
          "running: %s", err);
    CHECK(store_experiment_set_progress(st, id, 0.5, err, sizeof err) == 0, "progress");
    CHECK(store_experiment_set_progress(st, id, 1.5, err, sizeof err) == STORE_BAD_INPUT,
          "progress out of range refused");
    json_t *m = json_pack("{s:f, s:f, s:i}", "rise_time_s", 0.25, "overshoot_pct", 7.5,
                          "frames_lost", 0);
    json_t *p = json_pack("{s:s, s:{s:f}}", "server_version", "0.1", "gains", "roll_kp", 4.5);
    CHECK(store_experiment_set_metrics(st, id, m, err, sizeof err) == 0, "metrics");
    CHECK(store_experiment_set_provenance(st, id, p, err, sizeof err) == 0, "prov");
    json_t *arr = json_array();
    CHECK(store_experiment_set_metrics(st, id, arr, err, sizeof err) == STORE_BAD_INPUT,
          "metrics must be an object");
    json_decref(arr);
    CHECK(store_event_add(st, id, 1.25, "note", "board answered late", err, sizeof err) == 0,
          "event");
    CHECK(store_experiment_set_status(st, id, STORE_ABORTED, "link lost", err, sizeof err) == 0,
          "aborted");
    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) ==
              STORE_BUSY && strstr(err, "aborted"), "an aborted run cannot start: %s", err);
    CHECK(store_experiment_get(st, id, &o, err, sizeof err) == 0, "get again");
    CHECK(strcmp(json_string_value(json_object_get(o, "status")), "aborted") == 0, "aborted");
    CHECK(strcmp(json_string_value(json_object_get(o, "reason")), "link lost") == 0, "reason");
    CHECK(json_is_string(json_object_get(o, "started_at")), "started_at");
    CHECK(json_is_string(json_object_get(o, "finished_at")), "finished_at");
    /* An aborted run's progress is the rows it kept of the steps it planned (none). */
    CHECK(json_real_value(json_object_get(o, "progress")) == 0.0,
          "progress of the rows kept: %g", json_real_value(json_object_get(o, "progress")));
    CHECK(json_equal(json_object_get(o, "metrics"), m), "metrics round trip");
    CHECK(json_equal(json_object_get(o, "provenance"), p), "provenance round trip");
    json_decref(o);
    json_decref(m);
    json_decref(p);

    json_t *ev = NULL;
    CHECK(store_experiment_events(st, id, &ev, err, sizeof err) == 0, "events");
    CHECK(json_array_size(ev) == 3, "3 events (running, note, aborted), got %zu",
          json_array_size(ev));
    const char *last = json_string_value(json_object_get(json_array_get(ev, 2), "message"));
    CHECK(last && strcmp(last, "aborted: link lost") == 0, "reason as event: %s", last);
    CHECK(json_real_value(json_object_get(json_array_get(ev, 1), "t_s")) == 1.25, "t_s");
    json_decref(ev);

    store_status_t s;
    CHECK(store_experiment_get_status(st, id, &s, err, sizeof err) == 0 && s == STORE_ABORTED,
          "status");
    CHECK(store_experiment_get(st, 999999, &o, err, sizeof err) == STORE_NOT_FOUND,
          "unknown id: not found");
    CHECK(store_experiment_set_status(st, 999999, STORE_DONE, "x", err, sizeof err) ==
              STORE_NOT_FOUND, "set status of unknown id");
    store_experiment_spec_t bad = {.scenario = "hover", .board = "none", .mode = "fast"};
    int64_t bad_id;
    CHECK(store_experiment_create(st, &bad, &bad_id, err, sizeof err) == STORE_BAD_INPUT,
          "bad mode refused");
}

static void test_samples_round_trip(store_t *st)
{
    const int64_t n = 5000;
    int64_t id = create(st, "hover", "none", 1);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 0, &w, err, sizeof err) == 0, "writer: %s", err);
    sample_t s;
    int64_t refused = 0;
    for (int64_t i = 0; i < n; i++) {
        make_row(&s, i);
        refused += store_writer_push_wait(w, &s) != STORE_OK;
        if (i == n / 2)
            store_writer_progress(w, 0.5);
    }
    CHECK(refused == 0, "%lld pushes refused", (long long)refused);
    store_writer_stats_t stats;
    CHECK(store_writer_finish(w, &stats, err, sizeof err) == 0, "finish: %s", err);
    CHECK(stats.committed == (uint64_t)n && stats.pushed == (uint64_t)n && stats.dropped == 0,
          "stats %llu %llu %llu", (unsigned long long)stats.committed,
          (unsigned long long)stats.pushed, (unsigned long long)stats.dropped);

    store_cursor_t *c = NULL;
    CHECK(store_samples_open(st, id, &c, err, sizeof err) == 0, "cursor: %s", err);
    int64_t i = 0, bad = 0;
    sample_t got, want;
    while (store_samples_next(c, &got, err, sizeof err) == 1) {
        make_row(&want, i);
        for (int k = 0; k < SAMPLE_NCOLS; k++)
            if (!same_double(((double *)&got)[k], ((double *)&want)[k]))
                bad++;
        i++;
    }
    store_samples_close(c);
    CHECK(i == n, "read %lld rows of %lld", (long long)i, (long long)n);
    CHECK(bad == 0, "%lld values differ (NaN <-> NULL, exact doubles)", (long long)bad);

    json_t *o = NULL;
    store_experiment_get(st, id, &o, err, sizeof err);
    CHECK(json_integer_value(json_object_get(o, "samples")) == n, "sample count");
    CHECK(json_real_value(json_object_get(o, "progress")) == 0.5, "writer progress");
    json_decref(o);

    /* CSV: header is the vocabulary, every value parses back to the same double. */
    char line[4096];
    store_csv_header(line, sizeof line);
    CHECK(strncmp(line, "t_s,x_m,y_m,z_m,alt_m,", 22) == 0, "csv header: %.40s", line);
    make_row(&want, 3);
    store_csv_row(&want, line, sizeof line);
    char *p = line;
    int k = 0, csv_bad = 0;
    for (; k < SAMPLE_NCOLS; k++) {
        char *end;
        double v = (*p == ',' || *p == '\n') ? NAN : strtod(p, &end);
        if (!(*p == ',' || *p == '\n'))
            p = end;
        if (!same_double(v, ((double *)&want)[k]))
            csv_bad++;
        if (*p == ',')
            p++;
    }
    CHECK(csv_bad == 0 && *p == '\n', "csv row round trip (%d bad): %s", csv_bad, line);
    make_row(&want, 7);
    store_csv_row(&want, line, sizeof line);
    CHECK(strstr(line, ",,") != NULL, "NaN is an empty CSV field");

    char *buf = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&buf, &len);
    CHECK(store_samples_write_csv(st, id, mem, err, sizeof err) == 0, "csv export");
    fclose(mem);
    int64_t lines = 0;
    for (size_t j = 0; j < len; j++)
        lines += buf[j] == '\n';
    CHECK(lines == n + 1, "csv has header + %lld rows: %lld", (long long)n, (long long)lines);
    free(buf);

    mem = open_memstream(&buf, &len);
    CHECK(store_samples_write_json(st, id, mem, err, sizeof err) == 0, "json export");
    fclose(mem);
    json_error_t jerr;
    json_t *doc = json_loadb(buf, len, 0, &jerr);
    CHECK(doc != NULL, "json export parses: %s", jerr.text);
    json_t *rows = json_object_get(doc, "rows");
    CHECK(json_array_size(rows) == (size_t)n, "json rows");
    CHECK(json_is_null(json_array_get(json_array_get(rows, 7), 38)), "NaN as null");
    CHECK(json_real_value(json_array_get(json_array_get(rows, 3), 1)) == DBL_MIN, "exact");
    CHECK(json_integer_value(json_object_get(json_object_get(doc, "experiment"), "id")) == id,
          "experiment object");
    json_decref(doc);
    free(buf);
}

/* A producer faster than the disk: push never waits, refuses with QUEUE_FULL, and the
 * stats count exactly what was refused; every accepted row is stored, in order. */
static void test_queue_full(store_t *st)
{
    int64_t id = create(st, "hover", "none", 3);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 1024, &w, err, sizeof err) == 0, "writer: %s", err);
    sample_t s;
    int64_t accepted = 0, full = 0, other = 0;
    for (int64_t i = 0; i < 200000; i++) {
        make_row(&s, accepted);
        int rc = store_writer_push(w, &s);
        if (rc == STORE_OK)
            accepted++;
        else if (rc == STORE_QUEUE_FULL)
            full++;
        else
            other++;
    }
    store_writer_stats_t stats;
    CHECK(store_writer_finish(w, &stats, err, sizeof err) == 0, "finish: %s", err);
    CHECK(full > 0 && other == 0, "a 1024-row ring overflows (%lld full)", (long long)full);
    CHECK(stats.dropped == (uint64_t)full && stats.pushed == (uint64_t)accepted,
          "stats count refusals: %llu/%lld, %llu/%lld", (unsigned long long)stats.dropped,
          (long long)full, (unsigned long long)stats.pushed, (long long)accepted);
    CHECK(stats.committed == (uint64_t)accepted, "every accepted row committed");
    store_cursor_t *c;
    int64_t n = 0, bad = 0;
    sample_t got, want;
    store_samples_open(st, id, &c, err, sizeof err);
    while (store_samples_next(c, &got, err, sizeof err) == 1) {
        make_row(&want, n++);
        bad += memcmp(&got.t_s, &want.t_s, sizeof got.t_s) != 0;
    }
    store_samples_close(c);
    CHECK(n == accepted && bad == 0, "stored %lld of %lld accepted in order (%lld bad)",
          (long long)n, (long long)accepted, (long long)bad);
}

static void test_downsample(store_t *st)
{
    /* 100,000 rows of a slow sine with one-row spikes the plot must keep. */
    const int64_t n = 100000;
    int64_t id = create(st, "hover", "none", 2);
    store_writer_t *w = NULL;
    store_writer_start(st, id, 0, &w, err, sizeof err);
    sample_t s;
    for (int64_t i = 0; i < n; i++) {
        sample_clear(&s);
        s.t_s = (double)i * 0.004;
        s.alt_m = sin((double)i * 1e-4);
        s.roll_rad = (i == 31337) ? 5.0 : (i == 77777 ? -7.0 : 0.0);
        s.pwm1_us = (double)i;
        store_writer_push_wait(w, &s);
    }
    CHECK(store_writer_finish(w, NULL, err, sizeof err) == 0, "finish: %s", err);

    json_t *o = NULL;
    CHECK(store_samples_columns(st, id, "alt_m,roll_rad,pwm1_us", 2000, &o, err, sizeof err) ==
              0, "columns: %s", err);
    json_t *cols = json_object_get(o, "columns");
    json_t *t = json_object_get(cols, "t_s"), *roll = json_object_get(cols, "roll_rad");
    json_t *alt = json_object_get(cols, "alt_m"), *pwm = json_object_get(cols, "pwm1_us");
    size_t np = json_array_size(t);
    CHECK(np <= 2000 && np >= 1000, "points %zu within max_points", np);
    CHECK(json_integer_value(json_object_get(o, "rows")) == n, "rows reported");
    CHECK(json_is_true(json_object_get(o, "downsampled")), "downsampled");
    CHECK(json_array_size(roll) == np && json_array_size(alt) == np, "aligned columns");
    double rmax = -1e9, rmin = 1e9, amax = -1e9, amin = 1e9, tprev = -1;
    bool monotonic = true, pwm_ordered = true;
    double pprev = -1;
    for (size_t i = 0; i < np; i++) {
        double r = json_real_value(json_array_get(roll, i));
        double a = json_real_value(json_array_get(alt, i));
        double tt = json_real_value(json_array_get(t, i));
        double pw = json_real_value(json_array_get(pwm, i));
        rmax = fmax(rmax, r); rmin = fmin(rmin, r);
        amax = fmax(amax, a); amin = fmin(amin, a);
        if (tt < tprev) monotonic = false;
        if (pw < pprev) pwm_ordered = false;
        tprev = tt; pprev = pw;
    }
    CHECK(rmax == 5.0 && rmin == -7.0, "spikes kept: %g %g", rmax, rmin);
    double true_amax = -1e9, true_amin = 1e9;
    for (int64_t i = 0; i < n; i++) {
        true_amax = fmax(true_amax, sin((double)i * 1e-4));
        true_amin = fmin(true_amin, sin((double)i * 1e-4));
    }
    CHECK(amax == true_amax && amin == true_amin, "sine extremes exact: %.17g %.17g", amax, amin);
    CHECK(monotonic, "t_s non-decreasing");
    CHECK(pwm_ordered, "min and max in the order they occurred (ramp stays increasing)");
    CHECK(json_real_value(json_array_get(pwm, 0)) == 0.0 &&
              json_real_value(json_array_get(pwm, np - 1)) == (double)(n - 1),
          "first and last values present");
    json_decref(o);

    /* A small max_points on the raw path (few blocks per bucket) also keeps extremes. */
    CHECK(store_samples_columns(st, id, "roll_rad", 3000, &o, err, sizeof err) == 0, "raw");
    roll = json_object_get(json_object_get(o, "columns"), "roll_rad");
    rmax = -1e9; rmin = 1e9;
    for (size_t i = 0; i < json_array_size(roll); i++) {
        rmax = fmax(rmax, json_real_value(json_array_get(roll, i)));
        rmin = fmin(rmin, json_real_value(json_array_get(roll, i)));
    }
    CHECK(json_array_size(roll) <= 3000 && rmax == 5.0 && rmin == -7.0, "raw path extremes");
    json_decref(o);

    /* max_points 0 = every row; NaN columns as null; t_s first even if unlisted. */
    CHECK(store_samples_columns(st, id, "x_m", 0, &o, err, sizeof err) == 0, "all");
    CHECK(json_array_size(json_object_get(json_object_get(o, "columns"), "x_m")) == (size_t)n,
          "every row");
    CHECK(json_is_null(json_array_get(json_object_get(json_object_get(o, "columns"), "x_m"), 0)),
          "NaN -> null");
    CHECK(strcmp(json_string_value(json_array_get(json_object_get(o, "fields"), 0)), "t_s") == 0,
          "t_s first");
    json_decref(o);

    CHECK(store_samples_columns(st, id, "alt_m,bogus", 100, &o, err, sizeof err) ==
              STORE_BAD_INPUT && strstr(err, "bogus"), "unknown field named: %s", err);
    CHECK(store_samples_columns(st, id, "alt_m", 1, &o, err, sizeof err) == STORE_BAD_INPUT,
          "max_points 1 refused");
    CHECK(store_samples_columns(st, 424242, "alt_m", 100, &o, err, sizeof err) ==
              STORE_NOT_FOUND, "unknown id");
}

static size_t list_ids(store_t *st, store_list_query_t *q, int64_t *ids, int64_t *total)
{
    json_t *items = NULL;
    int rc = store_experiment_list(st, q, &items, total, err, sizeof err);
    CHECK(rc == 0, "list: %s", err);
    size_t n = json_array_size(items);
    for (size_t i = 0; i < n && i < 64; i++)
        ids[i] = json_integer_value(json_object_get(json_array_get(items, i), "id"));
    json_decref(items);
    return n;
}

static void set(store_list_query_t *q, const char *k, const char *v)
{
    int rc = store_list_query_set(q, k, v, err, sizeof err);
    CHECK(rc == 0, "set %s=%s: %s", k, v, err);
}

static void test_list(store_t *st)
{
    int64_t ids[10];
    for (int i = 0; i < 10; i++) {
        ids[i] = create(st, i % 2 ? "step-roll" : "hover", i < 5 ? "none" : "virtual", 100 + i);
        json_t *m = json_pack("{s:f}", "overshoot_pct", (double)(i * 3));
        if (i != 9)
            store_experiment_set_metrics(st, ids[i], m, err, sizeof err);
        json_decref(m);
        if (i < 8)
            store_experiment_set_status(st, ids[i], STORE_DONE, NULL, err, sizeof err);
    }
    int64_t got[64], total = 0;
    store_list_query_t q;

    store_list_query_init(&q);
    set(&q, "scenario", "step-roll");
    set(&q, "board", "none");
    size_t n = list_ids(st, &q, got, &total);
    CHECK(n == 2 && total == 2 && got[0] == ids[3] && got[1] == ids[1],
          "scenario+board, newest first: n=%zu", n);

    store_list_query_init(&q);
    set(&q, "status", "queued,running");
    set(&q, "order", "asc");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 2 && got[0] == ids[8] && got[1] == ids[9], "status list (n=%zu)", n);

    store_list_query_init(&q);
    set(&q, "min_overshoot_pct", "6");
    set(&q, "max_overshoot_pct", "15");
    set(&q, "sort", "overshoot_pct");
    set(&q, "order", "asc");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 4 && got[0] == ids[2] && got[3] == ids[5], "metric window sorted (n=%zu)", n);

    store_list_query_init(&q);
    set(&q, "scenario", "hover");
    set(&q, "sort", "metrics.overshoot_pct");
    set(&q, "order", "desc");
    set(&q, "limit", "2");
    set(&q, "offset", "1");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 2 && total == 5 && got[0] == ids[6] && got[1] == ids[4],
          "paging over a metric sort (n=%zu total=%lld)", n, (long long)total);

    store_list_query_init(&q);
    set(&q, "scenario", "step-roll");
    set(&q, "sort", "overshoot_pct");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 5 && got[4] == ids[9], "a run without the metric sorts last");

    store_list_query_init(&q);
    set(&q, "since", "2000-01-01");
    set(&q, "until", "2999-01-01T00:00:00Z");
    set(&q, "scenario", "hover");
    set(&q, "board", "virtual");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 2, "date range (n=%zu)", n);
    store_list_query_init(&q);
    set(&q, "until", "2000-01-01");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 0 && total == 0, "until in the past");

    store_list_query_init(&q);
    set(&q, "scenario", "x' OR '1'='1");
    n = list_ids(st, &q, got, &total);
    CHECK(n == 0, "SQL-looking value is just a value");

    const char *bad[][2] = {{"sort", "id; DROP TABLE experiments"}, {"order", "sideways"},
                            {"limit", "-1"}, {"limit", "abc"}, {"status", "flying"},
                            {"since", "yesterday"}, {"min_overshoot_pct", "x"},
                            {"min_a.b", "1"}, {"colour", "red"}, {"offset", "1e3"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        store_list_query_init(&q);
        CHECK(store_list_query_set(&q, bad[i][0], bad[i][1], err, sizeof err) == STORE_BAD_INPUT,
              "%s=%s refused", bad[i][0], bad[i][1]);
    }

    /* Queue place: queued runs on the same board ahead of this one. */
    int64_t q1 = create(st, "hover", "virtual", 1), q2 = create(st, "hover", "virtual", 2);
    int64_t ahead = -1;
    CHECK(store_queue_ahead(st, q2, &ahead, err, sizeof err) == 0 && ahead == 3,
          "queue ahead of q2: %lld", (long long)ahead); /* ids[8], ids[9], q1 */
    store_queue_ahead(st, q1, &ahead, err, sizeof err);
    CHECK(ahead == 2, "queue ahead of q1: %lld", (long long)ahead);

    /* Delete: refused while queued or running, then gone with its samples. */
    CHECK(store_experiment_delete(st, q1, err, sizeof err) == STORE_BUSY, "busy while queued");
    store_experiment_set_status(st, q1, STORE_RUNNING, NULL, err, sizeof err);
    CHECK(store_experiment_delete(st, q1, err, sizeof err) == STORE_BUSY, "busy while running");
    store_writer_t *w;
    store_writer_start(st, q1, 0, &w, err, sizeof err);
    sample_t s;
    for (int i = 0; i < 300; i++) {
        make_row(&s, i);
        store_writer_push_wait(w, &s);
    }
    store_writer_finish(w, NULL, err, sizeof err);
    store_experiment_set_status(st, q1, STORE_DONE, NULL, err, sizeof err);
    CHECK(store_experiment_delete(st, q1, err, sizeof err) == 0, "delete: %s", err);
    json_t *o;
    CHECK(store_experiment_get(st, q1, &o, err, sizeof err) == STORE_NOT_FOUND, "deleted");
    store_cursor_t *c;
    CHECK(store_samples_open(st, q1, &c, err, sizeof err) == STORE_NOT_FOUND, "samples gone");
    CHECK(store_experiment_delete(st, q1, err, sizeof err) == STORE_NOT_FOUND, "twice");
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-store-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    store_t *st = open_fresh("sub/dir/test.db"); /* directories created */
    if (st) {
        test_experiment_round_trip(st);
        test_samples_round_trip(st);
        test_queue_full(st);
        test_downsample(st);
        store_close(st);
    }
    st = open_fresh("list.db");
    if (st) {
        test_list(st);
        store_close(st);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
