/* link.h — the byte link to a board: one small interface, several transports.
 *
 * A link moves bytes; it knows nothing of MAVLink. Backends:
 *   serial  `serial:PATH[@BAUD]` on a real device: libserialport opens and configures
 *           it (8N1, no flow control, default 115200 baud), with TIOCEXCL and a flock
 *           so a second user sees "port busy" (taken before anything is configured:
 *           a refused opener leaves the port as it was). PATH may be a symlink
 *           (/dev/serial/by-id/...): the device it names decides the backend;
 *   pty     the same spec when PATH is a pseudo-terminal (the virtual board, socat):
 *           libserialport refuses ptys, so plain termios in raw mode is used.
 *           Either way BAUD is set exactly (any rate from 50 to 4,000,000: one without
 *           a B<rate> constant through termios2), read back after setting; a port that
 *           will not take it is an error naming the rate asked and the rate the device
 *           took, never a silent fallback, and the port is left as it was found;
 *   tcp     `tcp:HOST:PORT` (`tcp:[::1]:PORT` for an IPv6 literal), via getaddrinfo;
 *   pipe    an in-memory pair of thread-safe byte FIFOs, for tests and for putting
 *           host-built flight code behind the real codec;
 *   socket  a connected stream socket handed over by the caller (the virtual board's
 *           socketpair: unlike a pty, no kernel worker thread sits between the two
 *           ends, so a loaded machine cannot hold the bytes back).
 * Parsing a spec is separate from opening it: a spec that cannot be parsed is
 * LINK_ERR_BAD_SPEC (bad input), anything else that fails is a link that cannot be
 * opened. Errors carry a kind and a sentence a student can act on.
 *
 * Threads: one thread may read while another writes; the last error is kept per link
 * and is safe to read from either. */
#ifndef HILBENCH_LINK_H
#define HILBENCH_LINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

typedef struct link link_t;

typedef enum {
    LINK_OK = 0,
    LINK_ERR_BAD_SPEC,    /* the spec cannot be parsed */
    LINK_ERR_NO_DEVICE,   /* no such device (path missing, host unknown) */
    LINK_ERR_PERMISSION,  /* permission denied (hint: the device's group, or dialout) */
    LINK_ERR_BUSY,        /* port busy: another program has it open */
    LINK_ERR_NOT_SERIAL,  /* the path exists but is not a serial device */
    LINK_ERR_REFUSED,     /* tcp: connection refused */
    LINK_ERR_TIMEOUT,     /* connect or write deadline passed */
    LINK_ERR_UNPLUGGED,   /* the device went away during a run (EIO, ENXIO, hang-up);
                           * the link lets go of it at once, so it can come back under
                           * the same name (link_reopen) */
    LINK_ERR_CLOSED,      /* the peer closed the connection (tcp, pipe) */
    LINK_ERR_IO,          /* anything else; the message says what */
} link_err_t;

typedef struct link_error {
    link_err_t kind;
    char msg[256]; /* one line, names the device and the cause */
} link_error_t;

typedef enum {
    LINK_KIND_SERIAL,
    LINK_KIND_PTY,
    LINK_KIND_TCP,
    LINK_KIND_PIPE,
    LINK_KIND_SOCKET,
} link_kind_t;

#define LINK_DEFAULT_BAUD 115200

/* A parsed spec. kind is LINK_KIND_SERIAL for every serial: spec (whether it is a pty
 * is found out when it is opened) or LINK_KIND_TCP. */
typedef struct link_spec {
    link_kind_t kind;
    char path[256]; /* serial */
    int baud;       /* serial */
    char host[256]; /* tcp, without brackets */
    char port[8];   /* tcp, decimal 1..65535 */
    bool resets;    /* tcp: ",reset": the bridge resets the board as it connects (ser2net
                       to a USB APM), so the bootloader's seconds come first */
} link_spec_t;

/* Parse strictly: serial:/ABSOLUTE/PATH[@BAUD] (BAUD decimal 50..4000000) or
 * tcp:HOST:PORT[,reset]. Returns 0, or -1 with err->kind = LINK_ERR_BAD_SPEC. */
int link_spec_parse(const char *text, link_spec_t *out, link_error_t *err);

/* Open a link. connect_timeout_ms bounds a tcp connect (<= 0: 3000). Returns the link,
 * or NULL with *err filled. */
link_t *link_open(const char *spec, int connect_timeout_ms, link_error_t *err);
link_t *link_open_spec(const link_spec_t *spec, int connect_timeout_ms, link_error_t *err);

/* Take over fd, a connected stream socket (AF_UNIX socketpair end, say); name is what
 * messages call it. The link owns fd from here on, also when this fails (NULL, *err
 * filled). It cannot be reopened. */
link_t *link_adopt_socket(int fd, const char *name, link_error_t *err);

/* Two connected in-memory ends; each direction buffers up to capacity bytes
 * (0: 64 KiB). Writes beyond capacity wait for the reader, up to their deadline. */
int link_pipe_pair(size_t capacity, link_t **a, link_t **b);

/* Read what is there, waiting up to timeout_ms for the first byte (0: do not wait,
 * < 0: forever). Returns the count (> 0), 0 if nothing arrived in time, or -1 on a
 * link error (see link_last_error: unplugged, closed, ...). */
ssize_t link_read(link_t *l, void *buf, size_t cap, int timeout_ms);

/* Write all len bytes, waiting up to timeout_ms in total (< 0: forever). Returns len,
 * the count written so far (< len) if the deadline passed (LINK_ERR_TIMEOUT), or -1
 * on a link error. */
ssize_t link_write(link_t *l, const void *buf, size_t len, int timeout_ms);

/* A file descriptor that polls readable when link_read has something to return
 * (data, or an error to report). Owned by the link. */
int link_fd(const link_t *l);

/* The last error (kind LINK_OK if none yet). Copies it out, thread-safely. */
link_error_t link_last_error(link_t *l);

/* Close the device and open the same spec again: a board that was unplugged and came
 * back under the same name. Returns 0, or -1 with the error also kept as the last. */
int link_reopen(link_t *l, int connect_timeout_ms);

void link_close(link_t *l);

link_kind_t link_kind(const link_t *l);
const char *link_kind_name(link_kind_t kind); /* "serial", "pty", "tcp", "pipe", "socket" */
const char *link_err_name(link_err_t kind);   /* "no such device", "port busy", ... */
const char *link_spec_text(const link_t *l);  /* as opened ("pipe" for a pipe) */

/* Test hook: flip a random bit of each byte crossing the link (both directions) with
 * probability rate, from a seeded generator. 0 turns it off. */
void link_set_corruption(link_t *l, double rate, uint64_t seed);

/* Bytes moved so far (after corruption, as they crossed the wire). */
typedef struct link_counters {
    uint64_t bytes_read, bytes_written, bytes_corrupted;
} link_counters_t;
link_counters_t link_counters(link_t *l);

/* Serial ports libserialport can see, for the board picker. */
typedef struct link_port_info {
    char name[256];        /* /dev/ttyACM0 */
    char description[256]; /* "Arduino Mega 2560", or "" */
    int usb_vid, usb_pid;  /* -1 when not USB */
    bool is_console;       /* the kernel's active console (console=ttyS0 on many VMs) */
} link_port_info_t;

/* Is the device at path (after symlinks) one of the kernel's active consoles, as
 * /sys/class/tty/console/active names them (by name, or by the device number sysfs
 * gives the name), or /dev/console itself? The kernel writes its log to such a port,
 * and a run would leave it at the board's rate: no place for a board. */
bool link_port_is_console(const char *path);

/* Fill up to max entries; returns how many ports exist (may exceed max), or -1 with
 * *err filled. */
int link_list_ports(link_port_info_t *out, int max, link_error_t *err);

#endif
