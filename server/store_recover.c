/* store_recover.c — marking runs whose process died.
 *
 * Run at every open: each queued or running experiment whose owner is gone (killed,
 * crashed, machine rebooted) becomes `interrupted`, with an event saying why. Rows it
 * committed stay. An owner that is still alive is left alone, whatever it is doing:
 * a second process opening the same file never steals a live run. */
#include "store_internal.h"

#include <pthread.h>
#include <stdio.h>
#include <string.h>

static const char SQL_ACTIVE[] =
    "SELECT id, owner_pid, owner_start, owner_boot FROM experiments "
    "WHERE status IN ('queued', 'running')";
static const char SQL_MARK[] =
    "UPDATE experiments SET status = 'interrupted', reason = ?2, finished_at = ?3, "
    "progress = " STORE_SQL_KEPT_PROGRESS " WHERE id = ?1 AND status IN ('queued', 'running')";
static const char SQL_EVENT[] =
    "INSERT INTO events (experiment_id, at, t_s, kind, message) "
    "VALUES (?1, ?2, NULL, 'status', ?3)";

#define MAX_RECOVER 256 /* per open; more would be marked by the next open */

static int mark_one(store_t *st, int64_t id, const char *reason, char *err,
                    size_t errlen)
{
    sqlite3_stmt *u = store_stmt(st, SQL_MARK, err, errlen);
    if (!u)
        return STORE_ERR;
    sqlite3_bind_int64(u, 1, id);
    sqlite3_bind_text(u, 2, reason, -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(u, 3, store_now());
    int rc = sqlite3_step(u);
    if (rc != SQLITE_DONE)
        return store_sqlite_fail(st->db, rc, "mark interrupted", err, errlen);
    if (sqlite3_changes(st->db) == 0)
        return STORE_OK; /* someone else marked it first */
    sqlite3_stmt *e = store_stmt(st, SQL_EVENT, err, errlen);
    if (!e)
        return STORE_ERR;
    char msg[300];
    snprintf(msg, sizeof msg, "interrupted: %s", reason);
    sqlite3_bind_int64(e, 1, id);
    sqlite3_bind_double(e, 2, store_now());
    sqlite3_bind_text(e, 3, msg, -1, SQLITE_TRANSIENT);
    rc = sqlite3_step(e);
    if (rc != SQLITE_DONE)
        return store_sqlite_fail(st->db, rc, "interrupted event", err, errlen);
    st->recovered++;
    return STORE_OK;
}

int store_mark_interrupted(store_t *st, char *err, size_t errlen)
{
    int64_t dead[MAX_RECOVER], pids[MAX_RECOVER];
    int n = 0;
    sqlite3_stmt *s = store_stmt(st, SQL_ACTIVE, err, errlen);
    if (!s)
        return STORE_ERR;
    while (n < MAX_RECOVER && sqlite3_step(s) == SQLITE_ROW) {
        store_owner_t o = {.pid = sqlite3_column_int64(s, 1), .start_ticks = -1};
        if (sqlite3_column_type(s, 2) != SQLITE_NULL)
            o.start_ticks = sqlite3_column_int64(s, 2);
        const char *boot = (const char *)sqlite3_column_text(s, 3);
        snprintf(o.boot_id, sizeof o.boot_id, "%s", boot ? boot : "");
        if (!store_owner_alive(&o)) {
            pids[n] = o.pid;
            dead[n++] = sqlite3_column_int64(s, 0);
        }
    }
    sqlite3_reset(s);
    if (n == 0)
        return STORE_OK;
    int recovered_before = st->recovered;
    int rc = store_exec(st->db, "BEGIN IMMEDIATE", err, errlen);
    for (int i = 0; i < n && !rc; i++) {
        char reason[160];
        snprintf(reason, sizeof reason, "owner process %lld is gone", (long long)pids[i]);
        rc = mark_one(st, dead[i], reason, err, errlen);
    }
    if (!rc)
        rc = store_exec(st->db, "COMMIT", err, errlen);
    /* their processes are gone, and with them the need for their ballasts */
    for (int i = 0; i < n && !rc; i++)
        store_run_reserve_release(st->path, dead[i]);
    if (rc) {
        sqlite3_exec(st->db, "ROLLBACK", NULL, NULL, NULL);
        st->recovered = recovered_before; /* none of them was marked after all */
    }
    return rc;
}

int store_mark_dead_runs(store_t *st, char *err, size_t errlen)
{
    if (st->read_only)
        return STORE_OK; /* nothing can be marked; the open said it is read-only */
    pthread_mutex_lock(&st->lock);
    int rc = store_mark_interrupted(st, err, errlen);
    pthread_mutex_unlock(&st->lock);
    return rc;
}
