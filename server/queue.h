/* queue.h — one run queue and one runner thread per board.
 *
 * A board runs one experiment at a time; starts on a busy board wait in a FIFO (first
 * come, first served). Each queued or running experiment has a live record: its
 * status, place, progress, and a ring of recent samples (a subset of the columns,
 * about 50 rows per simulated second: each window of steps as a pair of rows holding
 * every field's minimum and maximum, so a one-step spike still reaches the live view)
 * that the live view streams. The run's hooks write it without blocking: progress is
 * an atomic, and a window that finds the ring busy takes in the next step rather than
 * waiting.
 *
 * Shutdown: the running experiment on each board is told to stop (the runner disarms
 * the board and commits its rows, ending `aborted`), and runs still queued end
 * `aborted` too ("the server stopped before this run started": `interrupted` is kept
 * for runs whose process died); nothing is picked up
 * again on the next start, so a restart never starts motors on its own. */
#ifndef HILBENCH_QUEUE_H
#define HILBENCH_QUEUE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "experiment.h"

#define LIVE_RING 4096

#define LIVE_FIELDS(X)                                                         \
    X(t_s) X(roll_rad) X(pitch_rad) X(yaw_rad) X(sp_roll_rad) X(sp_pitch_rad)  \
    X(sp_yaw_rad) X(alt_m) X(sp_alt_m) X(pwm1_us) X(pwm2_us) X(pwm3_us)        \
    X(pwm4_us) X(rpm1) X(rpm2) X(rpm3) X(rpm4) X(latency_ms) X(held) X(wall_s)

enum {
#define LIVE_COUNT_(n) +1
    LIVE_NFIELDS = 0 LIVE_FIELDS(LIVE_COUNT_)
#undef LIVE_COUNT_
};
extern const char *const live_field_names[LIVE_NFIELDS];

typedef struct live live_t;

typedef struct live_snapshot {
    int64_t id;
    char board[256];
    char status[16]; /* queued | running | the final status once ended */
    int place;       /* 0 running, N >= 1 N-th in line, -1 ended */
    double progress; /* 0..1 */
    bool ended;
    char reason[256];
    char stage[96];  /* what a board's set-up does now; "" once the steps run, or none */
} live_snapshot_t;

int queue_start(void);
/* Stop the running experiments and end the queued ones `aborted`, without waiting:
 * each run's live record ends once its end is stored (serve calls it before it closes
 * the live streams, so that they can send each run's stored end). Again is a no-op. */
void queue_shutdown_begin(void);
/* queue_shutdown_begin, then join the runners. */
void queue_shutdown(void);

/* Runs that may wait in one board's line, the running one not counted: a bench is
 * shared, and a line of 86,400 s runs would hold its board for weeks. */
#define QUEUE_MAX_WAITING 20

/* Put a created experiment in its board's line (the runner is created on first use).
 * 0, -1 with err, or QUEUE_FULL when QUEUE_MAX_WAITING runs already wait there. */
#define QUEUE_FULL (-2)
int queue_submit(int64_t id, const experiment_request_t *req, char *err, size_t errlen);

/* -1 not queued or running, 0 running, N >= 1 place in line. */
int queue_place(int64_t id);

typedef enum { QUEUE_NOT_FOUND, QUEUE_STOPPING, QUEUE_CANCELLED } queue_stop_t;
queue_stop_t queue_stop(int64_t id);

/* The name of the line a board spec's runs wait in: two specs with one key are one
 * board (a serial device however its path is spelt and at any baud; a tcp bridge by
 * the address it resolves to, every loopback address one). A tcp name is looked up. */
void queue_board_key(const char *board, char *out, size_t len);
/* The boards' keys worked out now (serve, at start-up: a tcp name's lookup happens
 * there, once, and the key is kept for the process's life). */
void queue_board_keys_warm(const char *const *boards, int n);

/* Per-board load for /api/boards: running id (0 none) and how many wait. */
void queue_board_load(const char *board, int64_t *running_id, int *waiting);

/* The live record of a queued or running experiment, or NULL; hold it while reading. */
live_t *queue_live_acquire(int64_t id);
void queue_live_release(live_t *l);
void live_snapshot(live_t *l, live_snapshot_t *out);
/* Copy the rows after *cursor (at most max_rows, the newest if more were lost) into
 * rows[LIVE_NFIELDS * n]; returns n and moves *cursor. */
size_t live_rows_since(live_t *l, uint64_t *cursor, double *rows, size_t max_rows);

#endif
