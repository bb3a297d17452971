/* api_live.c — GET /api/experiments/ID/live: a run as server-sent events.
 *
 * Events: `status` {"id","status","board","place","stage"} whenever one of them
 * changes (place null once ended or when the run is not in this server's queues;
 * stage what a board's set-up does now, null otherwise),
 * `progress` {"progress"} as it moves, `samples` {"fields","columns"} with the rows
 * since the last event (more than 200 in buckets, each its min and max per field),
 * and a last `end`
 * {"id","status","reason"} after which the stream closes. About 20 events a second.
 * At shutdown only a run this server was flying gets its `end` (the stored one, once
 * its runner has stopped it); every other stream closes without one, so that the page
 * takes it for a lost stream and reconnects.
 *
 * No thread waits for a stream: when a stream has nothing to send its connection is
 * suspended, and a ticker resumes every parked stream each 50 ms; the content reader
 * then looks again. A run that is not in this server's queues (finished, or run by
 * another process) is read from the store once a second until it ends: its status,
 * progress, and the rows it stored since the last look (at most 200 points, in the
 * same min/max buckets). */
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api.h"
#include "json_text.h"
#include "api_backend.h"
#include "minmax_buckets.h"
#include "queue.h"
#include "utf8.h"

#define LIVE_MAX_ROWS_PER_EVENT 200
#define LIVE_TICK_MS 50

typedef struct stream {
    struct MHD_Connection *conn;
    int64_t id;
    live_t *live;
    uint64_t cursor;
    char status[16];
    int place;
    char stage[96];
    double progress;
    bool done;
    double last_emit_s, last_poll_s, last_events_s;
    int64_t store_seq;       /* a run of another process: the next stored row to send (-1 none yet) */
    size_t events_seen;      /* of the run's stored events */
    char *buf;
    size_t len, off, cap;
    bool suspended;          /* g_mu */
    struct stream *next;     /* g_mu */
} stream_t;

static pthread_mutex_t g_mu = PTHREAD_MUTEX_INITIALIZER;
static stream_t *g_streams;
static pthread_t g_ticker;
/* Read by the HTTP threads and the ticker while the main thread shuts down. */
static atomic_bool g_ticker_run, g_stopping;
/* When g_stopping was set (written before it, read only once it is seen set). */
static double g_stop_at_s;
/* How long a stream of a run this server flies waits at shutdown for the run's end. */
#define LIVE_STOP_WAIT_S 4.0

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void emit_raw(stream_t *s, const char *text, size_t n)
{
    if (s->len + n > s->cap) {
        size_t cap = s->cap ? s->cap : 4096;
        while (cap < s->len + n)
            cap *= 2;
        char *p = realloc(s->buf, cap);
        if (!p)
            return;
        s->buf = p;
        s->cap = cap;
    }
    memcpy(s->buf + s->len, text, n);
    s->len += n;
}

static void emit(stream_t *s, const char *event, json_t *data)
{
    /* samples at 10 digits (plots, and ~20 events a second); everything else in the
     * shortest exact form GET gives */
    char *text = !strcmp(event, "samples") ? json_dumps(data, JSON_COMPACT | JSON_REAL_PRECISION(10))
                                           : json_text_dumps(data, JSON_COMPACT);
    json_decref(data);
    if (!text)
        return;
    char head[48];
    int n = snprintf(head, sizeof head, "event: %s\ndata: ", event);
    emit_raw(s, head, (size_t)n);
    emit_raw(s, text, strlen(text));
    emit_raw(s, "\n\n", 2);
    free(text);
}

/* The rows since the last event; more than LIVE_MAX_ROWS_PER_EVENT (a lockstep run
 * faster than real time, a stream catching up on the ring) go in min/max buckets
 * (minmax_buckets.h), as the stored samples are downsampled, so that a spike between
 * two sent points still reaches the plot. */
static void emit_rows(stream_t *s)
{
    static double rows[LIVE_RING * LIVE_NFIELDS];
    static double points[LIVE_MAX_ROWS_PER_EVENT * LIVE_NFIELDS];
    static pthread_mutex_t rows_mu = PTHREAD_MUTEX_INITIALIZER;
    pthread_mutex_lock(&rows_mu);
    size_t n = live_rows_since(s->live, &s->cursor, rows, LIVE_RING);
    size_t np = mm_rows_to_points(rows, n, LIVE_NFIELDS, LIVE_MAX_ROWS_PER_EVENT, points);
    if (np) {
        json_t *fields = json_array(), *cols = json_object();
        for (int f = 0; f < LIVE_NFIELDS; f++) {
            json_t *col = json_array();
            for (size_t i = 0; i < np; i++) {
                double v = points[i * LIVE_NFIELDS + (size_t)f];
                json_array_append_new(col, isfinite(v) ? json_real(v) : json_null());
            }
            json_array_append_new(fields, json_string(live_field_names[f]));
            json_object_set_new(cols, live_field_names[f], col);
        }
        emit(s, "samples", json_pack("{s:o,s:o}", "fields", fields, "columns", cols));
    }
    pthread_mutex_unlock(&rows_mu);
}

/* The board's messages (and warnings) stored since the last look, once a second:
 * "message" events {t_s, kind, message, at}. Status changes have their own event. */
static void emit_messages(stream_t *s, double t)
{
    if (t - s->last_events_s < 1.0)
        return;
    s->last_events_s = t;
    json_t *events = NULL;
    char err[128];
    if (bk_events(s->id, &events, err, sizeof err))
        return;
    size_t n = json_array_size(events);
    for (; s->events_seen < n; s->events_seen++) {
        json_t *e = json_array_get(events, s->events_seen);
        const char *kind = json_string_value(json_object_get(e, "kind"));
        if (kind && strcmp(kind, "status"))
            emit(s, "message", json_incref(e));
    }
    json_decref(events);
}

static void build_from_live(stream_t *s)
{
    live_snapshot_t snap;
    live_snapshot(s->live, &snap);
    if (snap.ended)
        snap.stage[0] = '\0';
    if (strcmp(snap.status, s->status) || snap.place != s->place ||
        strcmp(snap.stage, s->stage)) {
        snprintf(s->status, sizeof s->status, "%s", snap.status);
        snprintf(s->stage, sizeof s->stage, "%s", snap.stage);
        s->place = snap.place;
        emit(s, "status", json_pack("{s:I,s:s,s:s,s:o,s:o}", "id", (json_int_t)s->id, "status",
                                    snap.status, "board", snap.board, "place",
                                    snap.place >= 0 ? json_integer(snap.place) : json_null(),
                                    "stage", snap.stage[0] ? json_string(snap.stage)
                                                           : json_null()));
    }
    double p = snap.ended && !strcmp(snap.status, "done") ? 1.0 : snap.progress;
    if (fabs(p - s->progress) >= 0.001) {
        s->progress = p;
        emit(s, "progress", json_pack("{s:f}", "progress", p));
    }
    emit_rows(s);
    emit_messages(s, snap.ended ? INFINITY : now_s()); /* at the end, whatever is left */
    if (snap.ended) {
        /* The reason was copied into a fixed buffer and may end inside a character. */
        char reason[4 * sizeof snap.reason];
        utf8_clean(snap.reason, strlen(snap.reason), reason, sizeof reason);
        emit(s, "end", json_pack("{s:I,s:s,s:s?}", "id", (json_int_t)s->id, "status",
                                 snap.status, "reason", reason[0] ? reason : NULL));
        s->done = true;
    }
}

/* The live columns as a field list, for reading them from the store. */
static char g_live_fields[LIVE_NFIELDS * 16];
static pthread_once_t g_live_fields_once = PTHREAD_ONCE_INIT;

static void live_fields_fill(void)
{
    size_t n = 0;
    for (int f = 0; f < LIVE_NFIELDS; f++)
        n += (size_t)snprintf(g_live_fields + n, sizeof g_live_fields - n, "%s%s",
                              f ? "," : "", live_field_names[f]);
}

static const char *live_fields_text(void)
{
    pthread_once(&g_live_fields_once, live_fields_fill);
    return g_live_fields;
}

/* A run another process writes: the rows it stored since the last look (the last
 * LIVE_RING at most, as a live ring would hold), as one samples event. */
static void emit_stored_rows(stream_t *s, int64_t stored)
{
    if (s->store_seq < 0 || stored - s->store_seq > LIVE_RING)
        s->store_seq = stored > LIVE_RING ? stored - LIVE_RING : 0;
    if (stored <= s->store_seq)
        return;
    json_t *o = NULL;
    int64_t next = s->store_seq;
    char err[256];
    if (store_samples_since(bk_store(), s->id, live_fields_text(), s->store_seq,
                            LIVE_MAX_ROWS_PER_EVENT, &o, &next, err, sizeof err))
        return; /* the next look tries again */
    s->store_seq = next;
    if (json_integer_value(json_object_get(o, "rows")) > 0)
        emit(s, "samples", json_pack("{s:O,s:O}", "fields", json_object_get(o, "fields"),
                                     "columns", json_object_get(o, "columns")));
    json_decref(o);
}

static void build_from_store(stream_t *s, double t)
{
    if (t - s->last_poll_s < 1.0 && s->last_poll_s > 0)
        return;
    s->last_poll_s = t;
    json_t *j = NULL;
    char err[128];
    if (bk_get(s->id, &j, err, sizeof err)) {
        emit(s, "end", json_pack("{s:I,s:s,s:s}", "id", (json_int_t)s->id, "status",
                                 "deleted", "reason", "the experiment is gone"));
        s->done = true;
        return;
    }
    const char *st = json_string_value(json_object_get(j, "status"));
    const char *reason = json_string_value(json_object_get(j, "reason"));
    double p = json_number_value(json_object_get(j, "progress"));
    st = st ? st : "unknown";
    if (strcmp(st, s->status)) {
        snprintf(s->status, sizeof s->status, "%s", st);
        emit(s, "status", json_pack("{s:I,s:s,s:O?,s:n,s:n}", "id", (json_int_t)s->id,
                                    "status", st, "board", json_object_get(j, "board"),
                                    "place", "stage"));
    }
    if (fabs(p - s->progress) >= 0.001) {
        s->progress = p;
        emit(s, "progress", json_pack("{s:f}", "progress", p));
    }
    bool final = strcmp(st, "queued") && strcmp(st, "running");
    /* At the end of a run this stream followed, the rows stored since the last look
     * (up to a second's) come before `end`, so it reaches the run's last sample; a
     * run that had ended before the stream opened sends only `end`. */
    if (!strcmp(st, "running") || (final && s->store_seq >= 0))
        emit_stored_rows(s, json_integer_value(json_object_get(j, "samples")));
    if (final) {
        emit(s, "end", json_pack("{s:I,s:s,s:s?}", "id", (json_int_t)s->id, "status", st,
                                 "reason", reason));
        s->done = true;
    }
    json_decref(j);
}

static ssize_t sse_read(void *cls, uint64_t pos, char *out, size_t max)
{
    (void)pos;
    stream_t *s = cls;
    if (s->off == s->len) {
        s->off = s->len = 0;
        if (s->done)
            return MHD_CONTENT_READER_END_OF_STREAM;
        double t = now_s();
        /* Shutting down: a run this server flies sends its stored end (its runner was
         * told to stop first, queue_shutdown_begin) if that comes within
         * LIVE_STOP_WAIT_S; any other stream (a run another process flies, one that had
         * ended, one whose end did not come in time) closes without an end, as a lost
         * stream, so that the page reconnects and reads the run's real state then. */
        if (g_stopping && (!s->live || t - g_stop_at_s > LIVE_STOP_WAIT_S))
            return MHD_CONTENT_READER_END_OF_STREAM;
        if (t - s->last_emit_s >= 0.045) {
            if (s->live)
                build_from_live(s);
            else
                build_from_store(s, t);
            if (s->len == 0 && t - s->last_emit_s > 15.0)
                emit_raw(s, ": keepalive\n\n", 13);
            if (s->len)
                s->last_emit_s = t;
        }
        if (s->len == 0) {
            pthread_mutex_lock(&g_mu);
            s->suspended = true;
            MHD_suspend_connection(s->conn);
            pthread_mutex_unlock(&g_mu);
            return 0;
        }
    }
    size_t n = s->len - s->off < max ? s->len - s->off : max;
    memcpy(out, s->buf + s->off, n);
    s->off += n;
    return (ssize_t)n;
}

static void sse_free(void *cls)
{
    stream_t *s = cls;
    pthread_mutex_lock(&g_mu);
    for (stream_t **p = &g_streams; *p; p = &(*p)->next)
        if (*p == s) {
            *p = s->next;
            break;
        }
    pthread_mutex_unlock(&g_mu);
    queue_live_release(s->live);
    free(s->buf);
    free(s);
}

/* Every stream parked for want of news gets another look. */
static void resume_parked(void)
{
    pthread_mutex_lock(&g_mu);
    for (stream_t *s = g_streams; s; s = s->next)
        if (s->suspended) {
            s->suspended = false;
            MHD_resume_connection(s->conn);
        }
    pthread_mutex_unlock(&g_mu);
}

static void *ticker_main(void *arg)
{
    (void)arg;
    while (g_ticker_run) {
        usleep(LIVE_TICK_MS * 1000);
        resume_parked();
    }
    return NULL;
}


/* 200 with the event stream's headers; r is released. */
static enum MHD_Result queue_sse(struct MHD_Connection *conn, struct MHD_Response *r)
{
    MHD_add_response_header(r, "Content-Type", "text/event-stream");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    http_add_common_headers(r);
    enum MHD_Result ret = MHD_queue_response(conn, 200, r);
    MHD_destroy_response(r);
    return ret;
}

enum MHD_Result api_live_serve(const http_req_t *req, int64_t id)
{
    json_t *j;
    enum MHD_Result ret;
    if (!api_fetch_experiment(req, id, &j, &ret))
        return ret;
    json_decref(j);
    if (g_stopping)
        return http_send_error(req->conn, 503, "the server is shutting down");
    if (!strcmp(req->method, "HEAD")) {
        /* The headers only: a stream of unknown length would be sent chunked, and MHD
         * 0.9.75 reads and sends its body even for a HEAD (see api_export.c). */
        struct MHD_Response *h = MHD_create_response_from_buffer(0, (void *)"",
                                                                 MHD_RESPMEM_PERSISTENT);
        return h ? queue_sse(req->conn, h) : MHD_NO;
    }
    stream_t *s = calloc(1, sizeof *s);
    if (!s)
        return MHD_NO;
    s->conn = req->conn;
    s->id = id;
    s->live = queue_live_acquire(id);
    s->place = -2;
    s->progress = -1;
    s->store_seq = -1;
    s->last_emit_s = -1;
    struct MHD_Response *r =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 * 1024, sse_read, s, sse_free);
    if (!r) {
        queue_live_release(s->live);
        free(s);
        return MHD_NO;
    }
    pthread_mutex_lock(&g_mu);
    s->next = g_streams;
    g_streams = s;
    pthread_mutex_unlock(&g_mu);
    return queue_sse(req->conn, r);
}

int api_live_start(void)
{
    g_stopping = false;
    g_ticker_run = true;
    return pthread_create(&g_ticker, NULL, ticker_main, NULL) ? -1 : 0;
}

void api_live_stop(void)
{
    if (!g_ticker_run)
        return;
    g_stop_at_s = now_s();
    g_stopping = true;
    /* Let every stream see g_stopping and close (the ticker keeps resuming them): a
     * stream of a running run once the run's end is stored, LIVE_STOP_WAIT_S at most. */
    for (int i = 0; i < (int)(LIVE_STOP_WAIT_S * 40) + 20; i++) {
        pthread_mutex_lock(&g_mu);
        bool empty = g_streams == NULL;
        pthread_mutex_unlock(&g_mu);
        if (empty)
            break;
        usleep(25 * 1000);
    }
    g_ticker_run = false;
    pthread_join(g_ticker, NULL);
    /* A stream that parked itself after the ticker's last pass is resumed here: it
     * sees g_stopping, ends, and never parks again. */
    resume_parked();
}
