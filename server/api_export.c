/* api_export.c — whole-run downloads: samples.csv and export.json, streamed.
 *
 * A one-hour run is hundreds of megabytes of CSV, so nothing is built in memory: a
 * short-lived thread writes the store's export into a bounded buffer and MHD sends
 * what it holds. No HTTP thread ever waits for the writer: when the buffer is empty
 * the connection is suspended and the writer resumes it once it has put more in;
 * when the buffer is full the writer waits for the connection to take some.
 *
 * The writer is started by the first read of the body, so a client gone before the
 * headers were sent costs no export, and a HEAD is answered without one. When the
 * connection ends for any reason (done, the client went away, a timeout) the buffer
 * is marked closed: the writer's next write fails, the store's row loop stops at that
 * row, and the thread ends. At most API_EXPORTS_MAX downloads are in flight; more get
 * 503 with Retry-After. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api.h"
#include "api_backend.h"

#define EXPORT_BUF_BYTES (256 * 1024)
#define EXPORT_BLOCK_BYTES (64 * 1024)

typedef struct export_job {
    int64_t id;
    bool json;
    struct MHD_Connection *conn;
    pthread_mutex_t mu;
    pthread_cond_t cv;       /* the writer waits for room */
    char *buf;               /* a ring of EXPORT_BUF_BYTES */
    size_t head, used;       /* mu */
    bool started;            /* the writer thread runs (or ran) */
    bool writer_done, writer_failed, closed, suspended; /* mu */
    int refs;                /* mu: the response's, the writer's */
    struct export_job *next; /* g_count_mu: in flight */
} export_job_t;

static pthread_mutex_t g_count_mu = PTHREAD_MUTEX_INITIALIZER;
static int g_exports; /* downloads in flight */
static export_job_t *g_jobs;
static bool g_stopping;

static void job_unref(export_job_t *j)
{
    pthread_mutex_lock(&j->mu);
    bool last = --j->refs == 0;
    pthread_mutex_unlock(&j->mu);
    if (!last)
        return;
    pthread_mutex_lock(&g_count_mu);
    for (export_job_t **p = &g_jobs; *p; p = &(*p)->next)
        if (*p == j) {
            *p = j->next;
            break;
        }
    g_exports--;
    pthread_mutex_unlock(&g_count_mu);
    pthread_mutex_destroy(&j->mu);
    pthread_cond_destroy(&j->cv);
    free(j->buf);
    free(j);
}

/* Resume the connection if it parked itself waiting for data (with mu held). */
static void wake_reader_locked(export_job_t *j)
{
    if (j->suspended) {
        j->suspended = false;
        MHD_resume_connection(j->conn);
    }
}

/* The writer's stream: copies into the ring, waiting while it is full; fails once the
 * connection is gone, which is what stops the export. */
static ssize_t cookie_write(void *cookie, const char *data, size_t n)
{
    export_job_t *j = cookie;
    size_t done = 0;
    pthread_mutex_lock(&j->mu);
    while (done < n && !j->closed) {
        while (j->used == EXPORT_BUF_BYTES && !j->closed)
            pthread_cond_wait(&j->cv, &j->mu);
        if (j->closed)
            break;
        size_t tail = (j->head + j->used) % EXPORT_BUF_BYTES;
        size_t room = EXPORT_BUF_BYTES - j->used;
        size_t chunk = EXPORT_BUF_BYTES - tail < room ? EXPORT_BUF_BYTES - tail : room;
        if (chunk > n - done)
            chunk = n - done;
        memcpy(j->buf + tail, data + done, chunk);
        j->used += chunk;
        done += chunk;
        wake_reader_locked(j);
    }
    bool closed = j->closed;
    pthread_mutex_unlock(&j->mu);
    return closed ? -1 : (ssize_t)done;
}

static void *export_main(void *arg)
{
    export_job_t *j = arg;
    cookie_io_functions_t io = {.write = cookie_write};
    FILE *f = fopencookie(j, "w", io);
    int rc = -1;
    if (f) {
        setvbuf(f, NULL, _IOFBF, 16 * 1024);
        char err[256];
        rc = j->json ? store_samples_write_json(bk_store(), j->id, f, err, sizeof err)
                     : store_samples_write_csv(bk_store(), j->id, f, err, sizeof err);
        if (fclose(f))
            rc = -1;
    }
    pthread_mutex_lock(&j->mu);
    j->writer_done = true;
    j->writer_failed = rc != 0;
    wake_reader_locked(j);
    pthread_mutex_unlock(&j->mu);
    job_unref(j);
    return NULL;
}

static bool start_writer(export_job_t *j)
{
    pthread_t th;
    pthread_mutex_lock(&j->mu);
    j->refs++;
    pthread_mutex_unlock(&j->mu);
    if (pthread_create(&th, NULL, export_main, j)) {
        pthread_mutex_lock(&j->mu);
        j->refs--;
        pthread_mutex_unlock(&j->mu);
        return false;
    }
    pthread_detach(th);
    return true;
}

static ssize_t export_read(void *cls, uint64_t pos, char *out, size_t max)
{
    (void)pos;
    export_job_t *j = cls;
    /* started and closed are read by api_export_stop under mu. A download cut short by
     * the shutdown before its first read starts no writer: the store is about to go. */
    pthread_mutex_lock(&j->mu);
    bool start = !j->started && !j->closed, refused = !j->started && j->closed;
    j->started = j->started || start;
    pthread_mutex_unlock(&j->mu);
    if (refused || (start && !start_writer(j)))
        return MHD_CONTENT_READER_END_WITH_ERROR;
    pthread_mutex_lock(&j->mu);
    if (j->used == 0) {
        ssize_t r = 0;
        if (j->writer_done)
            r = j->writer_failed ? MHD_CONTENT_READER_END_WITH_ERROR
                                 : MHD_CONTENT_READER_END_OF_STREAM;
        else {
            j->suspended = true;
            MHD_suspend_connection(j->conn);
        }
        pthread_mutex_unlock(&j->mu);
        return r;
    }
    size_t n = 0;
    while (n < max && j->used) {
        size_t chunk = EXPORT_BUF_BYTES - j->head < j->used ? EXPORT_BUF_BYTES - j->head
                                                            : j->used;
        if (chunk > max - n)
            chunk = max - n;
        memcpy(out + n, j->buf + j->head, chunk);
        j->head = (j->head + chunk) % EXPORT_BUF_BYTES;
        j->used -= chunk;
        n += chunk;
    }
    pthread_cond_signal(&j->cv);
    pthread_mutex_unlock(&j->mu);
    return (ssize_t)n;
}

static void export_free(void *cls)
{
    export_job_t *j = cls;
    pthread_mutex_lock(&j->mu);
    j->closed = true;
    pthread_cond_signal(&j->cv);
    pthread_mutex_unlock(&j->mu);
    job_unref(j);
}

static export_job_t *job_new(int64_t id, bool json, struct MHD_Connection *conn)
{
    pthread_mutex_lock(&g_count_mu);
    bool room = g_exports < API_EXPORTS_MAX && !g_stopping;
    if (room)
        g_exports++;
    pthread_mutex_unlock(&g_count_mu);
    if (!room)
        return NULL;
    export_job_t *j = calloc(1, sizeof *j);
    char *buf = j ? malloc(EXPORT_BUF_BYTES) : NULL;
    if (!buf) {
        free(j);
        pthread_mutex_lock(&g_count_mu);
        g_exports--;
        pthread_mutex_unlock(&g_count_mu);
        return NULL;
    }
    *j = (export_job_t){.id = id, .json = json, .conn = conn, .buf = buf, .refs = 1};
    pthread_mutex_init(&j->mu, NULL);
    pthread_cond_init(&j->cv, NULL);
    pthread_mutex_lock(&g_count_mu);
    j->next = g_jobs;
    g_jobs = j;
    pthread_mutex_unlock(&g_count_mu);
    return j;
}

/* Before the daemon stops (it cannot stop with a parked connection) and before the
 * store closes (the writers are detached threads reading it): every download is cut
 * short, and this waits until no writer is still in the store and no connection is
 * parked. A writer whose writes all fail ends within a row, so the bound (10 s) is
 * only there against a wedged disk. */
void api_export_stop(void)
{
    for (int i = 0; i < 1000; i++) {
        bool busy = false;
        pthread_mutex_lock(&g_count_mu);
        g_stopping = true;
        for (export_job_t *j = g_jobs; j; j = j->next) {
            pthread_mutex_lock(&j->mu);
            j->closed = true;
            pthread_cond_signal(&j->cv);
            bool writing = j->started && !j->writer_done;
            if (j->suspended && !writing)
                wake_reader_locked(j);
            busy |= j->suspended || writing;
            pthread_mutex_unlock(&j->mu);
        }
        pthread_mutex_unlock(&g_count_mu);
        if (!busy)
            return;
        usleep(10 * 1000);
    }
}

enum MHD_Result api_export_serve(const http_req_t *req, int64_t id, const char *format)
{
    store_status_t st;
    char err[256];
    int rc = store_experiment_get_status(bk_store(), id, &st, err, sizeof err);
    if (rc == STORE_NOT_FOUND)
        return http_send_error(req->conn, 404, "no experiment %lld", (long long)id);
    if (rc < 0)
        return http_send_error(req->conn, 500, "%s", err);
    bool json = format[0] == 'j';
    bool head = !strcmp(req->method, "HEAD");
    struct MHD_Response *r;
    if (head) {
        /* The headers only, and no export. Not a response of unknown length: MHD
         * 0.9.75 answers a HEAD of one chunked and sends the last chunk after it (it
         * even calls the reader), which a client reads as a broken next response. So
         * a HEAD says Content-Length: 0; the length is known only by writing it. */
        r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    } else {
        export_job_t *j = job_new(id, json, req->conn);
        if (!j)
            return http_send_error(req->conn, 503, "%d downloads are being written now; "
                                                   "try again shortly", API_EXPORTS_MAX);
        r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, EXPORT_BLOCK_BYTES,
                                              export_read, j, export_free);
        if (!r)
            export_free(j);
    }
    if (!r)
        return MHD_NO;
    char disp[96];
    snprintf(disp, sizeof disp, "attachment; filename=\"hilbench-%lld.%s\"", (long long)id,
             json ? "json" : "csv");
    MHD_add_response_header(r, "Content-Type",
                            json ? "application/json" : "text/csv; charset=utf-8");
    MHD_add_response_header(r, "Content-Disposition", disp);
    MHD_add_response_header(r, "Cache-Control", "no-store");
    http_add_common_headers(r);
    enum MHD_Result ret = MHD_queue_response(req->conn, 200, r);
    MHD_destroy_response(r);
    return ret;
}
