/* api_backend.c — the API's seam onto the store, the experiment runner and the links.
 *
 * Holds the daemon's one store_t (shared by the HTTP threads and the runners: the
 * store serialises its calls, and sample cursors and writers have connections of
 * their own) and turns the catalogues (scenarios, airframes, serial ports) into JSON. */
#include "api_backend.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "airframe.h"
#include "link.h"

static store_t *g_store;

store_t *bk_store(void)
{
    return g_store;
}

int bk_open(const char *db_path, char *err, size_t errlen)
{
    return store_open(&g_store, db_path, err, errlen) < 0 ? -1 : 0;
}

void bk_close(void)
{
    store_close(g_store);
    g_store = NULL;
}

static json_t *num_or_null(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

static json_t *scenario_json(const scenario_t *sc)
{
    json_t *params = json_array();
    for (const scenario_param_t *p = sc->params; p && p->key; p++)
        json_array_append_new(
            params, json_pack("{s:s,s:o,s:s,s:s,s:o,s:o,s:b}", "key", p->key, "default",
                              num_or_null(p->default_value), "unit", p->unit ? p->unit : "",
                              "description", p->description ? p->description : "", "min",
                              num_or_null(p->min), "max", num_or_null(p->max), "integer",
                              p->integer));
    return json_pack("{s:s,s:s,s:s,s:b,s:f,s:o}", "name", sc->name, "description",
                     sc->description ? sc->description : "", "default_airframe",
                     sc->default_airframe ? sc->default_airframe : "", "closed_loop",
                     sc->closed_loop, "default_duration_s", sc->default_duration_s,
                     "params", params);
}

json_t *bk_scenarios(void)
{
    json_t *a = json_array();
    for (const scenario_t *const *sc = scenario_table; *sc; sc++)
        json_array_append_new(a, scenario_json(*sc));
    return a;
}

static json_t *airframe_summary(const char *name)
{
    airframe_t af;
    char err[256];
    if (airframe_load(name, &af, err, sizeof err))
        return json_pack("{s:s,s:s}", "name", name, "error", err);
    json_t *motors = json_array();
    for (int i = 0; i < AIRFRAME_MOTORS; i++)
        json_array_append_new(motors,
                              json_pack("{s:i,s:s,s:f,s:f,s:s}", "n", i + 1, "position",
                                        af.motor[i].position, "x_m", af.motor[i].x_m,
                                        "y_m", af.motor[i].y_m, "spin",
                                        af.motor[i].spin > 0 ? "ccw" : "cw"));
    return json_pack("{s:s,s:f,s:o,s:o,s:o}", "name", name, "mass_kg", af.mass_kg,
                     "esc_min_us", num_or_null(af.esc_min_us), "esc_max_us",
                     num_or_null(af.esc_max_us), "motors", motors);
}

json_t *bk_airframes(void)
{
    json_t *a = json_array();
    for (const char *const *n = airframe_builtin_names; *n; n++)
        json_array_append_new(a, airframe_summary(*n));
    return a;
}

json_t *bk_serial_ports(void)
{
    link_port_info_t ports[16];
    link_error_t lerr;
    json_t *a = json_array();
    int n = link_list_ports(ports, 16, &lerr);
    for (int i = 0; i < n && i < 16; i++) {
        char spec[300];
        snprintf(spec, sizeof spec, "serial:%.255s", ports[i].name);
        json_array_append_new(a, json_pack("{s:s,s:s,s:s}", "spec", spec, "path",
                                           ports[i].name, "description",
                                           ports[i].description));
    }
    return a;
}

int bk_validate(experiment_request_t *req, char *err, size_t errlen)
{
    return experiment_validate(req, err, errlen);
}

int bk_create(const experiment_request_t *req, int64_t *id, char *err, size_t errlen)
{
    json_t *params = json_object();
    for (int i = 0; i < req->n_params; i++)
        json_object_set_new(params, req->params[i].key, json_real(req->params[i].value));
    store_experiment_spec_t spec = {
        .scenario = req->scenario,
        .airframe = req->airframe,
        .board = req->board,
        .mode = req->mode == EXP_MODE_REALTIME ? "realtime" : "lockstep",
        .rate_hz = req->rate_hz,
        .duration_s = req->duration_s,
        .seed = req->seed,
        .props_off = req->props_off,
        .params = params,
    };
    /* A run writing rows as fast as it can may hold SQLite's write lock past the
     * busy timeout; a start request is worth a second and third try. */
    int rc = STORE_ERR;
    for (int attempt = 0; attempt < 3 && rc < 0; attempt++) {
        rc = store_experiment_create(g_store, &spec, id, err, errlen);
        if (rc < 0 && !strstr(err, "locked") && !strstr(err, "busy"))
            break;
    }
    json_decref(params);
    return rc < 0 ? -1 : 0;
}

int bk_execute(int64_t id, const experiment_request_t *req, const experiment_hooks_t *hooks,
               char *err, size_t errlen)
{
    experiment_sinks_t sinks = {.store = g_store, .id = id, .hooks = *hooks};
    experiment_result_t result;
    memset(&result, 0, sizeof result);
    int rc = experiment_execute(req, &sinks, &result);
    snprintf(err, errlen, "%s", result.reason);
    return rc;
}

int bk_finish_unstarted(int64_t id, const char *status, const char *reason)
{
    store_status_t st;
    if (store_status_parse(status, &st) < 0)
        return -1;
    char err[256];
    int rc = STORE_ERR;
    for (int attempt = 0; attempt < 3 && rc < 0; attempt++) /* see bk_create */
        rc = store_experiment_set_status(g_store, id, st, reason, err, sizeof err);
    if (rc < 0)
        fprintf(stderr, "hilbench serve: cannot mark run %lld %s: %s\n", (long long)id,
                status, err);
    return rc < 0 ? -1 : 0;
}

static int map_rc(int rc)
{
    return rc == STORE_NOT_FOUND ? 1 : rc == STORE_BAD_INPUT ? 2 : rc < 0 ? -1 : 0;
}

int bk_get(int64_t id, json_t **out, char *err, size_t errlen)
{
    return map_rc(store_experiment_get(g_store, id, out, err, errlen));
}

int bk_events(int64_t id, json_t **out, char *err, size_t errlen)
{
    return map_rc(store_experiment_events(g_store, id, out, err, errlen));
}

int bk_list(const store_list_query_t *q, json_t **out, char *err, size_t errlen)
{
    json_t *items = NULL;
    int64_t total = 0;
    int rc = store_experiment_list(g_store, q, &items, &total, err, errlen);
    if (rc < 0)
        return map_rc(rc);
    *out = json_pack("{s:o,s:I,s:I,s:I}", "experiments", items, "total", (json_int_t)total,
                     "limit", (json_int_t)q->limit, "offset", (json_int_t)q->offset);
    return 0;
}

int bk_delete(int64_t id, char *err, size_t errlen)
{
    int rc = store_experiment_delete(g_store, id, err, errlen);
    return rc == STORE_BUSY ? 3 : map_rc(rc);
}

int bk_samples(int64_t id, const char *fields, int64_t max_points, json_t **out,
               char *err, size_t errlen)
{
    return map_rc(store_samples_columns(g_store, id, fields, max_points, out, err, errlen));
}
