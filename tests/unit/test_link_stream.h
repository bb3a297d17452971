/* test_link_stream.h — the byte-stream check the link tests share.
 *
 * A writer sends a pseudo-random stream (byte i is a function of the seed and i) in
 * blocks of random sizes; a reader takes it in random small pieces and compares every
 * byte with what was sent. Either side can be a link or a raw fd (the far side of a
 * pty, an accepted socket), so each backend is checked the same way, at full speed
 * and with partial reads and writes. Header-only, included by the test_link_*.c. */
#ifndef TEST_LINK_STREAM_H
#define TEST_LINK_STREAM_H

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "link.h"

static inline uint8_t stream_byte(uint64_t seed, uint64_t i)
{
    uint64_t z = seed + i * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (uint8_t)(z ^ (z >> 31));
}

static inline uint32_t stream_rand(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(*s >> 33);
}

/* One end: a link, or a plain fd when l is NULL. */
typedef struct stream_end {
    link_t *l;
    int fd;
} stream_end_t;

typedef struct stream_job {
    stream_end_t end;
    uint64_t seed, total;
    size_t max_block; /* writer: largest block; reader: largest read */
    uint64_t moved;   /* bytes written, or bytes read and matching */
    uint64_t mismatches;
    int failed;       /* 1 on a link error or timeout */
} stream_job_t;

static inline ssize_t end_write(stream_end_t *e, const uint8_t *b, size_t n)
{
    if (e->l)
        return link_write(e->l, b, n, 5000);
    size_t done = 0;
    while (done < n) {
        struct pollfd p = { .fd = e->fd, .events = POLLOUT };
        if (poll(&p, 1, 5000) <= 0)
            return (ssize_t)done;
        ssize_t w = write(e->fd, b + done, n - done);
        if (w < 0 && errno != EAGAIN && errno != EINTR)
            return -1;
        if (w > 0)
            done += (size_t)w;
    }
    return (ssize_t)done;
}

static inline ssize_t end_read(stream_end_t *e, uint8_t *b, size_t cap)
{
    if (e->l)
        return link_read(e->l, b, cap, 5000);
    struct pollfd p = { .fd = e->fd, .events = POLLIN };
    if (poll(&p, 1, 5000) <= 0)
        return 0;
    ssize_t r = read(e->fd, b, cap);
    return r < 0 && (errno == EAGAIN || errno == EINTR) ? 0 : r;
}

static inline void *stream_writer(void *arg)
{
    stream_job_t *j = arg;
    static _Thread_local uint8_t block[65536];
    uint64_t rng = j->seed ^ 0xABCDEFull;
    while (j->moved < j->total) {
        size_t n = 1 + stream_rand(&rng) % j->max_block;
        if (n > j->total - j->moved)
            n = (size_t)(j->total - j->moved);
        for (size_t i = 0; i < n; i++)
            block[i] = stream_byte(j->seed, j->moved + i);
        ssize_t w = end_write(&j->end, block, n);
        if (w != (ssize_t)n) {
            j->failed = 1;
            break;
        }
        j->moved += n;
    }
    return NULL;
}

static inline void *stream_reader(void *arg)
{
    stream_job_t *j = arg;
    uint8_t buf[65536];
    uint64_t rng = j->seed ^ 0x123457ull;
    while (j->moved < j->total) {
        size_t cap = 1 + stream_rand(&rng) % j->max_block;
        ssize_t r = end_read(&j->end, buf, cap);
        if (r <= 0) {
            j->failed = 1;
            break;
        }
        for (ssize_t i = 0; i < r; i++)
            if (buf[i] != stream_byte(j->seed, j->moved + (uint64_t)i))
                j->mismatches++;
        j->moved += (uint64_t)r;
    }
    return NULL;
}

/* Send total bytes from w to r; both threads finish; the jobs hold the outcome. */
static inline void stream_run(stream_job_t *w, stream_job_t *r)
{
    pthread_t tw, tr;
    pthread_create(&tr, NULL, stream_reader, r);
    pthread_create(&tw, NULL, stream_writer, w);
    pthread_join(tw, NULL);
    pthread_join(tr, NULL);
}

#endif
