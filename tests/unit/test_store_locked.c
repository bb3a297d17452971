/* test_store_locked.c — another connection holding the store's write lock longer than
 * the busy timeout (5 s) while a run that is not real time writes (a sim): the writer
 * waits it out instead of stopping with "database is locked"; the producer, its ring
 * full (1024 rows), waits for room (store_writer_push_wait) rather than dropping; once
 * the lock is let go every row is committed, and the wait is one warning event; an
 * event handed to the writer meanwhile returns at once and is stored after. (The
 * real-time case, a full ring dropping rows, is tests/cli/test_cli_store_locked.sh's.) */
#include "check.h"
#include "store.h"
#include "test_sqlite.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define HOLD_S 6
#define N_ROWS 5000

static char err[256];

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Lets the lock go after HOLD_S. */
static void *release_later(void *arg)
{
    sleep(HOLD_S);
    sqlite3_exec(arg, "ROLLBACK", NULL, NULL, NULL);
    return NULL;
}

int main(void)
{
    char dir[64], path[128];
    snprintf(dir, sizeof dir, "/tmp/hilbench-locked-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/locked.db", dir);
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == STORE_OK, "open: %s", err);
    if (!st)
        return check_summary();
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250,
                                    .duration_s = N_ROWS / 250.0};
    int64_t id = 0;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == STORE_OK, "create: %s", err);
    store_writer_t *w = NULL;
    CHECK(store_writer_start(st, id, 1024, &w, err, sizeof err) == STORE_OK, "writer: %s", err);

    /* The other connection takes the write lock before the first row. */
    sqlite3 *other = NULL;
    sqlite3_open_v2(path, &other, SQLITE_OPEN_READWRITE, NULL);
    CHECK(sqlite3_exec(other, "BEGIN IMMEDIATE", NULL, NULL, NULL) == SQLITE_OK,
          "the other connection holds the write lock");
    pthread_t releaser;
    pthread_create(&releaser, NULL, release_later, other);

    /* An event handed to the writer while the lock is held: back at once (a step loop
     * must not wait on the lock), stored once it is let go. */
    double ev0 = now_s();
    CHECK(w && store_writer_event(w, 0.5, "board", "armed") == STORE_OK, "event handed to the writer");
    CHECK(now_s() - ev0 < 0.1, "without waiting on the lock (%.3f s)", now_s() - ev0);
    double t0 = now_s(), full_at = -1;
    int pushed = 0, rc = STORE_OK;
    sample_t s;
    sample_clear(&s);
    for (int i = 0; w && i < N_ROWS && rc == STORE_OK; i++) {
        s.t_s = i / 250.0;
        s.alt_m = i;
        double before = now_s();
        rc = store_writer_push_wait(w, &s);
        if (full_at < 0 && now_s() - before > 1.0)
            full_at = i;
        pushed += rc == STORE_OK;
    }
    double pushed_s = now_s() - t0;
    pthread_join(releaser, NULL);
    CHECK(rc == STORE_OK, "every push accepted (stopped at %d: %d)", pushed, rc);
    CHECK(full_at >= 1000 && full_at <= 1100, "the producer waited once the ring was full (at row %g)",
          full_at);
    CHECK(pushed_s >= HOLD_S - 0.5, "it waited out the lock (%.1f s)", pushed_s);
    store_writer_stats_t stats = {0};
    if (w)
        CHECK(store_writer_finish(w, &stats, err, sizeof err) == STORE_OK, "finish: %s", err);
    CHECK(stats.committed == N_ROWS, "all %d rows committed (got %llu)", N_ROWS,
          (unsigned long long)stats.committed);
    CHECK(stats.dropped == 0, "none dropped (%llu)", (unsigned long long)stats.dropped);

    char sql[256];
    snprintf(sql, sizeof sql, "SELECT count(*) FROM samples WHERE experiment_id = %lld",
             (long long)id);
    CHECK(query_int(other, sql) == N_ROWS, "the rows are in the table");
    snprintf(sql, sizeof sql, "SELECT count(*) FROM events WHERE experiment_id = %lld AND "
             "kind = 'warning' AND message LIKE '%%locked by another connection for%%'",
             (long long)id);
    CHECK(query_int(other, sql) == 1, "the wait noted once (%lld)", query_int(other, sql));
    snprintf(sql, sizeof sql, "SELECT count(*) FROM events WHERE experiment_id = %lld AND "
             "kind = 'board' AND message = 'armed' AND t_s = 0.5", (long long)id);
    CHECK(query_int(other, sql) == 1, "the writer stored the event after the lock (%lld)",
          query_int(other, sql));
    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) == STORE_OK,
          "the store takes writes again: %s", err);
    sqlite3_close(other);
    store_close(st);
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        printf("could not remove %s\n", dir);
    return check_summary();
}
