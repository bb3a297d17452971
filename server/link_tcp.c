/* link_tcp.c — the tcp backend: a board behind a network bridge (esp-link, ser2net,
 * MAVESP8266) or a MAVLink peer a test provides.
 *
 * getaddrinfo gives IPv4 and IPv6 addresses alike; each is tried with a non-blocking
 * connect bounded by what is left of the timeout. TCP_NODELAY, because a HIL step is
 * one small frame each way and Nagle would hold it back for the previous answer. */
#include "link_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

/* One address: 0 connected (fd in *out), else an errno. */
static int try_connect(const struct addrinfo *ai, int64_t deadline_ns, int *out)
{
    int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC,
                    ai->ai_protocol);
    if (fd < 0)
        return errno;
    int e = 0;
    if (connect(fd, ai->ai_addr, ai->ai_addrlen) != 0) {
        e = errno;
        if (e == EINPROGRESS) {
            struct pollfd pfd = { .fd = fd, .events = POLLOUT };
            int r;
            do
                r = poll(&pfd, 1, link_ms_left(deadline_ns));
            while (r < 0 && errno == EINTR);
            socklen_t len = sizeof e;
            if (r == 0)
                e = ETIMEDOUT;
            else if (r < 0 || getsockopt(fd, SOL_SOCKET, SO_ERROR, &e, &len) != 0)
                e = errno;
        }
    }
    if (e != 0) {
        close(fd);
        return e;
    }
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    *out = fd;
    return 0;
}

/* HOST:PORT as a user writes it: an IPv6 literal in brackets ([::1]:5760). */
static void host_port(const link_spec_t *s, char *out, size_t len)
{
    bool v6 = strchr(s->host, ':') != NULL;
    snprintf(out, len, "%s%s%s:%s", v6 ? "[" : "", s->host, v6 ? "]" : "", s->port);
}

int link_tcp_open(link_t *l, int connect_timeout_ms, link_error_t *err)
{
    const link_spec_t *s = &l->spec;
    struct addrinfo hints = { .ai_family = AF_UNSPEC, .ai_socktype = SOCK_STREAM };
    struct addrinfo *res = NULL;
    int g = getaddrinfo(s->host, s->port, &hints, &res);
    if (g != 0) {
        link_set_error(NULL, err, LINK_ERR_NO_DEVICE, "unknown host %s: %s", s->host,
                       gai_strerror(g));
        return -1;
    }
    int64_t deadline = link_now_ns() + (int64_t)connect_timeout_ms * 1000000;
    int e = ECONNREFUSED, fd = -1;
    for (struct addrinfo *ai = res; ai; ai = ai->ai_next) {
        e = try_connect(ai, deadline, &fd);
        if (e == 0 || link_ms_left(deadline) == 0)
            break;
    }
    freeaddrinfo(res);
    if (e != 0) {
        char where[300];
        host_port(s, where, sizeof where);
        if (e == ECONNREFUSED)
            link_set_error(NULL, err, LINK_ERR_REFUSED,
                           "connection refused by %s (is the bridge or peer running?)", where);
        else if (e == ETIMEDOUT)
            link_set_error(NULL, err, LINK_ERR_TIMEOUT,
                           "no answer from %s within %d ms", where, connect_timeout_ms);
        else
            link_set_error(NULL, err, link_errno_open_kind(e), "cannot connect to %s: %s", where,
                           strerror(e));
        return -1;
    }
    l->fd = fd;
    l->ops = &link_fd_ops;
    return 0;
}
