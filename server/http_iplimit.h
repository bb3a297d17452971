/* http_iplimit.h — at most a number of connections from one peer address, with the
 * loopback addresses exempt (http.c's accept policy and connection notices).
 *
 * MHD's own per-address limit (MHD_OPTION_PER_IP_CONNECTION_LIMIT) counts every
 * address, loopback too: there every local client is the same 127.0.0.1, so it lowered
 * the loopback cap from the global limit to the per-address one and protected nothing
 * (a local script holding its sockets kept the student's page from reaching Stop).
 * Loopback (127.0.0.0/8, ::1, and ::ffff:127.x.y.z) is held only by the global limit
 * (unless exempt_loopback is false: the tests' way to see the limit over loopback,
 * since a test may not listen beyond it). */
#ifndef HILBENCH_HTTP_IPLIMIT_H
#define HILBENCH_HTTP_IPLIMIT_H

#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <sys/socket.h>

#define IPLIMIT_SLOTS 512 /* distinct peers counted at once (the global limit's worth) */

typedef struct iplimit_slot {
    uint8_t addr[16]; /* IPv4 as IPv4-mapped IPv6 */
    unsigned count;
} iplimit_slot_t;

typedef struct iplimit {
    pthread_mutex_t lock;
    unsigned per_peer;
    bool exempt_loopback;
    iplimit_slot_t slot[IPLIMIT_SLOTS];
} iplimit_t;

void iplimit_init(iplimit_t *l, unsigned per_peer, bool exempt_loopback);
/* 127.0.0.0/8, ::1 or ::ffff:127.0.0.0/104. */
bool iplimit_is_loopback(const struct sockaddr *sa, socklen_t len);
/* May a connection from sa be accepted now: loopback, or a peer holding fewer than
 * per_peer (or an address that is not IP: nothing to count by). */
bool iplimit_admits(iplimit_t *l, const struct sockaddr *sa, socklen_t len);
/* A connection from sa opened: counted against its peer unless exempt. Returns the
 * slot + 1 to give to iplimit_release when it closes, 0 when not counted. */
int iplimit_acquire(iplimit_t *l, const struct sockaddr *sa, socklen_t len);
void iplimit_release(iplimit_t *l, int token);
/* How many connections sa's peer holds (tests). */
unsigned iplimit_held(iplimit_t *l, const struct sockaddr *sa, socklen_t len);

#endif
