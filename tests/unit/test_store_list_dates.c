/* test_store_list_dates.c — the list's since/until: a date alone covers its whole day
 * (since=D&until=D is day D, both ends), a time is an instant (inclusive), and dates
 * that do not exist (2026-02-30, 2026-13-01, 24:00) are bad input whose message names
 * the field and the accepted forms. */
#include "check.h"
#include "store.h"

#include <math.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[64], path[128];
static char err[256];

/* 2026-12-13T00:00:00Z and the runs' creation times around that day. */
#define DAY_S 1797120000.0
static const double created_s[] = {DAY_S - 0.001, DAY_S, DAY_S + 86399.9, DAY_S + 86400.0};
#define N_RUNS 4

static void make_runs(void)
{
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return;
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250, .duration_s = 1};
    for (int i = 0; i < N_RUNS; i++) {
        int64_t id;
        CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == STORE_OK,
              "create: %s", err);
    }
    store_close(st);
    sqlite3 *db;
    sqlite3_open(path, &db);
    for (int i = 0; i < N_RUNS; i++) {
        char sql[128];
        snprintf(sql, sizeof sql, "UPDATE experiments SET created_at = %.17g WHERE id = %d",
                 created_s[i], i + 1);
        CHECK(sqlite3_exec(db, sql, NULL, NULL, NULL) == SQLITE_OK, "%s", sql);
    }
    sqlite3_close(db);
}

/* The ids listed for since/until ("" = unset), ascending, as "1,2" (static). */
static const char *ids_for(store_t *st, const char *since, const char *until)
{
    static char out[64];
    store_list_query_t q;
    store_list_query_init(&q);
    q.descending = false;
    CHECK(store_list_query_set(&q, "since", since, err, sizeof err) == STORE_OK &&
              store_list_query_set(&q, "until", until, err, sizeof err) == STORE_OK,
          "since=%s until=%s: %s", since, until, err);
    json_t *items = NULL;
    int64_t total = -1;
    out[0] = '\0';
    if (store_experiment_list(st, &q, &items, &total, err, sizeof err) != STORE_OK)
        return "error";
    size_t i;
    json_t *e;
    json_array_foreach(items, i, e) {
        size_t n = strlen(out);
        snprintf(out + n, sizeof out - n, "%s%lld", n ? "," : "",
                 (long long)json_integer_value(json_object_get(e, "id")));
    }
    CHECK((size_t)total == json_array_size(items), "total matches the items");
    json_decref(items);
    return out;
}

static void expect(store_t *st, const char *since, const char *until, const char *want)
{
    const char *got = ids_for(st, since, until);
    CHECK(strcmp(got, want) == 0, "since='%s' until='%s': got [%s], want [%s]", since, until,
          got, want);
}

static void test_windows(void)
{
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return;
    expect(st, "2026-12-13", "2026-12-13", "2,3");          /* the whole day, both ends */
    expect(st, "", "2026-12-13", "1,2,3");
    expect(st, "2026-12-14", "", "4");
    expect(st, "2026-12-13", "2026-12-14", "2,3,4");
    expect(st, "", "2026-12-13T00:00:00Z", "1,2");          /* an instant: inclusive */
    expect(st, "", "2026-12-13T23:59:59", "1,2");
    expect(st, "", "2026-12-13 23:59:59.95", "1,2,3");
    expect(st, "2026-12-13T00:00", "2026-12-13T00:00", "2");
    expect(st, "1797120000", "1797120000", "2");            /* unix seconds */
    /* A later since or until replaces an earlier one, the day rule included. */
    store_list_query_t q;
    store_list_query_init(&q);
    store_list_query_set(&q, "until", "2026-12-13", err, sizeof err);
    store_list_query_set(&q, "until", "2026-12-13T00:00:00", err, sizeof err);
    json_t *items = NULL;
    int64_t total = 0;
    store_experiment_list(st, &q, &items, &total, err, sizeof err);
    CHECK(total == 2, "until replaced by an instant is inclusive of it only, got %lld",
          (long long)total);
    json_decref(items);
    store_close(st);
}

static void test_parse(void)
{
    struct { const char *text; double want; bool date_only; } good[] = {
        {"2026-12-13", DAY_S, true},
        {"2026-12-13T01:30", DAY_S + 5400, false},
        {"2026-12-13 01:30:15", DAY_S + 5415, false},
        {"2026-12-13T01:30:15.250Z", DAY_S + 5415.25, false},
        {"2028-02-29", 1835395200.0, true},
        {"2000-02-29T23:59:59Z", 951868799.0, false},
        {"1797120000.5", DAY_S + 0.5, false},
    };
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        double t = NAN;
        bool date_only = !good[i].date_only;
        int rc = store_parse_time(good[i].text, &t, &date_only);
        CHECK(rc == STORE_OK && fabs(t - good[i].want) < 1e-6 &&
                  date_only == good[i].date_only,
              "%s: rc %d, %.3f (want %.3f), date_only %d", good[i].text, rc, t,
              good[i].want, date_only);
    }
    const char *bad[] = {"2026-02-30", "2026-13-01", "2026-00-10", "2026-12-00",
                         "2026-02-29", "2100-02-29", "2026-04-31", "2026-12-13T24:00",
                         "2026-12-13T12:60", "2026-12-13T12:00:60", "2026-12-1",
                         "2026-12-13T10", "2026-12-13T10:00:00.", "2026-12-13Z",
                         "2026-12-13T10:00Zx", "2026-12-13x", "13/12/2026", "yesterday",
                         "", " 2026-12-13", "0000-01-01"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double t;
        CHECK(store_parse_time(bad[i], &t, NULL) == STORE_BAD_INPUT, "'%s' refused", bad[i]);
        if (!bad[i][0])
            continue;
        store_list_query_t q;
        store_list_query_init(&q);
        const char *key = i % 2 ? "until" : "since";
        err[0] = '\0';
        int rc = store_list_query_set(&q, key, bad[i], err, sizeof err);
        CHECK(rc == STORE_BAD_INPUT && strncmp(err, key, strlen(key)) == 0 &&
                  strstr(err, "YYYY-MM-DD") && strstr(err, "unix seconds"),
              "%s=%s: rc %d, '%s' names the field and the forms", key, bad[i], rc, err);
    }
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-dates-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/dates.db", dir);
    make_runs();
    test_windows();
    test_parse();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        printf("could not remove %s\n", dir);
    return check_summary();
}
