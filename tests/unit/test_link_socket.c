/* test_link_socket.c — the socket backend: an adopted end of a socketpair.
 *
 * This is how the server talks to its own virtual board. A stream crosses both ways
 * intact at full speed and in small pieces; the other end closing is "connection
 * closed"; such a link refuses to reopen (there is nothing to reopen); a descriptor
 * that is not a stream socket is refused and closed. */
#include "check.h"
#include "test_link_stream.h"

#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static bool fd_is_open(int fd) { return fcntl(fd, F_GETFD) != -1; }

static void test_stream(void)
{
    int sv[2];
    CHECK(socketpair(AF_UNIX, SOCK_STREAM, 0, sv) == 0, "socketpair");
    link_error_t e;
    link_t *l = link_adopt_socket(sv[0], "the virtual board", &e);
    CHECK(l != NULL, "adopt: %s", l ? "" : e.msg);
    if (!l)
        return;
    CHECK(link_kind(l) == LINK_KIND_SOCKET && strcmp(link_kind_name(link_kind(l)), "socket") == 0,
          "kind %s", link_kind_name(link_kind(l)));
    CHECK(strcmp(link_spec_text(l), "the virtual board") == 0, "named %s", link_spec_text(l));
    uint64_t total = 8u << 20;
    stream_job_t w = { { l, -1 }, 5, total, 30000, 0, 0, 0 };
    stream_job_t r = { { NULL, sv[1] }, 5, total, 50, 0, 0, 0 };
    stream_run(&w, &r);
    CHECK(!w.failed && r.moved == total && r.mismatches == 0, "link->peer: %llu, %llu wrong",
          (unsigned long long)r.moved, (unsigned long long)r.mismatches);
    stream_job_t w2 = { { NULL, sv[1] }, 6, total, 30000, 0, 0, 0 };
    stream_job_t r2 = { { l, -1 }, 6, total, 70, 0, 0, 0 };
    stream_run(&w2, &r2);
    CHECK(!w2.failed && r2.moved == total && r2.mismatches == 0, "peer->link: %llu, %llu wrong",
          (unsigned long long)r2.moved, (unsigned long long)r2.mismatches);

    close(sv[1]);
    uint8_t buf[8];
    CHECK(link_read(l, buf, sizeof buf, 1000) == -1 &&
              link_last_error(l).kind == LINK_ERR_CLOSED,
          "peer closed, on read: %s", link_err_name(link_last_error(l).kind));
    CHECK(link_write(l, "ab", 2, 200) == -1 && link_last_error(l).kind == LINK_ERR_CLOSED,
          "peer closed, on write (and no SIGPIPE): %s", link_err_name(link_last_error(l).kind));
    CHECK(link_reopen(l, 100) == -1 && strstr(link_last_error(l).msg, "cannot be reopened"),
          "reopen refused: %s", link_last_error(l).msg);
    link_close(l);
    CHECK(!fd_is_open(sv[0]), "closing the link closes the descriptor");
}

static void test_not_a_socket(void)
{
    int p[2];
    CHECK(pipe(p) == 0, "pipe");
    link_error_t e;
    link_t *l = link_adopt_socket(p[0], "a pipe", &e);
    CHECK(l == NULL && e.kind == LINK_ERR_NOT_SERIAL && strstr(e.msg, "not a connected stream socket"),
          "a pipe is refused: %s", l ? "(adopted)" : e.msg);
    CHECK(!fd_is_open(p[0]), "and its descriptor closed");
    link_close(l);
    close(p[1]);
    int d[2];
    CHECK(socketpair(AF_UNIX, SOCK_DGRAM, 0, d) == 0, "datagram pair");
    l = link_adopt_socket(d[0], "a datagram socket", &e);
    CHECK(l == NULL && e.kind == LINK_ERR_NOT_SERIAL, "a datagram socket is refused: %s",
          l ? "(adopted)" : e.msg);
    link_close(l);
    close(d[1]);
}

int main(void)
{
    test_stream();
    test_not_a_socket();
    return check_summary();
}
