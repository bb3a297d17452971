/* test_store_delete_ballast.c — a refused delete keeps the run's ballast. DELETE of a
 * running run is refused ("stop it first"); its ballast (DB-reserve-ID) is what lets
 * that run's end be stored on a full disk, so the refusal must leave it in place. Once
 * the run has ended, the delete goes through and the ballast goes with it. */
#include "check.h"
#include "store.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char err[256];

static bool exists(const char *path)
{
    return access(path, F_OK) == 0;
}

int main(void)
{
    char dir[] = "/tmp/hb-delballast-XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    char path[128], own[160];
    snprintf(path, sizeof path, "%s/h.db", dir);
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open: %s", err);
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "realtime", .rate_hz = 250, .duration_s = 60};
    int64_t id = -1;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == 0, "create: %s", err);
    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) == 0,
          "running: %s", err);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 0, &w, err, sizeof err) == 0, "writer: %s", err);
    snprintf(own, sizeof own, "%s-reserve-%lld", path, (long long)id);
    CHECK(exists(own), "the running run has its ballast %s", own);

    int rc = store_experiment_delete(st, id, err, sizeof err);
    CHECK(rc == STORE_BUSY, "delete of a running run refused (rc %d: %s)", rc, err);
    CHECK(strstr(err, "stop it first") != NULL, "says why: %s", err);
    CHECK(exists(own), "the refused delete left the run's ballast %s", own);

    sample_t s;
    memset(&s, 0, sizeof s);
    store_writer_push_wait(w, &s);
    CHECK(store_writer_finish(w, NULL, err, sizeof err) == 0, "finish: %s", err);
    CHECK(store_experiment_set_status(st, id, STORE_DONE, NULL, err, sizeof err) == 0,
          "done: %s", err);
    /* an ended run's ballast may already be gone; make the delete face one if not */
    FILE *f = exists(own) ? NULL : fopen(own, "wb");
    if (f)
        fclose(f);
    CHECK(store_experiment_delete(st, id, err, sizeof err) == 0, "delete of an ended run: %s",
          err);
    CHECK(!exists(own), "the deleted run's ballast is gone");
    store_close(st);

    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        printf("could not remove %s\n", dir);
    return check_summary();
}
