/* test_store_end.c — a run's end and its metrics are one transaction
 * (store_experiment_end): an end that cannot be written leaves the metrics unwritten
 * too, so a crash between the two can no longer leave a finished run's metrics on a
 * row the next open marks interrupted. The failure is made by a trigger another
 * connection puts on the table (the end's UPDATE is refused after the metrics' UPDATE
 * went through inside the same transaction). */
#include "check.h"
#include "store.h"

#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int sql(const char *path, const char *text)
{
    sqlite3 *db = NULL;
    int rc = sqlite3_open(path, &db);
    if (rc == SQLITE_OK)
        rc = sqlite3_exec(db, text, NULL, NULL, NULL);
    sqlite3_close(db);
    return rc;
}

static json_t *get(store_t *st, int64_t id)
{
    json_t *e = NULL;
    char err[256];
    if (store_experiment_get(st, id, &e, err, sizeof err) != STORE_OK)
        return NULL;
    return e;
}

int main(void)
{
    char dir[] = "/tmp/hilbench-end.XXXXXX", path[96], err[256] = "";
    if (!mkdtemp(dir))
        return 1;
    snprintf(path, sizeof path, "%s/e.db", dir);
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return check_summary();
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250, .duration_s = 1};
    int64_t id = 0;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == STORE_OK, "create: %s", err);
    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) == STORE_OK,
          "running: %s", err);
    json_t *m = json_pack("{s:f}", "rms_error", 0.01);

    CHECK(store_experiment_end(st, id, STORE_RUNNING, NULL, m, err, sizeof err) == STORE_BAD_INPUT,
          "running is not an end: refused (%s)", err);

    CHECK(sql(path, "CREATE TRIGGER no_done BEFORE UPDATE OF status ON experiments "
                    "WHEN NEW.status = 'done' BEGIN SELECT RAISE(ABORT, 'refused'); END") ==
              SQLITE_OK, "trigger made");
    int rc = store_experiment_end(st, id, STORE_DONE, NULL, m, err, sizeof err);
    CHECK(rc != STORE_OK, "the end refused by the trigger fails (%d: %s)", rc, err);
    json_t *e = get(st, id);
    const char *status = e ? json_string_value(json_object_get(e, "status")) : NULL;
    json_t *metrics = e ? json_object_get(e, "metrics") : NULL;
    CHECK(status && !strcmp(status, "running"), "still running (%s)", status ? status : "?");
    CHECK(!metrics || json_is_null(metrics) || json_object_size(metrics) == 0,
          "and its metrics were not written either (one transaction)");
    json_decref(e);

    CHECK(sql(path, "DROP TRIGGER no_done") == SQLITE_OK, "trigger dropped");
    CHECK(store_experiment_end(st, id, STORE_DONE, "all steps", m, err, sizeof err) == STORE_OK,
          "the end stored: %s", err);
    e = get(st, id);
    status = e ? json_string_value(json_object_get(e, "status")) : NULL;
    metrics = e ? json_object_get(e, "metrics") : NULL;
    CHECK(status && !strcmp(status, "done"), "done (%s)", status ? status : "?");
    CHECK(json_real_value(json_object_get(metrics, "rms_error")) == 0.01,
          "with its metrics, in the same write");
    const char *reason = e ? json_string_value(json_object_get(e, "reason")) : NULL;
    CHECK(reason && !strcmp(reason, "all steps"), "and its reason (%s)", reason ? reason : "?");
    json_decref(e);

    json_decref(m);
    store_close(st);
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
