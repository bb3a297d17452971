/* store.c — opening and closing the store: the file check, the embedded schema and
 * migrations, connection settings, and the helpers the other store files share.
 *
 * Opening reads before it writes: a file that is not a SQLite database, a SQLite
 * database of some other program, or a hilbench database with a newer schema is
 * refused with one line and not modified. Only then is WAL set and the schema applied.
 * The samples table is checked against sample.h's column list on every open, so a
 * changed vocabulary without a migration is a clear error, not a crash later. */
#include "store_internal.h"
#include "store_vfs.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdatomic.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>


int store_fail(char *err, size_t errlen, int code, const char *fmt, ...)
{
    if (err && errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

int store_sqlite_fail(sqlite3 *db, int rc, const char *what, char *err, size_t errlen)
{
    int base = rc & 0xff;
    const char *msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    int e = db ? sqlite3_system_errno(db) : 0;
    /* A sync or a write that found no room can come back as an I/O error. */
    if (base == SQLITE_FULL || (base == SQLITE_IOERR && (e == ENOSPC || e == EDQUOT)))
        return store_fail(err, errlen, STORE_DISK_FULL, "disk full (%s)", what);
    if (base == SQLITE_IOERR)
        return store_fail(err, errlen, STORE_IO_ERROR, "I/O error (%s: %s)", what, msg);
    return store_fail(err, errlen, STORE_ERR, "%s: %s", what, msg);
}

double store_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

json_t *store_time_json(double unix_s)
{
    if (isnan(unix_s))
        return json_null();
    time_t secs = (time_t)floor(unix_s);
    int ms = (int)((unix_s - (double)secs) * 1000.0);
    if (ms > 999)
        ms = 999;
    struct tm tm;
    gmtime_r(&secs, &tm);
    char buf[80];
    snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
             tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
    return json_string(buf);
}

int store_exec(sqlite3 *db, const char *sql, char *err, size_t errlen)
{
    int rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
    return rc == SQLITE_OK ? STORE_OK : store_sqlite_fail(db, rc, sql, err, errlen);
}

sqlite3_stmt *store_stmt(store_t *st, const char *sql, char *err, size_t errlen)
{
    int free_slot = -1;
    for (int i = 0; i < STORE_STMT_CACHE; i++) {
        if (st->cache[i].sql == sql) {
            sqlite3_reset(st->cache[i].stmt);
            sqlite3_clear_bindings(st->cache[i].stmt);
            return st->cache[i].stmt;
        }
        if (!st->cache[i].sql && free_slot < 0)
            free_slot = i;
    }
    sqlite3_stmt *stmt = NULL;
    int rc = sqlite3_prepare_v2(st->db, sql, -1, &stmt, NULL);
    if (rc != SQLITE_OK) {
        store_sqlite_fail(st->db, rc, "prepare", err, errlen);
        return NULL;
    }
    if (free_slot >= 0) {
        st->cache[free_slot].sql = sql;
        st->cache[free_slot].stmt = stmt;
    } else {
        /* Cache full: a programming error (more distinct statements than slots). */
        sqlite3_finalize(stmt);
        store_fail(err, errlen, STORE_ERR, "statement cache full");
        return NULL;
    }
    return stmt;
}

/* An errno that is the machine's trouble (a full or failing disk, no memory), not the
 * path's: the caller reports the first as a failure, the rest as bad input. */
static bool system_trouble(int e)
{
    return e == ENOSPC || e == EDQUOT || e == EIO || e == ENOMEM;
}

static int dir_fail(const char *dir, char *err, size_t errlen)
{
    int e = errno;
    return store_fail(err, errlen, system_trouble(e) ? STORE_ERR : STORE_BAD_INPUT,
                      "cannot create the directory %s for the store: %s", dir, strerror(e));
}

/* mkdir -p of the directory part of path. */
static int make_parent_dirs(const char *path, char *err, size_t errlen)
{
    char *dir = strdup(path);
    if (!dir)
        return store_fail(err, errlen, STORE_ERR, "out of memory");
    char *slash = strrchr(dir, '/');
    int rc = STORE_OK;
    if (slash && slash != dir) {
        *slash = '\0';
        for (char *p = dir + 1; *p; p++) {
            if (*p != '/')
                continue;
            *p = '\0';
            if (mkdir(dir, 0777) != 0 && errno != EEXIST)
                rc = dir_fail(dir, err, errlen);
            *p = '/';
            if (rc)
                break;
        }
        if (!rc && mkdir(dir, 0777) != 0 && errno != EEXIST)
            rc = dir_fail(dir, err, errlen);
    }
    free(dir);
    return rc;
}

/* SQLite's own busy handler backs off to sleeps of tens of milliseconds, and a writer
 * that commits batch after batch leaves the lock free only for short gaps (see
 * store_writer.c): a waiter polling that slowly would starve. Polling every 250 us
 * catches a gap; the total wait stays the connection's budget (store_wait_t). */
static const store_wait_t default_wait = {STORE_BUSY_TIMEOUT_MS, NULL};

/* Whether a wait that began waited_ms ago may go on: within the budget; once the stop
 * flag is set, not at all if it was set during this wait (a run's start is given up
 * at once), and up to 5 s if it was set before (the end of a stopped run still waits
 * as long as any other write). */
static bool may_wait_on(const store_wait_t *w, long waited_ms, bool stopped_at_start)
{
    bool stopping = w->stop && atomic_load(w->stop);
    if (stopping && !stopped_at_start)
        return false;
    long budget = w->budget_ms;
    if (stopping && budget > STORE_BUSY_TIMEOUT_MS)
        budget = STORE_BUSY_TIMEOUT_MS;
    return waited_ms < budget;
}

static bool stop_set(const store_wait_t *w)
{
    return w->stop && atomic_load(w->stop);
}

static int busy_poll(void *ctx, int count)
{
    const store_wait_t *w = ctx ? ctx : &default_wait;
    /* Timed by the clock, not by the count: each nap oversleeps (timer slack), and
     * 20000 naps of 250 us took 7 s. One connection is used by one thread at a time,
     * so the start of its wait can live in the thread. */
    static _Thread_local struct timespec started;
    static _Thread_local bool stopped_at_start;
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (count == 0) {
        started = now;
        stopped_at_start = stop_set(w);
    }
    long waited_ms = (now.tv_sec - started.tv_sec) * 1000L +
                     (now.tv_nsec - started.tv_nsec) / 1000000L;
    if (!may_wait_on(w, waited_ms, stopped_at_start))
        return 0;
    struct timespec nap = {0, 250 * 1000};
    nanosleep(&nap, NULL);
    return 1;
}

void store_set_busy(sqlite3 *db, store_wait_t *wait)
{
    sqlite3_busy_handler(db, busy_poll, wait);
}

static long mono_ms_since(const struct timespec *t0)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (now.tv_sec - t0->tv_sec) * 1000L + (now.tv_nsec - t0->tv_nsec) / 1000000L;
}

int store_exec_retrying(sqlite3 *db, const char *sql, const store_wait_t *wait)
{
    const store_wait_t *w = wait ? wait : &default_wait;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    bool stopped_at_start = stop_set(w);
    for (;;) {
        int rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
        int base = rc & 0xff;
        if ((base != SQLITE_BUSY && base != SQLITE_LOCKED) ||
            !may_wait_on(w, mono_ms_since(&t0), stopped_at_start))
            return rc;
        if (!sqlite3_get_autocommit(db))
            sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
        struct timespec nap = {0, 2 * 1000 * 1000};
        nanosleep(&nap, NULL);
    }
}

/* Closing the last connection would checkpoint the whole WAL into the database and
 * delete it (two fsyncs and an unlink of a file the size of the run: 15-30 ms at the
 * end of every `hilbench sim`), and the next process would create the WAL again (two
 * more fsyncs). Instead the WAL stays: the writer's checkpointer thread has copied a
 * run into the database by the time the run ends (store_writer.c), so the next write
 * starts the WAL over and what stays is short. A WAL left behind, by a close or by
 * kill -9, is what SQLite reads at every open anyway. */
static void keep_wal_on_close(sqlite3 *db)
{
    sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, NULL);
}

static int apply_settings(sqlite3 *db, int64_t max_pages, store_wait_t *wait, char *err,
                          size_t errlen)
{
    store_set_busy(db, wait);
    keep_wal_on_close(db);
    /* journal_size_limit: a WAL that grew during a fast run is cut back to 64 MiB. */
    int rc = store_exec(db, "PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = OFF; "
                            "PRAGMA journal_size_limit = 67108864;", err, errlen);
    if (rc == STORE_OK && max_pages > 0) {
        char sql[64];
        snprintf(sql, sizeof sql, "PRAGMA max_page_count = %lld", (long long)max_pages);
        sqlite3_stmt *s = NULL;
        if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK)
            sqlite3_step(s);
        sqlite3_finalize(s);
    }
    return rc;
}

int store_connect(const char *path, int64_t max_pages, sqlite3 **out, char *err,
                  size_t errlen)
{
    sqlite3 *db = NULL;
    /* NOMUTEX: each of these connections is used by one thread only, and SQLite's
     * per-call mutex is a measurable share of a 46-value insert. */
    int rc = sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        rc = store_sqlite_fail(db, rc, path, err, errlen);
        sqlite3_close(db);
        return rc;
    }
    rc = apply_settings(db, max_pages, NULL, err, errlen);
    if (rc) {
        sqlite3_close(db);
        return rc;
    }
    *out = db;
    return STORE_OK;
}

int store_reader_get(store_t *st, sqlite3 **out, char *err, size_t errlen)
{
    pthread_mutex_lock(&st->pool_lock);
    sqlite3 *db = st->n_idle ? st->idle[--st->n_idle] : NULL;
    pthread_mutex_unlock(&st->pool_lock);
    if (db) {
        *out = db;
        return STORE_OK;
    }
    if (st->read_only)
        return store_connect_read_only(st, out, err, errlen);
    return store_connect(st->path, 0, out, err, errlen);
}

void store_reader_put(store_t *st, sqlite3 *db)
{
    if (!db)
        return;
    if (!sqlite3_get_autocommit(db))
        sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
    pthread_mutex_lock(&st->pool_lock);
    if (st->n_idle < STORE_POOL) {
        st->idle[st->n_idle++] = db;
        db = NULL;
    }
    pthread_mutex_unlock(&st->pool_lock);
    sqlite3_close(db);
}

static int read_int(sqlite3 *db, const char *sql, int64_t *out, char *err, size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = sqlite3_prepare_v2(db, sql, -1, &s, NULL);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            *out = sqlite3_column_int64(s, 0);
            rc = SQLITE_OK;
        }
    }
    if (rc != SQLITE_OK)
        rc = store_sqlite_fail(db, rc, "read", err, errlen);
    sqlite3_finalize(s);
    return rc;
}

/* What is in the file before anything is written: new (empty), ours (version), or
 * something else (refused). */
static int classify(sqlite3 *db, const char *path, int64_t *version_out, char *err,
                    size_t errlen)
{
    int64_t app_id = 0, version = 0, n_objects = 0;
    char why[256];
    int rc = read_int(db, "SELECT count(*) FROM sqlite_schema", &n_objects, why, sizeof why);
    if (!rc)
        rc = read_int(db, "PRAGMA application_id", &app_id, why, sizeof why);
    if (!rc)
        rc = read_int(db, "PRAGMA user_version", &version, why, sizeof why);
    if (rc) {
        if (sqlite3_errcode(db) == SQLITE_NOTADB)
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "%s is not a database (not an SQLite file)", path);
        /* (a first read makes the wal-index, FILE-shm: on a full disk it finds no room) */
        return store_fail(err, errlen, rc == STORE_DISK_FULL ? STORE_DISK_FULL : STORE_ERR,
                          "cannot read %s: %s", path, why);
    }
    if (app_id == 0 && n_objects == 0) {
        *version_out = 0;
        return STORE_OK;
    }
    if (app_id != STORE_APPLICATION_ID)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s is an SQLite database of another program, not a hilbench "
                          "store", path);
    if (version > STORE_SCHEMA_VERSION)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s has schema version %lld, newer than this hilbench's %d: "
                          "use a newer hilbench", path, (long long)version,
                          STORE_SCHEMA_VERSION);
    if (version < 1)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s is a damaged hilbench store (schema version %lld)", path,
                          (long long)version);
    *version_out = version;
    return STORE_OK;
}

/* Creates or migrates inside one write transaction, re-reading the version there so
 * two processes opening a new file at once do not both apply the schema. A store that
 * is up to date is not written at all: opening (list, show) beside a run that is
 * writing must not wait for the write lock. */
static int bring_schema_up_to_date(sqlite3 *db, int64_t seen_version,
                                   const store_wait_t *wait, char *err, size_t errlen)
{
    if (seen_version == STORE_SCHEMA_VERSION)
        return STORE_OK;
    int rc = store_exec_retrying(db, "BEGIN IMMEDIATE", wait);
    if (rc != SQLITE_OK)
        return store_sqlite_fail(db, rc, "BEGIN IMMEDIATE", err, errlen);
    int64_t version = 0;
    rc = read_int(db, "PRAGMA user_version", &version, err, errlen);
    if (!rc && version == 0)
        rc = store_exec(db, store_schema_sql, err, errlen);
    for (int64_t v = version ? version : STORE_SCHEMA_VERSION;
         !rc && v < STORE_SCHEMA_VERSION; v++) {
        rc = store_exec(db, store_migrations[v], err, errlen);
        if (!rc) {
            char sql[48];
            snprintf(sql, sizeof sql, "PRAGMA user_version = %lld", (long long)(v + 1));
            rc = store_exec(db, sql, err, errlen);
        }
    }
    if (rc) {
        sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
        return rc;
    }
    return store_exec(db, "COMMIT", err, errlen);
}

/* The samples table must list sample_key, experiment_id, then sample.h's columns in
 * order. */
static int check_samples_columns(sqlite3 *db, char *err, size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = sqlite3_prepare_v2(db, "SELECT name FROM pragma_table_info('samples') "
                                    "ORDER BY cid", -1, &s, NULL);
    if (rc != SQLITE_OK)
        return store_sqlite_fail(db, rc, "samples columns", err, errlen);
    int i = -2;
    rc = STORE_OK;
    while (sqlite3_step(s) == SQLITE_ROW) {
        const char *name = (const char *)sqlite3_column_text(s, 0);
        const char *want = i == -2 ? "sample_key"
                           : i == -1 ? "experiment_id"
                           : i < SAMPLE_NCOLS ? sample_column_names[i] : "(none)";
        if (strcmp(name, want) != 0) {
            rc = store_fail(err, errlen, STORE_ERR,
                            "samples column %d is %s, sample.h says %s: the schema needs "
                            "a migration", i + 3, name, want);
            break;
        }
        i++;
    }
    sqlite3_finalize(s);
    if (rc == STORE_OK && i != SAMPLE_NCOLS)
        rc = store_fail(err, errlen, STORE_ERR,
                        "samples has %d sample columns, sample.h has %d: the schema "
                        "needs a migration", i, SAMPLE_NCOLS);
    return rc;
}

/* A 0-byte file is an empty database to SQLite, which would write a schema into it;
 * but with no write-ahead log beside it (where a new store's first pages could be) it
 * holds no store, and a query must not make one there. */
static bool holds_no_store(const char *path, const struct stat *sb)
{
    if (sb->st_size != 0)
        return false;
    char wal[4096];
    struct stat wb;
    snprintf(wal, sizeof wal, "%s-wal", path);
    return stat(wal, &wb) != 0 || wb.st_size == 0;
}

/* Opening the file, or making the write-ahead log (side "-wal") beside it, failed.
 * A full or failing disk is a failure (store_sqlite_fail's codes); anything else is
 * the path's (it is read-only, or a place such as /proc where no file can be made),
 * said in those words, as bad input. */
static int path_fail(store_t *st, int rc, const char *side, char *err, size_t errlen)
{
    int base = rc & 0xff, e = st->db ? sqlite3_system_errno(st->db) : 0;
    if (base == SQLITE_FULL || base == SQLITE_NOMEM || (base == SQLITE_IOERR && system_trouble(e)))
        return store_sqlite_fail(st->db, rc, st->path, err, errlen);
    /* ENOENT with the directory there: a file system (/proc, /sys) that makes no
     * files on request. */
    const char *why = e == ENOENT ? "no new file can be made in that directory"
                      : e         ? strerror(e)
                                  : sqlite3_errstr(rc);
    if (base == SQLITE_READONLY)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "cannot use %s as a store: it is read-only (a store is written "
                          "to, even to be read)", st->path);
    if (side)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "cannot use %s as a store: its write-ahead log %s%s cannot be "
                          "made beside it (%s)", st->path, st->path, side, why);
    return store_fail(err, errlen, STORE_BAD_INPUT, "cannot open %s as a store: %s",
                      st->path, why);
}

/* The schema and WAL mode written into a connection to an empty file, then
 * checkpointed into the file itself: the file is a whole store on its own. */
static int write_new_store(store_t *st, sqlite3 *db, char *err, size_t errlen)
{
    char sql[48];
    snprintf(sql, sizeof sql, "PRAGMA page_size = %d", STORE_PAGE_SIZE);
    int rc = store_exec(db, sql, err, errlen);
    if (rc)
        return rc;
    int wal = store_exec_retrying(db, "PRAGMA journal_mode = WAL", &st->wait);
    if (wal != SQLITE_OK)
        return path_fail(st, wal, "-wal", err, errlen);
    if ((rc = bring_schema_up_to_date(db, 0, &st->wait, err, errlen)))
        return rc;
    int log = -1, done = -1;
    int ck = sqlite3_wal_checkpoint_v2(db, NULL, SQLITE_CHECKPOINT_TRUNCATE, &log, &done);
    if (ck != SQLITE_OK)
        return store_sqlite_fail(db, ck, "checkpoint of the new store", err, errlen);
    if (log != 0)
        return store_fail(err, errlen, STORE_ERR, "the new store's schema was not "
                          "checkpointed (%d of %d frames)", done, log);
    return STORE_OK;
}

/* tmp at path unless path exists (EEXIST): link(), or on a file system without hard
 * links a rename that does not replace. */
static int put_in_place(const char *tmp, const char *path)
{
    if (link(tmp, path) == 0)
        return 0;
    if (errno != EPERM && errno != ENOTSUP && errno != EOPNOTSUPP && errno != ENOSYS)
        return -1;
    return renameat2(AT_FDCWD, tmp, AT_FDCWD, path, RENAME_NOREPLACE);
}

int store_link_target(const char *path, char *out, size_t len)
{
    if (snprintf(out, len, "%s", path) >= (int)len)
        return ENAMETOOLONG;
    for (int hops = 0; hops < 40; hops++) {
        struct stat sb;
        if (lstat(out, &sb) != 0 || !S_ISLNK(sb.st_mode))
            return 0;
        char to[4096];
        ssize_t n = readlink(out, to, sizeof to - 1);
        if (n < 0)
            return errno;
        to[n] = '\0';
        const char *slash = strrchr(out, '/');
        int dir_len = to[0] == '/' || !slash ? 0 : (int)(slash - out) + 1;
        char next[4096];
        if (snprintf(next, sizeof next, "%.*s%s", dir_len, out, to) >= (int)sizeof next ||
            snprintf(out, len, "%s", next) >= (int)len)
            return ENAMETOOLONG;
    }
    return ELOOP;
}

/* A name for a half-made store, PATH.new-PID-N, its file made (empty, mode 0644 less
 * the umask, as SQLite makes one): 0, or the errno. A name taken (by a process that
 * died with this pid, where pids repeat: containers, pid 1) is tried again with a
 * random suffix, a few times. */
static int make_tmp(const char *file, char *tmp, size_t len)
{
    static atomic_uint seq;
    unsigned n = atomic_fetch_add(&seq, 1);
    for (int attempt = 0; attempt < 8; attempt++) {
        unsigned salt = 0;
        if (attempt > 0 && getrandom(&salt, sizeof salt, GRND_NONBLOCK) != sizeof salt)
            salt = (unsigned)rand() ^ (unsigned)attempt;
        int w = attempt == 0 ? snprintf(tmp, len, "%s.new-%ld-%u", file, (long)getpid(), n)
                             : snprintf(tmp, len, "%s.new-%ld-%u-%08x", file,
                                        (long)getpid(), n, salt);
        if (w >= (int)len)
            return ENAMETOOLONG;
        int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
        if (fd >= 0) {
            close(fd);
            return 0;
        }
        if (errno != EEXIST)
            return errno;
    }
    return EEXIST;
}

/* The new store at file could not be made (errno e, said as why): a --db that is a
 * symlink names its target too, where the store was to be made. */
static int new_store_fail(const store_t *st, const char *file, int e, const char *why,
                          char *err, size_t errlen)
{
    int code = system_trouble(e) ? STORE_ERR : STORE_BAD_INPUT;
    if (strcmp(file, st->path) != 0)
        return store_fail(err, errlen, code, "cannot make the store at %s (the target of "
                          "%s): %s", file, st->path, why);
    return store_fail(err, errlen, code, "cannot open %s as a store: %s", st->path, why);
}

/* A store that does not exist yet is built whole under a name of this process's own
 * (PATH.new-PID-N) and linked into place: processes making the same new store at once
 * never open or remove one another's half-made files, and a path either holds a
 * whole store or nothing. The one whose link() finds the path taken uses that store
 * (someone else's, just as whole). On failure nothing of this process's is left.
 * file is where the store goes: st->path, or where it points if it is a symlink. */
static int build_new_store(store_t *st, const char *file, char *err, size_t errlen)
{
    char tmp[4096];
    store_drop_leftovers(file, NULL);
    int e = make_tmp(file, tmp, sizeof tmp);
    if (e) {
        const char *why = e == ENOENT        ? "no new file can be made in that directory"
                          : e == ENAMETOOLONG ? "the path is too long"
                          : e == EEXIST       ? "no name for a new file is free beside it"
                                              : strerror(e);
        char place[4200];
        if ((e == EROFS || e == EACCES || e == EPERM) &&
            store_read_only_place(file, place, sizeof place))
            why = place; /* "its directory D is read-only (…)" */
        return new_store_fail(st, file, e, why, err, errlen);
    }
    sqlite3 *db = NULL;
    int rc = sqlite3_open_v2(tmp, &db, SQLITE_OPEN_READWRITE, NULL);
    if (rc != SQLITE_OK) {
        rc = store_sqlite_fail(db, rc, st->path, err, errlen);
    } else {
        store_set_busy(db, &st->wait);
        sqlite3 *keep = st->db;
        st->db = db; /* path_fail reads the errno of st->db */
        rc = write_new_store(st, db, err, errlen);
        st->db = keep;
    }
    sqlite3_close(db); /* the WAL, empty now, and the -shm go with it */
    if (rc == STORE_OK && put_in_place(tmp, file) != 0 && errno != EEXIST) {
        e = errno;
        rc = new_store_fail(st, file, e, strerror(e), err, errlen);
    }
    store_remove_files(tmp);
    return rc;
}

/* A store this process cannot write (a read-only mount, a copy on a CD): a run's open
 * (STORE_OPEN_RUN) is refused, naming why, before anything is touched; the others
 * (queries, serve) read it as it is: no migration, no marking of dead runs, no
 * ballast, and every write on the handle refused (store_refuse_write). */
static int open_read_only(store_t *st, const char *file, const char *place,
                          unsigned flags, char *err, size_t errlen)
{
    if (flags & STORE_OPEN_RUN)
        return store_fail(err, errlen, STORE_BAD_INPUT, "cannot store a run in %s: %s "
                          "(list, show and export can still read it)", st->path, place);
    int rc = store_open_read_only(st, file, place, err, errlen);
    if (rc)
        return rc;
    store_set_busy(st->db, &st->wait);
    int64_t version = 0;
    if ((rc = classify(st->db, st->path, &version, err, errlen)))
        return rc;
    if (version == 0)
        return store_fail(err, errlen, (flags & STORE_OPEN_NOCREATE) ? STORE_NOT_FOUND
                                                                     : STORE_BAD_INPUT,
                          "%s holds no hilbench store (an empty SQLite database)", st->path);
    /* an older schema is read as it is: a read-only store cannot be migrated, and
     * version 1 differs only in how new ids are given */
    return check_samples_columns(st->db, err, errlen);
}

static int open_checked(store_t *st, unsigned flags, char *err, size_t errlen)
{
    /* A symlink, dangling or not, stands for the file it points to: a new store is
     * built and linked in beside that file, where SQLite will put its WAL. */
    char file[4096];
    int e = store_link_target(st->path, file, sizeof file);
    if (e)
        return store_fail(err, errlen, STORE_BAD_INPUT, "cannot open %s as a store: %s",
                          st->path, e == ENAMETOOLONG ? "the path is too long" : strerror(e));
    struct stat sb;
    if (stat(file, &sb) == 0) {
        if (!S_ISREG(sb.st_mode))
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "%s is not a database (not a regular file)", st->path);
        if ((flags & STORE_OPEN_NOCREATE) && holds_no_store(st->path, &sb))
            return store_fail(err, errlen, STORE_NOT_FOUND, "%s is empty", st->path);
        /* (a file with something in it: an empty one cannot be read as a store, and
         * one of /proc's, always empty, is said as the place it is) */
        char place[4200];
        if (sb.st_size > 0 && store_read_only_place(file, place, sizeof place))
            return open_read_only(st, file, place, flags, err, errlen);
        if (!(flags & STORE_OPEN_NOCREATE))
            store_drop_leftovers(file, &sb);
    } else if (flags & STORE_OPEN_NOCREATE) {
        return store_fail(err, errlen, STORE_NOT_FOUND, "%s does not exist", st->path);
    } else {
        int rc = make_parent_dirs(file, err, errlen);
        if (!rc)
            rc = build_new_store(st, file, err, errlen);
        if (rc)
            return rc;
    }
    /* No CREATE: a path made whole above, or there before, is opened; one that went
     * meanwhile is an error, not a new empty file. */
    int rc = sqlite3_open_v2(st->path, &st->db, SQLITE_OPEN_READWRITE, NULL);
    if (rc != SQLITE_OK)
        return path_fail(st, rc, NULL, err, errlen);
    store_set_busy(st->db, &st->wait);
    int64_t version = 0;
    rc = classify(st->db, st->path, &version, err, errlen);
    if (rc)
        return rc;
    /* an SQLite file with nothing in it, made by something else (a query must not turn
     * it into a store with our page size and WAL) */
    if (version == 0 && (flags & STORE_OPEN_NOCREATE))
        return store_fail(err, errlen, STORE_NOT_FOUND,
                          "%s holds no hilbench store (an empty SQLite database)", st->path);
    if (version == 0) {
        /* an empty file that was there (0 bytes): made a store in place */
        char sql[48];
        snprintf(sql, sizeof sql, "PRAGMA page_size = %d", STORE_PAGE_SIZE);
        if ((rc = store_exec(st->db, sql, err, errlen)))
            return rc;
    }
    int wal = store_exec_retrying(st->db, "PRAGMA journal_mode = WAL", &st->wait);
    if (wal != SQLITE_OK)
        return path_fail(st, wal, "-wal", err, errlen);
    if ((rc = apply_settings(st->db, 0, &st->wait, err, errlen)) ||
        (rc = bring_schema_up_to_date(st->db, version, &st->wait, err, errlen)) ||
        (rc = check_samples_columns(st->db, err, errlen)))
        return rc;
    /* Marking is a write: on a full disk it fails, and a store that cannot be read
     * because it cannot be written would hide every run it holds (list, show, export
     * and serve must still open). The runs stay as they are until an open that can
     * write marks them. */
    char why[256];
    if (store_mark_interrupted(st, why, sizeof why) == STORE_OK)
        return STORE_OK;
    /* A stop (^C) that cut the mark's wait short ends the open: what follows (a run's
     * row) would wait again, only to be given up. */
    if (st->wait.stop && atomic_load(st->wait.stop))
        return store_fail(err, errlen, STORE_ERR, "runs whose process died were being "
                          "marked interrupted: %s", why);
    snprintf(st->warning, sizeof st->warning,
             "runs whose process died are not marked interrupted yet: %s", why);
    return STORE_OK;
}

/* The ballast file: STORE_RESERVE_BYTES kept beside the database while there is room,
 * released when a writer meets a full disk, so that the small transaction that ends
 * the run (`aborted`, "disk full") still finds space. */
static void reserve_path(const char *db_path, char *out, size_t len)
{
    char file[4064]; /* room for "-reserve" in out's 4096 */
    if (store_link_target(db_path, file, sizeof file) != 0)
        snprintf(file, sizeof file, "%s", db_path);
    snprintf(out, len, "%s-reserve", file); /* beside the file itself, as its WAL is */
}

static int reserve_file_make(const char *path);

int store_reserve_make(const char *db_path)
{
    char path[4096];
    reserve_path(db_path, path, sizeof path);
    return reserve_file_make(path);
}

void store_reserve_release(const char *db_path)
{
    char path[4096];
    reserve_path(db_path, path, sizeof path);
    unlink(path);
}

/* A run's own ballast, FILE-reserve-ID: made as its rows begin, released (under the
 * write lock) only for its own end, so that another run that met the same full disk
 * and spent the store's ballast cannot leave this one without room for its end. */
static void run_reserve_path(const char *db_path, int64_t id, char *out, size_t len)
{
    char base[4096];
    reserve_path(db_path, base, sizeof base);
    snprintf(out, len, "%.4060s-%lld", base, (long long)id);
}

static int reserve_file_make(const char *path)
{
    struct stat sb;
    if (stat(path, &sb) == 0 && sb.st_size >= STORE_RESERVE_BYTES)
        return 0;
    int fd = open(path, O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
        return errno;
    int rc = posix_fallocate(fd, 0, STORE_RESERVE_BYTES);
    close(fd);
    if (rc != 0)
        unlink(path); /* no room for it: nothing to release later either */
    return rc;
}

int store_run_reserve_make(const char *db_path, int64_t id)
{
    char path[4096];
    run_reserve_path(db_path, id, path, sizeof path);
    return reserve_file_make(path);
}

bool store_run_reserve_release(const char *db_path, int64_t id)
{
    char path[4096];
    run_reserve_path(db_path, id, path, sizeof path);
    return unlink(path) == 0;
}

/* ---- the test hooks ------------------------------------------------------------ */

/* A whole decimal number in [lo, hi]. */
static bool hook_number(const char *text, long long lo, long long hi, long long *out)
{
    if (!*text || strspn(text, "0123456789") != strlen(text))
        return false;
    errno = 0;
    long long v = strtoll(text, NULL, 10);
    if (errno == ERANGE || v < lo || v > hi)
        return false;
    *out = v;
    return true;
}

/* The test hooks (a small disk, a failing write, a slow disk) take a whole number; a
 * value that is not one is ignored, and said once on stderr, so a mistyped test
 * does not pass for want of its fault. (store_vfs.c reads the last two itself.) */
static void check_test_hooks(void)
{
    static const struct { const char *name, *want; long long lo, hi; } hooks[] = {
        {"HILBENCH_STORE_MAX_PAGES", "a whole number of 16 KiB pages, 1 or more", 1, LLONG_MAX},
        {"HILBENCH_STORE_IOERR_AFTER", "a whole number of bytes, 0 or more", 0, LLONG_MAX},
        {"HILBENCH_STORE_SLOW_WRITE_MS", "a whole number of milliseconds, 0 to 10000", 0, 10000},
    };
    static atomic_bool warned[sizeof hooks / sizeof hooks[0]];
    for (size_t i = 0; i < sizeof hooks / sizeof hooks[0]; i++) {
        const char *v = getenv(hooks[i].name);
        long long ignored;
        if (!v || !*v || hook_number(v, hooks[i].lo, hooks[i].hi, &ignored))
            continue;
        if (!atomic_exchange(&warned[i], true))
            fprintf(stderr, "hilbench: warning: %s='%.40s' is not %s: ignored\n",
                    hooks[i].name, v, hooks[i].want);
    }
}

int store_open_flags(store_t **out, const char *path, unsigned flags, char *err,
                     size_t errlen)
{
    return store_open_watched(out, path, flags, NULL, err, errlen);
}

/* The ballast files beside the store that are there now ("h.db-reserve, h.db-reserve-3"),
 * for an error that says what holds the disk's last room; "" when none. */
static void ballast_names(const char *db_path, char *out, size_t len)
{
    char base[4096], dir[4096];
    reserve_path(db_path, base, sizeof base);
    const char *slash = strrchr(base, '/');
    const char *name = slash ? slash + 1 : base;
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else
        snprintf(dir, sizeof dir, "%.*s", slash == base ? 1 : (int)(slash - base), base);
    size_t n = 0, name_len = strlen(name);
    out[0] = '\0';
    DIR *d = opendir(dir);
    struct dirent *e;
    while (d && (e = readdir(d))) {
        if (strncmp(e->d_name, name, name_len) != 0 ||
            (e->d_name[name_len] && e->d_name[name_len] != '-'))
            continue;
        int k = snprintf(out + n, len - n, "%s%.*s%s", n ? ", " : "",
                         (int)(name - base), base, e->d_name);
        if (k < 0 || (size_t)k >= len - n)
            break;
        n += (size_t)k;
    }
    if (d)
        closedir(d);
}

/* Back to a handle with nothing opened, for another try at the open. */
static void open_reset(store_t *st)
{
    sqlite3_close(st->db);
    st->db = NULL;
    st->read_only = false;
    st->warning[0] = '\0';
    st->recovered = 0;
}

static bool is_full(const store_t *st, int rc)
{
    return rc == STORE_DISK_FULL || (st->db && (sqlite3_errcode(st->db) & 0xff) == SQLITE_FULL);
}

/* A query's or serve's open on a full disk (even its wal-index, FILE-shm, finds no room
 * when it is missing): the store's ballast (FILE-reserve, never a run's own, which a
 * live run's end needs) is given up for the open and made again where there is room
 * after it; if even that is not enough, the store is read as a read-only one. A
 * run's open fails as it did: a run cannot be stored there. */
static int open_on_full_disk(store_t *st, unsigned flags, int rc, char *err, size_t errlen)
{
    char reserve[4096];
    reserve_path(st->path, reserve, sizeof reserve);
    bool had_ballast = access(reserve, F_OK) == 0;
    if (had_ballast) {
        open_reset(st);
        store_reserve_release(st->path);
        rc = open_checked(st, flags, err, errlen);
        store_reserve_make(st->path); /* no room: the next run's creation says so */
        if (!rc || !is_full(st, rc))
            return rc;
    }
    char file[4096];
    if (store_link_target(st->path, file, sizeof file) == 0) {
        open_reset(st);
        char why[256];
        if (open_read_only(st, file, "the disk is full", flags, why, sizeof why) == STORE_OK)
            return STORE_OK;
        open_reset(st);
    }
    char names[1024];
    ballast_names(st->path, names, sizeof names);
    char why[256];
    snprintf(why, sizeof why, "%s", err);
    return store_fail(err, errlen, STORE_DISK_FULL, "%s (%s; %s)", why,
                      had_ballast ? "even with the store's ballast given up"
                                  : "the store has no ballast to give up",
                      names[0] ? names : "no ballast files beside it");
}

int store_open_watched(store_t **out, const char *path, unsigned flags,
                       const atomic_bool *stop, char *err, size_t errlen)
{
    *out = NULL;
    if (!path || !*path)
        return store_fail(err, errlen, STORE_BAD_INPUT, "no database file given");
    store_t *st = calloc(1, sizeof *st);
    if (!st || !(st->path = strdup(path))) {
        free(st);
        return store_fail(err, errlen, STORE_ERR, "out of memory");
    }
    pthread_mutex_init(&st->lock, NULL);
    pthread_mutex_init(&st->pool_lock, NULL);
    st->wait.budget_ms = flags & STORE_OPEN_RUN ? STORE_LOCKED_WAIT_MS : STORE_BUSY_TIMEOUT_MS;
    st->wait.stop = stop;
    check_test_hooks();
    store_vfs_install_from_env(); /* HILBENCH_STORE_IOERR_AFTER, for tests */
    const char *env_pages = getenv("HILBENCH_STORE_MAX_PAGES");
    long long pages;
    if (env_pages && *env_pages && hook_number(env_pages, 1, LLONG_MAX, &pages))
        st->max_pages = pages;
    int rc = open_checked(st, flags, err, errlen);
    if (rc && !(flags & STORE_OPEN_RUN) && is_full(st, rc))
        rc = open_on_full_disk(st, flags, rc, err, errlen);
    if (rc == STORE_ERR || rc == STORE_DISK_FULL || rc == STORE_IO_ERROR) {
        /* The machine's trouble (I/O, a full disk): said as the store's. */
        char why[256];
        snprintf(why, sizeof why, "%s", err ? err : "");
        store_fail(err, errlen, rc, "cannot open the store %s: %s", path, why);
    }
    if (rc) {
        store_close(st);
        return rc;
    }
    /* The ballast is for a store that runs are written to: a query (list, show,
     * export, which open with NOCREATE) leaves the directory as it found it. */
    if (!(flags & STORE_OPEN_NOCREATE) && !st->read_only)
        store_reserve_make(st->path); /* no room: a run's creation says so */
    *out = st;
    return STORE_OK;
}

int store_open(store_t **out, const char *path, char *err, size_t errlen)
{
    return store_open_flags(out, path, 0, err, errlen);
}

void store_watch_stop(store_t *st, const atomic_bool *stop)
{
    pthread_mutex_lock(&st->lock);
    st->wait.stop = stop;
    pthread_mutex_unlock(&st->lock);
}

void store_close(store_t *st)
{
    if (!st)
        return;
    for (int i = 0; i < STORE_STMT_CACHE; i++)
        sqlite3_finalize(st->cache[i].stmt);
    for (int i = 0; i < st->n_idle; i++)
        sqlite3_close(st->idle[i]);
    sqlite3_close(st->db);
    pthread_mutex_destroy(&st->lock);
    pthread_mutex_destroy(&st->pool_lock);
    free(st->path);
    free(st);
}

int store_recovered_count(const store_t *st)
{
    return st->recovered;
}

const char *store_open_warning(const store_t *st)
{
    return st->warning[0] ? st->warning : NULL;
}

const char *store_path(const store_t *st)
{
    return st->path;
}

void store_limit_pages(store_t *st, int64_t max_pages)
{
    pthread_mutex_lock(&st->lock);
    st->max_pages = max_pages;
    apply_settings(st->db, max_pages, &st->wait, NULL, 0);
    pthread_mutex_unlock(&st->lock);
}
