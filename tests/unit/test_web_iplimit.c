/* test_web_iplimit.c — the per-address connection limit (server/http_iplimit.c) on
 * synthetic peers: a peer other than loopback is admitted up to the limit and then
 * refused until one of its connections closes; loopback (127.0.0.0/8, ::1, IPv4-mapped
 * 127.x) is never counted; peers are counted apart, IPv4 and its mapped IPv6 as one. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <string.h>

#include "check.h"
#include "http_iplimit.h"

static struct sockaddr_in v4(const char *text)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons(40000)};
    inet_pton(AF_INET, text, &a.sin_addr);
    return a;
}

static struct sockaddr_in6 v6(const char *text)
{
    struct sockaddr_in6 a = {.sin6_family = AF_INET6, .sin6_port = htons(40000)};
    inet_pton(AF_INET6, text, &a.sin6_addr);
    return a;
}

#define SA(x) ((const struct sockaddr *)(const void *)&(x)), (socklen_t)sizeof(x)

int main(void)
{
    static iplimit_t l;
    iplimit_init(&l, 64, true);
    struct sockaddr_in lan = v4("192.0.2.7"), other = v4("198.51.100.1");
    struct sockaddr_in6 lan_mapped = v6("::ffff:192.0.2.7"), v6peer = v6("2001:db8::5");
    int tokens[64];
    for (int i = 0; i < 64; i++) {
        CHECK(iplimit_admits(&l, SA(lan)), "connection %d of a LAN peer admitted", i + 1);
        tokens[i] = iplimit_acquire(&l, SA(lan));
    }
    CHECK(iplimit_held(&l, SA(lan)) == 64, "64 held (%u)", iplimit_held(&l, SA(lan)));
    CHECK(!iplimit_admits(&l, SA(lan)), "the 65th from that peer is refused");
    CHECK(!iplimit_admits(&l, SA(lan_mapped)), "also as an IPv4-mapped IPv6 address");
    CHECK(iplimit_admits(&l, SA(other)) && iplimit_admits(&l, SA(v6peer)), "other peers are not");
    iplimit_release(&l, tokens[0]);
    CHECK(iplimit_admits(&l, SA(lan)), "one closed: the next is admitted");
    CHECK(iplimit_acquire(&l, SA(lan)) == tokens[0], "into the same slot");

    const char *loop4[] = {"127.0.0.1", "127.0.0.2", "127.255.255.254"};
    for (int k = 0; k < 3; k++) {
        struct sockaddr_in a = v4(loop4[k]);
        CHECK(iplimit_is_loopback(SA(a)), "%s is loopback", loop4[k]);
        int counted = 0;
        for (int i = 0; i < 600; i++)
            counted += iplimit_acquire(&l, SA(a)) != 0;
        CHECK(counted == 0 && iplimit_admits(&l, SA(a)), "%s: 600 connections, none counted, still admitted", loop4[k]);
    }
    const char *loop6[] = {"::1", "::ffff:127.0.0.1"};
    for (int k = 0; k < 2; k++) {
        struct sockaddr_in6 a = v6(loop6[k]);
        CHECK(iplimit_is_loopback(SA(a)) && iplimit_acquire(&l, SA(a)) == 0 && iplimit_admits(&l, SA(a)),
              "%s is loopback: not counted", loop6[k]);
    }
    const char *not_loop[] = {"128.0.0.1", "10.0.0.1", "126.255.255.255"};
    for (int k = 0; k < 3; k++) {
        struct sockaddr_in a = v4(not_loop[k]);
        CHECK(!iplimit_is_loopback(SA(a)), "%s is not loopback", not_loop[k]);
    }
    struct sockaddr_in6 not6 = v6("::2"), link_local = v6("fe80::1");
    CHECK(!iplimit_is_loopback(SA(not6)) && !iplimit_is_loopback(SA(link_local)), "::2 and fe80::1 are not loopback");

    /* The others close; a release of 0 (a connection not counted) changes nothing. */
    for (int i = 1; i < 64; i++)
        iplimit_release(&l, tokens[i]);
    iplimit_release(&l, 0);
    CHECK(iplimit_held(&l, SA(lan)) == 1, "after the releases the peer holds the one acquired since (%u)",
          iplimit_held(&l, SA(lan)));

    /* Loopback counted (the test hook): 127.0.0.1 is held to 64 like any peer. */
    static iplimit_t strict;
    iplimit_init(&strict, 64, false);
    struct sockaddr_in lo = v4("127.0.0.1");
    for (int i = 0; i < 64; i++)
        iplimit_acquire(&strict, SA(lo));
    CHECK(!iplimit_admits(&strict, SA(lo)) && iplimit_held(&strict, SA(lo)) == 64,
          "with loopback counted, the 65th from 127.0.0.1 is refused (%u held)", iplimit_held(&strict, SA(lo)));
    return check_summary();
}
