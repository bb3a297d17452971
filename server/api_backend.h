/* api_backend.h — what the HTTP API needs from the store and the experiment runner.
 *
 * A thin seam: the API and the run queues call these, and api_backend.c maps them
 * onto store.h, experiment.h and link.h. Keeping it narrow means the HTTP side sees
 * JSON in and out and one request type, and the store's and runner's details stay in
 * one file. Every function returns 0, or -1 with a one-line reason in err; a
 * "not found" is reported as 1 where it is an answer rather than a failure. */
#ifndef HILBENCH_API_BACKEND_H
#define HILBENCH_API_BACKEND_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

#include "experiment.h"
#include "store.h"

int bk_open(const char *db_path, char *err, size_t errlen); /* marks interrupted runs */
void bk_close(void);

/* Catalogues, as JSON arrays (caller owns the reference). */
json_t *bk_scenarios(void);
json_t *bk_airframes(void);
json_t *bk_serial_ports(void); /* [{"spec","path","description"}] */

/* Validate (fills defaults), then create the experiment row with status `queued`. */
int bk_validate(experiment_request_t *req, char *err, size_t errlen);
/* 0, -1 with err, 2 when the disk is full (err: "disk full: no room for a new run"),
 * 3 when the store is read-only (err names why). */
int bk_create(const experiment_request_t *req, int64_t *id, char *err, size_t errlen);

/* Run a created experiment to its end on the calling thread; status gets how the
 * runner saw it end ("done", "aborted", "failed"), whether or not the store took it. */
int bk_execute(int64_t id, const experiment_request_t *req, const experiment_hooks_t *hooks,
               char *status, size_t statuslen, char *err, size_t errlen);

/* Store a run's end (a run that never started, cancelled, left queued at shutdown, or
 * one whose runner could not store its own end). An end the store refuses (a full
 * disk) is kept in memory as a pending end: bk_get and bk_list show it instead of the
 * stored queued/running, with "(not stored yet: why)" after its reason, and it is
 * written again by bk_retry_pending (on later reads and writes, and at bk_close). A
 * restart marks such a row interrupted anyway (its owner is gone). */
int bk_finish_unstarted(int64_t id, const char *status, const char *reason);

/* The server is shutting down: from now on each end is written once, and once one
 * write has found another connection holding the store's write lock (after the
 * store's busy wait) no other is tried; they stay pending, are named on stderr by
 * bk_close, and the next open marks them interrupted. So a shutdown waits for a
 * held lock once, not once per queued run. */
void bk_shutdown_begin(void);

/* Write the pending ends again (at most once a second unless force). */
void bk_retry_pending(bool force);

/* The pending end of id, as shown (reason with its "not stored yet"); false if none. */
bool bk_pending_end(int64_t id, char *status, size_t statuslen, char *reason,
                    size_t reasonlen);

/* The experiment object (same as `hilbench show ID --json`); 1 = no such id. */
int bk_get(int64_t id, json_t **out, char *err, size_t errlen);

/* The run's events so far, [{"at","t_s","kind","message"}] in order. */
int bk_events(int64_t id, json_t **out, char *err, size_t errlen);

/* The list, {"experiments":[...],"total":N,"limit":L,"offset":O}. */
int bk_list(const store_list_query_t *q, json_t **out, char *err, size_t errlen);

/* 1 = no such id, 3 = queued or running (the store refuses those too), 4 = disk
 * full (a pending end that still cannot be stored first, or the delete itself). */
int bk_delete(int64_t id, char *err, size_t errlen);
/* Runs of other processes whose process died are marked interrupted now, not at most
 * once a second as a GET does (a stop or DELETE about to name "another process"). */
void bk_mark_dead_now(void);

/* Columnar samples (store_samples_columns): fields comma-separated, NULL = all,
 * max_points 0 = every row. 1 = no such id, 2 = bad field or max_points. */
int bk_samples(int64_t id, const char *fields, int64_t max_points, json_t **out,
               char *err, size_t errlen);

/* The shared store, for the streamed exports. */
store_t *bk_store(void);

#endif
