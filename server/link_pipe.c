/* link_pipe.c — the in-memory backend: two connected ends, one byte FIFO each way.
 *
 * For tests (a MAVLink peer in the same process, partial reads and writes on demand
 * with a small capacity) and for putting host-built flight code behind the real
 * codec. Each end has an eventfd that polls readable while its FIFO holds bytes or
 * the other end has closed, so a pipe end can sit in the same poll loop as a device.
 * One mutex guards the pair; condition variables wake the waiting side. */
#include "link_internal.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

typedef struct fifo {
    uint8_t *buf;
    size_t cap, head, count;
    bool writer_closed, reader_closed;
    pthread_cond_t data, space;
    int reader_efd;    /* the reading end's eventfd */
    bool efd_signaled; /* whether reader_efd currently reads as ready */
} fifo_t;

typedef struct pipe_shared {
    pthread_mutex_t lock;
    fifo_t dir[2]; /* dir[i]: written by end i, read by end 1 - i */
    int refs;
} pipe_shared_t;

struct link_pipe_end {
    pipe_shared_t *sh;
    int side;
};

static void efd_set(fifo_t *f, bool ready)
{
    if (f->reader_efd < 0 || f->efd_signaled == ready)
        return;
    uint64_t v = 1;
    ssize_t r = ready ? write(f->reader_efd, &v, sizeof v) : read(f->reader_efd, &v, sizeof v);
    (void)r;
    f->efd_signaled = ready;
}

static void deadline_ts(int timeout_ms, struct timespec *ts)
{
    clock_gettime(CLOCK_MONOTONIC, ts);
    ts->tv_sec += timeout_ms / 1000;
    ts->tv_nsec += (long)(timeout_ms % 1000) * 1000000;
    if (ts->tv_nsec >= 1000000000) {
        ts->tv_sec++;
        ts->tv_nsec -= 1000000000;
    }
}

static bool readable(const fifo_t *f) { return f->count > 0 || f->writer_closed; }
static bool writable(const fifo_t *f) { return f->count < f->cap || f->reader_closed; }

/* Wait on cv until pred(f) holds or the timeout passes (< 0: forever); false on
 * timeout. */
static bool wait_for(fifo_t *f, bool (*pred)(const fifo_t *), pthread_cond_t *cv,
                     pthread_mutex_t *lock, int timeout_ms)
{
    struct timespec ts;
    if (timeout_ms > 0)
        deadline_ts(timeout_ms, &ts);
    while (!pred(f)) {
        if (timeout_ms == 0)
            return false;
        if (timeout_ms < 0)
            pthread_cond_wait(cv, lock);
        else if (pthread_cond_timedwait(cv, lock, &ts) == ETIMEDOUT)
            return pred(f);
    }
    return true;
}

static ssize_t pipe_read_some(link_t *l, void *out, size_t cap, int timeout_ms)
{
    pipe_shared_t *sh = l->pipe->sh;
    fifo_t *f = &sh->dir[1 - l->pipe->side];
    pthread_mutex_lock(&sh->lock);
    bool ready = wait_for(f, readable, &f->data, &sh->lock, timeout_ms);
    ssize_t n = 0;
    if (ready && f->count == 0) { /* closed and drained */
        pthread_mutex_unlock(&sh->lock);
        link_set_error(l, NULL, LINK_ERR_CLOSED, "pipe: the other end closed");
        return -1;
    }
    if (ready) {
        size_t take = cap < f->count ? cap : f->count;
        for (size_t i = 0; i < take; i++)
            ((uint8_t *)out)[i] = f->buf[(f->head + i) % f->cap];
        f->head = (f->head + take) % f->cap;
        f->count -= take;
        n = (ssize_t)take;
        pthread_cond_broadcast(&f->space);
    }
    efd_set(f, f->count > 0 || f->writer_closed);
    pthread_mutex_unlock(&sh->lock);
    return n;
}

static ssize_t pipe_write_some(link_t *l, const void *in, size_t len, int timeout_ms)
{
    pipe_shared_t *sh = l->pipe->sh;
    fifo_t *f = &sh->dir[l->pipe->side];
    pthread_mutex_lock(&sh->lock);
    bool ready = wait_for(f, writable, &f->space, &sh->lock, timeout_ms);
    if (f->reader_closed) {
        pthread_mutex_unlock(&sh->lock);
        link_set_error(l, NULL, LINK_ERR_CLOSED, "pipe: the other end closed");
        return -1;
    }
    ssize_t n = 0;
    if (ready) {
        size_t room = f->cap - f->count, put = len < room ? len : room;
        size_t tail = (f->head + f->count) % f->cap;
        for (size_t i = 0; i < put; i++)
            f->buf[(tail + i) % f->cap] = ((const uint8_t *)in)[i];
        f->count += put;
        n = (ssize_t)put;
        pthread_cond_broadcast(&f->data);
        efd_set(f, true);
    }
    pthread_mutex_unlock(&sh->lock);
    return n;
}

static void pipe_close(link_t *l)
{
    if (!l->pipe)
        return;
    pipe_shared_t *sh = l->pipe->sh;
    int side = l->pipe->side;
    pthread_mutex_lock(&sh->lock);
    fifo_t *out = &sh->dir[side], *in = &sh->dir[1 - side];
    out->writer_closed = true;
    in->reader_closed = true;
    pthread_cond_broadcast(&out->data);
    pthread_cond_broadcast(&in->space);
    efd_set(out, true);
    in->reader_efd = -1; /* ours, closed below */
    bool last = --sh->refs == 0;
    pthread_mutex_unlock(&sh->lock);
    if (l->fd >= 0)
        close(l->fd);
    l->fd = -1;
    free(l->pipe);
    l->pipe = NULL;
    if (last) {
        for (int i = 0; i < 2; i++) {
            free(sh->dir[i].buf);
            pthread_cond_destroy(&sh->dir[i].data);
            pthread_cond_destroy(&sh->dir[i].space);
        }
        pthread_mutex_destroy(&sh->lock);
        free(sh);
    }
}

static const link_ops_t pipe_ops = { pipe_read_some, pipe_write_some, pipe_close };

static int fifo_init(fifo_t *f, size_t cap)
{
    memset(f, 0, sizeof *f);
    f->cap = cap;
    f->reader_efd = -1;
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&f->data, &ca);
    pthread_cond_init(&f->space, &ca);
    pthread_condattr_destroy(&ca);
    f->buf = malloc(cap);
    return f->buf ? 0 : -1;
}

int link_pipe_pair(size_t capacity, link_t **a, link_t **b)
{
    if (capacity == 0)
        capacity = 65536;
    pipe_shared_t *sh = calloc(1, sizeof *sh);
    link_t *ends[2] = { link_alloc(LINK_KIND_PIPE, "pipe"), link_alloc(LINK_KIND_PIPE, "pipe") };
    if (!sh || !ends[0] || !ends[1] || fifo_init(&sh->dir[0], capacity) != 0 ||
        fifo_init(&sh->dir[1], capacity) != 0)
        goto fail;
    pthread_mutex_init(&sh->lock, NULL);
    sh->refs = 2;
    for (int i = 0; i < 2; i++) {
        ends[i]->pipe = malloc(sizeof *ends[i]->pipe);
        ends[i]->fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
        if (!ends[i]->pipe || ends[i]->fd < 0)
            goto fail;
        ends[i]->pipe->sh = sh;
        ends[i]->pipe->side = i;
        ends[i]->ops = &pipe_ops;
        sh->dir[1 - i].reader_efd = ends[i]->fd; /* end i reads dir[1 - i] */
    }
    *a = ends[0];
    *b = ends[1];
    return 0;
fail:
    /* Only reached before the pair is usable: free by hand, nothing is shared yet. */
    for (int i = 0; i < 2; i++) {
        if (ends[i]) {
            if (ends[i]->fd >= 0)
                close(ends[i]->fd);
            free(ends[i]->pipe);
            free(ends[i]);
        }
    }
    if (sh) {
        free(sh->dir[0].buf);
        free(sh->dir[1].buf);
        free(sh);
    }
    return -1;
}
