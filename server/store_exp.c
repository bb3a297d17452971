/* store_exp.c — one experiment's row: create, status changes, progress, metrics,
 * provenance, events, the JSON object every front end shows, delete, queue place.
 *
 * Each call is one short statement (or one transaction) under the store's lock, on a
 * cached prepared statement. Every status change is also an event, so a run's history
 * (queued, running, aborted: "link lost") can be read back in order. */
#include "store_internal.h"
#include "utf8.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const status_names[] = {
    [STORE_QUEUED] = "queued",   [STORE_RUNNING] = "running",
    [STORE_DONE] = "done",       [STORE_ABORTED] = "aborted",
    [STORE_FAILED] = "failed",   [STORE_INTERRUPTED] = "interrupted",
};
#define N_STATUS ((int)(sizeof status_names / sizeof status_names[0]))

const char *store_status_name(store_status_t status)
{
    return (int)status >= 0 && (int)status < N_STATUS ? status_names[status] : NULL;
}

int store_status_parse(const char *name, store_status_t *out)
{
    for (int i = 0; name && i < N_STATUS; i++)
        if (strcmp(name, status_names[i]) == 0) {
            *out = (store_status_t)i;
            return STORE_OK;
        }
    return STORE_BAD_INPUT;
}

static int json_object_text(const json_t *obj, const char *what, char **out, char *err,
                            size_t errlen)
{
    if (!obj) {
        *out = strdup("{}");
    } else if (!json_is_object(obj)) {
        return store_fail(err, errlen, STORE_BAD_INPUT, "%s must be a JSON object", what);
    } else {
        *out = json_dumps(obj, JSON_COMPACT | JSON_SORT_KEYS);
    }
    return *out ? STORE_OK : store_fail(err, errlen, STORE_ERR, "cannot encode %s", what);
}

static const char SQL_CREATE[] =
    "INSERT INTO experiments (scenario, airframe, board, mode, rate_hz, duration_s, "
    "seed, props_off, params, created_at, owner_pid, owner_start, owner_boot) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)";

static void bind_owner(sqlite3_stmt *s, int first)
{
    store_owner_t me;
    store_owner_self(&me);
    sqlite3_bind_int64(s, first, me.pid);
    if (me.start_ticks >= 0)
        sqlite3_bind_int64(s, first + 1, me.start_ticks);
    sqlite3_bind_text(s, first + 2, me.boot_id, -1, SQLITE_TRANSIENT);
}

int store_experiment_create(store_t *st, const store_experiment_spec_t *spec,
                            int64_t *id_out, char *err, size_t errlen)
{
    const char *mode = spec->mode && *spec->mode ? spec->mode : "lockstep";
    if (!spec->scenario || !*spec->scenario || !spec->board || !*spec->board)
        return store_fail(err, errlen, STORE_BAD_INPUT, "scenario and board are required");
    if (strcmp(mode, "lockstep") != 0 && strcmp(mode, "realtime") != 0)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "mode must be lockstep or realtime, not %s", mode);
    if (st->read_only)
        return store_refuse_write(st, err, errlen);
    /* A run starts only with its ballast in place: on a disk already full, the write
     * that ends it could fail, and it would stay queued or running. */
    int full = store_reserve_make(st->path);
    if (full == ENOSPC || full == EDQUOT)
        return store_fail(err, errlen, STORE_DISK_FULL,
                          "disk full: no room for a new run (the store keeps %d KiB free "
                          "to end its runs)", STORE_RESERVE_BYTES / 1024);
    char *params = NULL;
    int rc = json_object_text(spec->params, "params", &params, err, errlen);
    if (rc)
        return rc;
    pthread_mutex_lock(&st->lock);
    sqlite3_stmt *s = store_stmt(st, SQL_CREATE, err, errlen);
    if (!s) {
        rc = STORE_ERR;
    } else {
        sqlite3_bind_text(s, 1, spec->scenario, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(s, 2, spec->airframe ? spec->airframe : "", -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(s, 3, spec->board, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(s, 4, mode, -1, SQLITE_TRANSIENT);
        sqlite3_bind_double(s, 5, spec->rate_hz);
        sqlite3_bind_double(s, 6, spec->duration_s);
        sqlite3_bind_int64(s, 7, (int64_t)spec->seed);
        sqlite3_bind_int(s, 8, spec->props_off ? 1 : 0);
        sqlite3_bind_text(s, 9, params, -1, SQLITE_TRANSIENT);
        sqlite3_bind_double(s, 10, store_now());
        bind_owner(s, 11);
        int sr = sqlite3_step(s);
        if (sr == SQLITE_DONE)
            *id_out = sqlite3_last_insert_rowid(st->db);
        else if ((sr & 0xff) == SQLITE_BUSY)
            rc = store_fail(err, errlen, STORE_ERR, "create experiment: %s",
                            st->wait.stop && atomic_load(st->wait.stop)
                                ? "stopped while another connection held the store's "
                                  "write lock"
                                : "another connection held the store's write lock "
                                  "too long (database is locked)");
        else
            rc = store_sqlite_fail(st->db, sr, "create experiment", err, errlen);
        sqlite3_reset(s);
        /* the ballast was there but the row itself found no room: the same words; a
         * disk that failed the write is not said to be full */
        if (rc == STORE_DISK_FULL || rc == STORE_IO_ERROR) {
            char why[200];
            snprintf(why, sizeof why, "%s", err);
            store_fail(err, errlen, rc, rc == STORE_DISK_FULL
                                            ? "disk full: no room for a new run (%s)"
                                            : "cannot store a new run: %s", why);
        }
    }
    pthread_mutex_unlock(&st->lock);
    free(params);
    return rc;
}

static const char SQL_OWNER[] =
    "SELECT owner_pid, owner_start, owner_boot FROM experiments WHERE id = ?1";

int store_experiment_owned_here(store_t *st, int64_t id, bool *mine, char *err,
                                size_t errlen)
{
    store_owner_t me;
    store_owner_self(&me);
    *mine = false;
    pthread_mutex_lock(&st->lock);
    sqlite3_stmt *s = store_stmt(st, SQL_OWNER, err, errlen);
    int rc = STORE_ERR;
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        int sr = sqlite3_step(s);
        if (sr == SQLITE_ROW) {
            const char *boot = (const char *)sqlite3_column_text(s, 2);
            *mine = sqlite3_column_int64(s, 0) == me.pid &&
                    (sqlite3_column_type(s, 1) == SQLITE_NULL ? me.start_ticks < 0
                         : sqlite3_column_int64(s, 1) == me.start_ticks) &&
                    !strcmp(boot ? boot : "", me.boot_id);
            rc = STORE_OK;
        } else if (sr == SQLITE_DONE) {
            rc = store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld", (long long)id);
        } else {
            rc = store_sqlite_fail(st->db, sr, "owner", err, errlen);
        }
        sqlite3_reset(s);
    }
    pthread_mutex_unlock(&st->lock);
    return rc;
}

static const char SQL_STATUS[] = "SELECT status FROM experiments WHERE id = ?1";

int store_lookup_status(store_t *st, int64_t id, store_status_t *out, char *err,
                        size_t errlen)
{
    sqlite3_stmt *s = store_stmt(st, SQL_STATUS, err, errlen);
    if (!s)
        return STORE_ERR;
    sqlite3_bind_int64(s, 1, id);
    int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) {
        store_status_parse((const char *)sqlite3_column_text(s, 0), out);
        rc = STORE_OK;
    } else if (rc == SQLITE_DONE) {
        rc = store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld", (long long)id);
    } else {
        rc = store_sqlite_fail(st->db, rc, "read status", err, errlen);
    }
    sqlite3_reset(s);
    return rc;
}

int store_experiment_get_status(store_t *st, int64_t id, store_status_t *out,
                                char *err, size_t errlen)
{
    pthread_mutex_lock(&st->lock);
    int rc = store_lookup_status(st, id, out, err, errlen);
    pthread_mutex_unlock(&st->lock);
    return rc;
}

/* One UPDATE on a cached statement that binds ?1 = id; NOT_FOUND if no row changed. */
typedef void (*binder_fn)(sqlite3_stmt *s, const void *arg);

static int update_one(store_t *st, const char *sql, int64_t id, binder_fn bind,
                      const void *arg, const char *what, char *err, size_t errlen)
{
    sqlite3_stmt *s = store_stmt(st, sql, err, errlen);
    if (!s)
        return STORE_ERR;
    sqlite3_bind_int64(s, 1, id);
    if (bind)
        bind(s, arg);
    int rc = sqlite3_step(s);
    sqlite3_reset(s);
    if (rc != SQLITE_DONE)
        return store_sqlite_fail(st->db, rc, what, err, errlen);
    if (sqlite3_changes(st->db) == 0)
        return store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld", (long long)id);
    return STORE_OK;
}

static const char SQL_EVENT_ADD[] =
    "INSERT INTO events (experiment_id, at, t_s, kind, message) VALUES (?1, ?2, ?3, ?4, ?5)";

static int event_add_locked(store_t *st, int64_t id, double t_s, const char *kind,
                            const char *message, char *err, size_t errlen)
{
    sqlite3_stmt *s = store_stmt(st, SQL_EVENT_ADD, err, errlen);
    if (!s)
        return STORE_ERR;
    sqlite3_bind_int64(s, 1, id);
    sqlite3_bind_double(s, 2, store_now());
    if (!isnan(t_s))
        sqlite3_bind_double(s, 3, t_s);
    sqlite3_bind_text(s, 4, kind, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 5, message ? message : "", -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(s);
    sqlite3_reset(s);
    return rc == SQLITE_DONE ? STORE_OK
                             : store_sqlite_fail(st->db, rc, "add event", err, errlen);
}

int store_event_add(store_t *st, int64_t id, double t_s, const char *kind,
                    const char *message, char *err, size_t errlen)
{
    if (!kind || !*kind)
        return store_fail(err, errlen, STORE_BAD_INPUT, "an event needs a kind");
    pthread_mutex_lock(&st->lock);
    store_status_t cur;
    int rc = store_lookup_status(st, id, &cur, err, errlen);
    if (!rc)
        rc = event_add_locked(st, id, t_s, kind, message, err, errlen);
    pthread_mutex_unlock(&st->lock);
    return rc;
}

static const char SQL_SET_RUNNING[] =
    "UPDATE experiments SET status = 'running', reason = ?2, started_at = ?3, "
    "owner_pid = ?4, owner_start = ?5, owner_boot = ?6 WHERE id = ?1 AND status = 'queued'";
static const char SQL_SET_QUEUED[] =
    "UPDATE experiments SET status = 'queued', reason = ?2 WHERE id = ?1";
static const char SQL_SET_FINAL[] =
    "UPDATE experiments SET status = ?4, reason = ?2, finished_at = ?3, "
    "progress = CASE WHEN ?4 = 'aborted' THEN " STORE_SQL_KEPT_PROGRESS
    " ELSE progress END WHERE id = ?1";

typedef struct { const char *reason; store_status_t status; } status_arg_t;

static void bind_status(sqlite3_stmt *s, const void *arg)
{
    const status_arg_t *a = arg;
    if (a->reason)
        sqlite3_bind_text(s, 2, a->reason, -1, SQLITE_TRANSIENT);
    if (a->status == STORE_QUEUED)
        return;
    sqlite3_bind_double(s, 3, store_now());
    if (a->status == STORE_RUNNING)
        bind_owner(s, 4);
    else
        sqlite3_bind_text(s, 4, store_status_name(a->status), -1, SQLITE_STATIC);
}

/* Which ballast a try at a status frees for itself: none, the run's own, or the
 * store's. It is freed once this connection holds the write lock, so that no other
 * connection's commit (another run's rows) takes the room it leaves before this
 * status is written. */
typedef enum { FREE_NONE, FREE_OWN, FREE_STORE } ballast_t;

static const char SQL_METRICS[] = "UPDATE experiments SET metrics = ?2 WHERE id = ?1";

static void bind_text2(sqlite3_stmt *s, const void *arg)
{
    sqlite3_bind_text(s, 2, (const char *)arg, -1, SQLITE_TRANSIENT);
}

/* metrics_text (or NULL): the run's metrics, written in the same transaction as its
 * end, so that no crash between the two leaves a finished run's metrics on a row the
 * next open marks interrupted. */
static int set_status_once(store_t *st, int64_t id, store_status_t status,
                           const char *reason, const char *metrics_text, ballast_t ballast,
                           char *err, size_t errlen)
{
    const char *name = store_status_name(status);
    const char *sql = status == STORE_RUNNING  ? SQL_SET_RUNNING
                      : status == STORE_QUEUED ? SQL_SET_QUEUED
                                               : SQL_SET_FINAL;
    status_arg_t arg = {reason && *reason ? reason : NULL, status};
    char msg[512];
    snprintf(msg, sizeof msg, "%s%s%s", name, arg.reason ? ": " : "",
             arg.reason ? arg.reason : "");
    /* A run's end is committed with the write-ahead log synced (synchronous FULL): the
     * store's connections otherwise sync it only at checkpoints (NORMAL), and a power
     * cut could lose the run's last rows and its end. The one sync covers every frame
     * the writer appended before it. */
    bool is_end = sql == SQL_SET_FINAL;
    pthread_mutex_lock(&st->lock);
    if (is_end)
        sqlite3_exec(st->db, "PRAGMA synchronous = FULL", NULL, NULL, NULL);
    int rc = store_exec(st->db, "BEGIN IMMEDIATE", err, errlen);
    if (!rc && ballast == FREE_OWN)
        store_run_reserve_release(st->path, id);
    else if (!rc && ballast == FREE_STORE)
        store_reserve_release(st->path);
    if (!rc && metrics_text)
        rc = update_one(st, SQL_METRICS, id, bind_text2, metrics_text, "metrics", err, errlen);
    if (!rc)
        rc = update_one(st, sql, id, bind_status, &arg, "set status", err, errlen);
    store_status_t cur;
    if (rc == STORE_NOT_FOUND && status == STORE_RUNNING &&
        store_lookup_status(st, id, &cur, err, errlen) == STORE_OK)
        rc = store_fail(err, errlen, STORE_BUSY, "experiment %lld is %s, not queued: it "
                        "cannot start", (long long)id, store_status_name(cur));
    if (!rc)
        rc = event_add_locked(st, id, NAN, "status", msg, err, errlen);
    if (!rc)
        rc = store_exec(st->db, "COMMIT", err, errlen);
    if (rc)
        sqlite3_exec(st->db, "ROLLBACK", NULL, NULL, NULL);
    if (is_end)
        sqlite3_exec(st->db, "PRAGMA synchronous = NORMAL", NULL, NULL, NULL);
    pthread_mutex_unlock(&st->lock);
    return rc;
}

/* The WAL frames already copied into the database are written over by the next
 * transaction, in space the WAL file already has: a checkpoint makes room for a small
 * write on a disk with none left. It runs before a ballast is freed, since it may
 * grow the database file into whatever room it finds. */
static void checkpoint_for_room(store_t *st)
{
    pthread_mutex_lock(&st->lock);
    sqlite3_wal_checkpoint_v2(st->db, NULL, SQLITE_CHECKPOINT_PASSIVE, NULL, NULL);
    pthread_mutex_unlock(&st->lock);
}

/* A run's end (done, aborted, failed, interrupted) is the write that must not be lost
 * to a full disk: a run left queued or running by a live process that has ended looks
 * alive to everyone until that process is gone. So on a full disk the ballast goes
 * (the writer releases it only when it met the full disk itself), a checkpoint makes
 * room in the WAL, and the write is tried once more. */
static int set_status_with(store_t *st, int64_t id, store_status_t status,
                           const char *reason, const char *metrics_text, char *err,
                           size_t errlen)
{
    if (!store_status_name(status))
        return store_fail(err, errlen, STORE_BAD_INPUT, "unknown status %d", (int)status);
    const char *m = metrics_text;
    int rc = set_status_once(st, id, status, reason, m, FREE_NONE, err, errlen);
    bool is_end = status != STORE_QUEUED && status != STORE_RUNNING;
    /* an I/O error may pass (a failed write is not a failed disk): the end tried again */
    if (rc == STORE_IO_ERROR && is_end)
        rc = set_status_once(st, id, status, reason, m, FREE_NONE, err, errlen);
    /* the run's own ballast first (a run whose rows began has one); then, after a
     * checkpoint, the store's, for a run that has none (its rows never began) */
    if (rc == STORE_DISK_FULL && is_end)
        rc = set_status_once(st, id, status, reason, m, FREE_OWN, err, errlen);
    if (rc == STORE_DISK_FULL && is_end) {
        checkpoint_for_room(st);
        rc = set_status_once(st, id, status, reason, m, FREE_STORE, err, errlen);
    }
    if (rc == STORE_OK && is_end)
        store_run_reserve_release(st->path, id); /* ended: its ballast is not needed */
    return rc;
}

int store_experiment_set_status(store_t *st, int64_t id, store_status_t status,
                                const char *reason, char *err, size_t errlen)
{
    return set_status_with(st, id, status, reason, NULL, err, errlen);
}

int store_experiment_end(store_t *st, int64_t id, store_status_t status, const char *reason,
                         const json_t *metrics, char *err, size_t errlen)
{
    if (status == STORE_QUEUED || status == STORE_RUNNING || !store_status_name(status))
        return store_fail(err, errlen, STORE_BAD_INPUT, "not an end: status %d", (int)status);
    char *text = NULL;
    int rc = metrics ? json_object_text(metrics, "metrics", &text, err, errlen) : STORE_OK;
    if (rc)
        return rc;
    rc = set_status_with(st, id, status, reason, text, err, errlen);
    free(text);
    return rc;
}

static const char SQL_PROGRESS[] = "UPDATE experiments SET progress = ?2 WHERE id = ?1";

static void bind_double2(sqlite3_stmt *s, const void *arg)
{
    sqlite3_bind_double(s, 2, *(const double *)arg);
}

int store_experiment_set_progress(store_t *st, int64_t id, double progress01,
                                  char *err, size_t errlen)
{
    if (!(progress01 >= 0.0 && progress01 <= 1.0))
        return store_fail(err, errlen, STORE_BAD_INPUT, "progress must be within 0..1");
    pthread_mutex_lock(&st->lock);
    int rc = update_one(st, SQL_PROGRESS, id, bind_double2, &progress01, "set progress",
                        err, errlen);
    pthread_mutex_unlock(&st->lock);
    return rc;
}

static int set_json(store_t *st, const char *sql, int64_t id, const json_t *obj,
                    const char *what, char *err, size_t errlen)
{
    if (!obj)
        return store_fail(err, errlen, STORE_BAD_INPUT, "%s must be a JSON object", what);
    char *text = NULL;
    int rc = json_object_text(obj, what, &text, err, errlen);
    if (rc)
        return rc;
    pthread_mutex_lock(&st->lock);
    rc = update_one(st, sql, id, bind_text2, text, what, err, errlen);
    pthread_mutex_unlock(&st->lock);
    free(text);
    return rc;
}

static const char SQL_PROVENANCE[] = "UPDATE experiments SET provenance = ?2 WHERE id = ?1";

int store_experiment_set_metrics(store_t *st, int64_t id, const json_t *metrics,
                                 char *err, size_t errlen)
{
    return set_json(st, SQL_METRICS, id, metrics, "metrics", err, errlen);
}

int store_experiment_set_provenance(store_t *st, int64_t id, const json_t *provenance,
                                    char *err, size_t errlen)
{
    return set_json(st, SQL_PROVENANCE, id, provenance, "provenance", err, errlen);
}

/* A text column as a JSON string. What a board said is stored as it came, and a
 * STATUSTEXT cut at its 50 bytes can end inside a character: jansson refuses such
 * text (json_string is NULL and the key would silently go), so bad bytes are spelled
 * \xNN (utf8.h). */
static json_t *text_json(sqlite3_stmt *s, int col)
{
    const char *t = (const char *)sqlite3_column_text(s, col);
    size_t n = (size_t)sqlite3_column_bytes(s, col);
    if (!t)
        return json_string("");
    if (utf8_valid(t, n) && !memchr(t, 0, n))
        return json_stringn(t, n);
    char *clean = utf8_clean_dup(t);
    json_t *j = clean ? json_string(clean) : json_string("");
    free(clean);
    return j;
}

static const char SQL_EVENTS[] =
    "SELECT at, t_s, kind, message FROM events WHERE experiment_id = ?1 ORDER BY id";

int store_experiment_events(store_t *st, int64_t id, json_t **out, char *err,
                            size_t errlen)
{
    *out = NULL;
    pthread_mutex_lock(&st->lock);
    store_status_t cur;
    int rc = store_lookup_status(st, id, &cur, err, errlen);
    sqlite3_stmt *s = rc ? NULL : store_stmt(st, SQL_EVENTS, err, errlen);
    if (!rc && !s)
        rc = STORE_ERR;
    if (!rc) {
        json_t *arr = json_array();
        sqlite3_bind_int64(s, 1, id);
        int sr;
        while ((sr = sqlite3_step(s)) == SQLITE_ROW) {
            json_t *ev = json_object();
            json_object_set_new(ev, "at", store_time_json(sqlite3_column_double(s, 0)));
            json_object_set_new(ev, "t_s", sqlite3_column_type(s, 1) == SQLITE_NULL
                                               ? json_null()
                                               : json_real(sqlite3_column_double(s, 1)));
            json_object_set_new(ev, "kind", text_json(s, 2));
            json_object_set_new(ev, "message", text_json(s, 3));
            json_array_append_new(arr, ev);
        }
        sqlite3_reset(s);
        if (sr != SQLITE_DONE) {
            json_decref(arr);
            rc = store_sqlite_fail(st->db, sr, "read events", err, errlen);
        } else {
            *out = arr;
        }
    }
    pthread_mutex_unlock(&st->lock);
    return rc;
}

/* ---- the experiment object ---------------------------------------------------- */

static json_t *text_or_null(sqlite3_stmt *s, int col)
{
    return sqlite3_column_text(s, col) ? text_json(s, col) : json_null();
}

static json_t *time_or_null(sqlite3_stmt *s, int col)
{
    return sqlite3_column_type(s, col) == SQLITE_NULL
               ? json_null()
               : store_time_json(sqlite3_column_double(s, col));
}

static json_t *object_column(sqlite3_stmt *s, int col)
{
    const char *t = (const char *)sqlite3_column_text(s, col);
    json_t *obj = t ? json_loads(t, 0, NULL) : NULL;
    if (!json_is_object(obj)) {
        json_decref(obj);
        obj = json_object();
    }
    return obj;
}

json_t *store_row_json(sqlite3_stmt *s)
{
    json_t *o = json_object();
    json_object_set_new(o, "id", json_integer(sqlite3_column_int64(s, 0)));
    json_object_set_new(o, "scenario", text_or_null(s, 1));
    json_object_set_new(o, "airframe", text_or_null(s, 2));
    json_object_set_new(o, "board", text_or_null(s, 3));
    json_object_set_new(o, "mode", text_or_null(s, 4));
    json_object_set_new(o, "rate_hz", json_real(sqlite3_column_double(s, 5)));
    json_object_set_new(o, "duration_s", json_real(sqlite3_column_double(s, 6)));
    json_object_set_new(o, "seed", json_integer(sqlite3_column_int64(s, 7)));
    json_object_set_new(o, "props_off", json_boolean(sqlite3_column_int(s, 8)));
    json_object_set_new(o, "status", text_or_null(s, 9));
    json_object_set_new(o, "reason", text_or_null(s, 10));
    json_object_set_new(o, "progress", json_real(sqlite3_column_double(s, 11)));
    json_object_set_new(o, "samples", json_integer(sqlite3_column_int64(s, 12)));
    json_object_set_new(o, "created_at", time_or_null(s, 13));
    json_object_set_new(o, "started_at", time_or_null(s, 14));
    json_object_set_new(o, "finished_at", time_or_null(s, 15));
    json_object_set_new(o, "params", object_column(s, 16));
    json_object_set_new(o, "provenance", object_column(s, 17));
    json_object_set_new(o, "metrics", object_column(s, 18));
    return o;
}

static const char SQL_GET[] =
    "SELECT " STORE_EXP_COLUMNS " FROM experiments WHERE id = ?1";

int store_experiment_get(store_t *st, int64_t id, json_t **out, char *err,
                         size_t errlen)
{
    *out = NULL;
    pthread_mutex_lock(&st->lock);
    int rc = STORE_ERR;
    sqlite3_stmt *s = store_stmt(st, SQL_GET, err, errlen);
    if (s) {
        sqlite3_bind_int64(s, 1, id);
        int sr = sqlite3_step(s);
        if (sr == SQLITE_ROW) {
            *out = store_row_json(s);
            rc = STORE_OK;
        } else if (sr == SQLITE_DONE) {
            rc = store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld",
                            (long long)id);
        } else {
            rc = store_sqlite_fail(st->db, sr, "read experiment", err, errlen);
        }
        sqlite3_reset(s);
    }
    pthread_mutex_unlock(&st->lock);
    /* The run's story (status changes with their reasons, the board's messages) belongs
     * with the run: `show` and GET /api/experiments/ID both carry it. */
    json_t *events = NULL;
    if (rc == STORE_OK && store_experiment_events(st, id, &events, err, errlen) == STORE_OK)
        json_object_set_new(*out, "events", events);
    return rc;
}

/* ---- delete and queue place --------------------------------------------------- */

static const char SQL_DEL_SAMPLES[] =
    "DELETE FROM samples WHERE sample_key BETWEEN ?1 AND ?2";
static const char SQL_DEL_BLOCKS[] = "DELETE FROM sample_blocks WHERE experiment_id = ?1";
static const char SQL_DEL_EVENTS[] = "DELETE FROM events WHERE experiment_id = ?1";
static const char SQL_DEL_EXP[] = "DELETE FROM experiments WHERE id = ?1";

static int delete_rows(store_t *st, const char *sql, int64_t id, char *err, size_t errlen)
{
    sqlite3_stmt *s = store_stmt(st, sql, err, errlen);
    if (!s)
        return STORE_ERR;
    if (sql == SQL_DEL_SAMPLES) {
        sqlite3_bind_int64(s, 1, STORE_KEY(id, 0));
        sqlite3_bind_int64(s, 2, STORE_KEY_LAST(id));
    } else {
        sqlite3_bind_int64(s, 1, id);
    }
    int rc = sqlite3_step(s);
    sqlite3_reset(s);
    return rc == SQLITE_DONE ? STORE_OK : store_sqlite_fail(st->db, rc, "delete", err, errlen);
}

int store_experiment_delete(store_t *st, int64_t id, char *err, size_t errlen)
{
    if (st->read_only)
        return store_refuse_write(st, err, errlen);
    pthread_mutex_lock(&st->lock);
    int rc = store_exec(st->db, "BEGIN IMMEDIATE", err, errlen);
    store_status_t cur = STORE_DONE;
    if (!rc)
        rc = store_lookup_status(st, id, &cur, err, errlen);
    if (!rc && (cur == STORE_QUEUED || cur == STORE_RUNNING))
        rc = store_fail(err, errlen, STORE_BUSY, "experiment %lld is %s: %s it first",
                        (long long)id, store_status_name(cur),
                        cur == STORE_QUEUED ? "cancel" : "stop");
    /* Only a run known to have ended gives up its ballast, and before its rows go: on a
     * full disk that room is what lets the delete itself be written. A refused delete
     * (a running run) keeps it. */
    if (!rc)
        store_run_reserve_release(st->path, id);
    if (!rc)
        rc = delete_rows(st, SQL_DEL_SAMPLES, id, err, errlen);
    if (!rc)
        rc = delete_rows(st, SQL_DEL_BLOCKS, id, err, errlen);
    if (!rc)
        rc = delete_rows(st, SQL_DEL_EVENTS, id, err, errlen);
    if (!rc)
        rc = delete_rows(st, SQL_DEL_EXP, id, err, errlen);
    if (!rc)
        rc = store_exec(st->db, "COMMIT", err, errlen);
    if (rc)
        sqlite3_exec(st->db, "ROLLBACK", NULL, NULL, NULL);
    pthread_mutex_unlock(&st->lock);
    return rc;
}

static const char SQL_AHEAD[] =
    "SELECT count(*) FROM experiments WHERE status = 'queued' AND id < ?1 "
    "AND board = (SELECT board FROM experiments WHERE id = ?1)";

int store_queue_ahead(store_t *st, int64_t id, int64_t *ahead_out, char *err,
                      size_t errlen)
{
    pthread_mutex_lock(&st->lock);
    store_status_t cur;
    int rc = store_lookup_status(st, id, &cur, err, errlen);
    sqlite3_stmt *s = rc ? NULL : store_stmt(st, SQL_AHEAD, err, errlen);
    if (!rc && !s)
        rc = STORE_ERR;
    if (!rc) {
        sqlite3_bind_int64(s, 1, id);
        int sr = sqlite3_step(s);
        if (sr == SQLITE_ROW)
            *ahead_out = sqlite3_column_int64(s, 0);
        else
            rc = store_sqlite_fail(st->db, sr, "queue place", err, errlen);
        sqlite3_reset(s);
    }
    pthread_mutex_unlock(&st->lock);
    return rc;
}
