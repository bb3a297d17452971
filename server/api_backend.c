/* api_backend.c — the API's seam onto the store, the experiment runner and the links.
 *
 * Holds the daemon's one store_t (shared by the HTTP threads and the runners: the
 * store serialises its calls, and sample cursors and writers have connections of
 * their own) and turns the catalogues (scenarios, airframes, serial ports) into JSON.
 * It also keeps the ends the store could not take (pending ends): a run this process
 * ran must never look queued or running once its runner is done with it. */
#include "api_backend.h"

#include <math.h>
#include <stdatomic.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "airframe.h"
#include "link.h"

static store_t *g_store;

store_t *bk_store(void)
{
    return g_store;
}

int bk_open(const char *db_path, char *err, size_t errlen)
{
    return store_open(&g_store, db_path, err, errlen) < 0 ? -1 : 0;
}

/* ---- pending ends ------------------------------------------------------------------ */

typedef struct pending {
    int64_t id;
    char status[16];
    char reason[256]; /* as it is to be stored */
    char why[160];    /* why the store refused it */
    struct pending *next;
} pending_t;

static pthread_mutex_t g_pending_mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_mutex_t g_retry_mu = PTHREAD_MUTEX_INITIALIZER; /* one retry at a time */
static pending_t *g_pending;
static double g_retried_s;

static double mono_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void pending_put(int64_t id, const char *status, const char *reason, const char *why)
{
    pthread_mutex_lock(&g_pending_mu);
    pending_t *p = g_pending;
    while (p && p->id != id)
        p = p->next;
    if (!p && (p = calloc(1, sizeof *p))) {
        p->id = id;
        p->next = g_pending;
        g_pending = p;
    }
    if (p) {
        snprintf(p->status, sizeof p->status, "%s", status);
        snprintf(p->reason, sizeof p->reason, "%s", reason ? reason : "");
        snprintf(p->why, sizeof p->why, "%s", why);
    }
    pthread_mutex_unlock(&g_pending_mu);
}

static void pending_drop(int64_t id)
{
    pthread_mutex_lock(&g_pending_mu);
    for (pending_t **pp = &g_pending; *pp; pp = &(*pp)->next)
        if ((*pp)->id == id) {
            pending_t *p = *pp;
            *pp = p->next;
            free(p);
            break;
        }
    pthread_mutex_unlock(&g_pending_mu);
}

bool bk_pending_end(int64_t id, char *status, size_t statuslen, char *reason,
                    size_t reasonlen)
{
    bool found = false;
    pthread_mutex_lock(&g_pending_mu);
    for (pending_t *p = g_pending; p; p = p->next)
        if (p->id == id) {
            snprintf(status, statuslen, "%s", p->status);
            snprintf(reason, reasonlen, "%s%s(not stored yet: %s)", p->reason,
                     p->reason[0] ? " " : "", p->why);
            found = true;
            break;
        }
    pthread_mutex_unlock(&g_pending_mu);
    return found;
}

static int write_status(int64_t id, store_status_t st, const char *reason, int tries,
                        char *err, size_t errlen);

/* One pending end written again: true when the store has it (or the row is gone). */
static bool store_pending(const pending_t *p)
{
    store_status_t st;
    char err[256];
    if (!g_store || store_status_parse(p->status, &st) < 0)
        return false;
    int rc = write_status(p->id, st, p->reason, 1, err, sizeof err);
    if (rc == STORE_OK || rc == STORE_NOT_FOUND) {
        if (rc == STORE_OK)
            fprintf(stderr, "hilbench serve: run %lld: its end (%s) is stored now\n",
                    (long long)p->id, p->status);
        return true;
    }
    pending_put(p->id, p->status, p->reason, err);
    return false;
}

void bk_retry_pending(bool force)
{
    pthread_mutex_lock(&g_pending_mu);
    bool any = g_pending != NULL;
    pthread_mutex_unlock(&g_pending_mu);
    if (!any)
        return;
    if (force)
        pthread_mutex_lock(&g_retry_mu);
    else if (pthread_mutex_trylock(&g_retry_mu))
        return; /* another thread is at it */
    double now = mono_s();
    if (force || now - g_retried_s >= 1.0) {
        g_retried_s = now;
        /* copied out: the writes happen without holding the list */
        pending_t copy[32];
        int n = 0;
        pthread_mutex_lock(&g_pending_mu);
        for (pending_t *p = g_pending; p && n < 32; p = p->next)
            copy[n++] = *p;
        pthread_mutex_unlock(&g_pending_mu);
        for (int i = 0; i < n; i++)
            if (store_pending(&copy[i]))
                pending_drop(copy[i].id);
    }
    pthread_mutex_unlock(&g_retry_mu);
}

/* The stored row still says queued or running: show the end this process holds. */
static void overlay_pending(json_t *e)
{
    const char *st = json_string_value(json_object_get(e, "status"));
    if (!st || (strcmp(st, "queued") && strcmp(st, "running")))
        return;
    char status[16], reason[600];
    if (!bk_pending_end(json_integer_value(json_object_get(e, "id")), status, sizeof status,
                        reason, sizeof reason))
        return;
    json_object_set_new(e, "stored_status", json_string(st)); /* before st is replaced */
    json_object_set_new(e, "status", json_string(status));
    json_object_set_new(e, "reason", json_string(reason));
}

void bk_close(void)
{
    bk_retry_pending(true); /* last chance; the next open marks it interrupted anyway */
    pthread_mutex_lock(&g_pending_mu);
    for (pending_t *p = g_pending; p; p = p->next)
        fprintf(stderr, "hilbench serve: run %lld: its end (%s: %s) is not stored (%s); "
                        "the next open marks it interrupted\n",
                (long long)p->id, p->status, p->reason, p->why);
    pthread_mutex_unlock(&g_pending_mu);
    store_close(g_store);
    g_store = NULL;
}

static json_t *num_or_null(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

static json_t *scenario_json(const scenario_t *sc)
{
    json_t *params = json_array();
    for (const scenario_param_t *p = sc->params; p && p->key; p++)
        json_array_append_new(
            params, json_pack("{s:s,s:o,s:s,s:s,s:o,s:o,s:b}", "key", p->key, "default",
                              num_or_null(p->default_value), "unit", p->unit ? p->unit : "",
                              "description", p->description ? p->description : "", "min",
                              num_or_null(p->min), "max", num_or_null(p->max), "integer",
                              p->integer));
    return json_pack("{s:s,s:s,s:s,s:b,s:f,s:o}", "name", sc->name, "description",
                     sc->description ? sc->description : "", "default_airframe",
                     sc->default_airframe ? sc->default_airframe : "", "closed_loop",
                     sc->closed_loop, "default_duration_s", sc->default_duration_s,
                     "params", params);
}

json_t *bk_scenarios(void)
{
    json_t *a = json_array();
    for (const scenario_t *const *sc = scenario_table; *sc; sc++)
        json_array_append_new(a, scenario_json(*sc));
    return a;
}

static json_t *airframe_summary(const char *name)
{
    airframe_t af;
    char err[256];
    if (airframe_load(name, &af, err, sizeof err))
        return json_pack("{s:s,s:s}", "name", name, "error", err);
    json_t *motors = json_array();
    for (int i = 0; i < AIRFRAME_MOTORS; i++)
        json_array_append_new(motors,
                              json_pack("{s:i,s:s,s:f,s:f,s:s}", "n", i + 1, "position",
                                        af.motor[i].position, "x_m", af.motor[i].x_m,
                                        "y_m", af.motor[i].y_m, "spin",
                                        af.motor[i].spin > 0 ? "ccw" : "cw"));
    return json_pack("{s:s,s:f,s:o,s:o,s:o}", "name", name, "mass_kg", af.mass_kg,
                     "esc_min_us", num_or_null(af.esc_min_us), "esc_max_us",
                     num_or_null(af.esc_max_us), "motors", motors);
}

json_t *bk_airframes(void)
{
    json_t *a = json_array();
    for (const char *const *n = airframe_builtin_names; *n; n++)
        json_array_append_new(a, airframe_summary(*n));
    return a;
}

json_t *bk_serial_ports(void)
{
    link_port_info_t ports[16];
    link_error_t lerr;
    json_t *a = json_array();
    int n = link_list_ports(ports, 16, &lerr);
    for (int i = 0; i < n && i < 16; i++) {
        char spec[300];
        snprintf(spec, sizeof spec, "serial:%.255s", ports[i].name);
        json_array_append_new(a, json_pack("{s:s,s:s,s:s,s:b}", "spec", spec, "path",
                                           ports[i].name, "description",
                                           ports[i].description, "console",
                                           ports[i].is_console));
    }
    return a;
}

int bk_validate(experiment_request_t *req, char *err, size_t errlen)
{
    return experiment_validate(req, err, errlen);
}

/* Set by bk_shutdown_begin (below, with the shutdown's other rules). */
static atomic_bool g_shutting_down;

int bk_create(const experiment_request_t *req, int64_t *id, char *err, size_t errlen)
{
    /* a start that arrives as the server shuts down would never run: refused before it
     * waits on the store (a held write lock: 5 s a try, which the shutdown would wait
     * out before it could stop the HTTP server) */
    if (atomic_load(&g_shutting_down)) {
        snprintf(err, errlen, "the server is shutting down");
        return -1;
    }
    json_t *params = json_object();
    for (int i = 0; i < req->n_params; i++)
        json_object_set_new(params, req->params[i].key, json_real(req->params[i].value));
    store_experiment_spec_t spec = {
        .scenario = req->scenario,
        .airframe = req->airframe,
        .board = req->board,
        .mode = req->mode == EXP_MODE_REALTIME ? "realtime" : "lockstep",
        .rate_hz = req->rate_hz,
        .duration_s = req->duration_s,
        .seed = req->seed,
        .props_off = req->props_off,
        .params = params,
    };
    /* A run writing rows as fast as it can may hold SQLite's write lock past the
     * busy timeout; a start request is worth a second and third try. */
    int rc = STORE_ERR;
    for (int attempt = 0; attempt < 3 && rc < 0; attempt++) {
        rc = store_experiment_create(g_store, &spec, id, err, errlen);
        if (rc < 0 && ((!strstr(err, "locked") && !strstr(err, "busy")) ||
                       atomic_load(&g_shutting_down)))
            break;
    }
    json_decref(params);
    if (rc == STORE_OK)
        bk_retry_pending(false); /* a write went through: there may be room for them */
    /* BAD_INPUT (the request was validated before): a store this process can only
     * read, which no retry mends */
    return rc == STORE_DISK_FULL ? 2 : rc == STORE_BAD_INPUT ? 3 : rc < 0 ? -1 : 0;
}

int bk_execute(int64_t id, const experiment_request_t *req, const experiment_hooks_t *hooks,
               char *status, size_t statuslen, char *err, size_t errlen)
{
    experiment_sinks_t sinks = {.store = g_store, .id = id, .hooks = *hooks};
    experiment_result_t result;
    memset(&result, 0, sizeof result);
    int rc = experiment_execute(req, &sinks, &result);
    snprintf(err, errlen, "%s", result.reason);
    snprintf(status, statuslen, "%s", exp_status_name(result.status));
    return rc;
}

/* ---- shutdown -------------------------------------------------------------------- */

/* At shutdown every end still to store (the queued runs', a running run's that its
 * runner could not store) gets at most one wait for another connection's write lock
 * between them: each write waits out the store's busy timeout (5 s) when the lock is
 * held, and one per run, tried three times as a request's are, kept `serve` 15 s a
 * queued run. Once one has found the lock held the rest are not tried: they are said
 * on stderr and left for the next open, which marks them interrupted. */
static atomic_bool g_locked_at_shutdown;

static bool is_lock_error(const char *err)
{
    return strstr(err, "locked") || strstr(err, "busy");
}

void bk_shutdown_begin(void)
{
    atomic_store(&g_shutting_down, true);
}

/* One status write, as a request makes it (tried again while a run's writer holds the
 * lock past the busy timeout) or, at shutdown, once and only while the lock has not
 * been found held. */
static int write_status(int64_t id, store_status_t st, const char *reason, int tries,
                        char *err, size_t errlen)
{
    bool shutting_down = atomic_load(&g_shutting_down);
    if (shutting_down && atomic_load(&g_locked_at_shutdown)) {
        snprintf(err, errlen, "another connection holds the store's write lock (not "
                              "waited for again at shutdown)");
        return STORE_ERR;
    }
    int rc = STORE_ERR;
    for (int attempt = 0; attempt < (shutting_down ? 1 : tries) && rc < 0; attempt++) {
        rc = store_experiment_set_status(g_store, id, st, reason, err, errlen);
        if (rc < 0 && !is_lock_error(err))
            break;
    }
    if (rc < 0 && shutting_down && is_lock_error(err))
        atomic_store(&g_locked_at_shutdown, true);
    return rc;
}

int bk_finish_unstarted(int64_t id, const char *status, const char *reason)
{
    store_status_t st;
    if (store_status_parse(status, &st) < 0)
        return -1;
    char err[256];
    int rc = write_status(id, st, reason, 3, err, sizeof err); /* see bk_create */
    if (rc == STORE_OK) {
        pending_drop(id);
        bk_retry_pending(false);
        return 0;
    }
    if (!atomic_load(&g_shutting_down)) /* at shutdown bk_close names what is left */
        fprintf(stderr, "hilbench serve: cannot mark run %lld %s: %s%s\n", (long long)id,
                status, err, rc == STORE_NOT_FOUND ? "" : " (kept in memory, tried again later)");
    if (rc != STORE_NOT_FOUND)
        pending_put(id, status, reason, err);
    return -1;
}

static int map_rc(int rc)
{
    return rc == STORE_NOT_FOUND ? 1 : rc == STORE_BAD_INPUT ? 2 : rc < 0 ? -1 : 0;
}

/* Runs of other processes on this store (`hilbench run --db` beside the daemon) whose
 * process died: marked interrupted as soon as someone looks (GET, a list, the live
 * view's polling of such a run), at most once a second, not only at the next open. */
static void mark_dead_runs(void)
{
    static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
    static double looked_s = -1e9;
    if (pthread_mutex_trylock(&mu))
        return; /* another thread is looking */
    double now = mono_s();
    if (now - looked_s >= 1.0) {
        looked_s = now;
        char err[256];
        store_mark_dead_runs(g_store, err, sizeof err); /* a busy store: next time */
    }
    pthread_mutex_unlock(&mu);
}

/* At shutdown (HTTP already stopped) only a runner reads a run: the one it was running
 * when the shutdown came. Found ended, its end was stored meanwhile, so the lock that
 * held the first shutdown write is free again and the ends left are worth a try. */
static void note_stored_end(const json_t *e)
{
    const char *st = json_string_value(json_object_get(e, "status"));
    if (atomic_load(&g_shutting_down) && st && strcmp(st, "queued") && strcmp(st, "running"))
        atomic_store(&g_locked_at_shutdown, false);
}

int bk_get(int64_t id, json_t **out, char *err, size_t errlen)
{
    bool shutting_down = atomic_load(&g_shutting_down);
    if (!shutting_down) { /* writes, which a held lock would keep waiting */
        bk_retry_pending(false);
        mark_dead_runs();
    }
    int rc = map_rc(store_experiment_get(g_store, id, out, err, errlen));
    if (rc == 0) {
        if (shutting_down)
            note_stored_end(*out);
        overlay_pending(*out);
    }
    return rc;
}

int bk_events(int64_t id, json_t **out, char *err, size_t errlen)
{
    return map_rc(store_experiment_events(g_store, id, out, err, errlen));
}

int bk_list(const store_list_query_t *q, json_t **out, char *err, size_t errlen)
{
    json_t *items = NULL;
    int64_t total = 0;
    bk_retry_pending(false);
    mark_dead_runs();
    int rc = store_experiment_list(g_store, q, &items, &total, err, errlen);
    if (rc < 0)
        return map_rc(rc);
    size_t i;
    json_t *e;
    json_array_foreach(items, i, e)
        overlay_pending(e);
    *out = json_pack("{s:o,s:I,s:I,s:I}", "experiments", items, "total", (json_int_t)total,
                     "limit", (json_int_t)q->limit, "offset", (json_int_t)q->offset);
    return 0;
}

void bk_mark_dead_now(void)
{
    if (atomic_load(&g_shutting_down))
        return; /* a write a held lock would keep waiting */
    char err[256];
    store_mark_dead_runs(g_store, err, sizeof err); /* a busy store: the next look */
}

int bk_delete(int64_t id, char *err, size_t errlen)
{
    char status[16], reason[600];
    if (bk_pending_end(id, status, sizeof status, reason, sizeof reason)) {
        bk_retry_pending(true); /* its end goes first: the store deletes only ended runs */
        if (bk_pending_end(id, status, sizeof status, reason, sizeof reason)) {
            snprintf(err, errlen, "experiment %lld ended %s, but its end cannot be stored "
                     "yet (%s): it can be deleted once there is room", (long long)id,
                     status, reason);
            return 4;
        }
    }
    /* a run whose owner died is marked first, unthrottled: "stop it first" would send
     * the user to a stop that cannot work (its process is gone) */
    bk_mark_dead_now();
    int rc = store_experiment_delete(g_store, id, err, errlen);
    if (rc == STORE_OK)
        pending_drop(id);
    bool mine = true;
    char owner_err[256];
    if (rc == STORE_BUSY &&
        store_experiment_owned_here(g_store, id, &mine, owner_err, sizeof owner_err) == 0 &&
        !mine)
        snprintf(err, errlen, "experiment %lld is being run by another process on this store "
                 "(a hilbench run beside this server): stop it there, then delete it",
                 (long long)id);
    /* BAD_INPUT: a store this process can only read (store_refuse_write) */
    return rc == STORE_BUSY || rc == STORE_BAD_INPUT ? 3 : rc == STORE_DISK_FULL ? 4 : map_rc(rc);
}

int bk_samples(int64_t id, const char *fields, int64_t max_points, json_t **out,
               char *err, size_t errlen)
{
    return map_rc(store_samples_columns(g_store, id, fields, max_points, out, err, errlen));
}
