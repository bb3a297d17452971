/* test_link_pty.c — the serial backend without hardware: a pty pair stands in for the
 * board, and the error paths are provoked on purpose.
 *
 * A serial: spec naming a pty opens through termios (libserialport refuses ptys);
 * a stream crosses both ways intact, at full speed and in pieces larger than the pty
 * buffer (partial writes) read in small bites (partial reads). The far side closing
 * is "device unplugged" on read and on write; a device that comes back under the same
 * name (a symlink, as socat or udev make) is reopened. Paths that do not exist, that
 * are not ttys, a second opener (port busy) and, when run as root, an unprivileged
 * opener (permission denied) give the errors a user should see. */
#include "check.h"
#include "test_link_stream.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>

/* A pty pair: returns the master fd (non-blocking), slave path in name. */
static int make_pty(char *name, size_t len)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0 || ptsname_r(m, name, len) != 0)
        return -1;
    return m;
}

static link_t *open_spec(const char *fmt, const char *path, link_error_t *e)
{
    char spec[400];
    snprintf(spec, sizeof spec, fmt, path);
    return link_open(spec, 0, e);
}

static void test_stream(void)
{
    char name[128];
    int m = make_pty(name, sizeof name);
    CHECK(m >= 0, "openpty");
    link_error_t e;
    link_t *l = open_spec("serial:%s@115200", name, &e);
    CHECK(l != NULL, "open %s: %s", name, e.msg);
    if (!l)
        return;
    CHECK(link_kind(l) == LINK_KIND_PTY, "kind %s", link_kind_name(link_kind(l)));
    uint64_t total = 4u << 20;
    /* link -> master: big blocks, so writes go partial against the pty buffer */
    stream_job_t w = { { l, -1 }, 1, total, 20000, 0, 0, 0 };
    stream_job_t r = { { NULL, m }, 1, total, 97, 0, 0, 0 };
    stream_run(&w, &r);
    CHECK(!w.failed && !r.failed && r.moved == total && r.mismatches == 0,
          "link->pty: moved %llu, %llu wrong", (unsigned long long)r.moved,
          (unsigned long long)r.mismatches);
    /* master -> link: small reads through link_read */
    stream_job_t w2 = { { NULL, m }, 2, total, 20000, 0, 0, 0 };
    stream_job_t r2 = { { l, -1 }, 2, total, 61, 0, 0, 0 };
    stream_run(&w2, &r2);
    CHECK(!w2.failed && !r2.failed && r2.moved == total && r2.mismatches == 0,
          "pty->link: moved %llu, %llu wrong", (unsigned long long)r2.moved,
          (unsigned long long)r2.mismatches);

    /* nobody reading the master: the write deadline returns what fitted */
    static uint8_t big[1 << 20];
    ssize_t n = link_write(l, big, sizeof big, 100);
    CHECK(n >= 0 && n < (ssize_t)sizeof big && link_last_error(l).kind == LINK_ERR_TIMEOUT,
          "write into a full pty returned %zd (%s)", n, link_err_name(link_last_error(l).kind));
    link_close(l);
    close(m);
}

static void test_busy_and_unplug(void)
{
    char name[128];
    int m = make_pty(name, sizeof name);
    link_error_t e;
    link_t *l = open_spec("serial:%s", name, &e);
    CHECK(l != NULL, "open: %s", e.msg);
    link_t *l2 = open_spec("serial:%s", name, &e);
    CHECK(l2 == NULL && e.kind == LINK_ERR_BUSY, "second open: %s", link_err_name(e.kind));
    CHECK(strstr(e.msg, "busy") != NULL, "message: %s", e.msg);
    link_close(l2);
    if (!l)
        return;
    close(m); /* the board goes away */
    uint8_t buf[16];
    struct pollfd p = { .fd = link_fd(l), .events = POLLIN };
    CHECK(poll(&p, 1, 1000) == 1, "an unplugged link should poll ready");
    CHECK(link_read(l, buf, sizeof buf, 1000) == -1, "read after unplug");
    CHECK(link_last_error(l).kind == LINK_ERR_UNPLUGGED, "read error %s: %s",
          link_err_name(link_last_error(l).kind), link_last_error(l).msg);
    CHECK(link_write(l, "x", 1, 1000) == -1 &&
              link_last_error(l).kind == LINK_ERR_UNPLUGGED, "write error %s",
          link_err_name(link_last_error(l).kind));
    link_close(l);
}

static void test_reopen(void)
{
    char dir[] = "/tmp/hilbench-link-XXXXXX", alias[200], name[128];
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(alias, sizeof alias, "%s/board", dir);
    int m = make_pty(name, sizeof name);
    CHECK(symlink(name, alias) == 0, "symlink");
    link_error_t e;
    link_t *l = open_spec("serial:%s", alias, &e);
    CHECK(l != NULL, "open via symlink: %s", e.msg);
    if (!l)
        return;
    CHECK(link_kind(l) == LINK_KIND_PTY, "a symlink to a pty is a pty");
    close(m);
    uint8_t buf[8];
    CHECK(link_read(l, buf, sizeof buf, 1000) == -1 &&
              link_last_error(l).kind == LINK_ERR_UNPLUGGED, "unplugged");
    unlink(alias);
    CHECK(link_reopen(l, 0) == -1 && link_last_error(l).kind == LINK_ERR_NO_DEVICE,
          "reopen while gone: %s", link_err_name(link_last_error(l).kind));
    CHECK(link_read(l, buf, 1, 0) == -1, "read on a closed link");
    /* the board comes back under the same name */
    m = make_pty(name, sizeof name);
    CHECK(symlink(name, alias) == 0, "symlink again");
    CHECK(link_reopen(l, 0) == 0, "reopen: %s", link_last_error(l).msg);
    CHECK(link_last_error(l).kind == LINK_OK, "error cleared");
    CHECK(link_write(l, "hello", 5, 1000) == 5, "write after reopen");
    struct pollfd p = { .fd = m, .events = POLLIN };
    CHECK(poll(&p, 1, 1000) == 1 && read(m, buf, sizeof buf) == 5 &&
              memcmp(buf, "hello", 5) == 0, "bytes after reopen");
    CHECK(write(m, "ok", 2) == 2, "master write");
    CHECK(link_read(l, buf, sizeof buf, 1000) == 2 && memcmp(buf, "ok", 2) == 0, "read back");
    link_close(l);
    close(m);
    unlink(alias);
    rmdir(dir);
}

static void expect_open_error(const char *path, link_err_t want)
{
    link_error_t e = { LINK_OK, "" };
    link_t *l = open_spec("serial:%s", path, &e);
    CHECK(l == NULL && e.kind == want, "%s: got %s (%s), want %s", path,
          link_err_name(e.kind), e.msg, link_err_name(want));
    CHECK(strstr(e.msg, path) != NULL, "message names the path: %s", e.msg);
    link_close(l);
}

static void test_error_paths(void)
{
    expect_open_error("/dev/ttyACM-hilbench-none", LINK_ERR_NO_DEVICE);
    expect_open_error("/nonexistent-dir/ttyUSB0", LINK_ERR_NO_DEVICE);
    expect_open_error("/dev/null", LINK_ERR_NOT_SERIAL);
    expect_open_error("/tmp", LINK_ERR_NOT_SERIAL);
    char file[] = "/tmp/hilbench-link-file-XXXXXX";
    int fd = mkstemp(file);
    CHECK(fd >= 0, "mkstemp");
    close(fd);
    expect_open_error(file, LINK_ERR_NOT_SERIAL);
    unlink(file);
    link_error_t e;
    link_t *l = link_open("serial:/dev/ttyACM-hilbench-none", 0, &e);
    CHECK(l == NULL && strstr(e.msg, "plugged in") != NULL, "hint: %s", e.msg);
}

/* As root every open succeeds; drop to nobody in a child to see the refusal. */
static void test_permission(void)
{
    if (geteuid() != 0) {
        printf("not root: permission case skipped (needs a device we cannot open)\n");
        return;
    }
    char name[128];
    int m = make_pty(name, sizeof name);
    chmod(name, 0600);
    pid_t pid = fork();
    if (pid == 0) {
        if (setgid(65534) != 0 || setuid(65534) != 0)
            _exit(3);
        link_error_t e;
        link_t *l = open_spec("serial:%s", name, &e);
        if (l)
            _exit(4);
        _exit(e.kind == LINK_ERR_PERMISSION && strstr(e.msg, "dialout") ? 0 : 5);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "unprivileged open: child exit %d",
          WEXITSTATUS(status));
    close(m);
}

int main(void)
{
    test_stream();
    test_busy_and_unplug();
    test_reopen();
    test_error_paths();
    test_permission();
    return check_summary();
}
