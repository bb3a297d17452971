/* store_internal.h — what the store's files share and nobody else sees: the store
 * handle, the statement cache, error helpers and the owner-process identity. */
#ifndef HILBENCH_STORE_INTERNAL_H
#define HILBENCH_STORE_INTERNAL_H

#include <pthread.h>
#include <stdatomic.h>
#include <sqlite3.h>
#include <stdint.h>
#include <sys/stat.h>

#include "store.h"

#define STORE_APPLICATION_ID 0x48494C42 /* 'HILB' */
#define STORE_PAGE_SIZE 16384
#define STORE_BUSY_TIMEOUT_MS 5000
#define STORE_BLOCK_ROWS 64 /* rows per sample_blocks summary row */
#define STORE_STMT_CACHE 32
#define STORE_POOL 4
#define STORE_RESERVE_BYTES (256 * 1024)

/* sample_key = experiment_id * 2^32 + seq (see db/schema.sql). */
#define STORE_KEY(id, seq) (((int64_t)(id) << 32) | (int64_t)(seq))
#define STORE_KEY_LAST(id) (STORE_KEY(id, 0) | 0xffffffffLL)

/* What a connection's busy handler waits for: budget_ms in all, less once *stop is
 * set (see store_watch_stop). */
typedef struct store_wait {
    int budget_ms;
    const atomic_bool *stop;
} store_wait_t;

struct store {
    sqlite3 *db;
    store_wait_t wait; /* db's busy handler's */
    pthread_mutex_t lock;
    char *path;
    int recovered;
    char warning[1024]; /* what opening could not do ("" if nothing) */
    /* A store that cannot be written (store_readonly.c): every connection opens
     * ro_uri on ro_vfs ("" = the default), and writes are refused. */
    bool read_only;
    char ro_uri[4200];
    char ro_vfs[32];
    char ro_place[4200]; /* why it cannot be written: "its directory D is read-only (…)" */
    int64_t max_pages; /* 0 = no limit (a test's stand-in for a small disk) */
    struct { const char *sql; sqlite3_stmt *stmt; } cache[STORE_STMT_CACHE];
    /* Idle reader connections, reused by columns and cursors (own lock). */
    pthread_mutex_t pool_lock;
    int n_idle;
    sqlite3 *idle[STORE_POOL];
};

/* The identity of a process that can own a run. */
typedef struct store_owner {
    int64_t pid;
    int64_t start_ticks; /* -1 if unknown */
    char boot_id[40];    /* "" if unknown */
} store_owner_t;

void store_owner_self(store_owner_t *out);
/* True if the process described is still the one running (same pid, start, boot). */
bool store_owner_alive(const store_owner_t *o);
/* True if the process that wrote a file last modified at since_unix_s (pid named in
 * its name) is gone: no process has the pid, it is a zombie, or the one that has it
 * started after the file was written (the pid was reused, or this is a later boot). */
bool store_pid_gone_since(int64_t pid, double since_unix_s);
/* path with the symbolic links at its end followed, to where the last one points
 * (which may not exist yet), relative ones from their link's directory, into out:
 * 0, or an errno (ELOOP for a cycle, ENAMETOOLONG). */
int store_link_target(const char *path, char *out, size_t len);
/* Where /proc is read from (NULL: /proc again): a test's stand-in for a /proc that
 * hides processes or shows other start times. */
void store_owner_set_proc_root(const char *dir);

/* Makes the ballast beside the database if it is not there: 0, or the errno
 * (ENOSPC: the disk is full). */
int store_reserve_make(const char *db_path);
/* Frees the ballast beside the database (after a full disk). */
void store_reserve_release(const char *db_path);
/* A run's own ballast, FILE-reserve-ID (store.c): made as its rows begin (0, or the
 * errno), released for its own end only: true if there was one to release. */
int store_run_reserve_make(const char *db_path, int64_t id);
bool store_run_reserve_release(const char *db_path, int64_t id);

/* Whether the store at file cannot be written here (its directory or the file itself
 * is read-only to this process): 1 with what says so in what ("its directory D is
 * read-only (Read-only file system)"), else 0. */
int store_read_only_place(const char *file, char *what, size_t len);
/* Opens the store at file read-only into st->db (store_readonly.c's ladder: mode=ro,
 * immutable=1, or no shared memory), place being store_read_only_place's words; sets
 * st->read_only and, when the reader cannot see a writer, st->warning. */
int store_open_read_only(store_t *st, const char *file, const char *place, char *err,
                         size_t errlen);
/* One more connection to a read-only store, as st->db was opened. */
int store_connect_read_only(const store_t *st, sqlite3 **out, char *err, size_t errlen);
/* The error for a write on a read-only store (STORE_BAD_INPUT), naming why. */
int store_refuse_write(const store_t *st, char *err, size_t errlen);

/* Schema text embedded from db/schema.sql (store_schema.c). */
extern const char store_schema_sql[];
/* store_migrations[v]: SQL taking a store from version v to v + 1 (index 0 unused). */
extern const char *const store_migrations[STORE_SCHEMA_VERSION];

int store_fail(char *err, size_t errlen, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Maps a SQLite result to a store code with "what: sqlite message" as the reason. */
int store_sqlite_fail(sqlite3 *db, int rc, const char *what, char *err, size_t errlen);

/* Opens one more connection to the store's file with the store's settings, for use
 * by one thread at a time (a writer, a cursor). */
int store_connect(const char *path, int64_t max_pages, sqlite3 **out, char *err,
                  size_t errlen);
/* A reader connection from the pool (or a new one), and its return. */
int store_reader_get(store_t *st, sqlite3 **out, char *err, size_t errlen);
void store_reader_put(store_t *st, sqlite3 *db);
/* A cached prepared statement (reset, bindings cleared); the caller holds st->lock.
 * sql must be a string with static storage: it is the cache key. */
sqlite3_stmt *store_stmt(store_t *st, const char *sql, char *err, size_t errlen);
int store_exec(sqlite3 *db, const char *sql, char *err, size_t errlen);
/* The store's busy handler (a fast poll up to wait's budget; NULL: 5 s). */
void store_set_busy(sqlite3 *db, store_wait_t *wait);
/* sqlite3_exec, tried again while it finds the database busy or locked without
 * waiting in the busy handler (a journal-mode switch, a new file's first write) until
 * wait's budget has passed: the SQLite result. */
int store_exec_retrying(sqlite3 *db, const char *sql, const store_wait_t *wait);

double store_now(void);
/* Removes the store at path and the files beside it (-wal, -shm, -journal). */
void store_remove_files(const char *path);
/* Removes the half-made stores beside file (the store's own file, links followed)
 * that builders killed while making one left behind (store_leftover.c). store_sb: the
 * store's own file, or NULL if it does not exist yet. */
void store_drop_leftovers(const char *file, const struct stat *store_sb);
/* ISO-8601 UTC with milliseconds, or JSON null for NaN. */
json_t *store_time_json(double unix_s);
/* The experiment's existence and status, caller holds the lock. */
int store_lookup_status(store_t *st, int64_t id, store_status_t *out, char *err,
                        size_t errlen);
int store_mark_interrupted(store_t *st, char *err, size_t errlen);

/* SQL: a run's progress as the rows it kept of the steps it planned (one row a step),
 * for a run that ended early (aborted, interrupted): what was stored last is the
 * progress reported while it ran, ahead of the rows committed when it stopped. */
#define STORE_SQL_KEPT_PROGRESS                                                    \
    "CASE WHEN round(duration_s * rate_hz) >= 1 "                                  \
    "THEN min(1.0, n_samples / round(duration_s * rate_hz)) ELSE progress END"

/* The experiment columns store_row_json reads, in its order. */
#define STORE_EXP_COLUMNS                                                          \
    "id, scenario, airframe, board, mode, rate_hz, duration_s, seed, props_off, "  \
    "status, reason, progress, n_samples, created_at, started_at, finished_at, "   \
    "params, provenance, metrics"
json_t *store_row_json(sqlite3_stmt *s);

#endif
