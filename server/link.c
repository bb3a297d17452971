/* link.c — the link object every backend shares: spec parsing, opening by spec,
 * read and write with deadlines on top of the backends' raw moves, the last error,
 * byte counters, and the corruption hook that fault tests use.
 *
 * The fd backends (serial, pty, tcp) share the poll/read/write code at the end of
 * this file, so a hang-up means the same thing on each: EIO, ENXIO or POLLHUP on a
 * tty is "device unplugged", EOF or a reset on a socket is "connection closed". */
#include "link_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

int64_t link_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int link_ms_left(int64_t deadline_ns)
{
    if (deadline_ns < 0)
        return -1;
    int64_t left = deadline_ns - link_now_ns();
    if (left <= 0)
        return 0;
    int64_t ms = (left + 999999) / 1000000;
    return ms > INT_MAX ? INT_MAX : (int)ms;
}

static int64_t deadline_after(int timeout_ms)
{
    return timeout_ms < 0 ? -1 : link_now_ns() + (int64_t)timeout_ms * 1000000;
}

const char *link_err_name(link_err_t kind)
{
    switch (kind) {
    case LINK_OK: return "ok";
    case LINK_ERR_BAD_SPEC: return "bad spec";
    case LINK_ERR_NO_DEVICE: return "no such device";
    case LINK_ERR_PERMISSION: return "permission denied";
    case LINK_ERR_BUSY: return "port busy";
    case LINK_ERR_NOT_SERIAL: return "not a serial device";
    case LINK_ERR_REFUSED: return "connection refused";
    case LINK_ERR_TIMEOUT: return "timed out";
    case LINK_ERR_UNPLUGGED: return "device unplugged";
    case LINK_ERR_CLOSED: return "connection closed";
    case LINK_ERR_IO: return "i/o error";
    }
    return "unknown error";
}

const char *link_kind_name(link_kind_t kind)
{
    switch (kind) {
    case LINK_KIND_SERIAL: return "serial";
    case LINK_KIND_PTY: return "pty";
    case LINK_KIND_TCP: return "tcp";
    case LINK_KIND_PIPE: return "pipe";
    case LINK_KIND_SOCKET: return "socket";
    }
    return "unknown";
}

void link_set_error(link_t *l, link_error_t *out, link_err_t kind, const char *fmt, ...)
{
    link_error_t e = { .kind = kind };
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e.msg, sizeof e.msg, fmt, ap);
    va_end(ap);
    if (out)
        *out = e;
    if (l) {
        pthread_mutex_lock(&l->err_lock);
        l->err = e;
        pthread_mutex_unlock(&l->err_lock);
    }
}

link_error_t link_last_error(link_t *l)
{
    pthread_mutex_lock(&l->err_lock);
    link_error_t e = l->err;
    pthread_mutex_unlock(&l->err_lock);
    return e;
}

link_err_t link_errno_open_kind(int e)
{
    switch (e) {
    case ENOENT: case ENODEV: case ENXIO: case ENOTDIR: return LINK_ERR_NO_DEVICE;
    case EACCES: case EPERM: return LINK_ERR_PERMISSION;
    case EBUSY: case EWOULDBLOCK: return LINK_ERR_BUSY;
    case ENOTTY: case EINVAL: return LINK_ERR_NOT_SERIAL;
    case ECONNREFUSED: return LINK_ERR_REFUSED;
    case ETIMEDOUT: return LINK_ERR_TIMEOUT;
    default: return LINK_ERR_IO;
    }
}

/* ---- specs ---------------------------------------------------------------- */

/* A decimal in [lo, hi] and nothing else. */
static bool parse_uint(const char *s, size_t n, long lo, long hi, long *out)
{
    if (n == 0 || n > 9)
        return false;
    long v = 0;
    for (size_t i = 0; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return false;
        v = v * 10 + (s[i] - '0');
    }
    if (v < lo || v > hi)
        return false;
    *out = v;
    return true;
}

static int bad_spec(link_error_t *err, const char *text, const char *why)
{
    link_set_error(NULL, err, LINK_ERR_BAD_SPEC,
                   "bad board spec \"%.120s\": %s", text, why);
    return -1;
}

static int parse_serial(const char *text, const char *rest, link_spec_t *out,
                        link_error_t *err)
{
    const char *at = strrchr(rest, '@');
    size_t path_len = at ? (size_t)(at - rest) : strlen(rest);
    long baud = LINK_DEFAULT_BAUD;
    if (at && !parse_uint(at + 1, strlen(at + 1), 50, 4000000, &baud))
        return bad_spec(err, text, "the baud rate after '@' must be a number from 50 "
                                   "to 4000000, e.g. serial:/dev/ttyACM0@115200");
    if (path_len == 0 || rest[0] != '/')
        return bad_spec(err, text, "expected serial:/dev/PATH[@BAUD], an absolute path");
    if (path_len >= sizeof out->path)
        return bad_spec(err, text, "the path is too long");
    for (size_t i = 0; i < path_len; i++)
        if ((unsigned char)rest[i] < 0x21)
            return bad_spec(err, text, "the path contains spaces or control characters");
    memcpy(out->path, rest, path_len);
    out->path[path_len] = '\0';
    out->baud = (int)baud;
    return 0;
}

static int parse_tcp(const char *text, const char *rest, link_spec_t *out,
                     link_error_t *err)
{
    const char *host = rest, *colon;
    size_t host_len;
    if (rest[0] == '[') {
        const char *close = strchr(rest, ']');
        if (!close || close[1] != ':')
            return bad_spec(err, text, "an IPv6 address is written tcp:[ADDR]:PORT");
        host = rest + 1;
        host_len = (size_t)(close - host);
        colon = close + 1;
    } else {
        colon = strrchr(rest, ':');
        if (!colon)
            return bad_spec(err, text, "expected tcp:HOST:PORT, e.g. tcp:127.0.0.1:5760");
        host_len = (size_t)(colon - rest);
        if (memchr(rest, ':', host_len))
            return bad_spec(err, text, "an IPv6 address is written tcp:[ADDR]:PORT");
    }
    if (host_len == 0 || host_len >= sizeof out->host)
        return bad_spec(err, text, "the host name is empty or too long");
    for (size_t i = 0; i < host_len; i++) {
        unsigned char c = (unsigned char)host[i];
        if (c < 0x21 || c == '/' || c == '@' || c == '[' || c == ']')
            return bad_spec(err, text, "the host name has characters a host cannot have");
    }
    size_t port_len = strlen(colon + 1);
    const char *comma = strchr(colon + 1, ',');
    if (comma) {
        if (strcmp(comma, ",reset") != 0)
            return bad_spec(err, text, "the only option after the port is \",reset\" (the "
                                       "bridge resets the board as it connects)");
        out->resets = true;
        port_len = (size_t)(comma - (colon + 1));
    }
    long port;
    if (!parse_uint(colon + 1, port_len, 1, 65535, &port))
        return bad_spec(err, text, "the port must be a number from 1 to 65535");
    memcpy(out->host, host, host_len);
    out->host[host_len] = '\0';
    snprintf(out->port, sizeof out->port, "%ld", port);
    return 0;
}

int link_spec_parse(const char *text, link_spec_t *out, link_error_t *err)
{
    memset(out, 0, sizeof *out);
    if (!text)
        return bad_spec(err, "", "no spec given");
    if (strncmp(text, "serial:", 7) == 0) {
        out->kind = LINK_KIND_SERIAL;
        return parse_serial(text, text + 7, out, err);
    }
    if (strncmp(text, "tcp:", 4) == 0) {
        out->kind = LINK_KIND_TCP;
        return parse_tcp(text, text + 4, out, err);
    }
    return bad_spec(err, text, "expected serial:PATH[@BAUD] or tcp:HOST:PORT[,reset]");
}

/* ---- the object ----------------------------------------------------------- */

link_t *link_alloc(link_kind_t kind, const char *spec_text)
{
    link_t *l = calloc(1, sizeof *l);
    if (!l)
        return NULL;
    l->kind = kind;
    l->fd = -1;
    l->lock_fd = -1;
    atomic_init(&l->released, false);
    snprintf(l->spec_text, sizeof l->spec_text, "%s", spec_text);
    pthread_mutex_init(&l->err_lock, NULL);
    atomic_init(&l->corrupt_rate, 0.0);
    return l;
}

static int open_into(link_t *l, int connect_timeout_ms, link_error_t *err)
{
    if (l->spec.kind == LINK_KIND_TCP) {
        l->kind = LINK_KIND_TCP;
        return link_tcp_open(l, connect_timeout_ms > 0 ? connect_timeout_ms : 3000, err);
    }
    return link_serial_open(l, err); /* sets kind to serial or pty */
}

link_t *link_open_spec(const link_spec_t *spec, int connect_timeout_ms, link_error_t *err)
{
    char text[300];
    if (spec->kind == LINK_KIND_TCP)
        snprintf(text, sizeof text, "tcp:%s%s%s:%s", strchr(spec->host, ':') ? "[" : "",
                 spec->host, strchr(spec->host, ':') ? "]" : "", spec->port);
    else
        snprintf(text, sizeof text, "serial:%s@%d", spec->path, spec->baud);
    link_t *l = link_alloc(spec->kind, text);
    if (!l) {
        link_set_error(NULL, err, LINK_ERR_IO, "out of memory");
        return NULL;
    }
    l->spec = *spec;
    if (open_into(l, connect_timeout_ms, err) != 0) {
        pthread_mutex_destroy(&l->err_lock);
        free(l);
        return NULL;
    }
    return l;
}

link_t *link_open(const char *spec, int connect_timeout_ms, link_error_t *err)
{
    link_spec_t s;
    if (link_spec_parse(spec, &s, err) != 0)
        return NULL;
    return link_open_spec(&s, connect_timeout_ms, err);
}

link_t *link_adopt_socket(int fd, const char *name, link_error_t *err)
{
    link_t *l = link_alloc(LINK_KIND_SOCKET, name);
    if (!l) {
        close(fd);
        link_set_error(NULL, err, LINK_ERR_IO, "out of memory");
        return NULL;
    }
    int type = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_STREAM) {
        link_set_error(NULL, err, LINK_ERR_NOT_SERIAL, "%s is not a connected stream socket",
                       name);
        close(fd);
        pthread_mutex_destroy(&l->err_lock);
        free(l);
        return NULL;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    fcntl(fd, F_SETFD, FD_CLOEXEC);
    l->fd = fd;
    l->ops = &link_fd_ops;
    return l;
}

int link_reopen(link_t *l, int connect_timeout_ms)
{
    if (l->kind == LINK_KIND_PIPE || l->kind == LINK_KIND_SOCKET) {
        link_set_error(l, NULL, LINK_ERR_IO, "%s cannot be reopened",
                       l->kind == LINK_KIND_PIPE ? "an in-memory pipe" : l->spec_text);
        return -1;
    }
    if (l->ops)
        l->ops->close(l);
    l->ops = NULL;
    link_error_t e;
    if (open_into(l, connect_timeout_ms, &e) != 0) {
        link_set_error(l, NULL, e.kind, "%s", e.msg);
        return -1;
    }
    link_set_error(l, NULL, LINK_OK, "%s", "");
    return 0;
}

void link_close(link_t *l)
{
    if (!l)
        return;
    if (l->ops)
        l->ops->close(l);
    pthread_mutex_destroy(&l->err_lock);
    free(l);
}

int link_fd(const link_t *l) { return l->fd; }
link_kind_t link_kind(const link_t *l) { return l->kind; }
const char *link_spec_text(const link_t *l) { return l->spec_text; }

/* ---- corruption and counters ---------------------------------------------- */

static uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void link_set_corruption(link_t *l, double rate, uint64_t seed)
{
    l->rng_read = seed ^ 0x5EEDull;
    l->rng_write = seed ^ 0xF00Dull;
    atomic_store(&l->corrupt_rate, rate > 0 ? rate : 0.0);
}

/* Flip one random bit in each byte chosen with probability rate. */
/* Flips one random bit in each byte chosen at the link's corruption rate; marks the
 * bytes it flipped in hit[] (when given) and returns how many it flipped. */
static size_t corrupt(link_t *l, uint8_t *b, size_t n, uint64_t *rng, uint8_t *hit)
{
    double rate = atomic_load(&l->corrupt_rate);
    size_t flipped = 0;
    if (rate <= 0)
        return 0;
    uint64_t threshold = rate >= 1 ? UINT64_MAX : (uint64_t)(rate * 18446744073709551616.0);
    for (size_t i = 0; i < n; i++) {
        uint64_t r = splitmix64(rng);
        bool flip = r < threshold;
        if (flip) {
            b[i] ^= (uint8_t)(1u << (r & 7));
            flipped++;
        }
        if (hit)
            hit[i] = flip;
    }
    return flipped;
}

link_counters_t link_counters(link_t *l)
{
    return (link_counters_t){ atomic_load(&l->bytes_read), atomic_load(&l->bytes_written),
                              atomic_load(&l->bytes_corrupted) };
}

/* ---- read and write ------------------------------------------------------- */

ssize_t link_read(link_t *l, void *buf, size_t cap, int timeout_ms)
{
    if (!l->ops) {
        link_set_error(l, NULL, LINK_ERR_UNPLUGGED, "%s is not open", l->spec_text);
        return -1;
    }
    if (cap == 0)
        return 0;
    ssize_t n = l->ops->read_some(l, buf, cap, timeout_ms);
    if (n > 0) {
        atomic_fetch_add(&l->bytes_corrupted, corrupt(l, buf, (size_t)n, &l->rng_read, NULL));
        atomic_fetch_add(&l->bytes_read, (uint64_t)n);
    }
    return n;
}

ssize_t link_write(link_t *l, const void *buf, size_t len, int timeout_ms)
{
    if (!l->ops) {
        link_set_error(l, NULL, LINK_ERR_UNPLUGGED, "%s is not open", l->spec_text);
        return -1;
    }
    int64_t deadline = deadline_after(timeout_ms);
    const uint8_t *p = buf;
    size_t done = 0;
    /* Corruption works on a copy (the caller's buffer stays as it was), one chunk at a
     * time; a chunk written only in part is finished as it was corrupted, and only the
     * flipped bytes that went out are counted. */
    uint8_t chunk[512], hit[512];
    size_t chunk_len = 0, chunk_sent = 0;
    bool corrupting = atomic_load(&l->corrupt_rate) > 0;
    while (done < len) {
        size_t want = len - done;
        const uint8_t *src = p + done;
        if (corrupting) {
            if (chunk_sent == chunk_len) {
                chunk_len = want < sizeof chunk ? want : sizeof chunk;
                chunk_sent = 0;
                memcpy(chunk, src, chunk_len);
                corrupt(l, chunk, chunk_len, &l->rng_write, hit);
            }
            src = chunk + chunk_sent;
            want = chunk_len - chunk_sent;
        }
        ssize_t n = l->ops->write_some(l, src, want, link_ms_left(deadline));
        if (n < 0)
            return -1;
        if (n == 0) {
            if (deadline >= 0 && link_now_ns() >= deadline) {
                link_set_error(l, NULL, LINK_ERR_TIMEOUT,
                               "%s: wrote %zu of %zu bytes before the deadline",
                               l->spec_text, done, len);
                return (ssize_t)done;
            }
            continue;
        }
        if (corrupting) {
            size_t flipped = 0;
            for (size_t i = chunk_sent; i < chunk_sent + (size_t)n; i++)
                flipped += hit[i];
            atomic_fetch_add(&l->bytes_corrupted, flipped);
            chunk_sent += (size_t)n;
        }
        done += (size_t)n;
        atomic_fetch_add(&l->bytes_written, (uint64_t)n);
    }
    return (ssize_t)done;
}

/* ---- file-descriptor backends ------------------------------------------------ */

static bool is_socket(const link_t *l)
{
    return l->kind == LINK_KIND_TCP || l->kind == LINK_KIND_SOCKET;
}

/* A tty that hung up is let go at once, so that a USB device (cdc_acm) unplugged and
 * plugged back comes back under the same name instead of the next free one: the kernel
 * keeps the old minor until its last open is closed. The fd is not closed but replaced
 * (dup3) by the read end of a pipe without writers, because another thread may be in
 * poll or write on it: a closed number could be reused by any file the process opens
 * next. The placeholder polls as a hang-up, reads EOF and refuses writes (EBADF), so
 * the link keeps reporting the unplug; reopen and close then close it like the device.
 * Only the first thread to see the hang-up does this. */
static void release_device(link_t *l)
{
    if (atomic_exchange(&l->released, true))
        return;
    ioctl(l->fd, TIOCNXCL); /* a tty that outlives the hang-up (a pty) is not left claimed */
    int p[2];
    if (pipe2(p, O_CLOEXEC | O_NONBLOCK) == 0) {
        close(p[1]);
        if (dup3(p[0], l->fd, O_CLOEXEC) < 0)
            atomic_store(&l->released, false); /* still holding it: nothing else to do */
        close(p[0]);
    }
    if (l->lock_fd >= 0) {
        close(l->lock_fd);
        l->lock_fd = -1;
    }
}

/* The link is gone: a tty that hung up is unplugged (and let go), a socket is closed.
 * Once let go, the first unplug error stands: the placeholder's EOF says nothing new. */
static ssize_t fd_gone(link_t *l, int e)
{
    if (is_socket(l)) {
        link_set_error(l, NULL, LINK_ERR_CLOSED, "%s: the peer closed the connection%s%s",
                       l->spec_text, e ? ": " : "", e ? strerror(e) : "");
        return -1;
    }
    if (atomic_load(&l->released))
        return -1;
    link_set_error(l, NULL, LINK_ERR_UNPLUGGED,
                   "%s: device unplugged (or its other end closed)%s%s", l->spec_text,
                   e ? ": " : "", e ? strerror(e) : "");
    release_device(l);
    return -1;
}

static bool gone_errno(int e)
{
    return e == EIO || e == ENXIO || e == ENODEV || e == EPIPE || e == ECONNRESET ||
           e == ENOTCONN || e == EBADF;
}

ssize_t link_fd_read_some(link_t *l, void *buf, size_t cap, int timeout_ms)
{
    int64_t deadline = deadline_after(timeout_ms);
    for (;;) {
        struct pollfd pfd = { .fd = l->fd, .events = POLLIN };
        int r = poll(&pfd, 1, link_ms_left(deadline));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            link_set_error(l, NULL, LINK_ERR_IO, "%s: poll: %s", l->spec_text, strerror(errno));
            return -1;
        }
        if (r == 0)
            return 0;
        ssize_t n = read(l->fd, buf, cap);
        if (n > 0)
            return n;
        if (n == 0)
            return fd_gone(l, 0); /* EOF: hang-up on a tty, close on a socket */
        if (errno == EINTR || errno == EAGAIN)
            continue;
        if (gone_errno(errno))
            return fd_gone(l, errno);
        link_set_error(l, NULL, LINK_ERR_IO, "%s: read: %s", l->spec_text, strerror(errno));
        return -1;
    }
}

ssize_t link_fd_write_some(link_t *l, const void *buf, size_t len, int timeout_ms)
{
    struct pollfd pfd = { .fd = l->fd, .events = POLLOUT };
    int r = poll(&pfd, 1, timeout_ms);
    if (r < 0)
        return errno == EINTR ? 0 : (link_set_error(l, NULL, LINK_ERR_IO, "%s: poll: %s",
                                                    l->spec_text, strerror(errno)), -1);
    if (r == 0)
        return 0;
    if ((pfd.revents & (POLLHUP | POLLERR)) && !(pfd.revents & POLLOUT))
        return fd_gone(l, 0);
    ssize_t n = is_socket(l) ? send(l->fd, buf, len, MSG_NOSIGNAL) : write(l->fd, buf, len);
    if (n >= 0)
        return n;
    if (errno == EINTR || errno == EAGAIN)
        return 0;
    if (gone_errno(errno))
        return fd_gone(l, errno);
    link_set_error(l, NULL, LINK_ERR_IO, "%s: write: %s", l->spec_text, strerror(errno));
    return -1;
}

/* A tty's TIOCEXCL (our claim) belongs to the tty, not to our fd: it stays set while
 * anyone else keeps the tty open (the far side of a pty, a console), locking every
 * later non-root opener out. So it is cleared before closing. */
static void fd_close(link_t *l)
{
    link_tty_put_back(l); /* a no-op but for a tty */
    if (l->fd >= 0 && !is_socket(l) && l->kind != LINK_KIND_PIPE)
        ioctl(l->fd, TIOCNXCL);
    if (l->fd >= 0)
        close(l->fd);
    l->fd = -1;
}

const link_ops_t link_fd_ops = { link_fd_read_some, link_fd_write_some, fd_close };
