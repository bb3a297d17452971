/* test_link_tcp.c — the tcp backend against a listener in this process.
 *
 * On 127.0.0.1 (and ::1 when the machine has IPv6 loopback): a stream crosses both
 * ways intact at full speed and in small pieces; the peer closing is "connection
 * closed" on read; a port nobody listens on is "connection refused", and errors
 * write an IPv6 address in brackets, as a spec does. */
#include "check.h"
#include "test_link_stream.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <sys/socket.h>

/* A listener on an ephemeral loopback port; -1 if the family is unavailable. */
static int listen_on(int family, int *port)
{
    int s = socket(family, SOCK_STREAM, 0);
    if (s < 0)
        return -1;
    struct sockaddr_storage ss = { 0 };
    socklen_t len;
    if (family == AF_INET) {
        struct sockaddr_in *a = (struct sockaddr_in *)&ss;
        a->sin_family = AF_INET;
        a->sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        len = sizeof *a;
    } else {
        struct sockaddr_in6 *a = (struct sockaddr_in6 *)&ss;
        a->sin6_family = AF_INET6;
        a->sin6_addr = in6addr_loopback;
        len = sizeof *a;
    }
    if (bind(s, (struct sockaddr *)&ss, len) != 0 || listen(s, 4) != 0) {
        close(s);
        return -1;
    }
    getsockname(s, (struct sockaddr *)&ss, &len);
    *port = ntohs(family == AF_INET ? ((struct sockaddr_in *)&ss)->sin_port
                                    : ((struct sockaddr_in6 *)&ss)->sin6_port);
    return s;
}

static void test_family(int family, const char *host_fmt)
{
    int port;
    int ls = listen_on(family, &port);
    if (ls < 0) {
        printf("%s loopback unavailable: skipped\n", family == AF_INET ? "IPv4" : "IPv6");
        return;
    }
    char spec[100];
    snprintf(spec, sizeof spec, host_fmt, port);
    link_error_t e;
    link_t *l = link_open(spec, 2000, &e);
    CHECK(l != NULL, "open %s: %s", spec, e.msg);
    int peer = accept(ls, NULL, NULL);
    CHECK(peer >= 0, "accept");
    if (!l || peer < 0)
        return;
    CHECK(link_kind(l) == LINK_KIND_TCP, "kind");
    uint64_t total = 8u << 20;
    stream_job_t w = { { l, -1 }, 3, total, 30000, 0, 0, 0 };
    stream_job_t r = { { NULL, peer }, 3, total, 50, 0, 0, 0 };
    stream_run(&w, &r);
    CHECK(!w.failed && r.moved == total && r.mismatches == 0, "%s link->peer: %llu, %llu wrong",
          spec, (unsigned long long)r.moved, (unsigned long long)r.mismatches);
    stream_job_t w2 = { { NULL, peer }, 4, total, 30000, 0, 0, 0 };
    stream_job_t r2 = { { l, -1 }, 4, total, 70, 0, 0, 0 };
    stream_run(&w2, &r2);
    CHECK(!w2.failed && r2.moved == total && r2.mismatches == 0,
          "%s peer->link: %llu, %llu wrong", spec, (unsigned long long)r2.moved,
          (unsigned long long)r2.mismatches);
    close(peer);
    uint8_t buf[8];
    CHECK(link_read(l, buf, sizeof buf, 1000) == -1 &&
              link_last_error(l).kind == LINK_ERR_CLOSED, "peer closed: %s",
          link_err_name(link_last_error(l).kind));
    /* the listener is still there: reopen connects again */
    CHECK(link_reopen(l, 2000) == 0, "reopen: %s", link_last_error(l).msg);
    peer = accept(ls, NULL, NULL);
    CHECK(link_write(l, "ab", 2, 1000) == 2 && read(peer, buf, 2) == 2 && buf[0] == 'a',
          "after reopen");
    close(peer);
    link_close(l);
    /* nobody listening any more */
    close(ls);
    l = link_open(spec, 2000, &e);
    CHECK(l == NULL && e.kind == LINK_ERR_REFUSED, "%s after close: %s (%s)", spec,
          link_err_name(e.kind), e.msg);
    CHECK(strstr(e.msg, spec + 4) != NULL, "the error names %s as written: %s", spec + 4, e.msg);
    link_close(l);
}

/* An IPv6 literal in an error is written as in a spec, in brackets, whatever the
 * error (refused with IPv6 loopback, unreachable without). */
static void test_v6_in_errors(void)
{
    link_error_t e;
    link_t *l = link_open("tcp:[::1]:1", 500, &e);
    CHECK(l == NULL && strstr(e.msg, "[::1]:1") != NULL, "tcp:[::1]:1: %s", l ? "opened" : e.msg);
    link_close(l);
    l = link_open("tcp:127.0.0.1:1", 500, &e);
    CHECK(l == NULL && strstr(e.msg, " 127.0.0.1:1 ") != NULL, "tcp:127.0.0.1:1: %s",
          l ? "opened" : e.msg);
    link_close(l);
}

int main(void)
{
    test_family(AF_INET, "tcp:127.0.0.1:%d");
    test_family(AF_INET6, "tcp:[::1]:%d");
    test_v6_in_errors();
    return check_summary();
}
