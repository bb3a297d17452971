/* hil_board.h — opening a board by its spec: a link, and for `virtual` the child.
 *
 * `virtual` starts build/hilbench-vboard on the firmware ELF (--fast for lockstep,
 * --realtime otherwise) with its UART0 on one end of a socketpair (a `socket` link).
 * The programs are found next to the running executable (or its parent directory,
 * for test binaries under build/tests), or where HILBENCH_VBOARD and
 * HILBENCH_FIRMWARE_ELF say. `serial:` and `tcp:` open the link directly. Closing
 * stops the child (SIGTERM, then SIGKILL after a second) and reaps it. The child runs
 * in its own process group: a terminal's Ctrl-C goes to hilbench, which stops the run
 * and disarms the board, not to the board first; it still dies with hilbench
 * (PR_SET_PDEATHSIG, set before its exec and again by the vboard). */
#ifndef HILBENCH_HIL_BOARD_H
#define HILBENCH_HIL_BOARD_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#include "link.h"

typedef struct hil_board {
    char spec[256];
    bool is_virtual;
    bool is_serial;       /* a serial: board (a pty too): opening may reset it */
    bool resets_on_open;  /* serial:, or tcp:...,reset: allow for the bootloader and
                             only listen for the heartbeat first */
    int baud;             /* serial: the spec's rate (the link's byte budget) */
    link_t *link;
    pid_t child;          /* the vboard, 0 when none */
    /* the vboard's stderr: a temporary file unlinked as soon as it is made (in $TMPDIR,
     * else /tmp), so that nothing is left however this process ends; read through
     * this descriptor for the error message */
    bool has_log;
    int child_log_fd;
    /* set while the real-time thread may ask whether it lives: no disk then (the log
     * is read for the reason after the steps, hil_board_exit_why) */
    bool log_later;
    bool exited;          /* reaped: how, for the reason */
    int exit_status;
    /* --fast vboard: its side channel says when it goes busy (took input) and idle
     * (done with it, answers flushed): lockstep resends a frame only when the board
     * went busy and idle again after it without answering, never on a wall-clock guess */
    int side_fd;          /* -1 when none */
    char side_buf[512];
    size_t side_len;
    bool side_busy, side_done;
} hil_board_t;

/* How the reaped vboard ended, with its log's last line: "the virtual board was
 * killed (signal 9): ...". */
void hil_board_exit_why(const hil_board_t *b, char *why, size_t len);

/* Syntax only: virtual, serial:PATH[@BAUD], tcp:HOST:PORT. */
int hil_board_spec_parse(const char *spec, bool *is_virtual, link_spec_t *ls, link_error_t *err);

/* Open the board. fast: the vboard's --fast (lockstep). stop (or NULL): a flag that,
 * once set, ends the wait for the virtual board to start at once. Returns 0, or -1
 * with a reason a user can act on (err->kind says which kind of failure). */
int hil_board_open(hil_board_t *b, const char *spec, bool fast, const atomic_bool *stop,
                   link_error_t *err);
/* Are the virtual board's program and firmware where hil_board_open looks for them
 * (HILBENCH_VBOARD / HILBENCH_FIRMWARE_ELF, else beside this program or one up)? */
bool hil_board_virtual_built(void);

/* For the virtual board: false once the child has exited (why says how). */
bool hil_board_alive(hil_board_t *b, char *why, size_t len);

/* Side channel (fd -1 without one): after a send, mark; read what the vboard said;
 * done = it went busy and then idle since the mark. */
void hil_board_side_mark(hil_board_t *b);
void hil_board_side_read(hil_board_t *b);
static inline bool hil_board_side_done(const hil_board_t *b) { return b->side_fd >= 0 && b->side_done; }

/* Close the link, stop and reap the child. The child's log stays for messages... */
void hil_board_close(hil_board_t *b);
/* ...until this closes it. */
void hil_board_forget(hil_board_t *b);

/* A serial board is only listened to for up to this long after the port opens: the
 * USB open resets it, and a stk500v2 bootloader that hears bytes while it waits for a
 * programmer can stay in the bootloader. firmware_shim sends its first heartbeat as it
 * starts; a board still silent then is sent the stream for the rest of the allowance. */
#define HIL_BOOT_QUIET_S 4
/* the first heartbeat's allowance: a board the open resets (resets_on_open) has its
 * ~2 s bootloader first; any other answers within 3 s */
#define HIL_HEARTBEAT_S_SERIAL 6
#define HIL_HEARTBEAT_S 3

#endif
