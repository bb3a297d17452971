/* api_request.c — a POST /api/experiments body into an experiment_request_t.
 *
 * Strict on purpose: the body is one JSON object, no deeper than API_JSON_MAX_DEPTH,
 * no duplicate keys, only the known fields, each with its own type. Whatever the
 * scenario and runner know beyond types (scenario names, parameter keys, ranges) is
 * checked afterwards by experiment_validate, so the CLI and the API refuse alike. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

#include <jansson.h>

#include "api.h"
#include "decimal.h"

static int fail(char *err, size_t errlen, const char *msg, const char *field)
{
    snprintf(err, errlen, msg, field);
    return -1;
}

static int get_string(json_t *v, const char *field, char *dst, size_t cap, char *err,
                      size_t errlen)
{
    if (!json_is_string(v))
        return fail(err, errlen, "'%s' must be a string", field);
    const char *s = json_string_value(v);
    if (strlen(s) >= cap || strlen(s) != json_string_length(v))
        return fail(err, errlen, "'%s' is too long or holds a NUL", field);
    snprintf(dst, cap, "%s", s);
    return 0;
}

static int get_positive(json_t *v, const char *field, double max, double *dst, char *err,
                        size_t errlen)
{
    if (!json_is_number(v))
        return fail(err, errlen, "'%s' must be a number", field);
    double x = json_number_value(v);
    if (!isfinite(x) || x <= 0)
        return fail(err, errlen, "'%s' must be greater than 0", field);
    if (x > max) {
        snprintf(err, errlen, "'%s' must be at most %s, not %s", field,
                 decimal_shortest(max).s, decimal_shortest(x).s);
        return -1;
    }
    *dst = x;
    return 0;
}

static int get_params(json_t *v, experiment_request_t *req, char *err, size_t errlen)
{
    if (!json_is_object(v))
        return fail(err, errlen, "'%s' must be an object of numbers", "params");
    const char *key;
    json_t *val;
    json_object_foreach(v, key, val) {
        if (!json_is_number(val)) {
            snprintf(err, errlen, "parameter '%.64s' must be a number", key);
            return -1;
        }
        if (strlen(key) >= sizeof req->params[0].key) {
            snprintf(err, errlen, "parameter name '%.64s...' is too long", key);
            return -1;
        }
        double x = json_number_value(val);
        if (!isfinite(x)) {
            snprintf(err, errlen, "parameter '%s' must be finite", key);
            return -1;
        }
        /* Names are case-insensitive (as --set's): two spellings of one are a repeat,
         * refused as the command line refuses it, not one of them kept. */
        for (int i = 0; i < req->n_params; i++)
            if (strcasecmp(req->params[i].key, key) == 0) {
                snprintf(err, errlen, "parameter '%s' given twice ('%s', then '%s'): "
                         "give it once", req->params[i].key, req->params[i].key, key);
                return -1;
            }
        if (experiment_request_set(req, key, x, err, errlen))
            return -1;
    }
    return 0;
}

/* Over HTTP only the built-in airframes: a path would let any client make the server
 * read (and quote from) its files. The command line still takes paths. */
static int get_airframe(json_t *v, experiment_request_t *req, char *err, size_t errlen)
{
    if (get_string(v, "airframe", req->airframe, sizeof req->airframe, err, errlen) != 0)
        return -1;
    for (const char *const *n = airframe_builtin_names; *n; n++)
        if (!strcmp(*n, req->airframe))
            return 0;
    return fail(err, errlen, "unknown airframe '%.64s' (the API takes the built-in airframes: "
                             "see GET /api/airframes)", req->airframe);
}

static int get_field(const char *key, json_t *v, experiment_request_t *req, char *err,
                     size_t errlen)
{
    if (!strcmp(key, "scenario"))
        return get_string(v, key, req->scenario, sizeof req->scenario, err, errlen);
    if (!strcmp(key, "board"))
        return get_string(v, key, req->board, sizeof req->board, err, errlen);
    if (!strcmp(key, "airframe"))
        return get_airframe(v, req, err, errlen);
    if (!strcmp(key, "duration_s"))
        return get_positive(v, key, EXP_DURATION_MAX_S, &req->duration_s, err, errlen);
    if (!strcmp(key, "rate_hz"))
        return get_positive(v, key, EXP_RATE_MAX_HZ, &req->rate_hz, err, errlen);
    if (!strcmp(key, "params"))
        return get_params(v, req, err, errlen);
    if (!strcmp(key, "seed")) {
        if (!json_is_integer(v) || json_integer_value(v) < 0)
            return fail(err, errlen, "'%s' must be a whole number >= 0", key);
        req->seed = (uint64_t)json_integer_value(v);
        return 0;
    }
    if (!strcmp(key, "mode")) {
        const char *m = json_string_value(v);
        if (m && !strcmp(m, "lockstep"))
            req->mode = EXP_MODE_LOCKSTEP;
        else if (m && !strcmp(m, "realtime"))
            req->mode = EXP_MODE_REALTIME;
        else
            return fail(err, errlen, "'%s' must be \"lockstep\" or \"realtime\"", key);
        return 0;
    }
    if (!strcmp(key, "props_off") || !strcmp(key, "noise")) {
        if (!json_is_boolean(v))
            return fail(err, errlen, "'%s' must be true or false", key);
        if (!strcmp(key, "props_off"))
            req->props_off = json_is_true(v);
        else
            req->noise = json_is_true(v);
        return 0;
    }
    return fail(err, errlen, "unknown field '%.64s' (known: scenario, board, airframe, "
                             "duration_s, rate_hz, params, seed, mode, props_off, noise)",
                key);
}

int api_parse_request(const char *body, size_t len, experiment_request_t *req, char *err,
                      size_t errlen)
{
    experiment_request_init(req);
    if (!body || len == 0)
        return fail(err, errlen, "%s", "the body must be a JSON object");
    if (http_json_depth(body, len) > API_JSON_MAX_DEPTH) {
        snprintf(err, errlen, "the JSON is nested deeper than %d levels", API_JSON_MAX_DEPTH);
        return -1;
    }
    json_error_t jerr;
    json_t *root = json_loadb(body, len, JSON_REJECT_DUPLICATES, &jerr);
    if (!root) {
        snprintf(err, errlen, "malformed JSON at line %d, column %d: %s", jerr.line,
                 jerr.column, jerr.text);
        return -1;
    }
    int rc = 0;
    if (!json_is_object(root)) {
        rc = fail(err, errlen, "%s", "the body must be a JSON object");
    } else if (!json_object_get(root, "scenario")) {
        rc = fail(err, errlen, "%s", "'scenario' is missing");
    } else {
        const char *key;
        json_t *v;
        json_object_foreach(root, key, v) {
            if ((rc = get_field(key, v, req, err, errlen)))
                break;
        }
    }
    json_decref(root);
    return rc;
}
