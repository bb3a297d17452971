/* http_iplimit.c — the per-peer connection count, loopback exempt (http_iplimit.h).
 *
 * MHD asks the accept policy before it sets a connection up and tells of the
 * connection once it is (NOTIFY_CONNECTION STARTED, then CLOSED): the policy only
 * reads the count, and the connection is counted when it starts, so a connection MHD
 * drops in between is never counted and never leaks a slot. The price: the daemon's
 * threads accept in parallel, so a peer may briefly hold a few (at most the thread
 * pool's size) over the limit. A linear scan of the slots under one lock: one per
 * accepted connection, not per request. */
#include "http_iplimit.h"

#include <netinet/in.h>
#include <string.h>

void iplimit_init(iplimit_t *l, unsigned per_peer, bool exempt_loopback)
{
    memset(l, 0, sizeof *l);
    pthread_mutex_init(&l->lock, NULL);
    l->per_peer = per_peer;
    l->exempt_loopback = exempt_loopback;
}

/* The peer as 16 bytes (IPv4 mapped into IPv6), false when it is not IP. */
static bool key_of(const struct sockaddr *sa, socklen_t len, uint8_t key[16])
{
    if (!sa)
        return false;
    if (sa->sa_family == AF_INET && len >= (socklen_t)sizeof(struct sockaddr_in)) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)(const void *)sa;
        memset(key, 0, 10);
        key[10] = key[11] = 0xff;
        memcpy(key + 12, &in->sin_addr, 4);
        return true;
    }
    if (sa->sa_family == AF_INET6 && len >= (socklen_t)sizeof(struct sockaddr_in6)) {
        const struct sockaddr_in6 *in6 = (const struct sockaddr_in6 *)(const void *)sa;
        memcpy(key, &in6->sin6_addr, 16);
        return true;
    }
    return false;
}

static bool key_is_loopback(const uint8_t key[16])
{
    static const uint8_t v6_loopback[16] = {[15] = 1};
    static const uint8_t mapped[12] = {[10] = 0xff, [11] = 0xff};
    return !memcmp(key, v6_loopback, 16) || (!memcmp(key, mapped, 12) && key[12] == 127);
}

bool iplimit_is_loopback(const struct sockaddr *sa, socklen_t len)
{
    uint8_t key[16];
    return key_of(sa, len, key) && key_is_loopback(key);
}

/* The slot holding key, or with add a free one for it; -1 if none (lock held). */
static int slot_for(iplimit_t *l, const uint8_t key[16], bool add)
{
    int free_slot = -1;
    for (int i = 0; i < IPLIMIT_SLOTS; i++) {
        if (l->slot[i].count && !memcmp(l->slot[i].addr, key, 16))
            return i;
        if (!l->slot[i].count && free_slot < 0)
            free_slot = i;
    }
    if (add && free_slot >= 0)
        memcpy(l->slot[free_slot].addr, key, 16);
    return add ? free_slot : -1;
}

unsigned iplimit_held(iplimit_t *l, const struct sockaddr *sa, socklen_t len)
{
    uint8_t key[16];
    if (!key_of(sa, len, key))
        return 0;
    pthread_mutex_lock(&l->lock);
    int i = slot_for(l, key, false);
    unsigned n = i >= 0 ? l->slot[i].count : 0;
    pthread_mutex_unlock(&l->lock);
    return n;
}

bool iplimit_admits(iplimit_t *l, const struct sockaddr *sa, socklen_t len)
{
    uint8_t key[16];
    if (!key_of(sa, len, key) || (l->exempt_loopback && key_is_loopback(key)))
        return true;
    return iplimit_held(l, sa, len) < l->per_peer;
}

int iplimit_acquire(iplimit_t *l, const struct sockaddr *sa, socklen_t len)
{
    uint8_t key[16];
    if (!key_of(sa, len, key) || (l->exempt_loopback && key_is_loopback(key)))
        return 0;
    pthread_mutex_lock(&l->lock);
    int i = slot_for(l, key, true);
    if (i >= 0)
        l->slot[i].count++;
    pthread_mutex_unlock(&l->lock);
    return i + 1; /* no free slot (more peers than the global limit): not counted */
}

void iplimit_release(iplimit_t *l, int token)
{
    if (token <= 0 || token > IPLIMIT_SLOTS)
        return;
    pthread_mutex_lock(&l->lock);
    if (l->slot[token - 1].count)
        l->slot[token - 1].count--;
    pthread_mutex_unlock(&l->lock);
}
