/* queue.c — the per-board FIFO queues, their runner threads, and the live records.
 *
 * One global mutex guards the lines and the registry of live records (both small);
 * each live record has its own mutex for its sample ring, so the stepping thread only
 * ever contends with a live-view reader copying rows out, and then it drops the row
 * instead of waiting (pthread_mutex_trylock). A record is reference counted: the
 * runner holds one while the run is queued or running, each live stream one more.
 *
 * The ring is thinned without losing a spike: the stepping thread folds each window
 * of steps into one min/max cell per field (minmax_buckets.h: a few compares a field,
 * no allocation) and pushes the window as two rows, the extremes in the order they
 * occurred, at the window's first and last t_s. A window that finds the ring busy
 * grows by the next step instead of being dropped, and the runner pushes the last
 * partial window once the steps are over. */
#include "queue.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <limits.h>
#include <math.h>
#include <netdb.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api_backend.h"
#include "link.h"
#include "minmax_buckets.h"
#include "utf8.h"

const char *const live_field_names[LIVE_NFIELDS] = {
#define LIVE_NAME_(n) #n,
    LIVE_FIELDS(LIVE_NAME_)
#undef LIVE_NAME_
};

typedef struct runner runner_t;

/* The steps since the last push, each field's extremes with the step they came at. */
typedef struct live_window {
    int64_t steps;
    double t_first, t_last;
    mm_cell_t cell[LIVE_NFIELDS]; /* [0], t_s, unused */
} live_window_t;

static void window_reset(live_window_t *w);

struct live {
    int refs;                /* g_mu */
    int64_t id;
    experiment_request_t req;
    runner_t *runner;
    live_t *next;            /* g_mu: next in the board's line */
    live_t *reg_next;        /* g_mu: registry */
    char status[16];         /* g_mu */
    char reason[256];        /* g_mu */
    bool ended;              /* g_mu */
    atomic_bool stop;
    char stop_reason[96];    /* written before stop is set; "" is a user's stop */
    _Atomic uint64_t progress_bits;
    int window_steps;        /* steps folded into one pushed pair of rows */
    live_window_t win;       /* stepping thread (the runner's once the steps are over) */
    int col[LIVE_NFIELDS];   /* sample column of each live field */
    pthread_mutex_t ring_mu;
    uint64_t pushed;         /* ring_mu: rows ever pushed */
    char stage[96];          /* ring_mu: the set-up's stage, cleared by the first row */
    double ring[LIVE_RING][LIVE_NFIELDS];
};

struct runner {
    char board[256];
    pthread_t thread;
    live_t *head, *tail;     /* g_mu: waiting, in order */
    live_t *current;         /* g_mu: running */
    runner_t *next;
};

static pthread_mutex_t g_mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t g_cv = PTHREAD_COND_INITIALIZER;
static runner_t *g_runners;
static live_t *g_registry;
static bool g_shutting_down;

/* ---- live records --------------------------------------------------------------- */

static live_t *live_new(int64_t id, const experiment_request_t *req)
{
    live_t *l = calloc(1, sizeof *l);
    if (!l)
        return NULL;
    l->refs = 1;
    l->id = id;
    l->req = *req;
    snprintf(l->status, sizeof l->status, "queued");
    pthread_mutex_init(&l->ring_mu, NULL);
    /* About 50 rows per simulated second reach the live view: a pair per window of
     * rate / 25 steps (at 50 steps/s or fewer, every step as it is). */
    double rate = req->rate_hz > 0 ? req->rate_hz : 250.0;
    l->window_steps = rate > 50.0 ? (int)fmax(2.0, (double)lround(rate / 25.0)) : 1;
    window_reset(&l->win);
    for (int i = 0; i < LIVE_NFIELDS; i++)
        l->col[i] = sample_column_index(live_field_names[i]);
    return l;
}

static void live_unref_locked(live_t *l)
{
    if (--l->refs == 0) {
        pthread_mutex_destroy(&l->ring_mu);
        free(l);
    }
}

void queue_live_release(live_t *l)
{
    if (!l)
        return;
    pthread_mutex_lock(&g_mu);
    live_unref_locked(l);
    pthread_mutex_unlock(&g_mu);
}

static live_t *registry_find_locked(int64_t id)
{
    for (live_t *l = g_registry; l; l = l->reg_next)
        if (l->id == id)
            return l;
    return NULL;
}

static void registry_remove_locked(live_t *l)
{
    for (live_t **p = &g_registry; *p; p = &(*p)->reg_next)
        if (*p == l) {
            *p = l->reg_next;
            return;
        }
}

live_t *queue_live_acquire(int64_t id)
{
    pthread_mutex_lock(&g_mu);
    live_t *l = registry_find_locked(id);
    if (l)
        l->refs++;
    pthread_mutex_unlock(&g_mu);
    return l;
}

static int place_locked(const live_t *l)
{
    if (l->ended)
        return -1;
    if (l->runner->current == l)
        return 0;
    /* On an idle board the head of the line is starting (its runner has only not
     * taken it yet): place 0, as it is a moment later, and the rest count from 1. */
    int n = l->runner->current ? 1 : 0;
    for (const live_t *w = l->runner->head; w; w = w->next, n++)
        if (w == l)
            return n;
    return -1;
}

static double live_progress(live_t *l)
{
    uint64_t bits = atomic_load(&l->progress_bits);
    double p;
    memcpy(&p, &bits, sizeof p);
    return p;
}

void live_snapshot(live_t *l, live_snapshot_t *out)
{
    pthread_mutex_lock(&g_mu);
    out->id = l->id;
    snprintf(out->board, sizeof out->board, "%s", l->req.board);
    snprintf(out->status, sizeof out->status, "%s", l->status);
    snprintf(out->reason, sizeof out->reason, "%s", l->reason);
    out->ended = l->ended;
    out->place = place_locked(l);
    pthread_mutex_unlock(&g_mu);
    out->progress = live_progress(l);
    pthread_mutex_lock(&l->ring_mu);
    snprintf(out->stage, sizeof out->stage, "%s", l->stage);
    pthread_mutex_unlock(&l->ring_mu);
}

size_t live_rows_since(live_t *l, uint64_t *cursor, double *rows, size_t max_rows)
{
    pthread_mutex_lock(&l->ring_mu);
    uint64_t end = l->pushed;
    uint64_t start = *cursor;
    if (end - start > LIVE_RING)
        start = end - LIVE_RING;
    if (end - start > max_rows)
        start = end - max_rows;
    size_t n = 0;
    for (uint64_t i = start; i < end; i++, n++)
        memcpy(rows + n * LIVE_NFIELDS, l->ring[i % LIVE_RING], sizeof l->ring[0]);
    pthread_mutex_unlock(&l->ring_mu);
    *cursor = end;
    return n;
}

/* ---- the window a ring pair is made of (stepping thread) ------------------------ */

static void window_reset(live_window_t *w)
{
    w->steps = 0;
    w->t_first = w->t_last = NAN;
    for (int f = 0; f < LIVE_NFIELDS; f++)
        mm_cell_reset(&w->cell[f]);
}

static void window_add(live_window_t *w, const int *col, const double *cols)
{
    double t = cols[col[0]];
    if (w->steps == 0)
        w->t_first = t;
    w->t_last = t;
    for (int f = 1; f < LIVE_NFIELDS; f++) {
        double v = col[f] >= 0 ? cols[col[f]] : NAN;
        mm_cell_add(&w->cell[f], v, w->steps, v, w->steps);
    }
    w->steps++;
}

static void ring_put_locked(live_t *l, const double *row)
{
    memcpy(l->ring[l->pushed % LIVE_RING], row, sizeof l->ring[0]);
    l->pushed++;
}

/* The window as one row (a single step) or two, into the ring; the window restarts. */
static void window_push_locked(live_t *l)
{
    live_window_t *w = &l->win;
    if (w->steps == 0)
        return;
    double first[LIVE_NFIELDS], second[LIVE_NFIELDS];
    first[0] = w->t_first;
    second[0] = w->t_last;
    for (int f = 1; f < LIVE_NFIELDS; f++)
        mm_cell_points(&w->cell[f], &first[f], &second[f]);
    ring_put_locked(l, first);
    if (w->steps > 1)
        ring_put_locked(l, second);
    l->stage[0] = '\0'; /* the set-up is over */
    window_reset(w);
}

/* After the steps: the last partial window, so the live view reaches the last row. */
static void window_flush(live_t *l)
{
    pthread_mutex_lock(&l->ring_mu);
    window_push_locked(l);
    pthread_mutex_unlock(&l->ring_mu);
}

/* ---- hooks (stepping thread: never block) -------------------------------------- */

static void hook_progress(void *ctx, double p)
{
    live_t *l = ctx;
    uint64_t bits;
    memcpy(&bits, &p, sizeof bits);
    atomic_store(&l->progress_bits, bits);
}

/* The set-up's thread, not a stepping one: waiting a moment for a reader is fine. */
static void hook_stage(void *ctx, const char *stage)
{
    live_t *l = ctx;
    pthread_mutex_lock(&l->ring_mu);
    snprintf(l->stage, sizeof l->stage, "%s", stage ? stage : "");
    pthread_mutex_unlock(&l->ring_mu);
}

static void hook_sample(void *ctx, const sample_t *s)
{
    live_t *l = ctx;
    window_add(&l->win, l->col, (const double *)s);
    if (l->win.steps < l->window_steps)
        return;
    if (pthread_mutex_trylock(&l->ring_mu))
        return; /* a reader is copying: this window takes the next step too */
    window_push_locked(l);
    pthread_mutex_unlock(&l->ring_mu);
}

/* ---- runners ------------------------------------------------------------------- */

static void finish_locked(live_t *l, const char *status, const char *reason)
{
    snprintf(l->status, sizeof l->status, "%s", status);
    snprintf(l->reason, sizeof l->reason, "%s", reason ? reason : "");
    l->ended = true;
    registry_remove_locked(l);
}

static void run_one(live_t *l)
{
    experiment_hooks_t hooks = {.on_progress = hook_progress, .on_sample = hook_sample,
                                .on_stage = hook_stage, .ctx = l, .stop = &l->stop,
                                .stop_reason = l->stop_reason};
    char err[256] = "", ran[16] = "";
    bk_execute(l->id, &l->req, &hooks, ran, sizeof ran, err, sizeof err);
    window_flush(l);
    /* The store has the final word on how it ended (or, when it could not take the
     * end, the pending end bk_get shows in its place). */
    char status[16] = "failed", reason[256], gerr[128];
    snprintf(reason, sizeof reason, "%s", err);
    json_t *j = NULL;
    if (bk_get(l->id, &j, gerr, sizeof gerr) == 0) {
        const char *st = json_string_value(json_object_get(j, "status"));
        const char *r = json_string_value(json_object_get(j, "reason"));
        if (st)
            snprintf(status, sizeof status, "%s", st);
        if (r)
            snprintf(reason, sizeof reason, "%s", r);
        json_decref(j);
    }
    /* A runner that gave up before touching the row (a board it cannot drive), or one
     * whose end the store refused (a full disk), leaves it queued or running: it ended
     * as the runner saw it (failed if it never said), and the end is stored now, or
     * kept as a pending end and shown as one. */
    if (!strcmp(status, "queued") || !strcmp(status, "running")) {
        snprintf(status, sizeof status, "%s", ran[0] ? ran : "failed");
        snprintf(reason, sizeof reason, "%s", err[0] ? err : "the run ended without a status");
        if (bk_finish_unstarted(l->id, status, reason) < 0)
            bk_pending_end(l->id, status, sizeof status, reason, sizeof reason);
    }
    /* the serve log is often a terminal: a board's words in the reason go cleaned */
    fprintf(stderr, "hilbench serve: run %lld on %s: %s%s", (long long)l->id, l->req.board,
            status, reason[0] ? " — " : "");
    utf8_print_clean(stderr, reason);
    fputc('\n', stderr);
    pthread_mutex_lock(&g_mu);
    finish_locked(l, status, reason);
    l->runner->current = NULL;
    live_unref_locked(l);
    pthread_mutex_unlock(&g_mu);
}

static void *runner_main(void *arg)
{
    runner_t *r = arg;
    pthread_mutex_lock(&g_mu);
    for (;;) {
        while (!r->head && !g_shutting_down)
            pthread_cond_wait(&g_cv, &g_mu);
        if (g_shutting_down)
            break;
        live_t *l = r->head;
        r->head = l->next;
        if (!r->head)
            r->tail = NULL;
        l->next = NULL;
        r->current = l;
        snprintf(l->status, sizeof l->status, "running");
        pthread_mutex_unlock(&g_mu);
        fprintf(stderr, "hilbench serve: run %lld on %s: starting %s\n", (long long)l->id,
                l->req.board, l->req.scenario);
        run_one(l);
        pthread_mutex_lock(&g_mu);
    }
    pthread_mutex_unlock(&g_mu);
    return NULL;
}

/* A tcp board's key: the address the bridge is reached at, not how it is spelt, so that
 * tcp:localhost:P, tcp:LOCALHOST:P, tcp:127.0.0.1:P and tcp:[::1]:P are one line and
 * two runs never fly one board at once. A name is resolved as link_tcp.c connects
 * (getaddrinfo); every loopback address is this machine's bridge ("loopback": a
 * bridge listening on a wildcard answers 127.0.0.1 and ::1 alike, and a name such as
 * localhost resolves to both); otherwise the smallest numeric address of the name
 * (the order DNS answers in may change between calls, the set seldom). A name that
 * does not resolve keys by its lower-cased text: its runs fail to connect anyway. */
static void tcp_key(const link_spec_t *ls, char *out, size_t len)
{
    struct addrinfo hints = { .ai_family = AF_UNSPEC, .ai_socktype = SOCK_STREAM };
    struct addrinfo *res = NULL;
    char best[INET6_ADDRSTRLEN] = "";
    bool loopback = false;
    if (getaddrinfo(ls->host, ls->port, &hints, &res) == 0) {
        for (struct addrinfo *ai = res; ai; ai = ai->ai_next) {
            char a[INET6_ADDRSTRLEN];
            if (ai->ai_family == AF_INET) {
                const struct in_addr *v4 = &((const struct sockaddr_in *)ai->ai_addr)->sin_addr;
                loopback |= (ntohl(v4->s_addr) >> 24) == 127;
                inet_ntop(AF_INET, v4, a, sizeof a);
            } else if (ai->ai_family == AF_INET6) {
                const struct in6_addr *v6 = &((const struct sockaddr_in6 *)ai->ai_addr)->sin6_addr;
                if (IN6_IS_ADDR_V4MAPPED(v6)) {
                    loopback |= v6->s6_addr[12] == 127;
                    inet_ntop(AF_INET, v6->s6_addr + 12, a, sizeof a);
                } else {
                    loopback |= IN6_IS_ADDR_LOOPBACK(v6);
                    inet_ntop(AF_INET6, v6, a, sizeof a);
                }
            } else {
                continue;
            }
            if (!best[0] || strcmp(a, best) < 0)
                snprintf(best, sizeof best, "%s", a);
        }
        freeaddrinfo(res);
    }
    if (loopback) {
        snprintf(out, len, "tcp:loopback:%s", ls->port);
    } else if (best[0]) {
        bool v6 = strchr(best, ':') != NULL;
        snprintf(out, len, "tcp:%s%s%s:%s", v6 ? "[" : "", best, v6 ? "]" : "", ls->port);
    } else {
        char host[sizeof ls->host];
        size_t i = 0;
        for (; ls->host[i] && i + 1 < sizeof host; i++)
            host[i] = (char)tolower((unsigned char)ls->host[i]);
        host[i] = '\0';
        bool v6 = strchr(host, ':') != NULL;
        snprintf(out, len, "tcp:%s%s%s:%s", v6 ? "[" : "", host, v6 ? "]" : "", ls->port);
    }
}

/* A tcp name's key is worked out once per process and kept: looked up again it could
 * change (a lookup that failed for a moment keys by the text, a round-robin name's
 * set moves), and one spec with two keys is two queues flying one bridge. serve
 * works out its boards' keys at start-up (queue_board_keys_warm), so neither a POST
 * nor GET /api/boards waits on a lookup later. The API takes only the boards serve
 * lists, so the table is bounded; a name beyond it keys by its text. */
#define TCP_KEYS_MAX 32
static struct {
    char name[300]; /* host:port as spelt */
    char key[300];
} g_tcp_keys[TCP_KEYS_MAX];
static int g_n_tcp_keys;
static pthread_mutex_t g_tcp_keys_mu = PTHREAD_MUTEX_INITIALIZER;

static void tcp_key_once(const link_spec_t *ls, char *out, size_t len)
{
    char name[sizeof g_tcp_keys[0].name];
    snprintf(name, sizeof name, "%s:%s", ls->host, ls->port);
    pthread_mutex_lock(&g_tcp_keys_mu);
    for (int i = 0; i < g_n_tcp_keys; i++)
        if (!strcmp(g_tcp_keys[i].name, name)) {
            snprintf(out, len, "%s", g_tcp_keys[i].key);
            pthread_mutex_unlock(&g_tcp_keys_mu);
            return;
        }
    /* held across the lookup: two first lookups of one name must not differ */
    if (g_n_tcp_keys < TCP_KEYS_MAX) {
        tcp_key(ls, g_tcp_keys[g_n_tcp_keys].key, sizeof g_tcp_keys[0].key);
        snprintf(g_tcp_keys[g_n_tcp_keys].name, sizeof name, "%s", name);
        snprintf(out, len, "%s", g_tcp_keys[g_n_tcp_keys++].key);
    } else {
        snprintf(out, len, "tcp:%s", name);
    }
    pthread_mutex_unlock(&g_tcp_keys_mu);
}

void queue_board_keys_warm(const char *const *boards, int n)
{
    for (int i = 0; i < n; i++) {
        char key[256];
        queue_board_key(boards[i], key, sizeof key);
    }
}

/* One queue per device: a serial spec's baud does not count, and a path is taken to
 * the device it names (/dev/serial/by-id/usb-... and /dev/ttyACM0 are one board; the
 * second start queues rather than failing as "port busy"); a tcp spec is keyed by
 * the address it reaches (tcp_key), with or without ",reset". */
void queue_board_key(const char *board, char *out, size_t len)
{
    snprintf(out, len, "%s", board);
    link_spec_t ls;
    link_error_t err;
    if (!strncmp(board, "tcp:", 4) && link_spec_parse(board, &ls, &err) == 0 &&
        ls.kind == LINK_KIND_TCP) {
        tcp_key_once(&ls, out, len);
        return;
    }
    if (!strncmp(out, "serial:", 7)) {
        char *at = strrchr(out, '@');
        if (at)
            *at = '\0';
        char real[PATH_MAX];
        if (realpath(out + 7, real) && strlen(real) + 8 <= len) {
            memcpy(out + 7, real, strlen(real) + 1);
        }
    }
}

/* board: the spec's queue_board_key, worked out before g_mu is taken (a name's
 * lookup may take a while). */
static runner_t *runner_get_locked(const char *board, char *err, size_t errlen)
{
    for (runner_t *r = g_runners; r; r = r->next)
        if (!strcmp(r->board, board))
            return r;
    runner_t *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    snprintf(r->board, sizeof r->board, "%s", board);
    if (pthread_create(&r->thread, NULL, runner_main, r)) {
        free(r);
        snprintf(err, errlen, "cannot start a runner thread for board %s", board);
        return NULL;
    }
    r->next = g_runners;
    g_runners = r;
    return r;
}

int queue_start(void)
{
    pthread_mutex_lock(&g_mu);
    g_shutting_down = false;
    pthread_mutex_unlock(&g_mu);
    return 0;
}

int queue_submit(int64_t id, const experiment_request_t *req, char *err, size_t errlen)
{
    live_t *l = live_new(id, req);
    if (!l) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    char key[sizeof ((runner_t *)0)->board];
    queue_board_key(req->board, key, sizeof key);
    pthread_mutex_lock(&g_mu);
    runner_t *r = g_shutting_down ? NULL : runner_get_locked(key, err, errlen);
    if (!r) {
        if (g_shutting_down)
            snprintf(err, errlen, "the server is shutting down");
        pthread_mutex_unlock(&g_mu);
        live_unref_locked(l); /* not shared yet */
        return -1;
    }
    int waiting = 0;
    for (live_t *w = r->head; w; w = w->next)
        waiting++;
    if (waiting >= QUEUE_MAX_WAITING) {
        snprintf(err, errlen, "board %s already has %d runs waiting", req->board, waiting);
        pthread_mutex_unlock(&g_mu);
        live_unref_locked(l); /* not shared yet */
        return QUEUE_FULL;
    }
    l->runner = r;
    l->refs = 1; /* the line's */
    if (r->tail)
        r->tail->next = l;
    else
        r->head = l;
    r->tail = l;
    l->reg_next = g_registry;
    g_registry = l;
    pthread_cond_broadcast(&g_cv);
    pthread_mutex_unlock(&g_mu);
    return 0;
}

int queue_place(int64_t id)
{
    pthread_mutex_lock(&g_mu);
    live_t *l = registry_find_locked(id);
    int place = l ? place_locked(l) : -1;
    pthread_mutex_unlock(&g_mu);
    return place;
}

static bool unlink_waiting_locked(runner_t *r, live_t *l)
{
    live_t *prev = NULL;
    for (live_t *w = r->head; w; prev = w, w = w->next) {
        if (w != l)
            continue;
        if (prev)
            prev->next = w->next;
        else
            r->head = w->next;
        if (r->tail == w)
            r->tail = prev;
        w->next = NULL;
        return true;
    }
    return false;
}

queue_stop_t queue_stop(int64_t id)
{
    pthread_mutex_lock(&g_mu);
    live_t *l = registry_find_locked(id);
    if (!l || l->ended) {
        pthread_mutex_unlock(&g_mu);
        return QUEUE_NOT_FOUND;
    }
    if (l->runner->current == l) {
        atomic_store(&l->stop, true);
        pthread_mutex_unlock(&g_mu);
        return QUEUE_STOPPING;
    }
    unlink_waiting_locked(l->runner, l);
    finish_locked(l, "aborted", "cancelled before it started");
    pthread_mutex_unlock(&g_mu);
    bk_finish_unstarted(id, "aborted", "cancelled before it started");
    queue_live_release(l);
    return QUEUE_CANCELLED;
}

void queue_board_load(const char *spec, int64_t *running_id, int *waiting)
{
    char board[sizeof ((runner_t *)0)->board];
    queue_board_key(spec, board, sizeof board);
    *running_id = 0;
    *waiting = 0;
    pthread_mutex_lock(&g_mu);
    for (runner_t *r = g_runners; r; r = r->next) {
        if (strcmp(r->board, board))
            continue;
        if (r->current)
            *running_id = r->current->id;
        for (live_t *w = r->head; w; w = w->next)
            (*waiting)++;
    }
    pthread_mutex_unlock(&g_mu);
}

void queue_shutdown_begin(void)
{
    static const char why[] = "the server stopped before this run started";
    pthread_mutex_lock(&g_mu);
    g_shutting_down = true;
    live_t *left = NULL;
    for (runner_t *r = g_runners; r; r = r->next) {
        /* The stepping thread reads stop_reason once it sees stop: a run a user
         * already stopped keeps its reason, and its string is not written under it. */
        if (r->current && !atomic_load(&r->current->stop)) {
            snprintf(r->current->stop_reason, sizeof r->current->stop_reason,
                     "stopped: the server shut down");
            atomic_store(&r->current->stop, true);
        }
        while (r->head) {
            live_t *l = r->head;
            r->head = l->next;
            finish_locked(l, "aborted", why);
            l->next = left;
            left = l;
        }
        r->tail = NULL;
    }
    pthread_cond_broadcast(&g_cv);
    pthread_mutex_unlock(&g_mu);
    while (left) {
        live_t *l = left;
        left = l->next;
        bk_finish_unstarted(l->id, "aborted", why);
        queue_live_release(l);
    }
}

void queue_shutdown(void)
{
    queue_shutdown_begin(); /* (nothing is left to stop when it was called before) */
    pthread_mutex_lock(&g_mu);
    runner_t *runners = g_runners;
    g_runners = NULL;
    pthread_mutex_unlock(&g_mu);
    while (runners) {
        runner_t *r = runners;
        runners = r->next;
        pthread_join(r->thread, NULL);
        free(r);
    }
}
