/* test_link.c — spec parsing, the in-memory pipe, the corruption hook, the port list.
 *
 * Specs: every accepted form parses to the right fields; every malformed one is
 * LINK_ERR_BAD_SPEC, never an open attempt. The pipe: a stream crosses intact both
 * ways at once, at full speed and through a tiny FIFO (partial writes and reads);
 * its fd polls readable exactly when there is something to read; a write deadline
 * returns the partial count; the far end closing is "connection closed". The port
 * list marks exactly the ports /sys/class/tty/console/active names as the kernel's
 * console, by their name or through a symlink. */
#include "check.h"
#include "test_link_stream.h"

#include <dirent.h>
#include <limits.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static void test_good_specs(void)
{
    link_spec_t s;
    link_error_t e;
    CHECK(link_spec_parse("serial:/dev/ttyACM0", &s, &e) == 0, "%s", e.msg);
    CHECK(s.kind == LINK_KIND_SERIAL && strcmp(s.path, "/dev/ttyACM0") == 0 &&
              s.baud == 115200, "path %s baud %d", s.path, s.baud);
    CHECK(link_spec_parse("serial:/dev/ttyUSB1@57600", &s, &e) == 0, "%s", e.msg);
    CHECK(strcmp(s.path, "/dev/ttyUSB1") == 0 && s.baud == 57600, "%s %d", s.path, s.baud);
    CHECK(link_spec_parse("serial:/tmp/a@b/tty@500000", &s, &e) == 0, "%s", e.msg);
    CHECK(strcmp(s.path, "/tmp/a@b/tty") == 0 && s.baud == 500000, "%s %d", s.path, s.baud);
    CHECK(link_spec_parse("tcp:127.0.0.1:5760", &s, &e) == 0, "%s", e.msg);
    CHECK(s.kind == LINK_KIND_TCP && strcmp(s.host, "127.0.0.1") == 0 &&
              strcmp(s.port, "5760") == 0, "%s %s", s.host, s.port);
    CHECK(link_spec_parse("tcp:[::1]:65535", &s, &e) == 0, "%s", e.msg);
    CHECK(strcmp(s.host, "::1") == 0 && strcmp(s.port, "65535") == 0, "%s %s", s.host, s.port);
    CHECK(link_spec_parse("tcp:esp-link.local:23", &s, &e) == 0, "%s", e.msg);
    CHECK(strcmp(s.host, "esp-link.local") == 0, "%s", s.host);
    CHECK(!s.resets, "a plain tcp: spec does not reset its board");
    CHECK(link_spec_parse("tcp:10.0.0.5:3000,reset", &s, &e) == 0, "%s", e.msg);
    CHECK(s.resets && strcmp(s.port, "3000") == 0 && strcmp(s.host, "10.0.0.5") == 0,
          ",reset: resets %d, host %s port %s", s.resets, s.host, s.port);
    CHECK(link_spec_parse("tcp:[::1]:23,reset", &s, &e) == 0 && s.resets, "%s", e.msg);
}

static void test_bad_specs(void)
{
    static const char *bad[] = {
        "", "serial", "serial:", "serial:dev/ttyACM0", "serial:/dev/ttyACM0@",
        "serial:/dev/ttyACM0@fast", "serial:/dev/ttyACM0@0", "serial:/dev/ttyACM0@-9600",
        "serial:/dev/ttyACM0@99999999", "serial:/dev/tty ACM0", "serial:@115200",
        "tcp:", "tcp:host", "tcp:host:", "tcp::5760", "tcp:host:0", "tcp:host:65536",
        "tcp:host:12ab", "tcp:::1:5760", "tcp:[::1]5760", "tcp:[::1", "tcp:a b:1",
        "udp:127.0.0.1:14550", "Serial:/dev/ttyACM0", "/dev/ttyACM0", "virtual", "none",
        "tcp:host:+80", "tcp:host: 80", "tcp:host:80,", "tcp:host:80,resets",
        "tcp:host:80,reset,reset", "tcp:host:,reset", "tcp:host,reset",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        link_spec_t s;
        link_error_t e = { LINK_OK, "" };
        int r = link_spec_parse(bad[i], &s, &e);
        CHECK(r == -1 && e.kind == LINK_ERR_BAD_SPEC && e.msg[0],
              "\"%s\" gave %d (%s)", bad[i], r, link_err_name(e.kind));
        /* link_open must refuse it the same way, before touching anything */
        e.kind = LINK_OK;
        link_t *l = link_open(bad[i], 100, &e);
        CHECK(l == NULL && e.kind == LINK_ERR_BAD_SPEC, "open \"%s\": %s", bad[i],
              link_err_name(e.kind));
        link_close(l);
    }
    CHECK(link_spec_parse(NULL, &(link_spec_t){0}, &(link_error_t){0}) == -1, "NULL spec");
}

static void test_pipe_stream(size_t capacity, size_t max_block, uint64_t total)
{
    link_t *a, *b;
    CHECK(link_pipe_pair(capacity, &a, &b) == 0, "pipe pair");
    CHECK(link_kind(a) == LINK_KIND_PIPE, "kind");
    /* both directions at once: four threads */
    stream_job_t w1 = { { a, -1 }, 11, total, max_block, 0, 0, 0 };
    stream_job_t r1 = { { b, -1 }, 11, total, max_block, 0, 0, 0 };
    stream_job_t w2 = { { b, -1 }, 22, total, max_block, 0, 0, 0 };
    stream_job_t r2 = { { a, -1 }, 22, total, max_block, 0, 0, 0 };
    pthread_t t[4];
    pthread_create(&t[0], NULL, stream_reader, &r1);
    pthread_create(&t[1], NULL, stream_reader, &r2);
    pthread_create(&t[2], NULL, stream_writer, &w1);
    pthread_create(&t[3], NULL, stream_writer, &w2);
    for (int i = 0; i < 4; i++)
        pthread_join(t[i], NULL);
    CHECK(!w1.failed && !r1.failed && r1.moved == total && r1.mismatches == 0,
          "a->b cap %zu: moved %llu of %llu, %llu wrong", capacity,
          (unsigned long long)r1.moved, (unsigned long long)total,
          (unsigned long long)r1.mismatches);
    CHECK(!w2.failed && !r2.failed && r2.moved == total && r2.mismatches == 0,
          "b->a cap %zu: moved %llu, %llu wrong", capacity, (unsigned long long)r2.moved,
          (unsigned long long)r2.mismatches);
    link_counters_t c = link_counters(a);
    CHECK(c.bytes_written == total && c.bytes_read == total, "counters %llu %llu",
          (unsigned long long)c.bytes_written, (unsigned long long)c.bytes_read);
    link_close(a);
    link_close(b);
}

static int poll_ready(link_t *l)
{
    struct pollfd p = { .fd = link_fd(l), .events = POLLIN };
    return poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
}

static void test_pipe_edges(void)
{
    link_t *a, *b;
    CHECK(link_pipe_pair(16, &a, &b) == 0, "pipe pair");
    uint8_t buf[100] = { 0 };
    CHECK(!poll_ready(b), "empty pipe polls readable");
    CHECK(link_read(b, buf, sizeof buf, 0) == 0, "non-blocking read of nothing");
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    CHECK(link_read(b, buf, sizeof buf, 50) == 0, "timed read of nothing");
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double waited = (t1.tv_sec - t0.tv_sec) + (t1.tv_nsec - t0.tv_nsec) * 1e-9;
    CHECK(waited >= 0.045 && waited < 1.0, "read timeout waited %.3f s", waited);

    /* a full FIFO and nobody reading: the deadline gives back what fitted */
    ssize_t w = link_write(a, buf, sizeof buf, 50);
    CHECK(w == 16, "partial write returned %zd", w);
    CHECK(link_last_error(a).kind == LINK_ERR_TIMEOUT, "error %s",
          link_err_name(link_last_error(a).kind));
    CHECK(poll_ready(b), "pipe with data does not poll readable");
    CHECK(link_read(b, buf, 10, 0) == 10, "partial read");
    CHECK(poll_ready(b), "still 6 bytes: should poll readable");
    CHECK(link_read(b, buf, 100, 0) == 6, "rest");
    CHECK(!poll_ready(b), "drained pipe still polls readable");

    /* close: the reader drains what is left, then sees the close */
    CHECK(link_write(a, "xyz", 3, 0) == 3, "write 3");
    link_close(a);
    CHECK(poll_ready(b), "closed end should poll readable");
    CHECK(link_read(b, buf, 100, 0) == 3, "bytes before the close are kept");
    CHECK(link_read(b, buf, 100, 100) == -1, "read after close");
    CHECK(link_last_error(b).kind == LINK_ERR_CLOSED, "error %s",
          link_err_name(link_last_error(b).kind));
    CHECK(link_write(b, "x", 1, 100) == -1 && link_last_error(b).kind == LINK_ERR_CLOSED,
          "write to a closed pipe");
    CHECK(link_reopen(b, 0) == -1, "a pipe cannot be reopened");
    link_close(b);
}

static void test_corruption(void)
{
    link_t *a, *b;
    CHECK(link_pipe_pair(1 << 20, &a, &b) == 0, "pipe pair");
    enum { N = 200000 };
    static uint8_t sent[N], got[N];
    for (int i = 0; i < N; i++)
        sent[i] = stream_byte(5, (uint64_t)i);
    link_set_corruption(a, 0.01, 42);
    CHECK(link_write(a, sent, N, 1000) == N, "write");
    CHECK(link_read(b, got, N, 1000) == N, "read");
    int differ = 0;
    for (int i = 0; i < N; i++)
        differ += sent[i] != got[i];
    uint64_t counted = link_counters(a).bytes_corrupted;
    CHECK((uint64_t)differ == counted, "differ %d, counted %llu", differ,
          (unsigned long long)counted);
    CHECK(differ > 1700 && differ < 2300, "1 %% of %d bytes: %d corrupted", N, differ);
    CHECK(sent[0] == stream_byte(5, 0), "the caller's buffer was left alone");
    link_set_corruption(a, 0, 0);
    CHECK(link_write(a, sent, 1000, 1000) == 1000 && link_read(b, got, 1000, 1000) == 1000 &&
              memcmp(sent, got, 1000) == 0, "corruption off: bytes intact");
    link_close(a);
    link_close(b);
}

typedef struct drain_job {
    link_t *l;
    uint8_t *got;
    size_t want, moved;
} drain_job_t;

static void *drain(void *arg)
{
    drain_job_t *d = arg;
    for (int idle = 0; d->moved < d->want && idle < 200;) {
        ssize_t n = link_read(d->l, d->got + d->moved, 37, 10);
        idle = n > 0 ? 0 : idle + 1;
        d->moved += n > 0 ? (size_t)n : 0;
    }
    return NULL;
}

/* Through a 64-byte FIFO every write is partial: the count must still be the bytes
 * that arrived changed, each flipped once. */
static void test_corruption_partial_writes(void)
{
    link_t *a, *b;
    CHECK(link_pipe_pair(64, &a, &b) == 0, "pipe pair");
    enum { N = 100000 };
    static uint8_t sent[N], got[N];
    for (int i = 0; i < N; i++)
        sent[i] = stream_byte(9, (uint64_t)i);
    drain_job_t d = { b, got, N, 0 };
    pthread_t t;
    pthread_create(&t, NULL, drain, &d);
    link_set_corruption(a, 0.01, 7);
    CHECK(link_write(a, sent, N, 5000) == N, "write through a small FIFO");
    pthread_join(t, NULL);
    CHECK(d.moved == N, "read %zu of %d", d.moved, N);
    int differ = 0, multi_bit = 0;
    for (int i = 0; i < N; i++) {
        uint8_t x = sent[i] ^ got[i];
        differ += x != 0;
        multi_bit += x && (x & (x - 1));
    }
    uint64_t counted = link_counters(a).bytes_corrupted;
    CHECK((uint64_t)differ == counted, "partial writes: differ %d, counted %llu", differ,
          (unsigned long long)counted);
    CHECK(multi_bit == 0, "%d bytes flipped more than once", multi_bit);
    CHECK(differ > 800 && differ < 1200, "1 %% of %d bytes: %d corrupted", N, differ);
    link_close(a);
    link_close(b);
}

static bool read_sys(const char *dir, const char *file, char *out, size_t cap)
{
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    FILE *f = fopen(path, "r");
    if (!f)
        return false;
    bool ok = fgets(out, (int)cap, f) != NULL;
    fclose(f);
    return ok;
}

/* Whether libserialport must list /dev/<tty>: a real serial device in sysfs (a
 * `device` link; not a UART placeholder of type 0, PORT_UNKNOWN) with its /dev node.
 * For the serial8250 driver libserialport opens the port to probe it, so there it
 * counts only if this user may open it (on kernels that put the serial-base "port"
 * driver in between it does not probe). */
static bool must_be_listed(const char *tty)
{
    char dir[300], dev[PATH_MAX], link[300], buf[64];
    snprintf(dir, sizeof dir, "/sys/class/tty/%s", tty);
    snprintf(dev, sizeof dev, "%s/device", dir);
    snprintf(link, sizeof link, "/dev/%s", tty);
    struct stat st;
    if (stat(dev, &st) != 0 || stat(link, &st) != 0 || !S_ISCHR(st.st_mode))
        return false;
    if (read_sys(dir, "type", buf, sizeof buf) && atoi(buf) == 0)
        return false;
    char drv[PATH_MAX];
    snprintf(dev, sizeof dev, "%s/device/driver", dir);
    ssize_t n = readlink(dev, drv, sizeof drv - 1);
    drv[n > 0 ? n : 0] = '\0';
    const char *base = strrchr(drv, '/');
    if (base && strcmp(base + 1, "serial8250") == 0 && access(link, R_OK | W_OK) != 0)
        return false;
    return true;
}

/* The console marks, against the kernel's own list read here. */
static void test_console_marks(const link_port_info_t *ports, int n)
{
    char active[256] = "";
    FILE *f = fopen("/sys/class/tty/console/active", "r");
    if (f) {
        if (!fgets(active, sizeof active, f))
            active[0] = '\0';
        fclose(f);
    }
    int consoles = 0;
    for (int i = 0; i < n; i++) {
        const char *base = strrchr(ports[i].name, '/') ? strrchr(ports[i].name, '/') + 1 : "";
        char word[300];
        snprintf(word, sizeof word, " %s ", base);
        char spaced[300];
        snprintf(spaced, sizeof spaced, " %.250s ", active);
        for (char *c = spaced; *c; c++)
            if (*c == '\n')
                *c = ' ';
        bool expect = *base && strstr(spaced, word) != NULL;
        CHECK(ports[i].is_console == expect, "%s: is_console %d, the kernel says %d (%s)",
              ports[i].name, ports[i].is_console, expect, active);
        if (!ports[i].is_console)
            continue;
        consoles++;
        char dir[] = "/tmp/hilbench-console-XXXXXX", alias[64];
        if (mkdtemp(dir)) {
            snprintf(alias, sizeof alias, "%s/board", dir);
            CHECK(symlink(ports[i].name, alias) == 0 && link_port_is_console(alias),
                  "a symlink to %s is the console too", ports[i].name);
            unlink(alias);
            rmdir(dir);
        }
    }
    CHECK(!link_port_is_console("/dev/null") && !link_port_is_console("/nonexistent/ttyS0x"),
          "/dev/null and a missing path are no console");
    /* /dev/console (5:1) is whatever the console is, whatever the list says (only its
     * device number is read: nothing is opened) */
    CHECK(link_port_is_console("/dev/console"), "/dev/console is a console");
    char list[] = "/tmp/hilbench-consoles-XXXXXX";
    int lfd = mkstemp(list);
    if (lfd >= 0) {
        CHECK(write(lfd, "pts/999\n", 8) == 8, "write a consoles list");
        close(lfd);
        char *old = getenv("HILBENCH_TEST_CONSOLES");
        old = old ? strdup(old) : NULL;
        setenv("HILBENCH_TEST_CONSOLES", list, 1);
        CHECK(link_port_is_console("/dev/console"), "/dev/console whatever the list names");
        CHECK(!link_port_is_console("/dev/tty"), "/dev/tty is none when the list names pts/999");
        if (old)
            setenv("HILBENCH_TEST_CONSOLES", old, 1);
        else
            unsetenv("HILBENCH_TEST_CONSOLES");
        free(old);
        unlink(list);
    }
    printf("kernel consoles among the ports: %d (active: %s)\n", consoles,
           active[0] ? active : "none\n");
}

/* The list against sysfs: every port listed is a tty with a device behind it, and
 * every real serial device this machine shows is listed (this one has /dev/ttyS0, a
 * 16550A, so the check is not empty here; on a machine without any it still holds). */
static void test_port_list(void)
{
    link_port_info_t ports[32];
    link_error_t e;
    int n = link_list_ports(ports, 32, &e);
    CHECK(n >= 0 && n <= 32, "list ports: %d (%s)", n, n < 0 ? e.msg : "");
    for (int i = 0; i < n && i < 32; i++) {
        char dev[PATH_MAX];
        struct stat st;
        const char *tty = strncmp(ports[i].name, "/dev/", 5) == 0 ? ports[i].name + 5 : "";
        snprintf(dev, sizeof dev, "/sys/class/tty/%s/device", tty);
        CHECK(*tty && stat(dev, &st) == 0, "port %d \"%s\" is a tty with a device in sysfs", i,
              ports[i].name);
    }
    int required = 0, missing = 0;
    DIR *d = opendir("/sys/class/tty");
    for (struct dirent *t; d && (t = readdir(d)) != NULL;) {
        if (t->d_name[0] == '.' || !must_be_listed(t->d_name))
            continue;
        required++;
        bool found = false;
        for (int i = 0; i < n && i < 32; i++)
            found |= strncmp(ports[i].name, "/dev/", 5) == 0 &&
                     strcmp(ports[i].name + 5, t->d_name) == 0;
        CHECK(found, "/dev/%s (a serial device in sysfs) listed", t->d_name);
        missing += !found;
    }
    if (d)
        closedir(d);
    printf("serial ports visible: %d; %d real serial devices in sysfs, %d of them missing\n", n,
           required, missing);
    test_console_marks(ports, n < 32 ? n : 32);
}

int main(void)
{
    test_good_specs();
    test_bad_specs();
    test_pipe_stream(0, 4096, 8u << 20);  /* full speed, 64 KiB FIFO */
    test_pipe_stream(7, 300, 200000);     /* every write and read partial */
    test_pipe_edges();
    test_corruption();
    test_corruption_partial_writes();
    test_port_list();
    CHECK(strcmp(link_err_name(LINK_ERR_UNPLUGGED), "device unplugged") == 0, "names");
    return check_summary();
}
