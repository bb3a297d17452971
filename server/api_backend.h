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
int bk_create(const experiment_request_t *req, int64_t *id, char *err, size_t errlen);

/* Run a created experiment to its end on the calling thread. */
int bk_execute(int64_t id, const experiment_request_t *req, const experiment_hooks_t *hooks,
               char *err, size_t errlen);

/* Mark a run that never started (cancelled, or left queued at shutdown). */
int bk_finish_unstarted(int64_t id, const char *status, const char *reason);

/* The experiment object (same as `hilbench show ID --json`); 1 = no such id. */
int bk_get(int64_t id, json_t **out, char *err, size_t errlen);

/* The run's events so far, [{"at","t_s","kind","message"}] in order. */
int bk_events(int64_t id, json_t **out, char *err, size_t errlen);

/* The list, {"experiments":[...],"total":N,"limit":L,"offset":O}. */
int bk_list(const store_list_query_t *q, json_t **out, char *err, size_t errlen);

/* 1 = no such id, 3 = queued or running (the store refuses those too). */
int bk_delete(int64_t id, char *err, size_t errlen);

/* Columnar samples (store_samples_columns): fields comma-separated, NULL = all,
 * max_points 0 = every row. 1 = no such id, 2 = bad field or max_points. */
int bk_samples(int64_t id, const char *fields, int64_t max_points, json_t **out,
               char *err, size_t errlen);

/* The shared store, for the streamed exports. */
store_t *bk_store(void);

#endif
