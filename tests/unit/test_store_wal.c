/* test_store_wal.c — the WAL stays short: a finished run leaves nothing in the WAL
 * that is not in the database, so the next write starts the WAL over (what the next
 * process must read at open is that write, not the run); and a run longer than the
 * WAL bound (4096 frames of 16 KiB, STORE_WAL_MAX_FRAMES in store_writer.c) restarts
 * the WAL while it runs instead of growing it for its whole length. Every row pushed
 * is committed and read back in both. */
#include "check.h"
#include "store.h"

#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>

static char dir[64];
static char err[256];

/* Frames in the WAL now (a checkpoint's pnLog), seen from a connection of our own. */
static int wal_frames(const char *path)
{
    sqlite3 *db = NULL;
    int n_log = -1, n_ckpt = -1;
    /* A read first: a connection knows the file is in WAL mode once it has read it. */
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK &&
        sqlite3_exec(db, "SELECT count(*) FROM sqlite_schema", NULL, NULL, NULL) == SQLITE_OK)
        sqlite3_wal_checkpoint_v2(db, NULL, SQLITE_CHECKPOINT_PASSIVE, &n_log, &n_ckpt);
    sqlite3_close(db);
    return n_log;
}

static int64_t count_rows(const char *path, int64_t id)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *s = NULL;
    int64_t n = -1;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, "SELECT count(*) FROM samples WHERE experiment_id = ?1", -1,
                           &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, id);
        if (sqlite3_step(s) == SQLITE_ROW)
            n = sqlite3_column_int64(s, 0);
    }
    sqlite3_finalize(s);
    sqlite3_close(db);
    return n;
}

/* One run of n_rows through the writer; returns its id (0 on failure). */
static int64_t run_rows(store_t *st, long n_rows)
{
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250,
                                    .duration_s = n_rows / 250.0};
    int64_t id = 0;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == STORE_OK, "create: %s",
          err);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 4096, &w, err, sizeof err) == STORE_OK, "writer: %s", err);
    if (!w)
        return 0;
    sample_t s;
    for (long i = 0; i < n_rows; i++) {
        double *v = (double *)&s;
        for (int c = 0; c < SAMPLE_NCOLS; c++)
            v[c] = (double)i * 1e-3 + c;
        s.t_s = (double)i / 250.0;
        if (store_writer_push_wait(w, &s) != STORE_OK)
            break;
    }
    store_writer_stats_t stats;
    CHECK(store_writer_finish(w, &stats, err, sizeof err) == STORE_OK, "finish: %s", err);
    CHECK(stats.committed == (uint64_t)n_rows, "%ld rows committed (got %llu)", n_rows,
          (unsigned long long)stats.committed);
    return id;
}

static void test_run_leaves_short_wal(const char *path)
{
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return;
    for (int k = 0; k < 3; k++) {
        int64_t id = run_rows(st, 5000); /* about 180 frames */
        CHECK(store_experiment_set_status(st, id, STORE_DONE, NULL, err, sizeof err) ==
                  STORE_OK, "done: %s", err);
        int frames = wal_frames(path);
        CHECK(frames >= 1 && frames < 16,
              "run %d: after the run and its status update the WAL has %d frames "
              "(the update's, not the run's ~180)", k + 1, frames);
        CHECK(count_rows(path, id) == 5000, "run %d: 5000 rows stored", k + 1);
    }
    store_close(st);
}

static void test_long_run_bounded(const char *path)
{
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return;
    long n = 200000; /* ~5,700 frames of rows: more than the bound */
    int64_t id = run_rows(st, n);
    int frames = wal_frames(path);
    CHECK(frames > 0 && frames <= 4096 + 64,
          "a %ld-row run leaves at most 4096 frames (+ a batch) in the WAL: %d", n, frames);
    CHECK(count_rows(path, id) == n, "%ld rows stored", n);
    store_close(st);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-wal-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    char a[128], b[128];
    snprintf(a, sizeof a, "%s/short.db", dir);
    snprintf(b, sizeof b, "%s/long.db", dir);
    test_run_leaves_short_wal(a);
    test_long_run_bounded(b);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
