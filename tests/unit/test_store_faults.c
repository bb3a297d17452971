/* test_store_faults.c — the store under faults, as ordinary tests:
 * - a writing process killed with SIGKILL mid-run: integrity_check ok, every committed
 *   row present and intact, the run marked interrupted by the next open;
 * - a run whose owner is alive is never marked (nor one owned by a live process), but a
 *   reused pid with another start time is;
 * - a reader (other connection) reading while the writer writes;
 * - a full disk: a 2 MiB tmpfs when this test may mount one (root), else
 *   PRAGMA max_page_count; the writer stops with "disk full", committed rows stay,
 *   the run ends aborted, the store reopens intact;
 * - a disk that stays full (a tmpfs, root): a run's end is still stored, a new run is
 *   refused before it has a row, the store opens to read;
 * - an I/O error (HILBENCH_STORE_IOERR_AFTER: one WAL write fails, store_vfs.c): the
 *   writer stops with "I/O error", committed rows stay, the run ends aborted, the
 *   store reopens intact;
 * - files that are not a hilbench store: refused with one line and left untouched. */
#include "check.h"
#include "fill_disk.h"
#include "store.h"

#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char dir[64];
static char err[256];

static void path_in(char *out, size_t len, const char *base, const char *name)
{
    snprintf(out, len, "%s/%s", base, name);
}

#define RUN_STEPS 15000 /* new_run's 60 s at 250 Hz */
#define LONG_RUN_STEPS 900000 /* new_run_s(3600) */

static int64_t new_run_s(store_t *st, const char *board, double duration_s)
{
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = board,
                                    .mode = "realtime", .rate_hz = 250,
                                    .duration_s = duration_s};
    int64_t id = -1;
    CHECK(store_experiment_create(st, &spec, &id, err, sizeof err) == 0, "create: %s", err);
    return id;
}

static int64_t new_run(store_t *st, const char *board)
{
    return new_run_s(st, board, 60);
}

static double progress_of(store_t *st, int64_t id)
{
    json_t *o = NULL;
    if (store_experiment_get(st, id, &o, err, sizeof err))
        return -1;
    double p = json_real_value(json_object_get(o, "progress"));
    json_decref(o);
    return p;
}

static void row(sample_t *s, int64_t i)
{
    double *v = (double *)s;
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        v[c] = (double)i + c * 1e-3;
    s->t_s = (double)i * 0.004;
}

static bool row_ok(const sample_t *s, int64_t i)
{
    sample_t want;
    row(&want, i);
    return memcmp(s, &want, sizeof want) == 0;
}

static int integrity(const char *path, char *out, size_t len)
{
    sqlite3 *db;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK)
        return -1;
    sqlite3_stmt *s;
    int rc = -1;
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, NULL) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW) {
        snprintf(out, len, "%s", (const char *)sqlite3_column_text(s, 0));
        rc = 0;
    }
    sqlite3_finalize(s);
    sqlite3_close(db);
    return rc;
}

/* Reads a run back: the rows must be 0..n-1 with their values; returns n. */
static int64_t verify_rows(store_t *st, int64_t id, int64_t *bad)
{
    store_cursor_t *c;
    *bad = 0;
    if (store_samples_open(st, id, &c, err, sizeof err))
        return -1;
    sample_t s;
    int64_t n = 0;
    while (store_samples_next(c, &s, err, sizeof err) == 1) {
        if (!row_ok(&s, n))
            (*bad)++;
        n++;
    }
    store_samples_close(c);
    return n;
}

static const char *status_of(store_t *st, int64_t id)
{
    store_status_t s;
    if (store_experiment_get_status(st, id, &s, err, sizeof err))
        return "?";
    return store_status_name(s);
}

/* ---- kill -9 ------------------------------------------------------------------ */

/* The child writes rows forever and reports its committed count through the pipe. */
static void child_writer(const char *path, int fd)
{
    store_t *st;
    if (store_open(&st, path, err, sizeof err))
        _exit(3);
    int64_t id = new_run_s(st, "none", 3600);
    store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err);
    store_writer_t *w;
    if (store_writer_start(st, id, 0, &w, err, sizeof err))
        _exit(4);
    if (write(fd, &id, sizeof id) != sizeof id)
        _exit(5);
    sample_t s;
    uint64_t reported = 0;
    for (int64_t i = 0;; i++) {
        row(&s, i);
        store_writer_push_wait(w, &s);
        /* as a run reports it: the steps pushed, ahead of the rows committed */
        store_writer_progress(w, (double)(i + 1) / LONG_RUN_STEPS);
        uint64_t c = store_writer_committed(w);
        if (c != reported) {
            reported = c;
            if (write(fd, &c, sizeof c) != sizeof c)
                _exit(6);
        }
    }
}

static void test_kill9(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "kill9.db");
    int fds[2];
    if (pipe(fds))
        return;
    pid_t pid = fork();
    if (pid == 0) {
        close(fds[0]);
        child_writer(path, fds[1]);
    }
    close(fds[1]);
    int64_t id = -1;
    uint64_t committed = 0, c;
    CHECK(read(fds[0], &id, sizeof id) == sizeof id, "child started");
    /* Let it commit a good number of batches, then kill it mid-stream. */
    for (int spins = 0; committed < 30000 && spins < 100000; spins++)
        if (read(fds[0], &c, sizeof c) == sizeof c)
            committed = c;
    kill(pid, SIGKILL);
    int status;
    waitpid(pid, &status, 0);
    while (read(fds[0], &c, sizeof c) == sizeof c)
        committed = c; /* reports sent just before the kill */
    close(fds[0]);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL, "child killed");
    CHECK(committed >= 30000, "child committed %llu rows before the kill",
          (unsigned long long)committed);

    char ic[64] = "";
    CHECK(integrity(path, ic, sizeof ic) == 0 && strcmp(ic, "ok") == 0,
          "integrity_check after kill -9: %s", ic);
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "reopen: %s", err);
    if (!st)
        return;
    CHECK(store_recovered_count(st) == 1, "one run marked at open (%d)",
          store_recovered_count(st));
    CHECK(strcmp(status_of(st, id), "interrupted") == 0, "status %s", status_of(st, id));
    int64_t bad;
    int64_t n = verify_rows(st, id, &bad);
    CHECK(n >= (int64_t)committed, "every committed row present: %lld >= %llu",
          (long long)n, (unsigned long long)committed);
    CHECK(bad == 0, "%lld damaged rows", (long long)bad);
    json_t *o = NULL;
    store_experiment_get(st, id, &o, err, sizeof err);
    CHECK(json_integer_value(json_object_get(o, "samples")) == n,
          "row count agrees with the rows (%lld)", (long long)n);
    CHECK(json_real_value(json_object_get(o, "progress")) == (double)n / LONG_RUN_STEPS,
          "progress is the rows kept of the steps planned: %.9g, want %.9g",
          json_real_value(json_object_get(o, "progress")), (double)n / LONG_RUN_STEPS);
    CHECK(strstr(json_string_value(json_object_get(o, "reason")), "gone") != NULL,
          "reason: %s", json_string_value(json_object_get(o, "reason")));
    json_decref(o);
    json_t *ev = NULL;
    store_experiment_events(st, id, &ev, err, sizeof err);
    const char *last = json_string_value(
        json_object_get(json_array_get(ev, json_array_size(ev) - 1), "message"));
    CHECK(last && strncmp(last, "interrupted", 11) == 0, "interrupted event: %s", last);
    json_decref(ev);
    /* Downsampling copes with the tail no summary block covers. */
    CHECK(store_samples_columns(st, id, "alt_m", 500, &o, err, sizeof err) == 0,
          "columns after kill: %s", err);
    json_t *alt = json_object_get(json_object_get(o, "columns"), "alt_m");
    double last_alt = json_real_value(json_array_get(alt, json_array_size(alt) - 1));
    CHECK(last_alt == (double)(n - 1) + 4 * 1e-3, "last row's value reached: %.17g", last_alt);
    json_decref(o);
    store_close(st);
    CHECK(store_open(&st, path, err, sizeof err) == 0 && store_recovered_count(st) == 0,
          "marked once only");
    store_close(st);
}

/* ---- a zombie owner -------------------------------------------------------------- */

/* An owner that died but is not yet reaped still answers kill(pid, 0); its runs must
 * be marked all the same (a daemon restarted right after a crash). */
static void test_zombie_owner(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "zombie.db");
    int ready[2];
    if (pipe(ready))
        return;
    pid_t pid = fork();
    if (pid == 0) {
        close(ready[0]);
        store_t *st;
        if (store_open(&st, path, err, sizeof err))
            _exit(3);
        int64_t id = new_run(st, "virtual");
        store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err);
        if (write(ready[1], &id, sizeof id) != sizeof id)
            _exit(4);
        _exit(0); /* dies with its run "running", as a crash would */
    }
    close(ready[1]);
    int64_t id = 0;
    CHECK(read(ready[0], &id, sizeof id) == sizeof id, "zombie child ready");
    close(ready[0]);
    /* Wait (bounded) until the child is a zombie: exited, not reaped. */
    bool zombie = false;
    for (int i = 0; i < 500 && !zombie; i++) {
        char statpath[64], buf[256] = "";
        snprintf(statpath, sizeof statpath, "/proc/%d/stat", (int)pid);
        FILE *f = fopen(statpath, "r");
        if (f) {
            size_t n = fread(buf, 1, sizeof buf - 1, f);
            buf[n] = '\0';
            fclose(f);
        }
        char *p = strrchr(buf, ')');
        zombie = p && p[1] == ' ' && p[2] == 'Z';
        if (!zombie)
            usleep(10000);
    }
    CHECK(zombie, "the child is a zombie");
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open beside a zombie owner: %s", err);
    if (st) {
        CHECK(store_recovered_count(st) == 1, "the zombie's run is marked (%d)",
              store_recovered_count(st));
        CHECK(strcmp(status_of(st, id), "interrupted") == 0, "status %s", status_of(st, id));
        store_close(st);
    }
    waitpid(pid, NULL, 0);
}

/* ---- a live owner --------------------------------------------------------------- */

static void test_live_owner(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "live.db");
    int ready[2], go[2];
    if (pipe(ready) || pipe(go))
        return;
    pid_t pid = fork();
    if (pid == 0) {
        close(ready[0]);
        close(go[1]);
        store_t *st;
        if (store_open(&st, path, err, sizeof err))
            _exit(3);
        int64_t ids[2] = {new_run(st, "virtual"), new_run(st, "virtual")};
        store_experiment_set_status(st, ids[0], STORE_RUNNING, NULL, err, sizeof err);
        if (write(ready[1], ids, sizeof ids) != sizeof ids)
            _exit(4);
        char b;
        if (read(go[0], &b, 1) < 0) /* hold the runs until the parent is done */
            _exit(5);
        _exit(0);
    }
    close(ready[1]);
    close(go[0]);
    int64_t ids[2] = {0, 0};
    CHECK(read(ready[0], ids, sizeof ids) == sizeof ids, "child ready");
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open beside a live owner: %s", err);
    CHECK(store_recovered_count(st) == 0, "nothing marked while the owner lives");
    CHECK(strcmp(status_of(st, ids[0]), "running") == 0, "live run stays running");
    CHECK(strcmp(status_of(st, ids[1]), "queued") == 0, "live queue stays queued");
    store_close(st);

    /* A run "owned" by this very pid but a different start time: a reused pid. */
    int64_t reused = 0;
    if (store_open(&st, path, err, sizeof err) == 0) {
        reused = new_run(st, "none");
        store_experiment_set_status(st, reused, STORE_RUNNING, NULL, err, sizeof err);
        store_close(st);
    }
    sqlite3 *db;
    sqlite3_open(path, &db);
    char sql[128];
    snprintf(sql, sizeof sql, "UPDATE experiments SET owner_start = owner_start - 1 WHERE id = %lld",
             (long long)reused);
    CHECK(sqlite3_exec(db, sql, NULL, NULL, NULL) == SQLITE_OK, "forge start time");
    sqlite3_close(db);
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open");
    CHECK(strcmp(status_of(st, reused), "interrupted") == 0, "reused pid is not the owner");
    CHECK(strcmp(status_of(st, ids[0]), "running") == 0, "the live child's run still running");
    store_close(st);

    close(go[1]); /* the child exits */
    waitpid(pid, NULL, 0);
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open after the owner exits");
    CHECK(store_recovered_count(st) == 2, "both of its runs marked (%d)",
          store_recovered_count(st));
    CHECK(strcmp(status_of(st, ids[0]), "interrupted") == 0, "running -> interrupted");
    CHECK(strcmp(status_of(st, ids[1]), "interrupted") == 0, "queued -> interrupted");
    store_close(st);
    close(ready[0]);
}

/* ---- a reader while writing ------------------------------------------------------ */

typedef struct {
    const char *path;
    int64_t id;
    atomic_bool done;
    int reads, errors, regressions, bad_rows;
} reader_t;

static void *reader_main(void *arg)
{
    reader_t *r = arg;
    store_t *st;
    char e[256];
    if (store_open(&st, r->path, e, sizeof e)) {
        r->errors++;
        return NULL;
    }
    int64_t last_rows = 0;
    while (!atomic_load(&r->done) || r->reads < 3) {
        json_t *o = NULL;
        if (store_samples_columns(st, r->id, "alt_m", 400, &o, e, sizeof e)) {
            r->errors++;
            printf("reader: %s\n", e);
            continue;
        }
        int64_t rows = json_integer_value(json_object_get(o, "rows"));
        if (rows < last_rows)
            r->regressions++;
        last_rows = rows;
        json_decref(o);
        store_cursor_t *c;
        if (store_samples_open(st, r->id, &c, e, sizeof e) == 0) {
            sample_t s;
            int64_t i = 0;
            while (store_samples_next(c, &s, e, sizeof e) == 1 && i < 20000) {
                if (!row_ok(&s, i))
                    r->bad_rows++;
                i++;
            }
            store_samples_close(c);
        } else {
            r->errors++;
        }
        r->reads++;
    }
    store_close(st);
    return NULL;
}

static void test_concurrent_reader(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "concurrent.db");
    store_t *st;
    if (store_open(&st, path, err, sizeof err))
        return;
    reader_t r = {.path = path, .id = new_run(st, "none")};
    store_writer_t *w;
    store_writer_start(st, r.id, 0, &w, err, sizeof err);
    pthread_t t;
    pthread_create(&t, NULL, reader_main, &r);
    sample_t s;
    const int64_t n = 60000;
    for (int64_t i = 0; i < n; i++) {
        row(&s, i);
        store_writer_push_wait(w, &s);
        if (i % 5000 == 0) { /* pace it, so reads interleave with many commits */
            struct timespec nap = {0, 20 * 1000000};
            nanosleep(&nap, NULL);
            store_experiment_set_progress(st, r.id, (double)i / n, err, sizeof err);
        }
    }
    CHECK(store_writer_finish(w, NULL, err, sizeof err) == 0, "finish: %s", err);
    atomic_store(&r.done, true);
    pthread_join(t, NULL);
    printf("concurrent reader: %d reads while writing\n", r.reads);
    CHECK(r.reads >= 3 && r.errors == 0, "reads %d errors %d", r.reads, r.errors);
    CHECK(r.regressions == 0, "row count never went back");
    CHECK(r.bad_rows == 0, "reader saw only whole, correct rows (%d bad)", r.bad_rows);
    int64_t bad;
    CHECK(verify_rows(st, r.id, &bad) == n && bad == 0, "all rows after");
    store_close(st);
}

/* ---- other writers beside a writer at full speed ---------------------------------- */

typedef struct {
    const char *path;
    atomic_bool writing;
    int done, failed;
    double worst_ms;
} bystander_t;

static double mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* Opens the store and starts and ends runs, as another process (or an API thread)
 * would while a fast run writes: each must get its turn at the write lock. */
static void *bystander_main(void *arg)
{
    bystander_t *b = arg;
    char e[256];
    while (!atomic_load(&b->writing))
        ;
    for (int k = 0; k < 10 && atomic_load(&b->writing); k++) {
        double t0 = mono_ms();
        store_t *st;
        if (store_open(&st, b->path, e, sizeof e)) {
            printf("bystander open: %s\n", e);
            b->failed++;
            continue;
        }
        store_experiment_spec_t spec = {.scenario = "hover", .board = "virtual",
                                        .mode = "lockstep"};
        int64_t id;
        if (store_experiment_create(st, &spec, &id, e, sizeof e) ||
            store_experiment_set_status(st, id, STORE_FAILED, "no heartbeat", e, sizeof e)) {
            printf("bystander write: %s\n", e);
            b->failed++;
        } else {
            b->done++;
        }
        store_close(st);
        double ms = mono_ms() - t0;
        if (ms > b->worst_ms)
            b->worst_ms = ms;
    }
    return NULL;
}

static void test_no_starvation(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "busy.db");
    store_t *st;
    if (store_open(&st, path, err, sizeof err))
        return;
    bystander_t b = {.path = path};
    int64_t id = new_run(st, "none");
    store_writer_t *w;
    store_writer_start(st, id, 4096, &w, err, sizeof err);
    pthread_t t;
    pthread_create(&t, NULL, bystander_main, &b);
    sample_t s;
    double t0 = mono_ms();
    atomic_store(&b.writing, true);
    /* Write flat out until the bystander is through (at most 20 s). */
    for (int64_t i = 0; b.done + b.failed < 10 && mono_ms() - t0 < 20000; i++) {
        row(&s, i);
        store_writer_push_wait(w, &s);
    }
    atomic_store(&b.writing, false);
    pthread_join(t, NULL);
    store_writer_stats_t stats;
    store_writer_finish(w, &stats, err, sizeof err);
    printf("beside a writer at full speed (%llu rows): 10 open+create+status, worst %.1f ms\n",
           (unsigned long long)stats.committed, b.worst_ms);
    CHECK(b.done == 10 && b.failed == 0, "other writers get the lock (%d ok, %d failed)",
          b.done, b.failed);
    CHECK(b.worst_ms < 2000, "within 2 s each (worst %.1f ms)", b.worst_ms);
    store_close(st);
}

/* ---- a full disk ---------------------------------------------------------------- */

/* try_mount: a real small filesystem if permitted; otherwise (and always once more)
 * the page-count cap, which gives SQLite the same SQLITE_FULL. */
/* After a fault: the store passes integrity_check, holds exactly the committed rows
 * of id, intact, and id is aborted. True with the reopened store in *st (to close). */
static bool reopen_kept_aborted(const char *path, int64_t id, uint64_t committed, store_t **st)
{
    char ic[64] = "";
    CHECK(integrity(path, ic, sizeof ic) == 0 && strcmp(ic, "ok") == 0, "integrity: %s", ic);
    CHECK(store_open(st, path, err, sizeof err) == 0, "reopen: %s", err);
    if (!*st)
        return false;
    int64_t bad;
    int64_t n = verify_rows(*st, id, &bad);
    CHECK(n == (int64_t)committed && bad == 0, "committed rows kept: %lld of %llu, %lld bad",
          (long long)n, (unsigned long long)committed, (long long)bad);
    CHECK(strcmp(status_of(*st, id), "aborted") == 0, "aborted: %s", status_of(*st, id));
    CHECK(progress_of(*st, id) == (double)committed / RUN_STEPS,
          "progress is the rows kept of the steps planned: %.9g, want %.9g",
          progress_of(*st, id), (double)committed / RUN_STEPS);
    return true;
}

/* Runs id and pushes rows 0.. until the writer refuses one or max_rows are in: the
 * last push's result; *w the writer (to finish), *n_out the rows tried. */
static int write_until_error(store_t *st, int64_t id, int64_t max_rows, store_writer_t **w,
                             int64_t *n_out)
{
    store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err);
    CHECK(store_writer_start(st, id, 0, w, err, sizeof err) == 0, "writer: %s", err);
    sample_t s;
    int rc = STORE_OK;
    int64_t i;
    for (i = 0; i < max_rows && (rc == STORE_OK || rc == STORE_QUEUE_FULL); i++) {
        row(&s, i);
        rc = store_writer_push_wait(*w, &s);
        store_writer_progress(*w, (double)(i + 1) / RUN_STEPS); /* ahead of the commits */
    }
    *n_out = i;
    return rc;
}

static void test_full_disk(bool try_mount)
{
    char mnt[128], path[160];
    path_in(mnt, sizeof mnt, dir, try_mount ? "small" : "capped");
    mkdir(mnt, 0755);
    bool mounted = try_mount && mount("tmpfs", mnt, "tmpfs", 0, "size=2m") == 0;
    if (mounted)
        printf("full disk: a 2 MiB tmpfs mounted at %s\n", mnt);
    else if (try_mount)
        printf("full disk: cannot mount a tmpfs (%s); the max_page_count run stands in\n",
               strerror(errno));
    else
        printf("full disk: PRAGMA max_page_count = 64 (1 MiB of 16 KiB pages)\n");
    if (try_mount && !mounted)
        return;
    path_in(path, sizeof path, mnt, "full.db");
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open on the small disk: %s", err);
    if (!st)
        goto out;
    if (!mounted)
        store_limit_pages(st, 64);
    int64_t id = new_run(st, "none");
    store_writer_t *w;
    int64_t i;
    int rc = write_until_error(st, id, 400000, &w, &i);
    char why[256] = "";
    CHECK(rc == STORE_DISK_FULL, "push reports the full disk (rc %d after %lld rows)", rc,
          (long long)i);
    CHECK(store_writer_status(w, why, sizeof why) == STORE_DISK_FULL, "status");
    store_writer_stats_t stats;
    rc = store_writer_finish(w, &stats, why, sizeof why);
    CHECK(rc == STORE_DISK_FULL && strstr(why, "disk full") != NULL, "finish: %s", why);
    char reserve[220];
    snprintf(reserve, sizeof reserve, "%s-reserve-%lld", path, (long long)id);
    CHECK(access(reserve, F_OK) == 0, "the run's own ballast is kept for its end");
    CHECK(stats.committed > 0 && stats.committed < (uint64_t)i, "committed %llu of %lld",
          (unsigned long long)stats.committed, (long long)i);
    rc = store_experiment_set_status(st, id, STORE_ABORTED, "disk full", err, sizeof err);
    CHECK(rc == 0, "run ends aborted even on the full disk: %s", err);
    CHECK(access(reserve, F_OK) != 0, "the run's ballast is gone with its end");
    store_close(st);
    if (reopen_kept_aborted(path, id, stats.committed, &st)) {
        json_t *o;
        store_experiment_get(st, id, &o, err, sizeof err);
        const char *reason = json_string_value(json_object_get(o, "reason"));
        CHECK(reason && strcmp(reason, "disk full") == 0, "reason %s", reason);
        json_decref(o);
        store_close(st);
    }
out:
    if (mounted && umount2(mnt, MNT_DETACH) != 0)
        printf("umount %s: %s\n", mnt, strerror(errno));
}


/* A disk that fills up and stays full, on a real small filesystem (root only): the
 * end of a run still gets stored (the store releases its ballast and tries again), a
 * new run is refused before it has a row (no ballast to end it with), and the store
 * still opens to read. */
static void test_still_full_disk(void)
{
    char mnt[128], path[160], filler[160], reserve[200];
    path_in(mnt, sizeof mnt, dir, "stays-full");
    mkdir(mnt, 0755);
    if (mount("tmpfs", mnt, "tmpfs", 0, "size=2m") != 0) {
        printf("still-full disk: cannot mount a tmpfs (%s): not tested\n", strerror(errno));
        return;
    }
    path_in(path, sizeof path, mnt, "full.db");
    path_in(filler, sizeof filler, mnt, "filler");
    snprintf(reserve, sizeof reserve, "%s-reserve", path);
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open: %s", err);
    if (!st)
        goto out;
    int64_t id = new_run(st, "none");
    store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err);
    /* A reader's snapshot keeps the WAL from starting over: the next write needs new
     * room on the disk, and there is none. */
    sqlite3 *reader;
    sqlite3_open_v2(path, &reader, SQLITE_OPEN_READONLY, NULL);
    sqlite3_exec(reader, "BEGIN; SELECT count(*) FROM experiments", NULL, NULL, NULL);
    fill_disk(filler);
    CHECK(access(reserve, F_OK) == 0, "the ballast is there before the end");
    int rc = store_experiment_set_status(st, id, STORE_ABORTED, "disk full", err, sizeof err);
    CHECK(rc == 0, "the run's end is stored on the full disk: %s", err);
    CHECK(strcmp(status_of(st, id), "aborted") == 0, "aborted: %s", status_of(st, id));
    CHECK(access(reserve, F_OK) != 0, "the ballast was released for it");
    sqlite3_exec(reader, "COMMIT", NULL, NULL, NULL);
    sqlite3_close(reader);
    fill_disk(filler); /* what the ballast gave back is taken too */
    int64_t id2 = -1;
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "lockstep", .rate_hz = 250, .duration_s = 60};
    rc = store_experiment_create(st, &spec, &id2, err, sizeof err);
    CHECK(rc == STORE_DISK_FULL && strstr(err, "disk full"), "a new run is refused: %d %s",
          rc, err);
    json_t *list = NULL;
    store_list_query_t all;
    store_list_query_init(&all);
    int64_t total = -1;
    CHECK(store_experiment_list(st, &all, &list, &total, err, sizeof err) == 0 && total == 1,
          "and has no row (%lld rows)", (long long)total);
    json_decref(list);
    store_close(st);
    CHECK(store_open_flags(&st, path, STORE_OPEN_NOCREATE, err, sizeof err) == 0,
          "the full store opens to read: %s", err);
    if (st) {
        CHECK(strcmp(status_of(st, id), "aborted") == 0, "reads back aborted");
        store_close(st);
    }
out:
    if (umount2(mnt, MNT_DETACH) != 0)
        printf("umount %s: %s\n", mnt, strerror(errno));
}

/* ---- an I/O error ---------------------------------------------------------------- */

/* Last of all: the fault VFS, once installed, stays the process's default (it fails one
 * write only, then passes everything through). */
static void test_io_error(void)
{
    char path[160];
    path_in(path, sizeof path, dir, "ioerr.db");
    setenv("HILBENCH_STORE_IOERR_AFTER", "2000000", 1);
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open: %s", err);
    if (!st)
        return;
    int64_t id = new_run(st, "none");
    store_writer_t *w;
    int64_t i;
    int rc = write_until_error(st, id, 100000, &w, &i);
    char why[256] = "";
    CHECK(rc == STORE_IO_ERROR, "push reports the I/O error (rc %d after %lld rows)", rc,
          (long long)i);
    store_writer_stats_t stats;
    rc = store_writer_finish(w, &stats, why, sizeof why);
    CHECK(rc == STORE_IO_ERROR && strstr(why, "I/O error") != NULL, "finish: %s", why);
    CHECK(stats.committed > 0 && stats.committed < (uint64_t)i, "committed %llu of %lld",
          (unsigned long long)stats.committed, (long long)i);
    rc = store_experiment_set_status(st, id, STORE_ABORTED, why, err, sizeof err);
    CHECK(rc == 0, "run ends aborted after the I/O error: %s", err);
    store_close(st);
    if (reopen_kept_aborted(path, id, stats.committed, &st)) {
        store_close(st);
    }
}

/* ---- not a hilbench store --------------------------------------------------------- */

static void check_refused(const char *path, const char *what, const char *expect)
{
    char *before = NULL, *after = NULL;
    size_t nb = 0, na = 0;
    FILE *f = fopen(path, "rb");
    if (f) {
        FILE *m = open_memstream(&before, &nb);
        int ch;
        while ((ch = fgetc(f)) != EOF)
            fputc(ch, m);
        fclose(m);
        fclose(f);
    }
    store_t *st = NULL;
    int rc = store_open(&st, path, err, sizeof err);
    CHECK(rc < 0 && st == NULL, "%s refused", what);
    CHECK(strstr(err, expect) != NULL && strchr(err, '\n') == NULL, "%s: one clear line: %s",
          what, err);
    f = fopen(path, "rb");
    if (f) {
        FILE *m = open_memstream(&after, &na);
        int ch;
        while ((ch = fgetc(f)) != EOF)
            fputc(ch, m);
        fclose(m);
        fclose(f);
    }
    CHECK(before && after && nb == na && memcmp(before, after, nb) == 0, "%s untouched", what);
    free(before);
    free(after);
}

static void test_not_a_store(void)
{
    char path[128];
    path_in(path, sizeof path, dir, "notes.txt");
    FILE *f = fopen(path, "w");
    fputs("t_s,alt_m\n0,1\nthis is not a database, it is a CSV someone named .db\n", f);
    fclose(f);
    check_refused(path, "a text file", "not a database");

    path_in(path, sizeof path, dir, "zeros.db");
    f = fopen(path, "w");
    for (int i = 0; i < 8192; i++)
        fputc(i % 251, f);
    fclose(f);
    check_refused(path, "a binary file", "not a database");

    path_in(path, sizeof path, dir, "other.db");
    sqlite3 *db;
    sqlite3_open(path, &db);
    sqlite3_exec(db, "CREATE TABLE recipes (name TEXT); INSERT INTO recipes VALUES ('soup')",
                 NULL, NULL, NULL);
    sqlite3_close(db);
    check_refused(path, "another program's database", "another program");

    path_in(path, sizeof path, dir, "newer.db");
    store_t *st;
    if (store_open(&st, path, err, sizeof err) == 0)
        store_close(st);
    sqlite3_open(path, &db);
    sqlite3_exec(db, "PRAGMA user_version = 99", NULL, NULL, NULL);
    sqlite3_close(db);
    check_refused(path, "a newer schema", "newer");

    CHECK(store_open(&st, dir, err, sizeof err) == STORE_BAD_INPUT, "a directory refused: %s",
          err);
    path_in(path, sizeof path, dir, "missing.db");
    CHECK(store_open_flags(&st, path, STORE_OPEN_NOCREATE, err, sizeof err) == STORE_NOT_FOUND,
          "NOCREATE on a missing file");
    CHECK(access(path, F_OK) != 0, "and nothing created");
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-faults-XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    setvbuf(stdout, NULL, _IOLBF, 0);
    test_not_a_store();
    test_live_owner();
    test_zombie_owner();
    test_kill9();
    test_concurrent_reader();
    test_no_starvation();
    test_full_disk(true);
    test_full_disk(false);
    test_still_full_disk();
    test_io_error();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
