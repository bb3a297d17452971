/* test_store_reserve.c — two runs in two processes end on one full disk, and both ends
 * are stored: the first run's end spends what room there is (the store's ballast, or
 * its own), something takes whatever that gave back (as the other run's rows would),
 * and the second run's end still finds room, in its own ballast (FILE-reserve-ID).
 * With one ballast for the store the second end had nothing left and its run stayed
 * `running` (later `interrupted`, its reason lost).
 *
 * On a real small disk (a 2 MiB tmpfs, root only; otherwise not tested, said so). A
 * reader's snapshot keeps the WAL from starting over, so each end needs new room on
 * the disk, as on a disk the runs' rows filled. */
#include "check.h"
#include "fill_disk.h"
#include "store.h"

#include <errno.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char err[256];


static bool exists(const char *path)
{
    return access(path, F_OK) == 0;
}

/* A run with some rows, its writer done, and a note after them (a WAL frame the
 * reader's snapshot will hold on to): the run's id, or -1. */
static int64_t run_with_rows(store_t *st)
{
    store_experiment_spec_t spec = {.scenario = "hover", .airframe = "x525", .board = "none",
                                    .mode = "realtime", .rate_hz = 250, .duration_s = 60};
    int64_t id = -1;
    if (store_experiment_create(st, &spec, &id, err, sizeof err) ||
        store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err))
        return -1;
    store_writer_t *w;
    if (store_writer_start(st, id, 0, &w, err, sizeof err))
        return -1;
    sample_t s;
    memset(&s, 0, sizeof s);
    for (int i = 0; i < 500; i++) {
        s.t_s = i * 0.004;
        store_writer_push_wait(w, &s);
    }
    if (store_writer_finish(w, NULL, err, sizeof err))
        return -1;
    if (store_event_add(st, id, 2.0, "note", "rows written", err, sizeof err))
        return -1;
    return id;
}

static const char *status_of(store_t *st, int64_t id, char *reason, size_t len)
{
    static char status[32];
    json_t *o = NULL;
    snprintf(status, sizeof status, "?");
    snprintf(reason, len, "?");
    if (store_experiment_get(st, id, &o, err, sizeof err) == 0) {
        const char *s = json_string_value(json_object_get(o, "status"));
        const char *r = json_string_value(json_object_get(o, "reason"));
        snprintf(status, sizeof status, "%s", s ? s : "?");
        snprintf(reason, len, "%s", r ? r : "(none)");
        json_decref(o);
    }
    return status;
}

/* The second process: run B, told when to end. Exit 0 when its end was stored. */
static int run_b(const char *path, int to_parent, int from_parent)
{
    store_t *st;
    if (store_open(&st, path, err, sizeof err)) {
        fprintf(stderr, "B: open: %s\n", err);
        return 2;
    }
    int64_t id = run_with_rows(st);
    if (write(to_parent, &id, sizeof id) != sizeof id || id < 0)
        return 2;
    char go;
    if (read(from_parent, &go, 1) != 1)
        return 2;
    int rc = store_experiment_set_status(st, id, STORE_ABORTED, "disk full", err, sizeof err);
    if (rc)
        fprintf(stderr, "B: its end was not stored: %s\n", err);
    store_close(st);
    return rc ? 1 : 0;
}

static void test_two_ends(const char *mnt)
{
    char path[256], filler[256], own_a[340], own_b[340], shared[280];
    snprintf(path, sizeof path, "%s/two.db", mnt);
    snprintf(filler, sizeof filler, "%s/filler", mnt);
    snprintf(shared, sizeof shared, "%s-reserve", path);
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "A: open: %s", err);
    if (!st)
        return;
    int up[2], down[2];
    if (pipe(up) || pipe(down))
        return;
    pid_t child = fork();
    if (child == 0) {
        close(up[0]);
        close(down[1]);
        _exit(run_b(path, up[1], down[0]));
    }
    close(up[1]);
    close(down[0]);
    int64_t id_a = run_with_rows(st), id_b = -1;
    CHECK(id_a > 0, "A: a run with rows: %s", err);
    CHECK(read(up[0], &id_b, sizeof id_b) == sizeof id_b && id_b > 0, "B: a run with rows");
    snprintf(own_a, sizeof own_a, "%s-%lld", shared, (long long)id_a);
    snprintf(own_b, sizeof own_b, "%s-%lld", shared, (long long)id_b);
    CHECK(exists(own_a) && exists(own_b), "each run keeps a ballast of its own (%s: %d, %s: %d)",
          own_a, exists(own_a), own_b, exists(own_b));

    /* The WAL cut to nothing, one more frame, and a snapshot on it: every write from
     * here appends to the log's end, which needs new room on the disk (a WAL that
     * once was longer would have room in it). */
    sqlite3 *reader = NULL;
    sqlite3_open_v2(path, &reader, SQLITE_OPEN_READWRITE, NULL);
    CHECK(sqlite3_exec(reader, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL) == SQLITE_OK,
          "the WAL checkpointed and cut: %s", sqlite3_errmsg(reader));
    store_event_add(st, id_a, 2.5, "note", "one more frame", err, sizeof err);
    sqlite3_exec(reader, "BEGIN; SELECT count(*) FROM events", NULL, NULL, NULL);
    fill_disk(filler);
    int rc = store_experiment_set_status(st, id_a, STORE_ABORTED, "disk full", err, sizeof err);
    CHECK(rc == 0, "A: its end is stored on the full disk: %s", rc ? err : "");
    CHECK(!exists(own_a), "A: its own ballast is gone with its end");
    /* The store's ballast spent as well (by a third run's end, or by A's where its
     * own did not do), and what A's end gave back taken, as B's rows would take it:
     * B has its own ballast left, and nothing else. */
    unlink(shared);
    fill_disk(filler);
    char go = 1;
    CHECK(write(down[1], &go, 1) == 1, "B told to end");
    int ws = 0;
    waitpid(child, &ws, 0);
    CHECK(WIFEXITED(ws) && WEXITSTATUS(ws) == 0,
          "B: its end is stored too, in another process, on the disk A's end left full "
          "(exit %d)", WIFEXITED(ws) ? WEXITSTATUS(ws) : -1);
    CHECK(!exists(own_b), "B: its own ballast is gone with its end");
    sqlite3_exec(reader, "COMMIT", NULL, NULL, NULL);
    sqlite3_close(reader);
    close(up[0]);
    close(down[1]);
    store_close(st);

    unlink(filler);
    CHECK(store_open_flags(&st, path, STORE_OPEN_NOCREATE, err, sizeof err) == 0,
          "reopened: %s", err);
    if (st) {
        char reason[128];
        const char *s = status_of(st, id_a, reason, sizeof reason);
        CHECK(!strcmp(s, "aborted") && !strcmp(reason, "disk full"), "A: %s (%s)", s, reason);
        s = status_of(st, id_b, reason, sizeof reason);
        CHECK(!strcmp(s, "aborted") && !strcmp(reason, "disk full"), "B: %s (%s)", s, reason);
        store_close(st);
    }
}

/* A run killed before its end leaves its ballast; the open that marks it
 * `interrupted` takes the ballast away too. */
static void test_dead_run_ballast(const char *mnt)
{
    char path[256], own[300];
    snprintf(path, sizeof path, "%s/dead.db", mnt);
    pid_t child = fork();
    if (child == 0) {
        store_t *st;
        if (store_open(&st, path, err, sizeof err))
            _exit(2);
        _exit(run_with_rows(st) > 0 ? 0 : 1); /* no end: as if killed */
    }
    int ws = 0;
    waitpid(child, &ws, 0);
    CHECK(WIFEXITED(ws) && WEXITSTATUS(ws) == 0, "a run left running by a process now gone");
    snprintf(own, sizeof own, "%s-reserve-1", path);
    CHECK(exists(own), "its ballast is left behind");
    store_t *st;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open: %s", err);
    if (st) {
        char reason[128];
        const char *s = status_of(st, 1, reason, sizeof reason);
        CHECK(!strcmp(s, "interrupted"), "marked interrupted: %s", s);
        CHECK(!exists(own), "and its ballast is gone");
        store_close(st);
    }
}

int main(void)
{
    char dir[] = "/tmp/hilbench-reserve.XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    char mnt[64];
    snprintf(mnt, sizeof mnt, "%s/small", dir);
    mkdir(mnt, 0755);
    if (mount("tmpfs", mnt, "tmpfs", 0, "size=2m") != 0) {
        printf("cannot mount a 2 MiB tmpfs (%s): two ends on one full disk are not tested\n",
               strerror(errno));
        test_dead_run_ballast(dir);
    } else {
        test_two_ends(mnt);
        test_dead_run_ballast(mnt);
        if (umount2(mnt, MNT_DETACH) != 0)
            printf("umount %s: %s\n", mnt, strerror(errno));
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        printf("could not remove %s\n", dir);
    return check_summary();
}
