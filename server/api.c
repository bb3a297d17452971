/* api.c — routes /api/ requests and answers the catalogue and experiment endpoints.
 *
 * Every answer is JSON; every refusal is a 4xx with {"error"} that names what was
 * wrong (a 5xx only when the store itself fails; 507 when the disk is full, where a
 * retry cannot help until room is made). A finished experiment never changes
 * again, so its JSON text is cached (and dropped on delete): that keeps
 * GET /api/experiments/ID off SQLite for the common case of a page polling past runs.
 * Queued and running experiments are read fresh and carry their place in line and
 * live progress. */
#include "api.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api_backend.h"
#include "link.h"
#include "queue.h"
#include "version.h"

static api_config_t g_cfg;
static char *g_scenarios_text, *g_airframes_text, *g_gains_text;
static struct timespec g_started;

/* ---- cache of finished experiments ---------------------------------------------- */

#define CACHE_SLOTS 1024
static struct { int64_t id; char *text; } g_cache[CACHE_SLOTS];
static pthread_rwlock_t g_cache_lock = PTHREAD_RWLOCK_INITIALIZER;

/* Counts deletions. A reader takes it before it reads the store and caches what it
 * read only if no deletion came in between: otherwise a GET that read a run just
 * before its DELETE committed would put the deleted run back in the cache. */
static atomic_uint_fast64_t g_deletions;

static uint64_t cache_generation(void)
{
    return atomic_load(&g_deletions);
}

static bool cache_send(struct MHD_Connection *c, int64_t id, enum MHD_Result *ret)
{
    bool hit = false;
    pthread_rwlock_rdlock(&g_cache_lock);
    unsigned slot = (unsigned)((uint64_t)id % CACHE_SLOTS);
    if (g_cache[slot].id == id && g_cache[slot].text) {
        *ret = http_send(c, 200, "application/json", g_cache[slot].text,
                         strlen(g_cache[slot].text), true);
        hit = true;
    }
    pthread_rwlock_unlock(&g_cache_lock);
    return hit;
}

static void cache_put(int64_t id, const char *text, uint64_t read_generation)
{
    char *copy = strdup(text);
    if (!copy)
        return;
    pthread_rwlock_wrlock(&g_cache_lock);
    if (cache_generation() != read_generation) {
        pthread_rwlock_unlock(&g_cache_lock);
        free(copy);
        return;
    }
    unsigned slot = (unsigned)((uint64_t)id % CACHE_SLOTS);
    free(g_cache[slot].text);
    g_cache[slot].id = id;
    g_cache[slot].text = copy;
    pthread_rwlock_unlock(&g_cache_lock);
}

static void cache_drop(int64_t id)
{
    pthread_rwlock_wrlock(&g_cache_lock);
    atomic_fetch_add(&g_deletions, 1);
    unsigned slot = (unsigned)((uint64_t)id % CACHE_SLOTS);
    if (g_cache[slot].id == id) {
        free(g_cache[slot].text);
        g_cache[slot].text = NULL;
        g_cache[slot].id = 0;
    }
    pthread_rwlock_unlock(&g_cache_lock);
}

static void samples_cache_drop(int64_t id);

static bool status_is_final(const char *s)
{
    return s && (!strcmp(s, "done") || !strcmp(s, "aborted") || !strcmp(s, "failed") ||
                 !strcmp(s, "interrupted"));
}

/* ---- boards ----------------------------------------------------------------------- */

static bool is_serial_spec(const char *b)
{
    return !strncmp(b, "serial:", 7);
}

static bool board_configured(const char *board)
{
    for (int i = 0; i < g_cfg.n_boards; i++)
        if (!strcmp(board, g_cfg.boards[i]))
            return true;
    return false;
}

bool api_board_allowed(const char *board, bool *is_serial)
{
    *is_serial = is_serial_spec(board);
    if (!strcmp(board, "none") || board_configured(board))
        return true;
    if (!*is_serial)
        return false;
    /* A serial port this machine has, at any baud: serial:PATH or serial:PATH@BAUD. */
    json_t *ports = bk_serial_ports();
    size_t i;
    json_t *p;
    bool found = false;
    json_array_foreach(ports, i, p) {
        const char *spec = json_string_value(json_object_get(p, "spec"));
        size_t n = strlen(spec);
        if (!strncmp(board, spec, n) && (board[n] == '\0' || board[n] == '@'))
            found = true;
    }
    json_decref(ports);
    return found;
}

static json_t *board_json(const char *spec, const char *kind, const char *description,
                          bool console)
{
    int64_t running = 0;
    int waiting = 0;
    queue_board_load(spec, &running, &waiting);
    return json_pack("{s:s,s:s,s:s,s:b,s:o,s:i,s:b}", "spec", spec, "kind", kind,
                     "description", description, "props_off_required",
                     experiment_board_is_real(spec), "running",
                     running ? json_integer(running) : json_null(), "waiting", waiting,
                     "console", console);
}

static const char *board_kind(const char *spec)
{
    if (!strcmp(spec, "virtual"))
        return "virtual";
    if (!strncmp(spec, "tcp:", 4))
        return "tcp";
    if (is_serial_spec(spec))
        return "serial";
    return "other";
}

static enum MHD_Result get_boards(const http_req_t *req)
{
    json_t *a = json_array();
    json_array_append_new(a, board_json("none", "none",
                                        "software in the loop: the flight code on the host",
                                        false));
    for (int i = 0; i < g_cfg.n_boards; i++) {
        const char *spec = g_cfg.boards[i];
        const char *kind = board_kind(spec);
        const char *desc = !strcmp(kind, "virtual")
                               ? "the firmware on a simulated ATmega2560 (simavr)"
                               : "the board this bench drives";
        json_array_append_new(a, board_json(spec, kind, desc, false));
    }
    json_t *ports = bk_serial_ports();
    size_t i;
    json_t *p;
    json_array_foreach(ports, i, p) {
        const char *spec = json_string_value(json_object_get(p, "spec"));
        if (board_configured(spec))
            continue;
        const char *d = json_string_value(json_object_get(p, "description"));
        bool console = json_is_true(json_object_get(p, "console"));
        char desc[400];
        snprintf(desc, sizeof desc, "%s%s", d && *d ? d : "serial port",
                 console ? " (the kernel's console: not for a board)" : "");
        json_array_append_new(a, board_json(spec, "serial", desc, console));
    }
    json_decref(ports);
    return http_send_json(req->conn, 200, json_pack("{s:o}", "boards", a));
}

/* ---- simple endpoints ------------------------------------------------------------- */

static enum MHD_Result get_health(const http_req_t *req)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    char body[160];
    int n = snprintf(body, sizeof body, "{\"ok\":true,\"version\":\"%s\",\"uptime_s\":%ld}",
                     hilbench_version(), (long)(now.tv_sec - g_started.tv_sec));
    return http_send(req->conn, 200, "application/json", body, (size_t)n, true);
}

static enum MHD_Result send_text(const http_req_t *req, const char *text)
{
    return http_send(req->conn, 200, "application/json", text, strlen(text), true);
}

/* ---- experiments ----------------------------------------------------------------- */

static enum MHD_Result queue_full(const http_req_t *req, const char *board)
{
    return http_send_error(req->conn, 429, "the queue of board %.200s is full: %d runs "
                                           "already wait; try again when one has run, or "
                                           "cancel one", board, QUEUE_MAX_WAITING);
}

static enum MHD_Result post_experiment(const http_req_t *req)
{
    experiment_request_t er;
    char err[512];
    if (api_parse_request(req->body, req->body_len, &er, err, sizeof err))
        return http_send_error(req->conn, 400, "%s", err);
    bool serial = false;
    if (!api_board_allowed(er.board, &serial))
        return http_send_error(req->conn, 400,
                               "unknown board '%.200s' (GET /api/boards lists this bench's)",
                               er.board);
    if (experiment_board_is_real(er.board) && !er.props_off)
        return http_send_error(req->conn, 400, "board %.200s is a real board: confirm that "
                                               "the propellers are off (\"props_off\": true)",
                               er.board);
    if (bk_validate(&er, err, sizeof err))
        return http_send_error(req->conn, 400, "%s", err);
    int64_t running = 0;
    int waiting = 0;
    queue_board_load(er.board, &running, &waiting);
    if (waiting >= QUEUE_MAX_WAITING)
        return queue_full(req, er.board);
    int64_t id = 0;
    /* a run's row and its place in line under one lock: first come (the lower id),
     * first served, however many requests arrive at once */
    static pthread_mutex_t submit_mu = PTHREAD_MUTEX_INITIALIZER;
    pthread_mutex_lock(&submit_mu);
    int crc = bk_create(&er, &id, err, sizeof err);
    int qrc = crc ? 0 : queue_submit(id, &er, err, sizeof err);
    int place = crc || qrc ? -1 : queue_place(id); /* as it stood when it joined */
    pthread_mutex_unlock(&submit_mu);
    if (crc == 2) /* waiting would not help: room must be made first */
        return http_send_error(req->conn, 507, "%s", err);
    if (crc == 3) /* nor here: the store is read-only */
        return http_send_error(req->conn, 409, "%s", err);
    if (crc)
        return http_send_error(req->conn, 503, "could not store the experiment now (%s); "
                                               "try again", err);
    if (qrc == QUEUE_FULL) { /* filled up meanwhile: the row goes again */
        bk_finish_unstarted(id, "failed", err);
        bk_delete(id, err, sizeof err);
        return queue_full(req, er.board);
    }
    if (qrc) { /* shutting down, or out of threads: refused, so nothing is kept */
        char why[512];
        snprintf(why, sizeof why, "%s", err);
        bk_finish_unstarted(id, "failed", why);
        bk_delete(id, err, sizeof err);
        return http_send_error(req->conn, 503, "%s", why);
    }
    json_t *j = json_pack("{s:I,s:s,s:s,s:i}", "id", (json_int_t)id, "status",
                          place == 0 ? "running" : "queued", "board", er.board, "place",
                          place < 0 ? 0 : place);
    return http_send_json(req->conn, 201, j);
}

#define LIST_MAX_ARGS 64 /* far more than the filters there are */

typedef struct list_args {
    store_list_query_t q;
    const char *given[LIST_MAX_ARGS]; /* each filter as the query spelled it */
    char canonical[LIST_MAX_ARGS][96]; /* ...and as the store names it */
    int n;
    char err[256];
    bool bad;
} list_args_t;

/* Two spellings of one filter (min_rms_error and metric.rms_error.min) are refused
 * like one key given twice (http.c): the store would keep one of them, a guess. */
static bool list_arg_again(list_args_t *a, const char *given, const char *canonical)
{
    for (int i = 0; i < a->n; i++)
        if (!strcmp(a->canonical[i], canonical)) {
            snprintf(a->err, sizeof a->err, "the query arguments '%.80s' and '%.80s' are "
                     "the same filter: give one", a->given[i], given);
            return true;
        }
    if (a->n < LIST_MAX_ARGS) {
        a->given[a->n] = given;
        snprintf(a->canonical[a->n++], sizeof a->canonical[0], "%s", canonical);
    }
    return false;
}

static enum MHD_Result list_arg(void *cls, enum MHD_ValueKind kind, const char *key,
                                const char *value)
{
    (void)kind;
    list_args_t *a = cls;
    if (a->bad)
        return MHD_NO;
    if (!key[0])
        return MHD_YES; /* ?a=1&&b=2: nothing between the two '&' (http.c skips it too) */
    const char *given = key;
    char mapped[96];
    /* metric.NAME.min / metric.NAME.max are spelled min_NAME / max_NAME in the store. */
    size_t n = strlen(key);
    if (!strncmp(key, "metric.", 7) && n > 11 &&
        (!strcmp(key + n - 4, ".min") || !strcmp(key + n - 4, ".max")) && n < 80) {
        snprintf(mapped, sizeof mapped, "%s_%.*s", key + n - 3, (int)(n - 11), key + 7);
        key = mapped;
    }
    if (list_arg_again(a, given, key)) {
        a->bad = true;
        return MHD_NO;
    }
    if (store_list_query_set(&a->q, key, value ? value : "", a->err, sizeof a->err) < 0) {
        a->bad = true;
        return MHD_NO;
    }
    return MHD_YES;
}

/* The rows the store still calls queued whose run has begun here (place 0: its board
 * is busy with its set-up, so the list shows it running): a status filter must count
 * them as running too, or ?status=running would miss a run the list calls running. */
static int note_running_ids(store_list_query_t *q, char *err, size_t errlen)
{
    store_list_query_t queued;
    store_list_query_init(&queued);
    snprintf(queued.status, sizeof queued.status, "queued");
    snprintf(queued.board, sizeof queued.board, "%s", q->board);
    queued.limit = 1000;
    json_t *items = NULL;
    int64_t total = 0;
    if (store_experiment_list(bk_store(), &queued, &items, &total, err, errlen) < 0)
        return -1;
    size_t i;
    json_t *e;
    json_array_foreach(items, i, e) {
        int64_t id = json_integer_value(json_object_get(e, "id"));
        if (q->n_running_ids < STORE_LIST_MAX_RUNNING_IDS && queue_place(id) == 0)
            q->running_ids[q->n_running_ids++] = id;
    }
    json_decref(items);
    return 0;
}

static enum MHD_Result list_experiments(const http_req_t *req)
{
    list_args_t a = {.n = 0, .bad = false};
    store_list_query_init(&a.q);
    MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, list_arg, &a);
    if (a.bad)
        return http_send_error(req->conn, 400, "%s", a.err);
    json_t *out = NULL;
    char err[256];
    if (a.q.status[0] && note_running_ids(&a.q, err, sizeof err))
        return http_send_error(req->conn, 500, "%s", err);
    int rc = bk_list(&a.q, &out, err, sizeof err);
    if (rc == 2)
        return http_send_error(req->conn, 400, "%s", err);
    if (rc)
        return http_send_error(req->conn, 500, "%s", err);
    /* Runs in line carry their place, as on the run's own page. */
    size_t i;
    json_t *e;
    json_array_foreach(json_object_get(out, "experiments"), i, e) {
        const char *st = json_string_value(json_object_get(e, "status"));
        if (st && !status_is_final(st)) {
            int64_t id = json_integer_value(json_object_get(e, "id"));
            int place = queue_place(id);
            json_object_set_new(e, "place", place >= 0 ? json_integer(place) : json_null());
            if (place == 0)
                json_object_set_new(e, "status", json_string("running"));
        }
    }
    return http_send_json(req->conn, 200, out);
}

/* No body, or a JSON object with nothing in it (what the page sends). */
static bool empty_body(const http_req_t *req)
{
    if (!req->body || req->body_len == 0)
        return true;
    json_error_t e;
    json_t *j = json_loadb(req->body, req->body_len, JSON_REJECT_DUPLICATES, &e);
    bool empty = j && json_is_object(j) && json_object_size(j) == 0;
    json_decref(j);
    return empty;
}

bool api_fetch_experiment(const http_req_t *req, int64_t id, json_t **j, enum MHD_Result *ret)
{
    char err[256];
    *j = NULL;
    int rc = bk_get(id, j, err, sizeof err);
    if (rc == 0)
        return true;
    *ret = rc == 1 ? http_send_error(req->conn, 404, "no experiment %lld", (long long)id)
                   : http_send_error(req->conn, 500, "%s", err);
    return false;
}

static enum MHD_Result get_experiment(const http_req_t *req, int64_t id)
{
    enum MHD_Result ret;
    if (cache_send(req->conn, id, &ret))
        return ret;
    uint64_t generation = cache_generation();
    json_t *j;
    if (!api_fetch_experiment(req, id, &j, &ret))
        return ret;
    const char *st = json_string_value(json_object_get(j, "status"));
    live_t *l = queue_live_acquire(id);
    if (l) {
        live_snapshot_t s;
        live_snapshot(l, &s);
        queue_live_release(l);
        if (!s.ended) {
            json_object_set_new(j, "place", json_integer(s.place));
            /* Its board is busy with it even while it boots (before the store says
             * running): show it as running. */
            if (s.place == 0) {
                json_object_set_new(j, "status", json_string("running"));
                json_object_set_new(j, "progress", json_real(s.progress));
            }
            /* what its board's set-up does now, until the first step */
            json_object_set_new(j, "stage", s.place == 0 && s.stage[0]
                                                ? json_string(s.stage) : json_null());
        }
    } else if (status_is_final(st) && !json_object_get(j, "stored_status")) {
        /* (an end not stored yet is shown, not cached: the stored one may differ) */
        char *text = http_json_text(j);
        if (text) {
            cache_put(id, text, generation);
            free(text);
        }
    }
    return http_send_json(req->conn, 200, j);
}

/* A row of this process that no queue holds (its runner is done with it) and the
 * store still says queued or running: stopping it ends it, as `aborted` unless an end
 * is already pending; the answer is that end (with its "not stored yet" if so). */
static bool owned_here(int64_t id)
{
    bool mine = false;
    char err[256];
    return store_experiment_owned_here(bk_store(), id, &mine, err, sizeof err) == 0 && mine &&
           queue_place(id) < 0;
}

static enum MHD_Result stop_unheld(const http_req_t *req, int64_t id, json_t *j)
{
    char status[16], reason[600];
    if (!json_object_get(j, "stored_status"))
        bk_finish_unstarted(id, "aborted", "stopped: no runner held it");
    json_decref(j);
    enum MHD_Result ret;
    if (!api_fetch_experiment(req, id, &j, &ret))
        return ret;
    if (bk_pending_end(id, status, sizeof status, reason, sizeof reason) ||
        status_is_final(json_string_value(json_object_get(j, "status")))) {
        cache_drop(id);
        ret = http_send_json(req->conn, 200, json_pack("{s:I,s:O?,s:O?}", "id", (json_int_t)id,
                                                       "status", json_object_get(j, "status"),
                                                       "reason", json_object_get(j, "reason")));
    } else {
        ret = http_send_error(req->conn, 500, "experiment %lld could not be ended", (long long)id);
    }
    json_decref(j);
    return ret;
}

static enum MHD_Result stop_experiment(const http_req_t *req, int64_t id)
{
    queue_stop_t r = queue_stop(id);
    if (r == QUEUE_STOPPING)
        return http_send_json(req->conn, 202, json_pack("{s:I,s:s}", "id", (json_int_t)id,
                                                        "status", "stopping"));
    if (r == QUEUE_CANCELLED)
        return http_send_json(req->conn, 200, json_pack("{s:I,s:s,s:s}", "id",
                                                        (json_int_t)id, "status", "aborted",
                                                        "reason",
                                                        "cancelled before it started"));
    json_t *j;
    enum MHD_Result ret;
    if (!api_fetch_experiment(req, id, &j, &ret))
        return ret;
    const char *st = json_string_value(json_object_get(j, "status"));
    if (json_object_get(j, "stored_status") || (st && !status_is_final(st) && owned_here(id)))
        return stop_unheld(req, id, j);
    if (st && !status_is_final(st)) {
        /* another process's run: if that process died, it is interrupted now, and the
         * answer says so rather than "stop it there" */
        bk_mark_dead_now();
        json_decref(j);
        if (!api_fetch_experiment(req, id, &j, &ret))
            return ret;
        st = json_string_value(json_object_get(j, "status"));
    }
    if (st && !status_is_final(st))
        ret = http_send_error(req->conn, 409, "experiment %lld is %s in another process on "
                                              "this store (a hilbench run beside this "
                                              "server): stop it there",
                              (long long)id, st);
    else
        ret = http_send_error(req->conn, 409, "experiment %lld is not running (status %s)",
                              (long long)id, st ? st : "unknown");
    json_decref(j);
    return ret;
}

static enum MHD_Result delete_experiment(const http_req_t *req, int64_t id)
{
    int place = queue_place(id);
    if (place >= 0)
        return http_send_error(req->conn, 409, "experiment %lld is %s: %s it first (POST "
                                               "/api/experiments/%lld/stop)",
                               (long long)id, place == 0 ? "running" : "queued",
                               place == 0 ? "stop" : "cancel", (long long)id);
    char err[256];
    int rc = bk_delete(id, err, sizeof err);
    if (rc == 0 || rc == 1) { /* gone from the store: gone from the caches too */
        cache_drop(id);
        samples_cache_drop(id);
    }
    if (rc == 1)
        return http_send_error(req->conn, 404, "no experiment %lld", (long long)id);
    if (rc == 3)
        return http_send_error(req->conn, 409, "%s", err);
    if (rc == 4)
        return http_send_error(req->conn, 507, "%s", err);
    if (rc)
        return http_send_error(req->conn, 500, "%s", err);
    return http_send_json(req->conn, 200, json_pack("{s:I}", "deleted", (json_int_t)id));
}

/* Downsampled samples of a finished run never change either: the last few answers
 * are kept whole (a page reload, a compare view, several students on one run). */
#define SAMPLES_CACHE_SLOTS 8
static struct {
    int64_t id;
    char key[600];
    char *text;
    size_t len;
    uint64_t used;
} g_scache[SAMPLES_CACHE_SLOTS];
static uint64_t g_scache_clock;
static pthread_mutex_t g_scache_lock = PTHREAD_MUTEX_INITIALIZER;

static bool samples_cache_send(struct MHD_Connection *c, int64_t id, const char *key,
                               enum MHD_Result *ret)
{
    bool hit = false;
    pthread_mutex_lock(&g_scache_lock);
    for (int i = 0; i < SAMPLES_CACHE_SLOTS && !hit; i++)
        if (g_scache[i].text && g_scache[i].id == id && !strcmp(g_scache[i].key, key)) {
            g_scache[i].used = ++g_scache_clock;
            *ret = http_send(c, 200, "application/json", g_scache[i].text, g_scache[i].len, true);
            hit = true;
        }
    pthread_mutex_unlock(&g_scache_lock);
    return hit;
}

static void samples_cache_put(int64_t id, const char *key, char *text, size_t len,
                              uint64_t read_generation)
{
    pthread_mutex_lock(&g_scache_lock);
    if (cache_generation() != read_generation) {
        pthread_mutex_unlock(&g_scache_lock);
        free(text);
        return;
    }
    int victim = 0;
    for (int i = 1; i < SAMPLES_CACHE_SLOTS; i++)
        if (g_scache[i].used < g_scache[victim].used)
            victim = i;
    free(g_scache[victim].text);
    g_scache[victim].id = id;
    snprintf(g_scache[victim].key, sizeof g_scache[victim].key, "%s", key);
    g_scache[victim].text = text;
    g_scache[victim].len = len;
    g_scache[victim].used = ++g_scache_clock;
    pthread_mutex_unlock(&g_scache_lock);
}

static void samples_cache_drop(int64_t id)
{
    pthread_mutex_lock(&g_scache_lock);
    atomic_fetch_add(&g_deletions, 1);
    for (int i = 0; i < SAMPLES_CACHE_SLOTS; i++)
        if (g_scache[i].id == id) {
            free(g_scache[i].text);
            g_scache[i].text = NULL;
            g_scache[i].id = 0;
        }
    pthread_mutex_unlock(&g_scache_lock);
}

static bool run_is_final(int64_t id)
{
    store_status_t st;
    char err[128];
    if (queue_place(id) >= 0 || store_experiment_get_status(bk_store(), id, &st, err, sizeof err) < 0)
        return false;
    return st != STORE_QUEUED && st != STORE_RUNNING;
}

/* How many values (points times fields, t_s included) a request would get: every
 * row unless max_points is smaller. A running run is counted at the rows it will have.
 * -1 with err for a list the store would refuse. */
static int count_fields(const char *fields, char *err, size_t errlen)
{
    int col[SAMPLE_NCOLS], nf = 0;
    if (store_samples_fields(fields, col, &nf, err, errlen) < 0)
        return -1;
    return nf + 1; /* t_s always comes with them */
}

typedef struct samples_job {
    int64_t id, max_points;
    char *fields;
    char key[600];
    bool cacheable;
    uint64_t generation; /* cache_generation() before the store was read */
} samples_job_t;

static void samples_job_free(void *arg)
{
    samples_job_t *j = arg;
    free(j->fields);
    free(j);
}

static void samples_work(void *arg, http_answer_t *out)
{
    samples_job_t *j = arg;
    json_t *o = NULL;
    char err[256];
    int rc = bk_samples(j->id, j->fields, j->max_points, &o, err, sizeof err);
    if (rc == 1)
        return http_answer_error(out, 404, "no experiment %lld", (long long)j->id);
    if (rc == 2)
        return http_answer_error(out, 400, "%s", err);
    if (rc)
        return http_answer_error(out, 500, "%s", err);
    char *text = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));
    json_decref(o);
    if (!text)
        return http_answer_error(out, 500, "could not encode the samples");
    out->status = 200;
    out->len = strlen(text);
    out->body = text;
    if (j->cacheable && out->len <= API_SAMPLES_CACHE_MAX_BYTES) {
        char *copy = malloc(out->len + 1);
        if (copy) {
            memcpy(copy, text, out->len + 1);
            samples_cache_put(j->id, j->key, copy, out->len, j->generation);
        }
    }
}

/* The run's rows, and for a run not yet ended the rows it is planned to have
 * (duration_s x rate_hz steps rounded, as run.c counts them, one row each; *planned
 * says the count is that). */
static int64_t rows_bound(const json_t *e, bool *planned_out)
{
    int64_t rows = json_integer_value(json_object_get(e, "samples"));
    const char *st = json_string_value(json_object_get(e, "status"));
    *planned_out = false;
    if (!status_is_final(st)) {
        double planned = json_number_value(json_object_get(e, "duration_s")) *
                         json_number_value(json_object_get(e, "rate_hz"));
        if (planned > (double)rows) {
            rows = planned < 1e12 ? (int64_t)llround(planned) : INT64_MAX / 2;
            *planned_out = true;
        }
    }
    return rows;
}

static enum MHD_Result get_samples(const http_req_t *req, int64_t id)
{
    static const char *const args[] = {"fields", "max_points", NULL};
    enum MHD_Result refused;
    if (!http_args_known(req, args, "GET /api/experiments/ID/samples", &refused))
        return refused;
    const char *fields = http_arg(req, "fields");
    const char *mp = http_arg(req, "max_points");
    int64_t max_points = 2000;
    if (mp) {
        char *end;
        errno = 0;
        long long v = strtoll(mp, &end, 10);
        if (!*mp || *end || errno || v < 0 || v > API_SAMPLES_MAX_POINTS)
            return http_send_error(req->conn, 400, "max_points must be a whole number from "
                                                   "2 to %d, or 0 (every row, for a run of "
                                                   "up to %d rows); samples.csv and "
                                                   "export.json have every row of any run",
                                   API_SAMPLES_MAX_POINTS, API_SAMPLES_MAX_POINTS);
        max_points = v;
    }
    /* fields= names no field, as an empty item (",alt_m", " ") does not: refused alike
     * (every field is fields left out), where the store would take "" for all */
    if (fields && !*fields)
        return http_send_error(req->conn, 400, "the field list '' has an empty item: name "
                                               "the fields (fields=alt_m,roll_rad), or leave "
                                               "fields out for all of them");
    if (fields && strlen(fields) >= 1000)
        return http_send_error(req->conn, 400, "the field list is too long");
    char key[600];
    uint64_t generation = cache_generation();
    bool cacheable = (!fields || strlen(fields) < 500) && run_is_final(id);
    snprintf(key, sizeof key, "%lld|%.500s", (long long)max_points, fields ? fields : "*");
    enum MHD_Result ret;
    if (cacheable && samples_cache_send(req->conn, id, key, &ret))
        return ret;
    json_t *e;
    if (!api_fetch_experiment(req, id, &e, &ret))
        return ret;
    bool planned = false;
    int64_t rows = rows_bound(e, &planned);
    json_decref(e);
    char err[320];
    int nf = count_fields(fields, err, sizeof err);
    if (nf < 0)
        return http_send_error(req->conn, 400, "%s", err);
    int64_t points = max_points > 0 && max_points < rows ? max_points : rows;
    if (max_points == 0 && rows > API_SAMPLES_MAX_POINTS)
        return http_send_error(req->conn, 400, "run %lld %s %lld rows: every row "
                               "(max_points=0) is answered for runs of up to %d rows; ask "
                               "for max_points of at most %d, or download samples.csv or "
                               "export.json, which stream every row",
                               (long long)id, planned ? "will have" : "has", (long long)rows,
                               API_SAMPLES_MAX_POINTS,
                               API_SAMPLES_MAX_POINTS);
    if (points * nf > API_SAMPLES_MAX_VALUES)
        return http_send_error(req->conn, 400, "%lld points of %d fields is more than the "
                               "%d values one samples answer holds: ask for fewer fields or "
                               "points (max_points=%lld), or download samples.csv or "
                               "export.json, which stream every row",
                               (long long)points, nf, API_SAMPLES_MAX_VALUES,
                               (long long)(API_SAMPLES_MAX_VALUES / nf));
    samples_job_t *j = calloc(1, sizeof *j);
    if (!j || (fields && !(j->fields = strdup(fields)))) {
        free(j);
        return http_send_error(req->conn, 503, "out of memory");
    }
    j->id = id;
    j->max_points = max_points;
    j->cacheable = cacheable;
    j->generation = generation;
    snprintf(j->key, sizeof j->key, "%s", key);
    return http_defer(req, samples_work, j, samples_job_free);
}

/* ---- routing --------------------------------------------------------------------- */

static bool parse_id(const char *s, size_t n, int64_t *id)
{
    if (n == 0 || n > 15)
        return false;
    int64_t v = 0;
    for (size_t i = 0; i < n; i++) {
        if (!isdigit((unsigned char)s[i]))
            return false;
        v = v * 10 + (s[i] - '0');
    }
    *id = v;
    return v > 0;
}

static enum MHD_Result not_allowed(const http_req_t *req, const char *allow)
{
    return http_send_not_allowed(req->conn, allow, req->method, req->url);
}

#define ALLOW_READ "GET, HEAD"

static enum MHD_Result takes_no_fields(const http_req_t *req, const char *what)
{
    return http_send_error(req->conn, 400, "%s takes no fields: send no body or {}", what);
}

/* An endpoint without arguments names an unknown one rather than ignore it: as with
 * samples and the list, a misspelt or misplaced argument (?fields= on export.json) must
 * not look as if it had been applied. */
static bool takes_no_args(const http_req_t *req, enum MHD_Result *ret)
{
    static const char *const none[] = {NULL};
    char what[1100];
    snprintf(what, sizeof what, "%s %.1000s", req->method, req->url);
    return http_args_known(req, none, what, ret);
}

static enum MHD_Result route_experiment(const http_req_t *req, const char *rest)
{
    const char *slash = strchr(rest, '/');
    size_t n = slash ? (size_t)(slash - rest) : strlen(rest);
    int64_t id;
    if (!parse_id(rest, n, &id))
        return http_send_error(req->conn, 404, "no experiment '%.*s'", (int)(n < 40 ? n : 40),
                               rest);
    const char *sub = slash ? slash + 1 : "";
    if (slash && !*sub) /* the one '/' a path may end in is gone already (api_handle) */
        return http_send_error(req->conn, 404, "no such endpoint: %.200s", req->url);
    bool get = !strcmp(req->method, "GET") || !strcmp(req->method, "HEAD");
    enum MHD_Result refused;
    static const char *const plain[] = {"", "stop", "samples.csv", "export.json", "live", NULL};
    for (int i = 0; plain[i]; i++)
        if (!strcmp(sub, plain[i]) && !takes_no_args(req, &refused))
            return refused;
    if (!*sub) {
        if (get)
            return get_experiment(req, id);
        if (!strcmp(req->method, "DELETE"))
            return empty_body(req) ? delete_experiment(req, id) : takes_no_fields(req, "DELETE /api/experiments/ID");
        return not_allowed(req, "GET, HEAD, DELETE");
    }
    if (!strcmp(sub, "stop")) {
        if (strcmp(req->method, "POST"))
            return not_allowed(req, "POST");
        return empty_body(req) ? stop_experiment(req, id)
                               : takes_no_fields(req, "POST /api/experiments/ID/stop");
    }
    static const char *const readable[] = {"samples", "samples.csv", "export.json", "live", NULL};
    bool known = false;
    for (int i = 0; readable[i]; i++)
        known |= !strcmp(sub, readable[i]);
    if (known && !get)
        return not_allowed(req, ALLOW_READ);
    if (!strcmp(sub, "samples"))
        return get_samples(req, id);
    if (!strcmp(sub, "samples.csv"))
        return api_export_serve(req, id, "csv");
    if (!strcmp(sub, "export.json"))
        return api_export_serve(req, id, "json");
    if (!strcmp(sub, "live"))
        return api_live_serve(req, id);
    return http_send_error(req->conn, 404, "no such endpoint: %.200s", req->url);
}

enum MHD_Result api_handle(const http_req_t *req)
{
    const char *p = req->url[4] == '/' ? req->url + 5 : "";
    /* Any path may end in one '/' (/api/health/, /api/experiments/1/samples/): it is
     * the path without it. A second one is not. */
    char bare[1024];
    size_t n = strlen(p);
    if (n && p[n - 1] == '/') {
        if (n > sizeof bare)
            return http_send_error(req->conn, 404, "no such endpoint: %.200s", req->url);
        memcpy(bare, p, n - 1);
        bare[n - 1] = '\0';
        p = bare;
    }
    bool get = !strcmp(req->method, "GET") || !strcmp(req->method, "HEAD");
    enum MHD_Result refused;
    static const char *const plain[] = {"health", "scenarios", "airframes", "gains", "boards", NULL};
    for (int i = 0; plain[i]; i++)
        if (!strcmp(p, plain[i]) && !takes_no_args(req, &refused))
            return refused;
    if (!strcmp(p, "health"))
        return get ? get_health(req) : not_allowed(req, ALLOW_READ);
    if (!strcmp(p, "scenarios"))
        return get ? send_text(req, g_scenarios_text) : not_allowed(req, ALLOW_READ);
    if (!strcmp(p, "airframes"))
        return get ? send_text(req, g_airframes_text) : not_allowed(req, ALLOW_READ);
    if (!strcmp(p, "gains"))
        return get ? send_text(req, g_gains_text) : not_allowed(req, ALLOW_READ);
    if (!strcmp(p, "boards"))
        return get ? get_boards(req) : not_allowed(req, ALLOW_READ);
    if (!strcmp(p, "experiments")) {
        if (get)
            return list_experiments(req);
        if (!strcmp(req->method, "POST"))
            return post_experiment(req);
        return not_allowed(req, "GET, HEAD, POST");
    }
    if (!strncmp(p, "experiments/", 12))
        return route_experiment(req, p + 12);
    return http_send_error(req->conn, 404, "no such endpoint: %.200s", req->url);
}

int api_init(const api_config_t *cfg)
{
    g_cfg = *cfg;
    clock_gettime(CLOCK_MONOTONIC, &g_started);
    json_t *s = json_pack("{s:o}", "scenarios", bk_scenarios());
    json_t *a = json_pack("{s:o}", "airframes", bk_airframes());
    json_t *g = json_pack("{s:o}", "gains", api_gains_json());
    g_scenarios_text = json_dumps(s, JSON_COMPACT | JSON_REAL_PRECISION(12));
    g_airframes_text = json_dumps(a, JSON_COMPACT | JSON_REAL_PRECISION(12));
    g_gains_text = json_dumps(g, JSON_COMPACT | JSON_REAL_PRECISION(12));
    json_decref(s);
    json_decref(a);
    json_decref(g);
    if (!g_scenarios_text || !g_airframes_text || !g_gains_text)
        return -1;
    return api_live_start();
}

void api_shutdown(void)
{
    api_live_stop();
    api_export_stop();
}
