/* store.h — the SQLite store: experiments, samples, events.
 *
 * One database file (WAL mode) holds every run: the experiments table (request,
 * status, timestamps, params/provenance/metrics as JSON text), the samples table (one
 * row per step, one column per sample_t column, NaN stored as NULL), a per-block
 * min/max summary of the samples written alongside them (so a long run downsamples
 * without a scan), and an events table (status changes with their reasons, notes).
 *
 * - store_open applies db/schema.sql (embedded in the binary) and migrations
 *   (PRAGMA user_version), sets WAL, and marks `interrupted` every queued or running
 *   experiment whose owner process (pid + start time from /proc) is gone. A file that
 *   is not a hilbench database, or one with a newer schema, is refused untouched.
 * - Sample rows go through a bounded single-producer ring to a writer thread with its
 *   own connection that commits in batches (1000 rows or 100 ms); store_writer_push
 *   never blocks the stepping loop. A full disk or I/O error stops the writer with its
 *   reason; rows already committed stay. A write lock held by another connection is
 *   waited out (up to two minutes; rows wait in the ring, noted once as a warning).
 * - A store_t may be shared by threads (calls are serialised by a mutex inside);
 *   writers, sample cursors and store_samples_columns use connections of their own,
 *   so a long read or a run's inserts never hold up the other calls.
 * - Every function returns STORE_OK (0) or a negative STORE_E* code with a one-line
 *   reason in err (err may be NULL when errlen is 0). */
#ifndef HILBENCH_STORE_H
#define HILBENCH_STORE_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <jansson.h>

#include "sample.h"

typedef struct store store_t;
typedef struct store_writer store_writer_t;
typedef struct store_cursor store_cursor_t;

/* Result codes. All failures are negative, so `if (rc < 0)` catches them; the web
 * layer maps NOT_FOUND to 404, BUSY to 409, BAD_INPUT to 400, the rest to 500. */
enum {
    STORE_OK = 0,
    STORE_ERR = -1,        /* SQLite or system error (reason in err) */
    STORE_NOT_FOUND = -2,  /* no such experiment */
    STORE_BUSY = -3,       /* e.g. delete of a queued or running experiment */
    STORE_BAD_INPUT = -4,  /* unknown field, sort key, filter value, bad JSON */
    STORE_QUEUE_FULL = -5, /* writer ring full: the row was dropped (count it) */
    STORE_DISK_FULL = -6,  /* SQLITE_FULL, ENOSPC: no room (the writer stopped) */
    STORE_IO_ERROR = -7,   /* SQLITE_IOERR: the disk failed a read or write */
    STORE_ABANDONED = 1,   /* push_wait: stopped while the ring was full; the row was
                              not taken, and is no dropped row (the run ends before it) */
};

/* How long a run's own writes on the store (its start, status changes, end) wait for
 * a write lock another connection holds, when the store was opened with
 * STORE_OPEN_RUN; the writer waits as long for each batch. */
#define STORE_LOCKED_WAIT_MS (120 * 1000)

#define STORE_SCHEMA_VERSION 2
#define STORE_DEFAULT_DB "var/hilbench.db"

typedef enum {
    STORE_QUEUED,
    STORE_RUNNING,
    STORE_DONE,
    STORE_ABORTED,
    STORE_FAILED,
    STORE_INTERRUPTED,
} store_status_t;

/* "queued", "running", ...; NULL for an out-of-range value. */
const char *store_status_name(store_status_t status);
/* Parses a status name; STORE_BAD_INPUT for anything else. */
int store_status_parse(const char *name, store_status_t *out);

/* ---- opening ------------------------------------------------------------------ */

/* NOCREATE: refuse (STORE_NOT_FOUND) if the file is missing, or empty (0 bytes, no
 * write-ahead log): nothing is written either way.
 * RUN: the store of one process's run (sim, run): opening it (the new store's schema,
 * marking dead runs) and every write on the store handle (the run's row, status
 * changes, provenance, metrics, events) wait for a write lock another connection holds
 * up to STORE_LOCKED_WAIT_MS, not 5 s; a flag given to store_watch_stop cuts that
 * short. (serve shares one handle between requests and keeps 5 s.) */
enum { STORE_OPEN_NOCREATE = 1, STORE_OPEN_RUN = 2 };

/* Opens (creating the file and its directory if needed) and prepares the store. */
int store_open(store_t **out, const char *path, char *err, size_t errlen);
int store_open_flags(store_t **out, const char *path, unsigned flags, char *err,
                     size_t errlen);
/* store_open_flags with stop watched from the start (as store_watch_stop): a ^C while
 * the open itself waits on a lock (marking dead runs, a migration) ends that wait. */
int store_open_watched(store_t **out, const char *path, unsigned flags,
                       const atomic_bool *stop, char *err, size_t errlen);
void store_close(store_t *st);
/* Once *stop is set, a wait for another connection's write lock on the store handle
 * ends after at most STORE_BUSY_TIMEOUT_MS (5 s) from its start: a ^C during a run's
 * start is not held up for two minutes, and its end still gets the usual wait. */
void store_watch_stop(store_t *st, const atomic_bool *stop);
/* How many experiments this open marked `interrupted`. */
int store_recovered_count(const store_t *st);
/* Mark interrupted, now, the queued or running runs whose owner process is gone (as an
 * open does): for a long-lived process (serve) beside runs of other processes, which
 * would otherwise show a run killed with kill -9 as running until the next open.
 * Never a run whose owner lives. Thread-safe. Returns STORE_OK or an error. */
int store_mark_dead_runs(store_t *st, char *err, size_t errlen);
/* What opening could not do but did not stop it (the disk is full, so runs whose
 * process died could not be marked interrupted), as one line; NULL if nothing. */
const char *store_open_warning(const store_t *st);
const char *store_path(const store_t *st);
/* Caps the file at max_pages pages of 16 KiB on this and every later connection
 * (writers, cursors): a small disk for tests (also HILBENCH_STORE_MAX_PAGES). */
void store_limit_pages(store_t *st, int64_t max_pages);

/* ---- experiments -------------------------------------------------------------- */

/* What a new experiment is; the strings are copied. params may be NULL ({}). */
typedef struct store_experiment_spec {
    const char *scenario;
    const char *airframe;
    const char *board;
    const char *mode; /* "lockstep" | "realtime" */
    double rate_hz;
    double duration_s;
    uint64_t seed; /* stored as a 64-bit integer; shown as a JSON integer */
    bool props_off;
    const json_t *params; /* object of the run's --set values (as requested) */
} store_experiment_spec_t;

/* Creates an experiment with status `queued`, owned by this process. STORE_DISK_FULL
 * ("disk full: no room for a new run (…)") when the disk has no room for the store's
 * ballast (the space that ends a run) or for the row itself; STORE_IO_ERROR
 * ("I/O error: cannot store a new run (…)") when the disk failed the write. */
int store_experiment_create(store_t *st, const store_experiment_spec_t *spec,
                            int64_t *id_out, char *err, size_t errlen);

/* Moves an experiment to a status. running stamps started_at and takes ownership
 * (this process), and only a queued run can start: STORE_BUSY otherwise (e.g. it was
 * cancelled meanwhile), so a runner can claim a run safely. done/aborted/failed/
 * interrupted stamp finished_at; aborted sets progress to the rows kept of the steps
 * planned. reason (may be NULL) is stored on the row and as a "status" event. On a
 * full disk an end (not queued, running) is tried again with the run's own ballast
 * freed once the write lock is held (no other connection's rows can take that room
 * first), then after a checkpoint with the store's ballast freed the same way. An
 * end stored frees the run's own ballast. A store opened read-only refuses it. */
int store_experiment_set_status(store_t *st, int64_t id, store_status_t status,
                                const char *reason, char *err, size_t errlen);
/* A run's end (done, aborted, failed, interrupted) with its metrics object (or NULL),
 * in one transaction: a crash leaves either both or neither. As set_status otherwise. */
int store_experiment_end(store_t *st, int64_t id, store_status_t status, const char *reason,
                         const json_t *metrics, char *err, size_t errlen);
int store_experiment_get_status(store_t *st, int64_t id, store_status_t *out,
                                char *err, size_t errlen);
/* *mine = the row's owner is this process (pid, start time and boot all match). */
int store_experiment_owned_here(store_t *st, int64_t id, bool *mine, char *err,
                                size_t errlen);
/* progress01 in [0, 1]. (A running writer also stores progress: store_writer_progress.) */
int store_experiment_set_progress(store_t *st, int64_t id, double progress01,
                                  char *err, size_t errlen);
/* Replace the metrics / provenance object (must be a JSON object). */
int store_experiment_set_metrics(store_t *st, int64_t id, const json_t *metrics,
                                 char *err, size_t errlen);
int store_experiment_set_provenance(store_t *st, int64_t id, const json_t *provenance,
                                    char *err, size_t errlen);
/* An event at run time t_s (NaN if none), stamped with the wall clock. */
int store_event_add(store_t *st, int64_t id, double t_s, const char *kind,
                    const char *message, char *err, size_t errlen);
/* Array of {"at", "t_s", "kind", "message"} in order. Caller json_decref()s. */
int store_experiment_events(store_t *st, int64_t id, json_t **out, char *err,
                            size_t errlen);

/* The experiment as one object, the same for `show --json` and GET /api/experiments/ID
 * (with its events under "events"):
 * {"id", "scenario", "airframe", "board", "mode", "rate_hz", "duration_s", "seed",
 *  "props_off", "status", "reason", "progress", "samples" (rows committed),
 *  "created_at", "started_at", "finished_at" (ISO-8601 UTC or null),
 *  "params": {...}, "provenance": {...}, "metrics": {...}}.  Caller json_decref()s. */
int store_experiment_get(store_t *st, int64_t id, json_t **out, char *err,
                         size_t errlen);

/* Deletes an experiment with its samples, summary and events. STORE_BUSY while it is
 * queued or running (stop it first). */
int store_experiment_delete(store_t *st, int64_t id, char *err, size_t errlen);

/* Number of queued experiments on the same board created before id (0 = next). */
int store_queue_ahead(store_t *st, int64_t id, int64_t *ahead_out, char *err,
                      size_t errlen);

/* ---- listing ------------------------------------------------------------------ */

#define STORE_MAX_METRIC_FILTERS 8
#define STORE_LIST_MAX_RUNNING_IDS 16

typedef struct store_metric_filter {
    char name[64];
    double min, max; /* NaN = unbounded */
} store_metric_filter_t;

typedef struct store_list_query {
    char scenario[64];  /* "" = any */
    char status[128];   /* "" = any; one status or a comma-separated list */
    char board[256];    /* "" = any */
    double since, until; /* created_at window, unix seconds; NaN = unbounded */
    bool until_exclusive; /* until is the start of the day after a date-only until */
    int n_metrics;
    store_metric_filter_t metrics[STORE_MAX_METRIC_FILTERS];
    /* A column (id, scenario, airframe, board, mode, status, rate_hz, duration_s,
     * seed, progress, created_at, started_at, finished_at) or a metric name
     * ("metrics.NAME" or a bare NAME that is not a column). Default "id". */
    char sort[80];
    bool descending; /* default true: newest first */
    int64_t limit;   /* default 50, at most 1000 */
    int64_t offset;  /* default 0 */
    /* Runs a board of this process has begun (its set-up: heartbeat, priming, arming)
     * while their row still says queued: the status filter counts them as running,
     * as the API shows them. Set by the caller; 0 by default. */
    int n_running_ids;
    int64_t running_ids[STORE_LIST_MAX_RUNNING_IDS];
} store_list_query_t;

void store_list_query_init(store_list_query_t *q);
/* Sets one filter from a key and its text value, as the HTTP query string and the
 * CLI give them: scenario, status, board, since, until (store_parse_time's forms; a
 * date alone is its whole day, so since=D&until=D is day D), sort, order (asc|desc), limit, offset, min_NAME, max_NAME (metric
 * thresholds, e.g. max_overshoot_pct=10). STORE_BAD_INPUT for an unknown key or value. */
int store_list_query_set(store_list_query_t *q, const char *key, const char *value,
                         char *err, size_t errlen);
/* Items (array of experiment objects as in store_experiment_get) and the total number
 * matching the filters ignoring limit/offset. Caller json_decref()s *items_out. */
int store_experiment_list(store_t *st, const store_list_query_t *q, json_t **items_out,
                          int64_t *total_out, char *err, size_t errlen);

/* Unix seconds (plain decimal) or a UTC date/time: YYYY-MM-DD, YYYY-MM-DDTHH:MM,
 * YYYY-MM-DDTHH:MM:SS, YYYY-MM-DDTHH:MM:SS.fff, a space for the T, an optional Z;
 * every field within its calendar (no 2026-02-30). *date_only_out (may be NULL) says
 * it was a date without a time. STORE_BAD_INPUT otherwise. */
int store_parse_time(const char *text, double *unix_s_out, bool *date_only_out);

/* ---- writing samples ---------------------------------------------------------- */

typedef struct store_writer_stats {
    uint64_t pushed;    /* rows accepted into the ring */
    uint64_t dropped;   /* rows refused because the ring was full */
    uint64_t committed; /* rows in committed transactions */
    uint64_t batches;   /* transactions committed */
    double writer_cpu_s; /* CPU time the writer thread used */
} store_writer_stats_t;

/* Starts the writer thread for one experiment, with its own ballast beside the store
 * (STORE_DISK_FULL, "no room for the run's rows", when there is no room for it). capacity_rows 0 = default (32768, a
 * little over two minutes at 250 Hz). Rows get seq 0, 1, 2, ... in push order. */
int store_writer_start(store_t *st, int64_t experiment_id, size_t capacity_rows,
                       store_writer_t **out, char *err, size_t errlen);
/* Single producer. Never blocks: STORE_QUEUE_FULL (row dropped, counted) or
 * STORE_DISK_FULL / STORE_IO_ERROR / STORE_ERR once the writer has stopped on an
 * error. */
int store_writer_push(store_writer_t *w, const sample_t *s);
/* For runs that are not real time (sim, lockstep): waits for room instead of
 * dropping. Returns as store_writer_push, or STORE_ABANDONED, never STORE_QUEUE_FULL. */
int store_writer_push_wait(store_writer_t *w, const sample_t *s);
/* The run's stop flag (set before the writer's first row, or not at all): once it is
 * set, push_wait no longer waits for room (STORE_ABANDONED: the run ends before that
 * row, which is not a dropped one) and a
 * writer kept out by another connection's write lock gives up after the busy wait in
 * progress (STORE_BUSY_TIMEOUT_MS) instead of STORE_LOCKED_MAX_MS, its unwritten rows lost: a
 * user's ^C is not held up for minutes by a lock someone else holds. */
void store_writer_abandon_on(store_writer_t *w, const atomic_bool *stop);
/* An event for the run, written by the writer with its next batch (its `at` is now):
 * the caller never waits on the disk or on another connection's lock. STORE_OK,
 * STORE_QUEUE_FULL (64 waiting: store it yourself), or the error that stopped the
 * writer. Not from a real-time thread (it takes a mutex). */
int store_writer_event(store_writer_t *w, double t_s, const char *kind, const char *message);
/* Progress in [0, 1] committed with the next batch (no I/O on the caller's thread). */
void store_writer_progress(store_writer_t *w, double progress01);
/* STORE_OK while healthy, else the code and reason that stopped the writer
 * (lock-free read; safe to call every step). */
int store_writer_status(store_writer_t *w, char *err, size_t errlen);
/* Rows committed so far (lock-free). */
uint64_t store_writer_committed(store_writer_t *w);
/* From now on the writer commits whatever it holds as soon as its queue is empty,
 * not at the next batch timer: a run's end waits for its last rows, not for a timer. */
void store_writer_flush(store_writer_t *w);
/* Flushes the ring, commits, stops the thread and frees the writer. Returns STORE_OK
 * or the error that stopped it (e.g. STORE_DISK_FULL, "disk full"). stats may be NULL.
 * It frees no ballast: the run's own (FILE-reserve-ID, 256 KiB, made by
 * store_writer_start beside the store's FILE-reserve) is kept for the status update
 * that ends the run, which frees it under the write lock if the disk is full. */
int store_writer_finish(store_writer_t *w, store_writer_stats_t *stats, char *err,
                        size_t errlen);

/* ---- reading samples ---------------------------------------------------------- */

/* All rows in seq order, on a connection of the cursor's own (a consistent snapshot;
 * it does not hold the store's lock, so a long export does not stall other calls). */
int store_samples_open(store_t *st, int64_t id, store_cursor_t **out, char *err,
                       size_t errlen);
/* 1 and *s filled (NULL columns as NaN), 0 at the end, or a negative code. */
int store_samples_next(store_cursor_t *c, sample_t *s, char *err, size_t errlen);
void store_samples_close(store_cursor_t *c);

/* CSV text: the header row is the vocabulary; numbers as %.17g (round-trip exact),
 * NaN as an empty field. Each returns the length written (as snprintf). */
int store_csv_header(char *buf, size_t len);
int store_csv_row(const sample_t *s, char *buf, size_t len);

/* Whole exports to a stream. CSV: header + rows. JSON: {"experiment": {...},
 * "fields": [...], "rows": [[...], ...]} with NaN as null, numbers as %.17g. */
int store_samples_write_csv(store_t *st, int64_t id, FILE *out, char *err,
                            size_t errlen);
int store_samples_write_json(store_t *st, int64_t id, FILE *out, char *err,
                             size_t errlen);

/* Columnar samples for plotting: fields is a comma-separated list of column names
 * (NULL or "" = all; t_s always comes first). max_points 0 = every row; otherwise at
 * most max_points points per field, each bucket giving its min and max in the order
 * they occurred (at the bucket's first and last t_s), built from the writer's block
 * summary so a 900k-row run answers in milliseconds. Result:
 * {"id", "rows" (total), "points", "downsampled": bool, "fields": [...],
 *  "columns": {"t_s": [...], "alt_m": [...]}} with null for NaN.
 * STORE_BAD_INPUT for an unknown field or max_points == 1. */
int store_samples_columns(store_t *st, int64_t id, const char *fields,
                          int64_t max_points, json_t **out, char *err, size_t errlen);
/* The columns a field list names (t_s not among them: it always comes first), each
 * once, into col[SAMPLE_NCOLS] and *nf: store_samples_columns' rule, for callers that
 * check a list before reading. STORE_BAD_INPUT for an unknown name or an empty item. */
int store_samples_fields(const char *fields, int *col, int *nf, char *err, size_t errlen);
/* The rows of seq from_seq on, as they are now (a run another process writes), at most
 * max_rows of them (in min/max buckets, the newest row closing the last; max_rows
 * at least 2): {"rows" (read), "fields",
 * "columns"} like store_samples_columns. *next_seq is the seq after the last row read
 * (from_seq when none was). */
int store_samples_since(store_t *st, int64_t id, const char *fields, int64_t from_seq,
                        int64_t max_rows, json_t **out, int64_t *next_seq, char *err,
                        size_t errlen);

#endif
