/* api.h — the JSON API under /api/: routing and handlers.
 *
 * api.c routes and answers the catalogue and experiment endpoints, api_request.c turns
 * a POST body into a validated experiment request, api_live.c streams a run as
 * server-sent events, api_export.c streams CSV/JSON downloads. The list of endpoints
 * is in DESIGN.md ("Interfaces") and README. */
#ifndef HILBENCH_API_H
#define HILBENCH_API_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "experiment.h"
#include "http.h"

#define API_MAX_BOARDS 8
#define API_JSON_MAX_DEPTH 8
/* GET .../samples builds its answer in memory: max_points at most this (0, every row,
 * only for runs of at most this many rows), and at most API_SAMPLES_MAX_VALUES values
 * (points x fields, t_s included) in one answer. Whole runs stream from samples.csv
 * and export.json. Answers up to API_SAMPLES_CACHE_MAX_BYTES are kept for reuse. */
#define API_SAMPLES_MAX_POINTS 100000
#define API_SAMPLES_MAX_VALUES 2000000
#define API_SAMPLES_CACHE_MAX_BYTES (4 * 1024 * 1024)
/* Downloads (samples.csv, export.json) being written at once; more get 503. */
#define API_EXPORTS_MAX 4

typedef struct api_config {
    const char *boards[API_MAX_BOARDS]; /* configured besides `none` (e.g. "virtual") */
    int n_boards;
} api_config_t;

int api_init(const api_config_t *cfg);
/* End every live stream (before the HTTP daemon stops). */
void api_shutdown(void);
enum MHD_Result api_handle(const http_req_t *req);

/* api_request.c: parse a POST /api/experiments body; returns 0 or -1 with err. */
int api_parse_request(const char *body, size_t len, experiment_request_t *req, char *err,
                      size_t errlen);

/* api_live.c */
int api_live_start(void);
void api_live_stop(void);
enum MHD_Result api_live_serve(const http_req_t *req, int64_t id);

/* api_export.c: "csv" or "json" download of a whole run. */
enum MHD_Result api_export_serve(const http_req_t *req, int64_t id, const char *format);
/* Cut every download short so that no connection stays parked (at shutdown). */
void api_export_stop(void);

/* The stored experiment id into *j (the caller frees it): true; or false with the
 * 404 (no such experiment) or 500 answer already sent, its result in *ret. */
bool api_fetch_experiment(const http_req_t *req, int64_t id, json_t **j, enum MHD_Result *ret);

/* api_gains.c: the flight gains [{key, default, min, max, unit, description, group}]
 * (caller owns the reference). */
json_t *api_gains_json(void);

/* Is board a spec this bench may run on (none, configured, a serial port found)? */
bool api_board_allowed(const char *board, bool *is_serial);

#endif
