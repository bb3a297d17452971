/* hil_board.c — open a board by spec; for `virtual`, run and reap the vboard child.
 *
 * The vboard's UART0 is one end of a socketpair (its --link-fd), not its pty: a pty
 * hands every byte to a kernel worker thread of ordinary priority, and on a loaded
 * machine (wrk on the API, measured) that thread waited 15–60 ms, long enough for
 * the firmware's 100 ms sensor failsafe to trip in a real-time run. simavr's UART
 * still paces the bytes at the baud rate, so the link budget is the same.
 * The child gets --die-with-parent so a server that dies does not leave simulated
 * boards behind, runs in its own process group (a Ctrl-C is hilbench's: it stops the
 * run and disarms), and its stderr goes to an unlinked temporary file: when it fails
 * to start, or dies during a run, its last line is the reason a user sees. */
#include "hil_board.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <limits.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define VBOARD_START_MS 5000

int hil_board_spec_parse(const char *spec, bool *is_virtual, link_spec_t *ls, link_error_t *err)
{
    *is_virtual = strcmp(spec, "virtual") == 0;
    if (*is_virtual)
        return 0;
    if (link_spec_parse(spec, ls, err) == 0) {
        const char *allow = getenv("HILBENCH_ALLOW_CONSOLE"); /* "1" only: =0 is no */
        if (ls->kind != LINK_KIND_SERIAL || !link_port_is_console(ls->path) ||
            (allow && strcmp(allow, "1") == 0))
            return 0;
        err->kind = LINK_ERR_BAD_SPEC;
        snprintf(err->msg, sizeof err->msg,
                 "%.60s is the kernel's console (its log shares the line): connect the board "
                 "to another port, or set HILBENCH_ALLOW_CONSOLE=1 if you freed it", ls->path);
        return -1;
    }
    if (strncmp(spec, "serial:", 7) != 0 && strncmp(spec, "tcp:", 4) != 0)
        snprintf(err->msg, sizeof err->msg,
                 "unknown board '%.100s' (use none, virtual, serial:/dev/PATH[@BAUD] or "
                 "tcp:HOST:PORT[,reset])", spec);
    return -1;
}

/* name in the directory of the running program, or the one above it; env wins. */
static int find_program(const char *env, const char *name, char *out, size_t len)
{
    const char *e = getenv(env);
    if (e && *e) {
        snprintf(out, len, "%s", e);
        return access(out, R_OK) == 0 ? 0 : -1;
    }
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n <= 0)
        return -1;
    exe[n] = '\0';
    char *dir = dirname(exe);
    snprintf(out, len, "%s/%s", dir, name);
    if (access(out, R_OK) == 0)
        return 0;
    snprintf(out, len, "%s/../%s", dir, name);
    return access(out, R_OK) == 0 ? 0 : -1;
}

bool hil_board_virtual_built(void)
{
    char path[PATH_MAX + 64];
    return find_program("HILBENCH_VBOARD", "hilbench-vboard", path, sizeof path) == 0 &&
           find_program("HILBENCH_FIRMWARE_ELF", "firmware_shim.elf", path, sizeof path) == 0;
}

/* The last non-empty line of the child's stderr, for messages (its last 4 KiB). */
static void child_last_line(const hil_board_t *b, char *out, size_t len)
{
    out[0] = '\0';
    if (!b->has_log)
        return;
    struct stat st;
    char buf[4097];
    if (fstat(b->child_log_fd, &st) != 0)
        return;
    off_t from = st.st_size > 4096 ? st.st_size - 4096 : 0;
    ssize_t n = pread(b->child_log_fd, buf, sizeof buf - 1, from);
    if (n <= 0)
        return;
    buf[n] = '\0';
    for (char *line = strtok(buf, "\n"); line; line = strtok(NULL, "\n"))
        if (line[0])
            snprintf(out, len, "%s", line);
}

/* A temporary file for the child's stderr, unlinked at once: 0, or -1. */
static int open_child_log(hil_board_t *b)
{
    const char *dir = getenv("TMPDIR");
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/hilbench-vboard-XXXXXX", dir && *dir ? dir : "/tmp");
    int fd = mkostemp(path, O_CLOEXEC);
    if (fd < 0)
        return -1;
    unlink(path);
    b->child_log_fd = fd;
    b->has_log = true;
    return 0;
}

/* Read the first stdout line (`fd 4`, or a pty's path) within the start-up allowance:
 * the board is up once it is there. 0; -1 it did not start; -2 stop was set (looked
 * at every 50 ms: a stop during a slow start is answered at once, not in 5 s). */
#define VBOARD_STOP_POLL_MS 50
static int read_ready_line(int fd, char *out, size_t len, const atomic_bool *stop)
{
    size_t got = 0;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        struct timespec now;
        clock_gettime(CLOCK_MONOTONIC, &now);
        long ms = (now.tv_sec - t0.tv_sec) * 1000 + (now.tv_nsec - t0.tv_nsec) / 1000000;
        if (stop && atomic_load(stop))
            return -2;
        if (ms >= VBOARD_START_MS)
            return -1;
        struct pollfd p = { .fd = fd, .events = POLLIN };
        long wait_ms = VBOARD_START_MS - ms;
        if (stop && wait_ms > VBOARD_STOP_POLL_MS)
            wait_ms = VBOARD_STOP_POLL_MS;
        if (poll(&p, 1, (int)wait_ms) <= 0)
            continue;
        ssize_t r = read(fd, out + got, len - 1 - got);
        if (r <= 0)
            return -1; /* the child closed stdout: it died */
        got += (size_t)r;
        out[got] = '\0';
        char *nl = strchr(out, '\n');
        if (nl) {
            *nl = '\0';
            return 0;
        }
        if (got >= len - 1)
            return -1;
    }
}

/* In the child: the link socket becomes fd 4 and the side channel fd 3 (moved above
 * both first, so that neither dup2 closes the other), then exec. */
static void exec_vboard(const char *vboard, const char *elf, bool fast, int link_fd, int side_fd)
{
    int lf = fcntl(link_fd, F_DUPFD_CLOEXEC, 10);
    int sf = side_fd >= 0 ? fcntl(side_fd, F_DUPFD_CLOEXEC, 10) : -1;
    if (lf < 0 || dup2(lf, 4) < 0 || (sf >= 0 && dup2(sf, 3) < 0)) {
        fprintf(stderr, "cannot pass the link to %s: %s\n", vboard, strerror(errno));
        _exit(127);
    }
    const char *argv[12];
    int n = 0;
    argv[n++] = vboard;
    argv[n++] = fast ? "--fast" : "--realtime";
    argv[n++] = "--link-fd";
    argv[n++] = "4";
    if (sf >= 0) {
        argv[n++] = "--side-fd";
        argv[n++] = "3";
    }
    argv[n++] = "--die-with-parent";
    argv[n++] = elf;
    argv[n] = NULL;
    execv(vboard, (char *const *)argv);
    fprintf(stderr, "cannot run %s: %s\n", vboard, strerror(errno));
    _exit(127);
}

static int spawn_vboard(hil_board_t *b, bool fast, const atomic_bool *stop, int *link_out,
                        link_error_t *err)
{
    char vboard[PATH_MAX], elf[PATH_MAX];
    const char *missing = find_program("HILBENCH_VBOARD", "hilbench-vboard", vboard, sizeof vboard)
                              ? "HILBENCH_VBOARD"
                          : find_program("HILBENCH_FIRMWARE_ELF", "firmware_shim.elf", elf, sizeof elf)
                              ? "HILBENCH_FIRMWARE_ELF" : NULL;
    if (missing) {
        /* a path the environment gives that is not there is named, not "run make" */
        const char *given = getenv(missing);
        if (given && *given)
            snprintf(err->msg, sizeof err->msg, "%s names %.150s, which cannot be read",
                     missing, given);
        else
            snprintf(err->msg, sizeof err->msg,
                     "the virtual board is not built: run make (needs build/hilbench-vboard "
                     "and build/firmware_shim.elf)");
        err->kind = LINK_ERR_NO_DEVICE;
        return -1;
    }
    int logfd = open_child_log(b) == 0 ? b->child_log_fd : -1;
    int out[2] = { -1, -1 }, side[2] = { -1, -1 }, link[2] = { -1, -1 };
    if (fast && socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, side) != 0)
        side[0] = side[1] = -1;
    if (logfd < 0 || pipe2(out, O_CLOEXEC) != 0 ||
        socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, link) != 0) {
        snprintf(err->msg, sizeof err->msg, "cannot start the virtual board: %s",
                 strerror(errno));
        err->kind = LINK_ERR_IO;
        int fds[] = { out[0], out[1], side[0], side[1] };
        for (size_t i = 0; i < sizeof fds / sizeof fds[0]; i++)
            if (fds[i] >= 0)
                close(fds[i]);
        return -1;
    }
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        /* its own process group (a terminal's SIGINT is hilbench's to handle), and
         * dead with hilbench even before the vboard sets its own PDEATHSIG */
        setpgid(0, 0);
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != parent)
            _exit(127);
        /* A real-time run needs the simulated AVR to keep up with the wall clock on a
         * busy machine: SCHED_FIFO where permitted, below the server's step thread. It
         * paces itself by sleeping, so it takes only what the AVR's time needs. */
        if (!fast) {
            struct sched_param sp = { .sched_priority = sched_get_priority_min(SCHED_FIFO) + 30 };
            sched_setscheduler(0, SCHED_FIFO, &sp);
        }
        dup2(out[1], STDOUT_FILENO);
        dup2(logfd, STDERR_FILENO);
        exec_vboard(vboard, elf, fast, link[1], side[1]);
    }
    close(out[1]);
    close(link[1]);
    if (side[1] >= 0) {
        close(side[1]);
        fcntl(side[0], F_SETFL, O_NONBLOCK);
        b->side_fd = side[0];
    }
    if (pid < 0) {
        close(out[0]);
        close(link[0]);
        snprintf(err->msg, sizeof err->msg, "cannot start the virtual board: %s",
                 strerror(errno));
        err->kind = LINK_ERR_IO;
        return -1;
    }
    b->child = pid;
    char ready[64];
    int r = read_ready_line(out[0], ready, sizeof ready, stop);
    close(out[0]);
    if (r == -2) {
        close(link[0]);
        hil_board_close(b);
        snprintf(err->msg, sizeof err->msg, "stopped while the virtual board was starting");
        err->kind = LINK_ERR_IO;
        return -1;
    }
    if (r != 0) {
        char last[256];
        close(link[0]);
        hil_board_close(b); /* kills and reaps; the log survives until below */
        child_last_line(b, last, sizeof last);
        snprintf(err->msg, sizeof err->msg, "the virtual board did not start%s%.200s",
                 last[0] ? ": " : "", last);
        err->kind = LINK_ERR_IO;
        return -1;
    }
    *link_out = link[0];
    return 0;
}

int hil_board_open(hil_board_t *b, const char *spec, bool fast, const atomic_bool *stop,
                   link_error_t *err)
{
    memset(b, 0, sizeof *b);
    b->side_fd = -1;
    b->child_log_fd = -1;
    snprintf(b->spec, sizeof b->spec, "%s", spec);
    link_spec_t ls;
    if (hil_board_spec_parse(spec, &b->is_virtual, &ls, err) != 0)
        return -1;
    if (b->is_virtual) {
        int fd;
        if (spawn_vboard(b, fast, stop, &fd, err) != 0) {
            hil_board_forget(b);
            return -1;
        }
        b->link = link_adopt_socket(fd, "the virtual board", err);
        ls.baud = LINK_DEFAULT_BAUD; /* the firmware's USB rate, simulated by simavr */
    } else {
        b->link = link_open_spec(&ls, 3000, err);
    }
    if (!b->link) {
        hil_board_close(b);
        hil_board_forget(b);
        return -1;
    }
    /* a serial: spec, a pty included (a bridge to a board, a vboard in --realtime):
     * treated as a board that the open may just have reset */
    b->is_serial = !b->is_virtual && ls.kind == LINK_KIND_SERIAL;
    b->resets_on_open = b->is_serial || (ls.kind == LINK_KIND_TCP && ls.resets);
    b->baud = ls.baud;
    return 0;
}

bool hil_board_alive(hil_board_t *b, char *why, size_t len)
{
    if (!b->child)
        return true;
    int status;
    pid_t r = waitpid(b->child, &status, WNOHANG);
    if (r == 0)
        return true;
    b->child = 0;
    b->exited = true;
    b->exit_status = r > 0 ? status : 0;
    if (b->log_later) { /* the real-time thread: the log's line is added after the steps */
        if (r > 0 && WIFSIGNALED(status))
            snprintf(why, len, "the virtual board was killed (signal %d)", WTERMSIG(status));
        else
            snprintf(why, len, "the virtual board exited");
    } else {
        hil_board_exit_why(b, why, len);
    }
    return false;
}

void hil_board_exit_why(const hil_board_t *b, char *why, size_t len)
{
    char last[256];
    child_last_line(b, last, sizeof last);
    if (WIFSIGNALED(b->exit_status))
        snprintf(why, len, "the virtual board was killed (signal %d)%s%.180s",
                 WTERMSIG(b->exit_status), last[0] ? ": " : "", last);
    else
        snprintf(why, len, "the virtual board exited%s%.200s", last[0] ? ": " : "", last);
}

void hil_board_side_mark(hil_board_t *b)
{
    b->side_busy = b->side_done = false;
}

/* Lines: "busy CYCLE", "idle CYCLE" matter here; pwm, mark, ready lines do not. */
void hil_board_side_read(hil_board_t *b)
{
    if (b->side_fd < 0)
        return;
    for (;;) {
        ssize_t n = read(b->side_fd, b->side_buf + b->side_len, sizeof b->side_buf - 1 - b->side_len);
        if (n == 0) { /* the vboard is gone; the link says so too */
            close(b->side_fd);
            b->side_fd = -1;
            return;
        }
        if (n < 0)
            return;
        b->side_len += (size_t)n;
        b->side_buf[b->side_len] = '\0';
        char *line = b->side_buf, *nl;
        while ((nl = strchr(line, '\n'))) {
            *nl = '\0';
            if (strncmp(line, "busy ", 5) == 0)
                b->side_busy = true;
            else if (strncmp(line, "idle ", 5) == 0 && b->side_busy)
                b->side_done = true;
            line = nl + 1;
        }
        b->side_len = strlen(line);
        memmove(b->side_buf, line, b->side_len);
        if (b->side_len >= sizeof b->side_buf - 1)
            b->side_len = 0; /* a line longer than any the vboard writes: drop it */
    }
}

void hil_board_close(hil_board_t *b)
{
    if (b->link) {
        link_close(b->link);
        b->link = NULL;
    }
    if (b->side_fd >= 0) {
        close(b->side_fd);
        b->side_fd = -1;
    }
    if (b->child > 0) {
        kill(b->child, SIGTERM);
        kill(b->child, SIGCONT); /* a stopped board (SIGSTOP, a debugger) takes it too */
        for (int i = 0; i < 100; i++) { /* up to 1 s, then no more waiting */
            if (waitpid(b->child, NULL, WNOHANG) != 0) {
                b->child = 0;
                break;
            }
            usleep(10000);
        }
        if (b->child > 0) {
            kill(b->child, SIGKILL);
            waitpid(b->child, NULL, 0);
            b->child = 0;
        }
    }
}

void hil_board_forget(hil_board_t *b)
{
    if (b->has_log)
        close(b->child_log_fd);
    b->has_log = false;
    b->child_log_fd = -1;
}
