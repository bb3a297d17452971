/* options.c — parsing and checking hilbench-vboard's options (see options.h).
 *
 * Numbers are parsed whole (strtoul with nothing left over, no sign), so `abc`, `12x`
 * or `-1` are errors instead of atoi's silent 0. The ranges keep --fast meaningful:
 * each budget is at least one 1 ms slice (the granularity the board runs in) and at
 * most 20 ms. In --fast each separate host write costs simulated time: its bytes
 * (93.5 us each), then the budget after the last of them and the tail after the
 * board's last answer byte, to the next 1 ms slice. With the defaults (6 and 2 ms) a
 * sensor frame's span ends ~6 ms after the frame is stepped, a 50-byte command costs
 * ~12 ms and the next frame ~10 ms to its step, so a lockstep step may carry six such
 * writes besides its frame and stay inside the firmware's shortest failsafe timeout
 * (FS_TIMEOUT_MS >= 100 ms, firmware_shim/flight/flight_params.c); at the 20 ms maxima
 * a frame and one command still fit. A pause on the host side is never one on the
 * board. Descriptors are checked for what the vboard will do with them. */
#include "options.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#define BUDGET_MIN_US 1000ul
#define BUDGET_MAX_US 20000ul
#define GATHER_MAX_US 100000ul

void options_usage(FILE *to)
{
    fputs("usage: hilbench-vboard [--realtime | --fast] [--link PATH | --link-fd N] [--side-fd N]\n"
          "                       [--budget-us N] [--tx-tail-us N] [--gather-us N] [--marks]\n"
          "                       [--tx-events] [--radio] [--die-with-parent] FIRMWARE.elf\n"
          "Runs the firmware (an AVR ELF) on a simulated ATmega2560 at 16 MHz; UART0 is a pty\n"
          "whose path is the first line on stdout (--link-fd N: UART0 is the connected stream\n"
          "socket N instead, and that line is `fd N`). --link PATH: a symlink to the pty there\n"
          "(only a symlink already at PATH is replaced; removed at exit while it is ours).\n"
          "--radio holds the USB-sense pin PA1 high, as on a 3DR radio (the firmware then runs\n"
          "its RADIO_BAUD, 57600 unless built otherwise; a one-rate BAUD= build ignores PA1).\n"
          "--fast: the board runs only while there is input, then --budget-us (default 6000)\n"
          "after the last byte in and --tx-tail-us (default 2000) after the last byte out, each\n"
          "1000..20000; --gather-us (default 500, 0..100000) is how long it waits on the wall\n"
          "clock for the rest of a burst the host writes in pieces. A run is deterministic given\n"
          "its byte stream and its write boundaries (one write a step, or its pieces within\n"
          "--gather-us of each other).\n"
          "Side channel (--side-fd, one line each):\n"
          "  events: ready CYCLE MODE | pwm RISE_CYCLE CH WIDTH_US | busy CYCLE |\n"
          "          idle CYCLE | mark CYCLE VALUE (--marks) | ocr CYCLE CH OCR (--marks) |\n"
          "          tx CYCLE BYTE (--tx-events) |\n"
          "          exit CYCLE REASON\n"
          "  commands: pwm? -> pwmnow CYCLE W1 W2 W3 W4 (0: no pulse in two periods) |\n"
          "          period? -> period CYCLE P1 P2 P3 P4 (us, rise to rise; 0: < 2 pulses) |\n"
          "          time? -> time CYCLE |\n"
          "          mem? -> mem FREE_BYTES | run USEC (--fast) |\n"
          "          peek ADDR (0..RAMEND-1) -> peek ADDR B0 B1 or error ... |\n"
          "          pa1 0|1 -> pa1 CYCLE LEVEL (the USB-sense pin: 0 USB, 1 radio) | quit\n"
          "  at exit the reader has 1 s to take what is left; the rest is dropped (stderr says\n"
          "  how many bytes)\n"
          "Exit: 0 SIGTERM, SIGINT or SIGHUP, quit or the --link-fd peer closed; 1 a resource\n"
          "failed at start; 3 the firmware crashed or stopped; 64 a bad argument or not an AVR\n"
          "ELF firmware (another MCU's by .mmcu, or without it not avr6).\n",
          to);
}

/* One line on stderr; returns -1 for the caller to pass on. */
static int fail(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("vboard: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return -1;
}

/* A whole unsigned decimal in [min, max], or -1 with the reason on stderr. */
static int parse_number(const char *opt, const char *s, unsigned long min, unsigned long max,
                        unsigned long *out)
{
    char range[64];
    snprintf(range, sizeof range, "%lu..%lu", min, max);
    char *end = NULL;
    errno = 0;
    unsigned long v = s[0] >= '0' && s[0] <= '9' ? strtoul(s, &end, 10) : 0;
    if (!end || *end != '\0' || errno == ERANGE || v < min || v > max) {
        return fail("%s wants a whole number in %s, not '%s'", opt, range, s);
    }
    *out = v;
    return 0;
}

static int parse_u32(const char *opt, const char *s, unsigned long min, unsigned long max,
                     uint32_t *out)
{
    unsigned long v;
    if (parse_number(opt, s, min, max, &v) < 0)
        return -1;
    *out = (uint32_t)v;
    return 0;
}

static int parse_fd(const char *opt, const char *s, int *out)
{
    unsigned long v;
    if (parse_number(opt, s, 0, INT_MAX, &v) < 0)
        return -1;
    *out = (int)v;
    return 0;
}

/* The value of option argv[*i], or NULL (with the error said) when it is missing. */
static const char *value_of(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc || argv[*i + 1][0] == '\0') {
        fail("%s needs a value", argv[*i]);
        return NULL;
    }
    if (strncmp(argv[*i + 1], "--", 2) == 0) { /* `--link --fast`: the value was left out */
        fail("%s needs a value, not the option '%s'", argv[*i], argv[*i + 1]);
        return NULL;
    }
    return argv[++*i];
}

static int parse_value_option(const char *a, const char *v, options_t *o)
{
    if (strcmp(a, "--link") == 0) { o->link_path = v; return 0; }
    if (strcmp(a, "--side-fd") == 0) return parse_fd(a, v, &o->side_fd);
    if (strcmp(a, "--link-fd") == 0) return parse_fd(a, v, &o->link_fd);
    if (strcmp(a, "--budget-us") == 0) return parse_u32(a, v, BUDGET_MIN_US, BUDGET_MAX_US, &o->budget_us);
    if (strcmp(a, "--tx-tail-us") == 0) return parse_u32(a, v, BUDGET_MIN_US, BUDGET_MAX_US, &o->tx_tail_us);
    if (strcmp(a, "--gather-us") == 0) return parse_u32(a, v, 0, GATHER_MAX_US, &o->gather_us);
    return fail("unknown option '%s' (hilbench-vboard --help lists them)", a);
}

static bool takes_value(const char *a)
{
    static const char *const names[] = {"--link", "--side-fd", "--link-fd", "--budget-us",
                                        "--tx-tail-us", "--gather-us"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++)
        if (strcmp(a, names[k]) == 0)
            return true;
    return false;
}

/* Flags and the ELF path; 1 for --help. */
static int parse_args(int argc, char **argv, options_t *o, bool *saw_fast, bool *saw_realtime)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--fast") == 0) *saw_fast = o->fast = true;
        else if (strcmp(a, "--realtime") == 0) *saw_realtime = true;
        else if (strcmp(a, "--marks") == 0) o->marks = true;
        else if (strcmp(a, "--tx-events") == 0) o->tx_events = true;
        else if (strcmp(a, "--die-with-parent") == 0) o->die_with_parent = true;
        else if (strcmp(a, "--radio") == 0) o->radio = true;
        else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) return 1;
        else if (takes_value(a)) {
            const char *v = value_of(argc, argv, &i);
            if (!v || parse_value_option(a, v, o) < 0)
                return -1;
        } else if (a[0] == '-' && a[1] != '\0')
            return fail("unknown option '%s' (hilbench-vboard --help lists them)", a);
        else if (o->elf_path)
            return fail("one firmware ELF only (got '%s' and '%s')", o->elf_path, a);
        else
            o->elf_path = a;
    }
    return 0;
}

static int check_open(const char *opt, int fd)
{
    if (fcntl(fd, F_GETFD) == -1) {
        return fail("%s %d is not an open file descriptor", opt, fd);
    }
    return 0;
}

static int check_link_fd(int fd)
{
    if (check_open("--link-fd", fd) < 0)
        return -1;
    int type = 0;
    socklen_t len = sizeof type;
    struct sockaddr_storage peer;
    socklen_t plen = sizeof peer;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_STREAM ||
        getpeername(fd, (struct sockaddr *)&peer, &plen) != 0) {
        return fail("--link-fd %d is not a connected stream socket", fd);
    }
    return 0;
}

static int check_side_fd(int fd, int link_fd)
{
    if (check_open("--side-fd", fd) < 0)
        return -1;
    if (fd == link_fd) {
        return fail("--side-fd and --link-fd are both %d: the side channel needs its own", fd);
    }
    if ((fcntl(fd, F_GETFL) & O_ACCMODE) == O_RDONLY) {
        return fail("--side-fd %d is open read-only: the vboard writes its events there", fd);
    }
    return 0;
}

/* The directory the --link symlink goes in must exist and be writable, and whatever
 * is at the path already must be a symlink (a stale one from an earlier run, which
 * setup replaces): a file or a directory there is someone's, never removed. */
static int check_link_path(const char *path)
{
    struct stat st;
    if (lstat(path, &st) == 0 && !S_ISLNK(st.st_mode)) {
        return fail("--link %s exists and is not a symlink: not replacing it (remove it or "
                    "give another path)", path);
    }
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == dir)
        dir[1] = '\0';
    else
        *slash = '\0';
    if (access(dir, W_OK | X_OK) != 0) {
        return fail("cannot make --link %s: %s: %s", path, dir, strerror(errno));
    }
    return 0;
}

static int check_combination(const options_t *o, bool saw_fast, bool saw_realtime)
{
    if (saw_fast && saw_realtime)
        return fail("--fast and --realtime exclude each other: give one");
    if (!o->elf_path)
        return fail("no firmware ELF given (hilbench-vboard --help)");
    if (o->link_path && o->link_fd >= 0)
        return fail("--link names a pty, --link-fd replaces it: give one");
    if (o->link_fd >= 0 && check_link_fd(o->link_fd) < 0)
        return -1;
    if (o->side_fd >= 0 && check_side_fd(o->side_fd, o->link_fd) < 0)
        return -1;
    if (o->link_path && check_link_path(o->link_path) < 0)
        return -1;
    return 0;
}

int options_parse(int argc, char **argv, options_t *o)
{
    *o = (options_t){.link_fd = -1, .side_fd = -1, .budget_us = 6000, .tx_tail_us = 2000, .gather_us = 500};
    bool saw_fast = false, saw_realtime = false;
    int r = parse_args(argc, argv, o, &saw_fast, &saw_realtime);
    if (r != 0)
        return r;
    return check_combination(o, saw_fast, saw_realtime);
}
