/* store_writer.c — the sample writer: a single-producer ring and a thread that commits.
 *
 * The stepping loop (possibly the real-time thread) only copies a row into the ring
 * and publishes it with one release store: no lock, no syscall, no allocation. The
 * writer thread, on its own SQLite connection, drains the ring into one transaction
 * and commits every STORE_BATCH_ROWS rows or STORE_BATCH_MS after the transaction's
 * first row, whichever comes first; when the ring is empty it sleeps 1 ms (polling
 * keeps the producer free of any wake-up call). With each committed batch go the
 * run's row count and progress, and the min/max summary of every completed block of
 * STORE_BLOCK_ROWS rows, so a reader always sees rows, count and summary agree.
 *
 * Checkpoints (copying the WAL into the database file, with an fsync) would stall
 * the inserts if the committing thread ran them, so the writer's connection does not
 * auto-checkpoint; a second thread with its own connection runs PASSIVE checkpoints:
 * once when it starts (what an earlier run left), after every commit of the writer
 * (so it copies while the run is still writing and falls behind by a batch or two at
 * most), and a last one when the run's rows are all committed. After that last one
 * the WAL holds nothing that is not in the database, so the next write (the run's
 * final status) starts the WAL over from its beginning: the WAL stays the size of
 * one run, and the next process that opens the store, which must read every frame
 * in the WAL to rebuild its index, reads only that status update. A long fast run
 * would still grow the WAL for its whole length; when a commit leaves more than
 * STORE_WAL_MAX_FRAMES frames, the writer waits for the checkpointer to catch up
 * before its next batch, which then restarts the WAL (rows wait in the ring
 * meanwhile: a real-time run's ring holds two minutes at 250 Hz). A reader that
 * keeps an older snapshot open (another process) holds the checkpoint back, and the
 * WAL then grows until it lets go; nothing waits on it but that wait per batch.
 *
 * SQLITE_FULL or an I/O error rolls the batch back and stops the writer; earlier
 * batches stay committed and pushes report the error, so the run can end `aborted`
 * ("disk full"). The rolled-back WAL frames are reused by the next small write (the
 * status update), which is why that update still fits on a full disk.
 *
 * A write lock held by another connection (an open transaction in another process)
 * is waited out, not an error: the writer tries again, rows wait in the ring, and the
 * wait is noted once as a "warning" event; only a lock held for STORE_LOCKED_MAX_MS
 * stops the writer ("database is locked"). */
#include "store_internal.h"

#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define STORE_BATCH_ROWS 1000
#define STORE_BATCH_MS 100
#define STORE_DEFAULT_RING 32768
#define STORE_CKPT_MS 100
/* 4096 frames of 16 KiB: 64 MiB of WAL, journal_size_limit's figure (store.c). */
#define STORE_WAL_MAX_FRAMES 4096
/* While rows keep coming faster than they commit, the writer would hold the write
 * lock back to back and starve every other writer (another process creating a run, a
 * status update): so every STORE_YIELD_EVERY batches it leaves the lock free for
 * STORE_YIELD_US, which the store's 250 us busy poll catches. About 4 % of the peak
 * insert rate; a real-time run never hits it. */
/* Events handed to the writer (store_writer_event): the step loop's board messages
 * and warnings, written with the next batch rather than on the caller's thread. */
#define STORE_WRITER_EVENTS 64
#define STORE_WRITER_EVENT_LEN 384
#define STORE_YIELD_EVERY 2
#define STORE_YIELD_US 300
/* A write lock held elsewhere (another process's transaction, a backup) stalls the
 * writer only: it tries again until the lock has been held this long, about the
 * default ring's span at 250 Hz. */
#define STORE_LOCKED_MAX_MS STORE_LOCKED_WAIT_MS

typedef struct pending_event {
    double at, t_s;
    char kind[16];
    char message[STORE_WRITER_EVENT_LEN];
} pending_event_t;

typedef struct block_acc {
    int64_t seq_first;
    int n;
    double t_first, t_last;
    double min[SAMPLE_NCOLS], max[SAMPLE_NCOLS];
    int min_at[SAMPLE_NCOLS], max_at[SAMPLE_NCOLS];
} block_acc_t;

struct store_writer {
    int64_t exp_id;
    const char *path; /* the store's: the ballast file, the checkpointer's connection */
    int64_t max_pages;
    sqlite3 *db;
    sqlite3_stmt *ins, *blk, *upd;
    pthread_t thread;
    sqlite3 *ckpt_db;
    pthread_t ckpt_thread;
    bool ckpt_running;
    /* Under ckpt_lock: stop, the writer's commits so far, and the checkpoints done;
     * ckpt_done is signalled on ckpt_idle. */
    bool ckpt_stop;
    uint64_t ckpt_commits, ckpt_done;
    pthread_mutex_t ckpt_lock;
    pthread_cond_t ckpt_wake, ckpt_idle;
    int wal_frames; /* writer-owned: the WAL's length after the last commit */

    sample_t *ring;
    size_t mask;
    _Atomic size_t head; /* next slot the producer writes */
    _Atomic size_t tail; /* next slot the writer reads */
    atomic_bool stop;
    atomic_bool flush; /* commit as soon as drained, without waiting for the batch timer */
    const atomic_bool *abandon; /* the run's stop flag (store_writer_abandon_on), or NULL */
    sqlite3_stmt *evt;
    pthread_mutex_t ev_lock; /* guards ev, ev_n */
    pending_event_t ev[STORE_WRITER_EVENTS];
    pending_event_t ev_taken[STORE_WRITER_EVENTS]; /* writer-owned: the ones being written */
    int ev_n;
    atomic_int ev_waiting; /* ev_n, readable without the lock */
    atomic_int state; /* STORE_OK, or the code that stopped the writer */
    char reason[256]; /* written before state is published */
    _Atomic uint64_t progress_bits; /* a double; all ones = unset */

    /* producer-owned */
    uint64_t pushed, dropped;
    /* writer-owned (read after join, or atomically) */
    _Atomic uint64_t committed;
    uint64_t batches, seq, txn_rows;
    bool lock_noted; /* the wait for another connection's lock is in the events */
    double cpu_s;
    block_acc_t blk_acc;
};

static double mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* ---- the block summary -------------------------------------------------------- */

static void block_reset(block_acc_t *b, int64_t seq_first)
{
    b->seq_first = seq_first;
    b->n = 0;
    for (int c = 0; c < SAMPLE_NCOLS; c++) {
        b->min[c] = b->max[c] = NAN;
        b->min_at[c] = b->max_at[c] = 0;
    }
}

static void block_add(block_acc_t *b, const sample_t *s)
{
    const double *v = (const double *)s;
    if (b->n == 0)
        b->t_first = s->t_s;
    b->t_last = s->t_s;
    for (int c = 0; c < SAMPLE_NCOLS; c++) {
        double x = v[c];
        if (isnan(x))
            continue;
        if (isnan(b->min[c]) || x < b->min[c]) {
            b->min[c] = x;
            b->min_at[c] = b->n;
        }
        if (isnan(b->max[c]) || x > b->max[c]) {
            b->max[c] = x;
            b->max_at[c] = b->n;
        }
    }
    b->n++;
}

/* float64 arrays are stored little-endian whatever the host. */
static void put_le_doubles(unsigned char *out, const double *v, int n)
{
    for (int i = 0; i < n; i++) {
        uint64_t bits;
        memcpy(&bits, &v[i], 8);
        for (int k = 0; k < 8; k++)
            out[i * 8 + k] = (unsigned char)(bits >> (8 * k));
    }
}

static int block_write(store_writer_t *w)
{
    block_acc_t *b = &w->blk_acc;
    unsigned char mins[SAMPLE_NCOLS * 8], maxs[SAMPLE_NCOLS * 8], first[SAMPLE_NCOLS];
    put_le_doubles(mins, b->min, SAMPLE_NCOLS);
    put_le_doubles(maxs, b->max, SAMPLE_NCOLS);
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        first[c] = b->min_at[c] <= b->max_at[c];
    sqlite3_stmt *s = w->blk;
    sqlite3_bind_int64(s, 1, w->exp_id);
    sqlite3_bind_int64(s, 2, b->seq_first);
    sqlite3_bind_int(s, 3, b->n);
    if (isnan(b->t_first)) sqlite3_bind_null(s, 4); else sqlite3_bind_double(s, 4, b->t_first);
    if (isnan(b->t_last)) sqlite3_bind_null(s, 5); else sqlite3_bind_double(s, 5, b->t_last);
    sqlite3_bind_blob(s, 6, mins, sizeof mins, SQLITE_TRANSIENT);
    sqlite3_bind_blob(s, 7, maxs, sizeof maxs, SQLITE_TRANSIENT);
    sqlite3_bind_blob(s, 8, first, sizeof first, SQLITE_TRANSIENT);
    int rc = sqlite3_step(s);
    sqlite3_reset(s);
    return rc;
}

/* ---- the checkpointer --------------------------------------------------------- */

/* Errors are ignored (a busy database, a full disk): the writer reports its own
 * failures, and an unfinished checkpoint only leaves the WAL longer. */
static void *checkpoint_main(void *arg)
{
    store_writer_t *w = arg;
    char ignored[128];
    /* Its own connection, opened here rather than in store_writer_start: that is
     * a schema parse less before the run's first row. */
    int rc = store_connect(w->path, w->max_pages, &w->ckpt_db, ignored, sizeof ignored);
    pthread_mutex_lock(&w->ckpt_lock);
    if (rc != STORE_OK) {
        /* No checkpoints this run: the store's other connections auto-checkpoint. */
        w->ckpt_done = UINT64_MAX;
        pthread_cond_broadcast(&w->ckpt_idle);
        pthread_mutex_unlock(&w->ckpt_lock);
        return NULL;
    }
    uint64_t seen = w->ckpt_commits;
    bool stop = false;
    for (;;) {
        pthread_mutex_unlock(&w->ckpt_lock);
        sqlite3_wal_checkpoint_v2(w->ckpt_db, NULL, SQLITE_CHECKPOINT_PASSIVE, NULL, NULL);
        pthread_mutex_lock(&w->ckpt_lock);
        w->ckpt_done = seen;
        pthread_cond_broadcast(&w->ckpt_idle);
        if (stop)
            break;
        /* The next commit, the stop (then one last pass), or every STORE_CKPT_MS for
         * what the store's other connections commit. */
        struct timespec until;
        clock_gettime(CLOCK_MONOTONIC, &until);
        until.tv_nsec += STORE_CKPT_MS * 1000000L;
        until.tv_sec += until.tv_nsec / 1000000000L;
        until.tv_nsec %= 1000000000L;
        while (!w->ckpt_stop && w->ckpt_commits == seen &&
               pthread_cond_timedwait(&w->ckpt_wake, &w->ckpt_lock, &until) == 0)
            ;
        stop = w->ckpt_stop;
        seen = w->ckpt_commits;
    }
    pthread_mutex_unlock(&w->ckpt_lock);
    return NULL;
}

/* Called by the writer after each commit. */
static void checkpoint_notify(store_writer_t *w)
{
    if (!w->ckpt_running)
        return;
    pthread_mutex_lock(&w->ckpt_lock);
    w->ckpt_commits++;
    pthread_cond_signal(&w->ckpt_wake);
    pthread_mutex_unlock(&w->ckpt_lock);
}

/* Waits until a checkpoint that began after the writer's last commit is done. */
static void checkpoint_catch_up(store_writer_t *w)
{
    if (!w->ckpt_running)
        return;
    pthread_mutex_lock(&w->ckpt_lock);
    while (w->ckpt_done < w->ckpt_commits)
        pthread_cond_wait(&w->ckpt_idle, &w->ckpt_lock);
    pthread_mutex_unlock(&w->ckpt_lock);
}

/* The WAL's length after each commit on the writer's connection. Installing it also
 * turns that connection's auto-checkpoint off (they share SQLite's WAL hook). */
static int wal_length_hook(void *arg, sqlite3 *db, const char *name, int n_frames)
{
    (void)db;
    (void)name;
    ((store_writer_t *)arg)->wal_frames = n_frames;
    return SQLITE_OK;
}

static void checkpointer_start(store_writer_t *w)
{
    w->ckpt_running = pthread_create(&w->ckpt_thread, NULL, checkpoint_main, w) == 0;
    if (w->ckpt_running)
        sqlite3_wal_hook(w->db, wal_length_hook, w);
}

/* After the writer's last commit: the last pass runs before the thread ends. */
static void checkpointer_stop(store_writer_t *w)
{
    if (w->ckpt_running) {
        pthread_mutex_lock(&w->ckpt_lock);
        w->ckpt_stop = true;
        pthread_cond_signal(&w->ckpt_wake);
        pthread_mutex_unlock(&w->ckpt_lock);
        pthread_join(w->ckpt_thread, NULL);
        w->ckpt_running = false;
    }
}

/* ---- the writer thread -------------------------------------------------------- */

static void writer_stop_on(store_writer_t *w, int rc, const char *what)
{
    int code = store_sqlite_fail(w->db, rc, what, w->reason, sizeof w->reason);
    atomic_store_explicit(&w->state, code, memory_order_release);
}

static int insert_row(store_writer_t *w, const sample_t *s)
{
    const double *v = (const double *)s;
    sqlite3_stmt *st = w->ins;
    sqlite3_bind_int64(st, 1, STORE_KEY(w->exp_id, w->seq));
    for (int c = 0; c < SAMPLE_NCOLS; c++) {
        if (isnan(v[c]))
            sqlite3_bind_null(st, c + 2);
        else
            sqlite3_bind_double(st, c + 2, v[c]);
    }
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE)
        return rc;
    block_add(&w->blk_acc, s);
    w->seq++;
    w->txn_rows++;
    if (w->blk_acc.n == STORE_BLOCK_ROWS) {
        rc = block_write(w);
        if (rc != SQLITE_DONE)
            return rc;
        block_reset(&w->blk_acc, (int64_t)w->seq);
    }
    return SQLITE_DONE;
}

static int commit_batch(store_writer_t *w, bool final)
{
    int rc;
    if (final && w->blk_acc.n > 0 && (rc = block_write(w)) != SQLITE_DONE)
        return rc;
    sqlite3_stmt *u = w->upd;
    sqlite3_bind_int64(u, 1, w->exp_id);
    sqlite3_bind_int64(u, 2, (int64_t)w->seq);
    uint64_t bits = atomic_load_explicit(&w->progress_bits, memory_order_relaxed);
    double p;
    memcpy(&p, &bits, sizeof p);
    if (bits == UINT64_MAX)
        sqlite3_bind_null(u, 3);
    else
        sqlite3_bind_double(u, 3, p);
    rc = sqlite3_step(u);
    sqlite3_reset(u);
    if (rc != SQLITE_DONE)
        return rc;
    rc = sqlite3_exec(w->db, "COMMIT", NULL, NULL, NULL);
    if (rc != SQLITE_OK)
        return rc;
    atomic_store_explicit(&w->committed, w->seq, memory_order_release);
    w->batches++;
    w->txn_rows = 0;
    checkpoint_notify(w);
    return SQLITE_DONE;
}

/* Row counts and block state as of the last commit, after a rolled-back batch. */
static void forget_uncommitted(store_writer_t *w)
{
    sqlite3_exec(w->db, "ROLLBACK", NULL, NULL, NULL);
    w->seq = atomic_load(&w->committed);
    w->txn_rows = 0;
}

/* Once per run, in the batch that follows the wait: the wait, at the run time of the
 * first row that waited. A failed insert only loses the note (the batch goes on). */
static void note_lock_wait(store_writer_t *w, double t_s, double waited_ms)
{
    if (w->lock_noted)
        return;
    w->lock_noted = true;
    static const char sql[] =
        "INSERT INTO events (experiment_id, at, t_s, kind, message) "
        "VALUES (?1, ?2, ?3, 'warning', ?4)";
    char msg[200];
    snprintf(msg, sizeof msg,
             "store: the database was locked by another connection for %.1f s; "
             "rows waited in the writer's ring meanwhile", waited_ms / 1000.0);
    sqlite3_stmt *s = NULL;
    if (sqlite3_prepare_v2(w->db, sql, -1, &s, NULL) != SQLITE_OK)
        return;
    sqlite3_bind_int64(s, 1, w->exp_id);
    sqlite3_bind_double(s, 2, store_now());
    if (isnan(t_s)) sqlite3_bind_null(s, 3); else sqlite3_bind_double(s, 3, t_s);
    sqlite3_bind_text(s, 4, msg, -1, SQLITE_TRANSIENT);
    sqlite3_step(s);
    sqlite3_finalize(s);
}

/* The events handed over so far, in the open transaction, in the order given. A
 * failed insert loses that event only (the batch goes on). */
static void insert_events(store_writer_t *w)
{
    pending_event_t *batch = w->ev_taken;
    pthread_mutex_lock(&w->ev_lock);
    int n = w->ev_n;
    memcpy(batch, w->ev, (size_t)n * sizeof w->ev[0]);
    w->ev_n = 0;
    atomic_store(&w->ev_waiting, 0);
    pthread_mutex_unlock(&w->ev_lock);
    for (int i = 0; i < n; i++) {
        sqlite3_stmt *s = w->evt;
        sqlite3_bind_double(s, 1, batch[i].at);
        if (isnan(batch[i].t_s)) sqlite3_bind_null(s, 2); else sqlite3_bind_double(s, 2, batch[i].t_s);
        sqlite3_bind_text(s, 3, batch[i].kind, -1, SQLITE_STATIC);
        sqlite3_bind_text(s, 4, batch[i].message, -1, SQLITE_STATIC);
        sqlite3_step(s);
        sqlite3_reset(s);
    }
}

/* BEGIN IMMEDIATE, retried while another connection holds the write lock (each try
 * waits STORE_BUSY_TIMEOUT_MS in the busy handler): meanwhile rows wait in the ring
 * (a sim's producer waits for room, a real-time one counts what it drops). Only a
 * lock held for STORE_LOCKED_MAX_MS stops the writer. */
static int begin_batch(store_writer_t *w, double first_t_s)
{
    double locked_since = NAN;
    for (;;) {
        double tried_at = mono_ms();
        int rc = sqlite3_exec(w->db, "BEGIN IMMEDIATE", NULL, NULL, NULL);
        if ((rc & 0xff) != SQLITE_BUSY) {
            if (rc == SQLITE_OK && !isnan(locked_since))
                note_lock_wait(w, first_t_s, mono_ms() - locked_since);
            return rc;
        }
        if (isnan(locked_since))
            locked_since = tried_at;
        if (mono_ms() - locked_since >= STORE_LOCKED_MAX_MS)
            return rc;
        /* a run stopped by its user (or a shutdown) does not wait out another's lock:
         * after the busy wait in progress, its rows still in the ring go */
        if (w->abandon && atomic_load(w->abandon))
            return rc;
    }
}

static void *writer_main(void *arg)
{
    store_writer_t *w = arg;
    double txn_start = 0;
    bool in_txn = false;
    unsigned streak = 0;
    for (;;) {
        size_t tail = atomic_load_explicit(&w->tail, memory_order_relaxed);
        size_t head = atomic_load_explicit(&w->head, memory_order_acquire);
        bool stopping = atomic_load_explicit(&w->stop, memory_order_acquire);
        bool events = atomic_load(&w->ev_waiting) > 0;
        if ((head != tail || events) && !in_txn) {
            if (w->wal_frames > STORE_WAL_MAX_FRAMES) {
                checkpoint_catch_up(w); /* then this batch starts the WAL over */
                w->wal_frames = 0;
            }
            int rc = begin_batch(w, head != tail ? w->ring[tail & w->mask].t_s : NAN);
            if (rc != SQLITE_OK) {
                writer_stop_on(w, rc, "begin batch");
                break;
            }
            in_txn = true;
            txn_start = mono_ms();
        }
        if (events && in_txn)
            insert_events(w);
        int rc = SQLITE_DONE;
        while (head != tail && w->txn_rows < STORE_BATCH_ROWS && rc == SQLITE_DONE) {
            rc = insert_row(w, &w->ring[tail & w->mask]);
            tail++;
            atomic_store_explicit(&w->tail, tail, memory_order_release);
        }
        bool drained = head == tail && atomic_load(&w->ev_waiting) == 0;
        if (rc == SQLITE_DONE && in_txn &&
            (w->txn_rows >= STORE_BATCH_ROWS || mono_ms() - txn_start >= STORE_BATCH_MS ||
             ((stopping || atomic_load(&w->flush)) && drained))) {
            rc = commit_batch(w, stopping && drained);
            in_txn = false;
            if (rc == SQLITE_DONE && !drained && ++streak % STORE_YIELD_EVERY == 0) {
                struct timespec gap = {0, STORE_YIELD_US * 1000};
                nanosleep(&gap, NULL);
            }
        }
        if (rc != SQLITE_DONE) {
            writer_stop_on(w, rc, "write samples");
            forget_uncommitted(w);
            break;
        }
        if (stopping && drained && !in_txn)
            break;
        if (drained) {
            struct timespec nap = {0, 1000000};
            nanosleep(&nap, NULL);
        }
    }
    struct timespec cpu;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
    w->cpu_s = cpu.tv_sec + cpu.tv_nsec * 1e-9;
    return NULL;
}

/* ---- the public calls --------------------------------------------------------- */

static int prepare_all(store_writer_t *w, char *err, size_t errlen)
{
    char sql[4096];
    size_t n = (size_t)snprintf(sql, sizeof sql,
                                "INSERT INTO samples (sample_key, experiment_id");
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        n += (size_t)snprintf(sql + n, sizeof sql - n, ", %s", sample_column_names[c]);
    /* The run's id is ours (an integer), so it goes in the text: one bind less a row. */
    n += (size_t)snprintf(sql + n, sizeof sql - n, ") VALUES (?, %lld",
                          (long long)w->exp_id);
    for (int c = 0; c < SAMPLE_NCOLS; c++)
        n += (size_t)snprintf(sql + n, sizeof sql - n, ", ?");
    snprintf(sql + n, sizeof sql - n, ")");
    static const char blk[] =
        "INSERT OR REPLACE INTO sample_blocks (experiment_id, seq_first, n_rows, "
        "t_first, t_last, min_values, max_values, min_first) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)";
    static const char upd[] =
        "UPDATE experiments SET n_samples = ?2, progress = coalesce(?3, progress) "
        "WHERE id = ?1";
    char evt[160];
    snprintf(evt, sizeof evt,
             "INSERT INTO events (experiment_id, at, t_s, kind, message) "
             "VALUES (%lld, ?1, ?2, ?3, ?4)", (long long)w->exp_id);
    int rc;
    if ((rc = sqlite3_prepare_v2(w->db, sql, -1, &w->ins, NULL)) != SQLITE_OK ||
        (rc = sqlite3_prepare_v2(w->db, blk, -1, &w->blk, NULL)) != SQLITE_OK ||
        (rc = sqlite3_prepare_v2(w->db, upd, -1, &w->upd, NULL)) != SQLITE_OK ||
        (rc = sqlite3_prepare_v2(w->db, evt, -1, &w->evt, NULL)) != SQLITE_OK)
        return store_sqlite_fail(w->db, rc, "prepare writer", err, errlen);
    /* Appends touch only the right edge of the b-tree: a batch of STORE_BATCH_ROWS
     * rows dirties about 27 pages of 16 KiB, and 64 pages hold that with room to
     * spare. A larger cache costs page faults on fresh memory for every new page and
     * no longer fits the core's L2: 2 MiB made a 60 s sim 4-6 ms slower than 1 MiB
     * (tests/bench/RESULTS.exp.md). */
    sqlite3_exec(w->db, "PRAGMA cache_size = -1024", NULL, NULL, NULL);
    return STORE_OK;
}

static void writer_free(store_writer_t *w)
{
    sqlite3_finalize(w->ins);
    sqlite3_finalize(w->blk);
    sqlite3_finalize(w->upd);
    sqlite3_finalize(w->evt);
    sqlite3_close(w->db);
    pthread_mutex_destroy(&w->ev_lock);
    sqlite3_close(w->ckpt_db);
    pthread_mutex_destroy(&w->ckpt_lock);
    pthread_cond_destroy(&w->ckpt_wake);
    pthread_cond_destroy(&w->ckpt_idle);
    free(w->ring);
    free(w);
}

/* A writer appends after the rows the run already has (none, for a new run). */
static int existing_rows(store_writer_t *w, char *err, size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = sqlite3_prepare_v2(w->db, "SELECT n_samples FROM experiments WHERE id = ?1",
                                -1, &s, NULL);
    if (rc != SQLITE_OK)
        return store_sqlite_fail(w->db, rc, "writer start", err, errlen);
    sqlite3_bind_int64(s, 1, w->exp_id);
    rc = sqlite3_step(s);
    int out = STORE_OK;
    if (rc == SQLITE_ROW)
        w->seq = (uint64_t)sqlite3_column_int64(s, 0);
    else if (rc == SQLITE_DONE)
        out = store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld",
                         (long long)w->exp_id);
    else
        out = store_sqlite_fail(w->db, rc, "writer start", err, errlen);
    sqlite3_finalize(s);
    return out;
}

int store_writer_start(store_t *st, int64_t experiment_id, size_t capacity_rows,
                       store_writer_t **out, char *err, size_t errlen)
{
    *out = NULL;
    if (st->read_only)
        return store_refuse_write(st, err, errlen);
    /* the ballast again as the rows begin: a run that waited in a queue (or beside
     * another run) may find it spent by a run that met the full disk meanwhile, and
     * without it this run's end could not be stored */
    int full = store_reserve_make(store_path(st));
    if (full != ENOSPC && full != EDQUOT)
        full = store_run_reserve_make(store_path(st), experiment_id);
    if (full == ENOSPC || full == EDQUOT)
        return store_fail(err, errlen, STORE_DISK_FULL,
                          "disk full: no room for the run's rows (the store keeps %d KiB "
                          "free to end its runs)", STORE_RESERVE_BYTES / 1024);
    size_t cap = 1024;
    size_t want = capacity_rows ? capacity_rows : STORE_DEFAULT_RING;
    while (cap < want)
        cap <<= 1;
    store_writer_t *w = calloc(1, sizeof *w);
    if (!w || !(w->ring = malloc(cap * sizeof(sample_t)))) {
        free(w);
        return store_fail(err, errlen, STORE_ERR, "out of memory for the writer ring");
    }
    w->exp_id = experiment_id;
    pthread_mutex_init(&w->ev_lock, NULL);
    w->path = store_path(st);
    w->max_pages = st->max_pages;
    w->mask = cap - 1;
    pthread_mutex_init(&w->ckpt_lock, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&w->ckpt_wake, &ca);
    pthread_condattr_destroy(&ca);
    pthread_cond_init(&w->ckpt_idle, NULL);
    atomic_init(&w->progress_bits, UINT64_MAX);
    int rc = store_connect(store_path(st), st->max_pages, &w->db, err, errlen);
    if (!rc)
        rc = prepare_all(w, err, errlen);
    if (!rc)
        rc = existing_rows(w, err, errlen);
    if (!rc) {
        atomic_init(&w->committed, w->seq);
        block_reset(&w->blk_acc, (int64_t)w->seq);
        checkpointer_start(w);
        if (pthread_create(&w->thread, NULL, writer_main, w) != 0)
            rc = store_fail(err, errlen, STORE_ERR, "cannot start the writer thread");
    }
    if (rc) {
        checkpointer_stop(w);
        writer_free(w);
        return rc;
    }
    *out = w;
    return STORE_OK;
}

static int try_push(store_writer_t *w, const sample_t *s)
{
    int state = atomic_load_explicit(&w->state, memory_order_acquire);
    if (state != STORE_OK)
        return state;
    size_t head = atomic_load_explicit(&w->head, memory_order_relaxed);
    size_t tail = atomic_load_explicit(&w->tail, memory_order_acquire);
    if (head - tail > w->mask)
        return STORE_QUEUE_FULL;
    w->ring[head & w->mask] = *s;
    atomic_store_explicit(&w->head, head + 1, memory_order_release);
    w->pushed++;
    return STORE_OK;
}

int store_writer_push(store_writer_t *w, const sample_t *s)
{
    int rc = try_push(w, s);
    if (rc == STORE_QUEUE_FULL)
        w->dropped++;
    return rc;
}

int store_writer_push_wait(store_writer_t *w, const sample_t *s)
{
    for (;;) {
        int rc = try_push(w, s);
        if (rc != STORE_QUEUE_FULL)
            return rc;
        if (w->abandon && atomic_load(w->abandon))
            return STORE_ABANDONED; /* stopped while the ring was full: do not wait on */
        struct timespec nap = {0, 200000};
        nanosleep(&nap, NULL);
    }
}

void store_writer_abandon_on(store_writer_t *w, const atomic_bool *stop)
{
    w->abandon = stop;
}

int store_writer_event(store_writer_t *w, double t_s, const char *kind, const char *message)
{
    int state = atomic_load_explicit(&w->state, memory_order_acquire);
    if (state != STORE_OK)
        return state;
    if (!kind || !*kind || strlen(kind) >= sizeof w->ev[0].kind)
        return STORE_BAD_INPUT;
    pthread_mutex_lock(&w->ev_lock);
    int rc = STORE_QUEUE_FULL;
    if (w->ev_n < STORE_WRITER_EVENTS) {
        pending_event_t *e = &w->ev[w->ev_n++];
        e->at = store_now();
        e->t_s = t_s;
        snprintf(e->kind, sizeof e->kind, "%s", kind);
        snprintf(e->message, sizeof e->message, "%s", message ? message : "");
        atomic_store(&w->ev_waiting, w->ev_n);
        rc = STORE_OK;
    }
    pthread_mutex_unlock(&w->ev_lock);
    return rc;
}

void store_writer_progress(store_writer_t *w, double progress01)
{
    if (!(progress01 >= 0.0 && progress01 <= 1.0))
        return;
    uint64_t bits;
    memcpy(&bits, &progress01, sizeof bits);
    atomic_store_explicit(&w->progress_bits, bits, memory_order_relaxed);
}

int store_writer_status(store_writer_t *w, char *err, size_t errlen)
{
    int state = atomic_load_explicit(&w->state, memory_order_acquire);
    if (state != STORE_OK)
        store_fail(err, errlen, state, "%s", w->reason);
    return state;
}

uint64_t store_writer_committed(store_writer_t *w)
{
    return atomic_load_explicit(&w->committed, memory_order_acquire);
}

void store_writer_flush(store_writer_t *w)
{
    if (w)
        atomic_store(&w->flush, true);
}

int store_writer_finish(store_writer_t *w, store_writer_stats_t *stats, char *err,
                        size_t errlen)
{
    if (!w)
        return STORE_OK;
    atomic_store_explicit(&w->stop, true, memory_order_release);
    pthread_join(w->thread, NULL);
    checkpointer_stop(w);
    if (stats) {
        stats->pushed = w->pushed;
        stats->dropped = w->dropped;
        stats->committed = atomic_load(&w->committed);
        stats->batches = w->batches;
        stats->writer_cpu_s = w->cpu_s;
    }
    int rc = store_writer_status(w, err, errlen);
    /* No ballast is released here: the run's own goes for its end, under the write
     * lock (store_experiment_set_status), where no other run's rows can take it. */
    writer_free(w);
    return rc;
}
