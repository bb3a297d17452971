/* http.c — the libmicrohttpd daemon, request bodies, and the rules every request obeys.
 *
 * One daemon, epoll with a thread pool the size of the machine (the API is cheap per
 * request; the live streams park themselves with suspend/resume instead of holding a
 * thread). A request's body is collected up to HTTP_BODY_LIMIT (a declared
 * Content-Length above it is refused before the body is read). Before any handler
 * runs: the Host header must name this server (this is what defeats DNS rebinding):
 * its listen address, a --host name, loopback names on loopback, and on a wildcard
 * address any address literal and this machine's gethostname() (and NAME.local);
 * Host, Origin, Content-Type and Authorization come at most once each (400); and a
 * request that changes something (not GET, HEAD or OPTIONS) must also carry a matching
 * Origin if any, Content-Type: application/json (which a foreign page cannot send
 * without a CORS preflight, and a preflight gets 405), and the bearer token when one
 * is set. A request target in absolute-form (http://host:port/path, RFC 9112 3.2.2) is
 * served by its path once its authority names this server as a Host must. Framing a
 * proxy could read otherwise than MHD does (Transfer-Encoding with Content-Length, two
 * of either, a transfer coding other than chunked, chunked in HTTP/1.0) is refused
 * before the body is read, and the connection closed.
 *
 * Nothing slow runs on the daemon's threads: a request whose answer takes long to
 * build (a large samples answer) is handed to a small pool of job threads with its
 * connection suspended (http_defer), and downloads are fed by their own threads
 * (api_export.c), so /api/health and a Stop are answered at once whatever else is
 * being served. One address but loopback holds at most HTTP_PER_IP_LIMIT connections
 * (http_iplimit.c) and an idle one is closed after HTTP_IDLE_TIMEOUT_S (http.h). A query key given twice is
 * refused. Over-long query strings and headers are refused here as JSON; only
 * what does not fit MHD's per-connection memory, or a Content-Length it cannot parse,
 * gets MHD's own HTML error page (it has no hook for those). */
#include "http.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <netinet/in.h>
#include <netdb.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include "api.h"
#include "http_iplimit.h"
#include "json_text.h"
#include "utf8.h"

#define HTTP_THREAD_NICE 10

static struct MHD_Daemon *g_daemon;
static http_config_t g_cfg;

typedef struct http_job http_job_t;

typedef struct conn_ctx {
    char *body;
    size_t len, cap;
    bool too_big;
    bool answered;
    http_job_t *job; /* deferred: its answer is sent when the connection resumes */
} conn_ctx_t;

struct http_job {
    struct MHD_Connection *conn;
    http_work_fn work;
    void *arg;
    void (*free_arg)(void *);
    http_answer_t answer;
    bool done;
    http_job_t *next;
};

static pthread_mutex_t g_job_mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t g_job_cv = PTHREAD_COND_INITIALIZER;
static http_job_t *g_job_head, *g_job_tail;
static int g_job_waiting;
static bool g_job_stop;
static pthread_t g_job_threads[HTTP_JOB_THREADS];
static int g_job_nthreads;

static const char CSP[] =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "connect-src 'self'; font-src 'self'; manifest-src 'self'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'";

void http_add_common_headers(struct MHD_Response *r)
{
    MHD_add_response_header(r, "Content-Security-Policy", CSP);
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(r, "X-Frame-Options", "DENY");
    MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
    MHD_add_response_header(r, "Cross-Origin-Resource-Policy", "same-origin");
}

/* A response with the common headers, and one more (name NULL: none). */
static enum MHD_Result send_with(struct MHD_Connection *c, unsigned status, const char *ctype,
                                 const void *body, size_t len, bool no_store,
                                 const char *name, const char *value)
{
    struct MHD_Response *r =
        MHD_create_response_from_buffer(len, (void *)body, MHD_RESPMEM_MUST_COPY);
    if (!r)
        return MHD_NO;
    MHD_add_response_header(r, "Content-Type", ctype);
    if (no_store)
        MHD_add_response_header(r, "Cache-Control", "no-store");
    http_add_common_headers(r);
    if (status == 401)
        MHD_add_response_header(r, "WWW-Authenticate", "Bearer");
    if (status == 503 || status == 429)
        MHD_add_response_header(r, "Retry-After", "5");
    if (name)
        MHD_add_response_header(r, name, value);
    enum MHD_Result ret = MHD_queue_response(c, status, r);
    MHD_destroy_response(r);
    return ret;
}

enum MHD_Result http_send(struct MHD_Connection *c, unsigned status, const char *ctype,
                          const void *body, size_t len, bool no_store)
{
    return send_with(c, status, ctype, body, len, no_store, NULL, NULL);
}

char *http_json_text(const json_t *j) { return json_text_dumps(j, JSON_COMPACT); }

/* text (freed here; NULL: out of memory) as a JSON answer */
static enum MHD_Result send_json_text(struct MHD_Connection *c, unsigned status, char *text)
{
    if (!text)
        return http_send_error(c, 500, "could not encode the answer");
    enum MHD_Result ret = http_send(c, status, "application/json", text, strlen(text), true);
    free(text);
    return ret;
}

enum MHD_Result http_send_json(struct MHD_Connection *c, unsigned status, json_t *j)
{
    char *text = http_json_text(j);
    json_decref(j);
    return send_json_text(c, status, text);
}

enum MHD_Result http_send_json_prec(struct MHD_Connection *c, unsigned status, json_t *j,
                                    int digits)
{
    char *text = json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(digits));
    json_decref(j);
    return send_json_text(c, status, text);
}

/* {"error": the message}, as text to free; NULL when out of memory. The message
 * quotes what the client sent, which need not be UTF-8 (a %ff in a query, a byte in a
 * header), and may have been cut inside a character: jansson takes neither, so the
 * bad bytes are spelled \xNN first. A refusal must never turn into a 500 or lose the
 * words that say what was wrong. */
static char *error_text(const char *fmt, va_list ap)
{
    char msg[512], clean[4 * sizeof msg];
    vsnprintf(msg, sizeof msg, fmt, ap);
    utf8_clean(msg, strlen(msg), clean, sizeof clean);
    json_t *j = json_pack("{s:s}", "error", clean);
    char *text = j ? json_dumps(j, JSON_COMPACT) : NULL;
    json_decref(j);
    return text;
}

enum MHD_Result http_send_error(struct MHD_Connection *c, unsigned status, const char *fmt,
                                ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *text = error_text(fmt, ap);
    va_end(ap);
    const char *body = text ? text : "{\"error\":\"out of memory while building the message\"}";
    enum MHD_Result ret = http_send(c, status, "application/json", body, strlen(body), true);
    free(text);
    return ret;
}

static char *error_textf(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *text = error_text(fmt, ap);
    va_end(ap);
    return text;
}

enum MHD_Result http_send_not_allowed(struct MHD_Connection *c, const char *allow,
                                      const char *method, const char *url)
{
    char *text = error_textf("%.40s is not allowed on %.200s (allowed: %s)", method, url, allow);
    const char *body = text ? text : "{\"error\":\"method not allowed\"}";
    enum MHD_Result ret = send_with(c, 405, "application/json", body, strlen(body), true,
                                    "Allow", allow);
    free(text);
    return ret;
}

const char *http_arg(const http_req_t *req, const char *key)
{
    return MHD_lookup_connection_value(req->conn, MHD_GET_ARGUMENT_KIND, key);
}

typedef struct args_check {
    const char *const *known;
    const char *unknown;
} args_check_t;

static enum MHD_Result find_unknown(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value)
{
    (void)kind;
    (void)value;
    args_check_t *a = cls;
    if (!key[0]) /* ?a=1&&b=2: an empty piece, no argument */
        return MHD_YES;
    for (int i = 0; a->known[i]; i++)
        if (!strcmp(key, a->known[i]))
            return MHD_YES;
    a->unknown = key;
    return MHD_NO;
}

/* MHD looks arguments up ignoring case, so an exact spelling is asked for here: a
 * misspelt or differently cased argument is named rather than silently used or dropped. */
bool http_args_known(const http_req_t *req, const char *const *known, const char *what,
                     enum MHD_Result *ret)
{
    args_check_t a = {.known = known, .unknown = NULL};
    MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, find_unknown, &a);
    if (!a.unknown)
        return true;
    char list[256] = "";
    size_t n = 0;
    for (int i = 0; known[i] && n < sizeof list; i++)
        n += (size_t)snprintf(list + n, sizeof list - n, "%s%s", i ? ", " : "", known[i]);
    *ret = http_send_error(req->conn, 400, "unknown query argument '%.100s' (%s takes %s)",
                           a.unknown, what, known[0] ? list : "none");
    return false;
}

/* ---- deferred work ------------------------------------------------------------- */

void http_answer_error(http_answer_t *out, unsigned status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    free(out->body);
    out->status = status;
    out->body = error_text(fmt, ap);
    if (!out->body) /* out of memory: the status still says what kind of refusal */
        out->body = strdup("{\"error\":\"out of memory while building the message\"}");
    out->len = out->body ? strlen(out->body) : 0;
    va_end(ap);
}

static void *job_main(void *arg)
{
    (void)arg;
    if (setpriority(PRIO_PROCESS, (id_t)gettid(), HTTP_THREAD_NICE)) { /* best effort */ }
    pthread_mutex_lock(&g_job_mu);
    for (;;) {
        while (!g_job_head && !g_job_stop)
            pthread_cond_wait(&g_job_cv, &g_job_mu);
        if (!g_job_head)
            break; /* stopping, and nothing left to do */
        http_job_t *j = g_job_head;
        g_job_head = j->next;
        if (!g_job_head)
            g_job_tail = NULL;
        g_job_waiting--;
        pthread_mutex_unlock(&g_job_mu);
        j->work(j->arg, &j->answer);
        if (j->free_arg)
            j->free_arg(j->arg);
        if (!j->answer.body)
            http_answer_error(&j->answer, 500, "could not build the answer");
        struct MHD_Connection *conn = j->conn;
        pthread_mutex_lock(&g_job_mu);
        j->done = true;
        pthread_mutex_unlock(&g_job_mu);
        MHD_resume_connection(conn);
        pthread_mutex_lock(&g_job_mu);
    }
    pthread_mutex_unlock(&g_job_mu);
    return NULL;
}

enum MHD_Result http_defer(const http_req_t *req, http_work_fn work, void *arg,
                           void (*free_arg)(void *))
{
    conn_ctx_t *cx = req->ctx;
    http_job_t *j = calloc(1, sizeof *j);
    /* The check and the enqueue are one step: a job queued after jobs_stop saw an
     * empty queue would never run, and its connection would stay parked, which
     * MHD_stop_daemon does not survive. */
    pthread_mutex_lock(&g_job_mu);
    bool full = g_job_waiting >= HTTP_JOB_QUEUE || g_job_stop || !g_job_nthreads;
    if (!j || full) {
        pthread_mutex_unlock(&g_job_mu);
        free(j);
        if (free_arg)
            free_arg(arg);
        return http_send_error(req->conn, 503, "the server is busy with %d large requests; "
                                               "try again shortly", HTTP_JOB_QUEUE);
    }
    *j = (http_job_t){.conn = req->conn, .work = work, .arg = arg, .free_arg = free_arg};
    cx->job = j;
    /* Suspended before the job can finish and resume it. */
    MHD_suspend_connection(req->conn);
    if (g_job_tail)
        g_job_tail->next = j;
    else
        g_job_head = j;
    g_job_tail = j;
    g_job_waiting++;
    pthread_cond_signal(&g_job_cv);
    pthread_mutex_unlock(&g_job_mu);
    return MHD_YES;
}

static enum MHD_Result job_send(struct MHD_Connection *c, conn_ctx_t *cx)
{
    http_job_t *j = cx->job;
    cx->job = NULL;
    struct MHD_Response *r = MHD_create_response_from_buffer(
        j->answer.len, j->answer.body, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(j->answer.body);
        free(j);
        return MHD_NO;
    }
    MHD_add_response_header(r, "Content-Type", "application/json");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    http_add_common_headers(r);
    if (j->answer.status == 503)
        MHD_add_response_header(r, "Retry-After", "5");
    enum MHD_Result ret = MHD_queue_response(c, j->answer.status, r);
    MHD_destroy_response(r);
    free(j);
    return ret;
}

static int jobs_start(void)
{
    g_job_stop = false;
    g_job_nthreads = 0;
    for (int i = 0; i < HTTP_JOB_THREADS; i++) {
        if (pthread_create(&g_job_threads[i], NULL, job_main, NULL))
            break;
        g_job_nthreads++;
    }
    return g_job_nthreads ? 0 : -1;
}

/* The jobs left are run to their end (each is bounded), so every suspended
 * connection has been resumed before the daemon stops. */
static void jobs_stop(void)
{
    pthread_mutex_lock(&g_job_mu);
    g_job_stop = true;
    pthread_cond_broadcast(&g_job_cv);
    pthread_mutex_unlock(&g_job_mu);
    for (int i = 0; i < g_job_nthreads; i++)
        pthread_join(g_job_threads[i], NULL);
    pthread_mutex_lock(&g_job_mu); /* http_defer reads it under the lock */
    g_job_nthreads = 0;
    pthread_mutex_unlock(&g_job_mu);
}

/* libmicrohttpd's own messages, on stderr as before, but without the one a client
 * closing a stream gives (a page leaving a live view, a cut download): that is how
 * streams end, not a fault worth a line each time. */
static void mhd_log(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    char line[512];
    vsnprintf(line, sizeof line, fmt, ap);
    if (strstr(line, "socket is no longer available for sending"))
        return;
    fputs(line, stderr);
}

/* ---- pure checks ---------------------------------------------------------------- */

bool http_token_ok(const char *expected, const char *authorization)
{
    /* The scheme name is case-insensitive (RFC 9110, 11.1), then one or more spaces. */
    static const char scheme[] = "Bearer";
    if (!expected || !authorization || strncasecmp(authorization, scheme, sizeof scheme - 1) ||
        authorization[sizeof scheme - 1] != ' ')
        return false;
    const char *given = authorization + sizeof scheme - 1;
    while (*given == ' ')
        given++;
    size_t n_exp = strlen(expected), n_given = strlen(given);
    /* Every byte of the expected token is compared whatever the given one holds, so
     * the time taken says nothing about how much of it matched. */
    unsigned char diff = (unsigned char)(n_exp != n_given);
    for (size_t i = 0; i < n_exp; i++) {
        unsigned char g = i < n_given ? (unsigned char)given[i] : 0;
        diff |= g ^ (unsigned char)expected[i];
    }
    return diff == 0 && n_exp > 0;
}

int http_json_depth(const char *text, size_t len)
{
    int depth = 0, deepest = 0;
    bool in_string = false;
    for (size_t i = 0; i < len; i++) {
        char ch = text[i];
        if (in_string) {
            if (ch == '\\')
                i++;
            else if (ch == '"')
                in_string = false;
        } else if (ch == '"') {
            in_string = true;
        } else if (ch == '[' || ch == '{') {
            if (++depth > deepest)
                deepest = depth;
        } else if (ch == ']' || ch == '}') {
            depth--;
        }
    }
    return deepest;
}

bool http_path_is_safe(const char *path)
{
    if (!path || path[0] != '/')
        return false;
    const char *seg = path + 1;
    for (const char *p = path + 1;; p++) {
        if (*p == '/' || *p == '\0') {
            size_t n = (size_t)(p - seg);
            /* no empty, "." or ".." segment, no hidden file, no trailing slash */
            if (n == 0)
                return false;
            if (n > 0 && seg[0] == '.')
                return false;
            if (*p == '\0')
                return true;
            seg = p + 1;
            continue;
        }
        if (!(isalnum((unsigned char)*p) || *p == '.' || *p == '-' || *p == '_'))
            return false;
    }
}

const char *http_mime_for(const char *path)
{
    static const struct { const char *ext, *type; } types[] = {
        {".html", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".mjs", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".svg", "image/svg+xml"},
        {".png", "image/png"},
        {".ico", "image/x-icon"},
        {".txt", "text/plain; charset=utf-8"},
        {".webmanifest", "application/manifest+json"},
    };
    const char *dot = strrchr(path, '.');
    if (!dot || strchr(dot, '/'))
        return NULL;
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (!strcasecmp(dot, types[i].ext))
            return types[i].type;
    return NULL;
}

/* Any spelling of INADDR_ANY ("0.0.0.0", "0", what inet_aton takes, as getaddrinfo
 * does) or in6addr_any ("::", "0:0::0"). */
static bool is_wildcard(const char *host)
{
    struct in_addr v4;
    struct in6_addr v6;
    if (!host[0])
        return true;
    if (inet_aton(host, &v4))
        return v4.s_addr == htonl(INADDR_ANY);
    return inet_pton(AF_INET6, host, &v6) == 1 && !memcmp(&v6, &in6addr_any, sizeof v6);
}

static bool is_ip_literal(const char *name)
{
    unsigned char buf[16];
    return inet_pton(AF_INET, name, buf) == 1 || inet_pton(AF_INET6, name, buf) == 1;
}

static bool name_allowed(const http_config_t *cfg, const char *name)
{
    if (!strcasecmp(name, cfg->host))
        return true;
    for (int i = 0; i < cfg->n_names; i++)
        if (!strcasecmp(name, cfg->names[i]))
            return true;
    bool loopback_name = !strcasecmp(name, "localhost") || !strcmp(name, "127.0.0.1") ||
                         !strcmp(name, "::1");
    if (cfg->loopback && loopback_name)
        return true;
    if (is_wildcard(cfg->host)) {
        /* Listening everywhere: any address literal names us (DNS rebinding needs a
         * domain name), and so does this machine's own name. */
        if (loopback_name || is_ip_literal(name))
            return true;
        char me[256];
        if (gethostname(me, sizeof me) == 0) {
            me[sizeof me - 1] = '\0';
            size_t n = strlen(me);
            if (!strcasecmp(name, me))
                return true;
            if (!strncasecmp(name, me, n) && !strcasecmp(name + n, ".local"))
                return true;
        }
    }
    return false;
}

static bool dns_name_valid(const char *name)
{
    size_t n = strlen(name);
    if (n == 0 || n > 253)
        return false;
    const char *label = name;
    bool all_digits = true;
    for (;;) {
        size_t len = strcspn(label, ".");
        if (len == 0 || len > 63 || label[0] == '-' || label[len - 1] == '-' ||
            strspn(label, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-") <
                len)
            return false;
        all_digits = strspn(label, "0123456789") >= len;
        if (label[len] == '\0')
            break;
        label += len + 1;
    }
    return !all_digits; /* 10.0.0.300 is neither an address nor a name */
}

bool http_name_valid(const char *name, char *out, size_t cap)
{
    char bare[256];
    size_t n = strlen(name);
    if (n >= sizeof bare)
        return false;
    unsigned char addr[16];
    if (n > 2 && name[0] == '[' && name[n - 1] == ']') {
        memcpy(bare, name + 1, n - 2);
        bare[n - 2] = '\0';
        if (inet_pton(AF_INET6, bare, addr) != 1)
            return false;
    } else {
        memcpy(bare, name, n + 1);
        if (inet_pton(AF_INET6, bare, addr) != 1 && inet_pton(AF_INET, bare, addr) != 1 &&
            !dns_name_valid(bare))
            return false;
    }
    if (strlen(bare) >= cap)
        return false;
    memcpy(out, bare, strlen(bare) + 1);
    return true;
}

/* "name:port", "[v6]:port" or a bare name (port 80), with any spaces or tabs around
 * it (a field value's optional whitespace, RFC 9110 5.5, which MHD may leave on). */
bool http_host_allowed(const http_config_t *cfg, const char *value)
{
    if (!value)
        return false;
    while (*value == ' ' || *value == '\t')
        value++;
    size_t len = strlen(value);
    while (len && (value[len - 1] == ' ' || value[len - 1] == '\t'))
        len--;
    if (len == 0 || len > 255)
        return false;
    char host[256];
    memcpy(host, value, len);
    host[len] = '\0';
    char name[256];
    const char *port_s = NULL;
    if (host[0] == '[') {
        const char *end = strchr(host, ']');
        if (!end)
            return false;
        size_t n = (size_t)(end - host - 1);
        memcpy(name, host + 1, n);
        name[n] = '\0';
        if (end[1] == ':')
            port_s = end + 2;
        else if (end[1] != '\0')
            return false;
    } else {
        const char *colon = strchr(host, ':');
        size_t n = colon ? (size_t)(colon - host) : strlen(host);
        memcpy(name, host, n);
        name[n] = '\0';
        if (colon)
            port_s = colon + 1;
    }
    unsigned long port = 80;
    if (port_s) {
        char *end;
        if (!isdigit((unsigned char)*port_s))
            return false;
        port = strtoul(port_s, &end, 10);
        if (*end)
            return false;
    }
    return port == cfg->port && name_allowed(cfg, name);
}

bool http_origin_allowed(const http_config_t *cfg, const char *origin)
{
    static const char scheme[] = "http://";
    while (origin && (*origin == ' ' || *origin == '\t'))
        origin++; /* the field's optional whitespace; none inside the origin */
    if (!origin || strncasecmp(origin, scheme, sizeof scheme - 1))
        return false;
    const char *host = origin + sizeof scheme - 1;
    return *host != ' ' && *host != '\t' && http_host_allowed(cfg, host);
}

/* ---- the access handler ----------------------------------------------------------- */

/* OPTIONS and TRACE change nothing either: they go on to the router's 405 with Allow
 * (no preflight is answered, so a foreign page still cannot send JSON). Any other
 * method, one unknown included, is held to the rules of one that changes things. */
static bool is_mutating(const char *method)
{
    return strcmp(method, "GET") && strcmp(method, "HEAD") && strcmp(method, "OPTIONS") &&
           strcmp(method, "TRACE");
}

static bool content_type_is_json(const char *ct)
{
    static const char want[] = "application/json";
    if (!ct || strncasecmp(ct, want, sizeof want - 1))
        return false;
    char next = ct[sizeof want - 1];
    return next == '\0' || next == ';' || next == ' ';
}

/* The headers the rules read, each of which must come at most once: a check reads
 * one of two Host (or Origin, Content-Type, Authorization) headers, and a proxy or
 * handler behind it might read the other. */
static const char *const single_headers[] = {"Host", "Origin", "Content-Type",
                                             "Authorization"};
#define N_SINGLE (sizeof single_headers / sizeof single_headers[0])

static enum MHD_Result count_single(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value)
{
    (void)kind;
    (void)value;
    int *count = cls;
    for (size_t i = 0; i < N_SINGLE; i++)
        if (!strcasecmp(key, single_headers[i]))
            count[i]++;
    return MHD_YES;
}

static bool check_repeats(struct MHD_Connection *c, enum MHD_Result *ret)
{
    int count[N_SINGLE] = {0};
    MHD_get_connection_values(c, MHD_HEADER_KIND, count_single, count);
    for (size_t i = 0; i < N_SINGLE; i++)
        if (count[i] > 1) {
            *ret = http_send_error(c, 400, "the %s header is given %d times: give it once",
                                   single_headers[i], count[i]);
            return false;
        }
    return true;
}

/* Returns true when the request may go on; otherwise an error is queued in *ret. */
static bool check_rules(struct MHD_Connection *c, const char *method, enum MHD_Result *ret)
{
    if (!check_repeats(c, ret))
        return false;
    const char *host = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Host");
    if (!http_host_allowed(&g_cfg, host)) {
        *ret = http_send_error(c, 403, "the Host header (%s) does not name this server",
                               host ? host : "missing");
        return false;
    }
    if (!is_mutating(method))
        return true;
    const char *origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
    if (origin && !http_origin_allowed(&g_cfg, origin)) {
        *ret = http_send_error(c, 403, "requests from another site (Origin %s) are refused",
                               origin);
        return false;
    }
    const char *ct = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Type");
    if (!content_type_is_json(ct)) {
        *ret = http_send_error(c, 415, "a request that changes something needs "
                                       "Content-Type: application/json");
        return false;
    }
    if (g_cfg.token) {
        const char *auth = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Authorization");
        if (!http_token_ok(g_cfg.token, auth)) {
            *ret = http_send_error(c, 401, "this server needs Authorization: Bearer <token> "
                                           "for requests that change something");
            return false;
        }
    }
    return true;
}

static enum MHD_Result add_size(void *cls, enum MHD_ValueKind kind, const char *key,
                                const char *value)
{
    (void)kind;
    size_t *n = cls;
    *n += strlen(key) + (value ? strlen(value) : 0) + 4;
    return MHD_YES;
}

#define QUERY_MAX_KEYS 256

typedef struct query_keys {
    const char *key[QUERY_MAX_KEYS];
    int n;
    bool too_many;
    const char *nameless; /* the value of an argument with no name (?=1), if any */
} query_keys_t;

static enum MHD_Result add_key(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *value)
{
    (void)kind;
    (void)value;
    query_keys_t *k = cls;
    if (!key[0] && value) { /* ?=1: a value for no name, which every handler skipped */
        k->nameless = value;
        return MHD_NO;
    }
    if (!key[0]) /* ?a=1&&b=2: an empty piece, no argument (every handler skips it) */
        return MHD_YES;
    if (k->n == QUERY_MAX_KEYS) {
        k->too_many = true;
        return MHD_NO;
    }
    k->key[k->n++] = key;
    return MHD_YES;
}

static int key_cmp(const void *a, const void *b)
{
    return strcasecmp(*(const char *const *)a, *(const char *const *)b);
}

/* A key given twice (?scenario=a&scenario=b) is refused: a handler reads one of them,
 * and which one would be a guess the client did not make. */
static bool check_query_keys(struct MHD_Connection *c, enum MHD_Result *ret)
{
    query_keys_t k = {.n = 0};
    MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, add_key, &k);
    if (k.nameless) {
        char shown[64];
        utf8_clean(k.nameless, strlen(k.nameless), shown, sizeof shown);
        *ret = http_send_error(c, 400, "a query argument has no name ('=%s'): give it as "
                                       "NAME=VALUE", shown);
        return false;
    }
    if (k.too_many) {
        *ret = http_send_error(c, 400, "the query string has more than %d arguments",
                               QUERY_MAX_KEYS);
        return false;
    }
    qsort(k.key, (size_t)k.n, sizeof k.key[0], key_cmp);
    for (int i = 1; i < k.n; i++)
        if (!strcasecmp(k.key[i], k.key[i - 1])) {
            *ret = http_send_error(c, 400, "the query argument '%.100s' is given more than "
                                           "once: give it once", k.key[i]);
            return false;
        }
    return true;
}

/* Query strings and headers within bounds a sane client keeps (MHD has let through
 * anything that fits HTTP_CONN_MEMORY), and no query key twice. */
static bool check_sizes(struct MHD_Connection *c, enum MHD_Result *ret)
{
    size_t query = 0, headers = 0;
    MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, add_size, &query);
    if (query > HTTP_QUERY_LIMIT) {
        *ret = http_send_error(c, 414, "the query string is longer than %d bytes",
                               HTTP_QUERY_LIMIT);
        return false;
    }
    if (query && !check_query_keys(c, ret))
        return false;
    MHD_get_connection_values(c, MHD_HEADER_KIND, add_size, &headers);
    if (headers > HTTP_HEADERS_LIMIT) {
        *ret = http_send_error(c, 431, "the request headers are larger than %d bytes",
                               HTTP_HEADERS_LIMIT);
        return false;
    }
    return true;
}

/* ---- message framing (RFC 9112 6) ------------------------------------------------ */

typedef struct framing {
    int n_te, n_cl;
    const char *te;
    const char *bad_name;  /* a header name that is no token, or a framing name run on */
    const char *bad_value; /* the name of a header whose value holds a CR or LF */
} framing_t;

/* RFC 9110 5.6.2: a header name is a token. */
static bool is_token(const char *s)
{
    if (!*s)
        return false;
    for (; *s; s++)
        if (!isalnum((unsigned char)*s) && !strchr("!#$%&'*+-.^_`|~", *s))
            return false;
    return true;
}

/* libmicrohttpd 0.9.75 keeps what a proxy may read as a framing header under another
 * name: "Transfer-Encoding : chunked" as "Transfer-Encoding ", a folded
 * "Transfer-Encoding:\r\n chunked" as "Transfer-Encodingchunked", a continuation line
 * glued onto the header before it. */
static bool runs_on(const char *key, const char *name)
{
    size_t n = strlen(name);
    return strncasecmp(key, name, n) == 0 && key[n] != '\0';
}

static enum MHD_Result scan_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                   const char *value)
{
    (void)kind;
    framing_t *f = cls;
    if (!f->bad_name && (!is_token(key) || runs_on(key, "Transfer-Encoding") ||
                         runs_on(key, "Content-Length")))
        f->bad_name = key;
    if (!f->bad_value && value && strpbrk(value, "\r\n"))
        f->bad_value = key;
    if (!strcasecmp(key, "Transfer-Encoding")) {
        f->n_te++;
        f->te = value;
    } else if (!strcasecmp(key, "Content-Length")) {
        f->n_cl++;
    }
    return MHD_YES;
}

/* An answer that ends the connection: the body of a request whose framing is in doubt
 * is never read as the start of another request. */
static enum MHD_Result send_closing(struct MHD_Connection *c, unsigned status,
                                    const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static enum MHD_Result send_closing(struct MHD_Connection *c, unsigned status,
                                    const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *text = error_text(fmt, ap);
    va_end(ap);
    const char *body = text ? text : "{\"error\":\"bad request framing\"}";
    enum MHD_Result ret = send_with(c, status, "application/json", body, strlen(body), true,
                                    "Connection", "close");
    free(text);
    return ret;
}

/* What libmicrohttpd 0.9.75 (Debian's) lets through: it takes a chunked body whatever
 * Content-Length also says and keeps the connection open, reads the first of two
 * Content-Length or Transfer-Encoding headers, and waits until the idle timeout for a
 * body in a transfer coding it does not know. A front proxy reading the other header,
 * or the other length, would see another request in the same bytes: request
 * smuggling. Each is refused here, before any of the body is read, and the connection
 * closed. (MHD itself refuses a Content-Length it cannot parse, bad chunk sizes and a
 * NUL in a header name. A NUL in a header value, or in the request target, libmicrohttpd
 * 0.9.75 ends the text at and hands on no length that tells it (MHD_get_connection_values_n
 * counts the cut text): what is checked here and used is the text before the NUL, and
 * nothing after it reaches a handler.) */
static bool check_framing(struct MHD_Connection *c, const char *version,
                          enum MHD_Result *ret)
{
    framing_t f = {0};
    MHD_get_connection_values(c, MHD_HEADER_KIND, scan_header, &f);
    if (f.bad_name) {
        *ret = send_closing(c, 400, "a header line is malformed (its name reads '%.60s'): "
                                    "a name is a token followed at once by ':', on one line "
                                    "(RFC 9112 5)", f.bad_name);
        return false;
    }
    if (f.bad_value) {
        *ret = send_closing(c, 400, "the %.60s header's value holds a CR or LF (RFC 9112 5): "
                                    "give it on one line", f.bad_value);
        return false;
    }
    if (f.n_te > 1 || f.n_cl > 1) {
        *ret = send_closing(c, 400, "the %s header is given %d times: give it once",
                            f.n_te > 1 ? "Transfer-Encoding" : "Content-Length",
                            f.n_te > 1 ? f.n_te : f.n_cl);
        return false;
    }
    if (!f.n_te)
        return true;
    if (f.n_cl) {
        *ret = send_closing(c, 400, "a request with both Transfer-Encoding and "
                                    "Content-Length is refused (RFC 9112 6.1: they can "
                                    "be read as two different requests): send one of them");
        return false;
    }
    if (!strcmp(version, MHD_HTTP_VERSION_1_0)) {
        *ret = send_closing(c, 400, "Transfer-Encoding is not HTTP/1.0 (RFC 9112 6.1): send "
                                    "Content-Length, or use HTTP/1.1");
        return false;
    }
    const char *te = f.te ? f.te : "";
    while (*te == ' ' || *te == '\t')
        te++;
    size_t n = strlen(te);
    while (n && (te[n - 1] == ' ' || te[n - 1] == '\t'))
        n--;
    if (n != 7 || strncasecmp(te, "chunked", 7)) {
        /* RFC 9112 6.1 suggests 501 here, but the bench answers every bad request with
         * a 4xx (a 5xx reads as the server's fault and invites a retry) */
        *ret = send_closing(c, 400, "Transfer-Encoding '%.*s' is not supported: send the "
                                    "body as it is (Content-Length) or chunked",
                            (int)(n < 60 ? n : 60), te);
        return false;
    }
    return true;
}

/* ---- the request target (RFC 9112 3.2) -------------------------------------------- */

/* The path of the target: origin-form (/path) as it is, absolute-form
 * (http://authority/path, which a server must accept, RFC 9112 3.2.2) by its path once
 * its authority names this server, as the Host rules have it. The Host header must name
 * it too (check_rules): a proxy in front reading Host and this server reading the
 * target can then never disagree about which server a request is for. Any other scheme
 * is 400: this server speaks plain http. */
static bool target_path(struct MHD_Connection *c, const char *url, const char **path,
                        enum MHD_Result *ret)
{
    *path = url;
    static const char http[] = "http://";
    if (strncasecmp(url, http, sizeof http - 1)) {
        const char *colon = strstr(url, "://");
        if (colon && url[0] != '/' && colon > url &&
            strspn(url, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789+-.") ==
                (size_t)(colon - url)) {
            *ret = http_send_error(c, 400, "the request target %.200s is not an http:// URL "
                                           "(this server speaks plain HTTP)", url);
            return false;
        }
        return true;
    }
    const char *auth = url + sizeof http - 1;
    size_t n = strcspn(auth, "/");
    char authority[256];
    if (n == 0 || n >= sizeof authority || memchr(auth, '@', n)) {
        *ret = http_send_error(c, 400, "the request target %.200s needs an authority "
                                       "(host:port, no user name)", url);
        return false;
    }
    memcpy(authority, auth, n);
    authority[n] = '\0';
    if (!http_host_allowed(&g_cfg, authority)) {
        *ret = http_send_error(c, 403, "the request target's authority (%s) does not name "
                                       "this server", authority);
        return false;
    }
    *path = auth[n] ? auth + n : "/";
    return true;
}

static bool body_append(conn_ctx_t *cx, const char *data, size_t n)
{
    if (cx->len + n > HTTP_BODY_LIMIT)
        return false;
    if (cx->len + n + 1 > cx->cap) {
        size_t cap = cx->cap ? cx->cap * 2 : 1024;
        while (cap < cx->len + n + 1)
            cap *= 2;
        char *p = realloc(cx->body, cap);
        if (!p)
            return false;
        cx->body = p;
        cx->cap = cap;
    }
    memcpy(cx->body + cx->len, data, n);
    cx->len += n;
    cx->body[cx->len] = '\0';
    return true;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version,
                                  const char *upload, size_t *upload_size, void **con_cls)
{
    (void)cls;
    /* The HTTP threads yield to the runs: a busy page must not starve the stepping
     * thread, the virtual board or the sample writer. (Linux: nice is per thread.) */
    static _Thread_local bool niced;
    if (!niced) {
        niced = true;
        if (setpriority(PRIO_PROCESS, (id_t)gettid(), HTTP_THREAD_NICE)) { /* best effort */ }
    }
    conn_ctx_t *cx = *con_cls;
    if (!cx) {
        cx = calloc(1, sizeof *cx);
        if (!cx)
            return MHD_NO;
        *con_cls = cx;
        enum MHD_Result refused;
        if (!check_framing(c, version, &refused)) {
            cx->answered = true;
            return refused;
        }
        const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Length");
        if (cl && strtoull(cl, NULL, 10) > HTTP_BODY_LIMIT) {
            cx->answered = true;
            return http_send_error(c, 413, "the request body is larger than %d bytes",
                                   HTTP_BODY_LIMIT);
        }
        return MHD_YES;
    }
    if (*upload_size) {
        if (!cx->too_big && !body_append(cx, upload, *upload_size))
            cx->too_big = true;
        *upload_size = 0;
        return MHD_YES;
    }
    if (cx->job)
        return job_send(c, cx); /* resumed: the job is done */
    if (cx->answered)
        return MHD_YES;
    cx->answered = true;
    if (cx->too_big)
        return http_send_error(c, 413, "the request body is larger than %d bytes",
                               HTTP_BODY_LIMIT);

    enum MHD_Result refused;
    if (!target_path(c, url, &url, &refused) || !check_sizes(c, &refused) ||
        !check_rules(c, method, &refused))
        return refused;

    http_req_t req = {.conn = c, .method = method, .url = url, .body = cx->body,
                      .body_len = cx->len, .ctx = cx};
    if (!strncmp(url, "/api/", 5) || !strcmp(url, "/api"))
        return api_handle(&req);
    if (strcmp(method, "GET") && strcmp(method, "HEAD"))
        return http_send_not_allowed(c, "GET, HEAD", method, url);
    return http_static_serve(&req, &g_cfg);
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode toe)
{
    (void)cls;
    (void)c;
    (void)toe;
    conn_ctx_t *cx = *con_cls;
    if (cx) {
        if (cx->job) { /* done (jobs_stop ran them all) but never sent */
            free(cx->job->answer.body);
            free(cx->job);
        }
        free(cx->body);
        free(cx);
        *con_cls = NULL;
    }
}

/* MHD's own unescaping, except that %00 stays as it is: a NUL would cut the path
 * short ("/index.html%00.js" would name index.html), while a '%' left in it is simply
 * refused by http_path_is_safe. */
static size_t unescape(void *cls, struct MHD_Connection *c, char *s)
{
    (void)cls;
    (void)c;
    char *out = s;
    for (char *in = s; *in; in++) {
        if (in[0] == '%' && isxdigit((unsigned char)in[1]) && isxdigit((unsigned char)in[2])) {
            char hex[3] = {in[1], in[2], 0};
            long v = strtol(hex, NULL, 16);
            if (v != 0) {
                *out++ = (char)v;
                in += 2;
                continue;
            }
        }
        *out++ = *in;
    }
    *out = '\0';
    return (size_t)(out - s);
}

/* The per-address limit, loopback exempt (http_iplimit.h): MHD's own would count
 * 127.0.0.1 too, which every local client shares. */
static iplimit_t g_iplimit;

static enum MHD_Result accept_policy(void *cls, const struct sockaddr *addr, socklen_t len)
{
    (void)cls;
    return iplimit_admits(&g_iplimit, addr, len) ? MHD_YES : MHD_NO;
}

static void on_connection(void *cls, struct MHD_Connection *c, void **socket_context,
                          enum MHD_ConnectionNotificationCode code)
{
    (void)cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *ci =
            MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
        const struct sockaddr *sa = ci ? ci->client_addr : NULL;
        socklen_t len = !sa ? 0 : sa->sa_family == AF_INET6 ? sizeof(struct sockaddr_in6)
                                                              : sizeof(struct sockaddr_in);
        *socket_context = (void *)(intptr_t)iplimit_acquire(&g_iplimit, sa, len);
    } else if (code == MHD_CONNECTION_NOTIFY_CLOSED) {
        iplimit_release(&g_iplimit, (int)(intptr_t)*socket_context);
        *socket_context = NULL;
    }
}

int http_listen(http_config_t *cfg, char *err, size_t errlen)
{
    cfg->listen_fd = -1;
    struct addrinfo hints = {.ai_socktype = SOCK_STREAM, .ai_flags = AI_NUMERICHOST | AI_PASSIVE};
    struct addrinfo *ai = NULL;
    char port_s[8];
    snprintf(port_s, sizeof port_s, "%u", cfg->port);
    int rc = getaddrinfo(cfg->host[0] ? cfg->host : NULL, port_s, &hints, &ai);
    if (rc) {
        snprintf(err, errlen, "cannot listen on %s: %s (give a numeric address)", cfg->host,
                 gai_strerror(rc));
        return -1;
    }
    int fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    int on = 1;
    /* [::] listens on every address, IPv4 ones too (dual stack), as 0.0.0.0 does for
     * IPv4 and as the Host rules for a wildcard address expect; any other IPv6
     * address is that address alone */
    int v6only = !(ai->ai_family == AF_INET6 &&
                   IN6_IS_ADDR_UNSPECIFIED(&((const struct sockaddr_in6 *)ai->ai_addr)->sin6_addr));
    /* SO_REUSEADDR only passes a port's TIME_WAIT of a server just stopped; on Linux a
     * second listener is still refused (that would take SO_REUSEPORT) */
    bool ok = fd >= 0 && setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on) == 0 &&
              (ai->ai_family != AF_INET6 ||
               setsockopt(fd, IPPROTO_IPV6, IPV6_V6ONLY, &v6only, sizeof v6only) == 0) &&
              bind(fd, ai->ai_addr, ai->ai_addrlen) == 0 && listen(fd, SOMAXCONN) == 0;
    int e = errno;
    freeaddrinfo(ai);
    if (!ok) {
        if (fd >= 0)
            close(fd);
        snprintf(err, errlen, "cannot listen on %s port %u: %s", cfg->host, cfg->port,
                 e == EADDRINUSE      ? "the port is in use (another server? pick another with --listen)"
                 : e == EADDRNOTAVAIL ? "not an address of this machine"
                 : e == EINVAL        ? "not an address a server can listen on (an IPv4-mapped "
                                        "address: give the IPv4 one; a link-local one needs "
                                        "its interface)"
                 : e == EACCES        ? "permission denied (ports below 1024 need root)"
                                      : strerror(e));
        /* the port taken is the machine's state; an address it does not have, the user's */
        return e == EADDRINUSE || e == EACCES ? -1 : -2;
    }
    cfg->listen_fd = fd;
    return 0;
}

int http_start(const http_config_t *cfg, char *err, size_t errlen)
{
    /* HILBENCH_HTTP_LIMIT_LOOPBACK=1 (a test hook) counts loopback peers too. */
    const char *limit_loopback = getenv("HILBENCH_HTTP_LIMIT_LOOPBACK");
    iplimit_init(&g_iplimit, HTTP_PER_IP_LIMIT, !(limit_loopback && !strcmp(limit_loopback, "1")));
    g_cfg = *cfg;
    if (jobs_start()) {
        close(cfg->listen_fd);
        snprintf(err, errlen, "cannot start the HTTP job threads");
        return -1;
    }
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    unsigned pool = ncpu < 2 ? 2 : ncpu > 8 ? 8 : (unsigned)ncpu;
    unsigned flags = MHD_USE_EPOLL_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME |
                     MHD_USE_ERROR_LOG;
    if (strchr(cfg->host, ':'))
        flags |= MHD_USE_IPv6;
    g_daemon = MHD_start_daemon(flags, cfg->port, accept_policy, NULL, on_request, NULL,
                                MHD_OPTION_EXTERNAL_LOGGER, mhd_log, NULL,
                                MHD_OPTION_LISTEN_SOCKET, (MHD_socket)cfg->listen_fd,
                                MHD_OPTION_THREAD_POOL_SIZE, pool,
                                MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)HTTP_IDLE_TIMEOUT_S,
                                MHD_OPTION_CONNECTION_LIMIT, (unsigned)HTTP_CONNECTION_LIMIT,
                                MHD_OPTION_NOTIFY_CONNECTION, on_connection, NULL,
                                MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)HTTP_CONN_MEMORY,
                                MHD_OPTION_NOTIFY_COMPLETED, on_completed, NULL,
                                MHD_OPTION_UNESCAPE_CALLBACK, unescape, NULL,
                                MHD_OPTION_END);
    if (!g_daemon) {
        jobs_stop();
        close(cfg->listen_fd);
        snprintf(err, errlen, "cannot start the HTTP server on %s port %u", cfg->host, cfg->port);
        return -1;
    }
    return 0;
}

void http_stop(void)
{
    jobs_stop();
    if (g_daemon) {
        MHD_stop_daemon(g_daemon);
        g_daemon = NULL;
    }
}
