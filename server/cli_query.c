/* cli_query.c — the commands that read: list, show, export (from the store), and
 * scenarios, airframe show (from the built-in tables). Output goes to stdout, errors
 * to stderr as one line. */
#include "cli.h"
#include "json_text.h"

#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include "airframe.h"
#include "experiment.h"
#include "store.h"
#include "utf8.h"

/* --json output: the answer the API gives, reals in the same shortest spelling. */
static void print_json(const json_t *j)
{
    char *text = json_text_dumps(j, JSON_INDENT(2));
    if (text) {
        fputs(text, stdout);
        free(text);
    }
    fputc('\n', stdout);
}

/* Opens the store named by --db without creating it: a query on a path with no store
 * is bad input (one line, exit 2), never an empty answer from a store made for it. */
static int open_store(const char *path, store_t **out)
{
    char err[256];
    *out = NULL;
    int st = store_open_flags(out, path, STORE_OPEN_NOCREATE, err, sizeof err);
    if (st == STORE_NOT_FOUND && strstr(err, "holds no hilbench store"))
        return cli_bad("%s", err); /* an SQLite file, but not ours: say so */
    if (st == STORE_NOT_FOUND)
        return cli_bad("no database at %s (sim, run and serve create one; see --db)", path);
    if (st < 0)
        return cli_store_fail(st, err);
    if (store_open_warning(*out))
        fprintf(stderr, "hilbench: warning: %s\n", store_open_warning(*out));
    return CLI_OK;
}

static bool parse_id(const char *text, int64_t *id)
{
    uint64_t v;
    if (!cli_parse_u64(text, &v) || v == 0 || v > INT64_MAX)
        return false;
    *id = (int64_t)v;
    return true;
}

static const char *str_or(const json_t *obj, const char *key, const char *dflt)
{
    const char *s = json_string_value(json_object_get(obj, key));
    return s ? s : dflt;
}

/* text fitted to a column of width characters: as it is when it fits, else cut with
 * a '~' at the end. With basename, a path is shown by its last component (an
 * airframe given as a file). */
static const char *fit(const char *text, int width, bool basename, char *buf, size_t len)
{
    if (basename && strrchr(text, '/') && strrchr(text, '/')[1])
        text = strrchr(text, '/') + 1;
    if ((int)strlen(text) <= width)
        return text;
    snprintf(buf, len, "%.*s~", width - 1, text);
    return buf;
}

/* The key a list is sorted by when the table has no column for it (a metric, named
 * without "metrics.", or a run field such as seed), else NULL. */
static const char *list_sort_key(const store_list_query_t *q)
{
    static const char *const shown[] = {"id", "scenario", "airframe", "board", "status",
                                        "created_at", "rms_error", NULL};
    const char *name = strncmp(q->sort, "metrics.", 8) == 0 ? q->sort + 8 : q->sort;
    if (!name[0])
        return NULL;
    for (int i = 0; shown[i]; i++)
        if (strcmp(shown[i], name) == 0)
            return NULL;
    return name;
}

/* The sort key's value in one run: a run field (seed, rate_hz, ...) at the top level,
 * a metric under "metrics". */
static const json_t *sort_value(const json_t *e, const char *key)
{
    const json_t *v = json_object_get(e, key);
    return v && strcmp(key, "metrics") != 0 ? v : json_object_get(json_object_get(e, "metrics"), key);
}

/* The sort key's column: as wide as its name, at least 10. */
static size_t sort_column_width(const char *metric)
{
    size_t n = strlen(metric);
    return n < 10 ? 10 : n;
}

/* A value for the table: a whole number whole (a seed, a count: one to 4 digits could
 * not be given back to --seed), another to 4 significant digits, "-" where the run has
 * none. */
static void value_text(const json_t *v, char *buf, size_t len)
{
    if (json_is_integer(v))
        snprintf(buf, len, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    else if (json_is_number(v))
        snprintf(buf, len, "%.4g", json_number_value(v));
    else if (json_is_boolean(v))
        snprintf(buf, len, "%s", json_is_true(v) ? "true" : "false");
    else if (json_is_string(v))
        snprintf(buf, len, "%s", json_string_value(v));
    else
        snprintf(buf, len, "-");
}

/* One run's line; sort_key (or NULL: list_sort_key) is what the list is sorted by,
 * shown in a column of its own after RMS_ERROR. */
static void print_list_row(const json_t *e, const char *sort_metric)
{
    char scenario[16], airframe[16], board[32], rms_text[32], sort_text[48] = "";
    value_text(json_object_get(json_object_get(e, "metrics"), "rms_error"), rms_text,
               sizeof rms_text);
    if (sort_metric)
        value_text(sort_value(e, sort_metric), sort_text, sizeof sort_text);
    printf("%-6" JSON_INTEGER_FORMAT " %-12s %-8s %-22s %-11s %-24s %8" JSON_INTEGER_FORMAT
           " %10s%s%*s\n",
           json_integer_value(json_object_get(e, "id")),
           fit(str_or(e, "scenario", "?"), 12, false, scenario, sizeof scenario),
           fit(str_or(e, "airframe", "?"), 8, true, airframe, sizeof airframe),
           fit(str_or(e, "board", "?"), 22, false, board, sizeof board), str_or(e, "status", "?"),
           str_or(e, "created_at", "-"), json_integer_value(json_object_get(e, "samples")),
           rms_text, sort_metric ? " " : "",
           sort_metric ? (int)sort_column_width(sort_metric) : 0, sort_text);
}

/* A filter key given twice, as --KEY V or --filter KEY=V, is refused: both would be
 * one setting, the last silently winning. */
static int filter_once(cli_seen_t *seen, const char *key, const char *value)
{
    char name[96];
    snprintf(name, sizeof name, "the %.80s filter", key);
    return cli_once(seen, name, value);
}

static int list_filters(int argc, char **argv, store_list_query_t *q, const char **db,
                        bool *as_json)
{
    static const char *const keys[] = {"scenario", "status", "board", "since", "until",
                                       "sort", "order", "limit", "offset", NULL};
    cli_seen_t seen = {0}; /* "--db" and each filter key (--scenario X is scenario=X) */
    for (int i = 1; i < argc; i++) {
        const char *v;
        int m;
        if (cli_is_help(argv[i])) return cli_help("list");
        if (strcmp(argv[i], "--json") == 0) {
            if (cli_once(&seen, "--json", "") != CLI_OK) return CLI_BAD_INPUT;
            *as_json = true;
            continue;
        }
        if ((m = cli_opt_value(argc, argv, &i, "--db", db)) != 0) {
            if (m < 0 || cli_once(&seen, "--db", *db) != CLI_OK) return CLI_BAD_INPUT;
            continue;
        }
        if ((m = cli_opt_value(argc, argv, &i, "--filter", &v)) != 0) {
            if (m < 0) return CLI_BAD_INPUT;
            const char *eq = strchr(v, '=');
            char key[80], err[256];
            if (!eq || eq == v || (size_t)(eq - v) >= sizeof key)
                return cli_bad("--filter needs KEY=VALUE (e.g. max_overshoot_pct=10), got '%s'", v);
            memcpy(key, v, (size_t)(eq - v));
            key[eq - v] = '\0';
            if (filter_once(&seen, key, eq + 1) != CLI_OK)
                return CLI_BAD_INPUT;
            if (store_list_query_set(q, key, eq + 1, err, sizeof err) < 0)
                return cli_bad("%s", err);
            continue;
        }
        bool matched = false;
        for (int k = 0; keys[k] && !matched; k++) {
            char flag[32];
            snprintf(flag, sizeof flag, "--%s", keys[k]);
            if ((m = cli_opt_value(argc, argv, &i, flag, &v)) < 0) return CLI_BAD_INPUT;
            if (m > 0) {
                char err[256];
                if (filter_once(&seen, keys[k], v) != CLI_OK)
                    return CLI_BAD_INPUT;
                if (store_list_query_set(q, keys[k], v, err, sizeof err) < 0)
                    return cli_bad("%s", err);
                matched = true;
            }
        }
        if (!matched)
            return cli_bad("unknown option '%s' for list (see hilbench --help)", argv[i]);
    }
    return CLI_OK;
}

int cli_list(int argc, char **argv)
{
    store_list_query_t q;
    store_list_query_init(&q);
    const char *db = STORE_DEFAULT_DB;
    bool as_json = false;
    int rc = list_filters(argc, argv, &q, &db, &as_json);
    if (rc != CLI_OK)
        return rc;
    store_t *st;
    if ((rc = open_store(db, &st)) != CLI_OK)
        return rc;
    json_t *items = NULL;
    int64_t total = 0;
    char err[256];
    if (store_experiment_list(st, &q, &items, &total, err, sizeof err) < 0) {
        store_close(st);
        return cli_bad("%s", err);
    }
    if (as_json) {
        /* The shape of GET /api/experiments. */
        json_t *out = json_pack("{s:O, s:I, s:I, s:I}", "experiments", items, "total",
                                (json_int_t)total, "limit", (json_int_t)q.limit, "offset",
                                (json_int_t)q.offset);
        print_json(out);
        json_decref(out);
    } else {
        const char *sort_metric = list_sort_key(&q);
        char heading[80] = "";
        if (sort_metric) {
            size_t n = 0;
            for (const char *c = sort_metric; *c && n + 1 < sizeof heading; c++)
                heading[n++] = (char)toupper((unsigned char)*c);
            heading[n] = '\0';
        }
        printf("%-6s %-12s %-8s %-22s %-11s %-24s %8s %10s%s%*s\n", "ID", "SCENARIO",
               "AIRFRAME", "BOARD", "STATUS", "CREATED", "SAMPLES", "RMS_ERROR",
               sort_metric ? " " : "", sort_metric ? (int)sort_column_width(sort_metric) : 0,
               heading);
        size_t i;
        json_t *e;
        json_array_foreach(items, i, e) print_list_row(e, sort_metric);
    }
    /* an empty answer to a scenario this build does not know: likely a misspelling
     * (step_roll for step-roll); a note, not an error, as older runs may have one */
    if (total == 0 && q.scenario[0] && !scenario_find(q.scenario))
        fprintf(stderr, "hilbench: note: no scenario is named '%s' (hilbench scenarios "
                        "lists them)\n", q.scenario);
    json_decref(items);
    store_close(st);
    return CLI_OK;
}

/* Parses "ID [--db FILE] [flag...]" where the extra flags are handled by `extra`. */
typedef int (*extra_opt_fn)(int argc, char **argv, int *i, void *ctx);

static int id_and_db(int argc, char **argv, const char *cmd, int64_t *id, const char **db,
                     extra_opt_fn extra, void *ctx)
{
    bool have_id = false;
    cli_seen_t seen = {0};
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i]))
            return cli_help(cmd);
        int m = cli_opt_value(argc, argv, &i, "--db", db);
        if (m < 0) return CLI_BAD_INPUT;
        if (m > 0) {
            if (cli_once(&seen, "--db", *db) != CLI_OK) return CLI_BAD_INPUT;
            continue;
        }
        if (argv[i][0] == '-') {
            m = extra ? extra(argc, argv, &i, ctx) : 0;
            if (m < 0) return CLI_BAD_INPUT;
            if (m == 0)
                return cli_bad("unknown option '%s' for %s (see hilbench --help)", argv[i], cmd);
            continue;
        }
        if (have_id)
            return cli_bad("%s takes one experiment id, got '%s' too", cmd, argv[i]);
        if (!parse_id(argv[i], id))
            return cli_bad("bad experiment id '%s' (a positive whole number)", argv[i]);
        have_id = true;
    }
    if (!have_id)
        return cli_bad("%s needs an experiment id (see hilbench list)", cmd);
    return CLI_OK;
}

static int json_flag(int argc, char **argv, int *i, void *ctx)
{
    (void)argc;
    if (strcmp(argv[*i], "--json") != 0)
        return 0;
    if (*(bool *)ctx) {
        cli_bad("--json given twice: give it once");
        return -1;
    }
    *(bool *)ctx = true;
    return 1;
}

static void print_object_lines(const char *title, const json_t *obj)
{
    const char *key;
    json_t *v;
    if (!json_is_object(obj) || json_object_size(obj) == 0)
        return;
    printf("%s:\n", title);
    json_object_foreach((json_t *)obj, key, v) {
        char *text = json_dumps(v, JSON_COMPACT | JSON_ENCODE_ANY | JSON_REAL_PRECISION(10));
        printf("  %-22s %s\n", key, text ? text : "?");
        free(text);
    }
}

/* One line per event: when, the run time if it has one, what kind, what happened. */
static void print_events(const json_t *events)
{
    if (!json_is_array(events) || json_array_size(events) == 0)
        return;
    printf("events:\n");
    size_t i;
    json_t *ev;
    json_array_foreach(events, i, ev) {
        const json_t *t = json_object_get(ev, "t_s");
        char t_text[32] = "";
        if (json_is_number(t))
            snprintf(t_text, sizeof t_text, "t=%.3f s", json_number_value(t));
        /* a board's message (or a store another program wrote) may hold control
         * characters: shown as \xNN, never sent to the terminal raw */
        char *at = utf8_clean_controls_dup(str_or(ev, "at", "?"));
        char *kind = utf8_clean_controls_dup(str_or(ev, "kind", "?"));
        char *message = utf8_clean_controls_dup(str_or(ev, "message", ""));
        printf("  %s %-10s %-8s %s\n", at ? at : "?", t_text, kind ? kind : "?",
               message ? message : "?");
        free(at);
        free(kind);
        free(message);
    }
}

/* The airframe as the run was given it (a built-in's name, or the file's path), with
 * the name inside the file when that differs: an edited copy of x525 says "x525". */
static json_t *airframe_as_stored(const char *given, const char *name)
{
    if (!given || strcmp(given, name) == 0)
        return json_string(name);
    char text[600];
    snprintf(text, sizeof text, "%s (its name: %s)", given, name);
    return json_string(text);
}

static void print_experiment(const json_t *e)
{
    static const char *const fields[] = {"id", "scenario", "airframe", "board", "mode",
                                         "props_off", "rate_hz", "duration_s", "seed", "status",
                                         "reason", "progress", "samples", "created_at",
                                         "started_at", "finished_at", NULL};
    for (int i = 0; fields[i]; i++) {
        json_t *v = json_object_get(e, fields[i]);
        if (!v || json_is_null(v))
            continue;
        char *text = json_is_string(v) ? utf8_clean_controls_dup(json_string_value(v))
                                       : json_dumps(v, JSON_ENCODE_ANY | JSON_REAL_PRECISION(10));
        printf("%-12s %s\n", fields[i], text ? text : "?");
        free(text);
    }
    print_object_lines("params", json_object_get(e, "params"));
    print_object_lines("metrics", json_object_get(e, "metrics"));
    const json_t *prov = json_object_get(e, "provenance");
    json_t *brief = json_deep_copy(prov);
    if (json_is_object(brief)) {
        json_object_del(brief, "airframe"); /* long: see show --json */
        json_object_del(brief, "gains");
        json_t *af = json_object_get(prov, "airframe");
        if (json_is_object(af) && json_is_string(json_object_get(af, "name")))
            json_object_set_new(brief, "airframe",
                                airframe_as_stored(json_string_value(json_object_get(e, "airframe")),
                                                   json_string_value(json_object_get(af, "name"))));
    }
    print_object_lines("provenance", brief);
    json_decref(brief);
    print_object_lines("gains", json_object_get(prov, "gains"));
    print_events(json_object_get(e, "events"));
}

int cli_show(int argc, char **argv)
{
    int64_t id = 0;
    const char *db = STORE_DEFAULT_DB;
    bool as_json = false;
    int rc = id_and_db(argc, argv, "show", &id, &db, json_flag, &as_json);
    if (rc != CLI_OK)
        return rc;
    store_t *st;
    if ((rc = open_store(db, &st)) != CLI_OK)
        return rc;
    json_t *e = NULL;
    char err[256];
    int got = store_experiment_get(st, id, &e, err, sizeof err);
    store_close(st);
    if (got == STORE_NOT_FOUND)
        return cli_bad("no experiment %" PRId64 " in %s", id, db);
    if (got < 0)
        return cli_bad("%s", err);
    if (as_json) {
        print_json(e);
    } else {
        print_experiment(e);
    }
    json_decref(e);
    return CLI_OK;
}

typedef struct export_format {
    const char *format;
    bool given;
} export_format_t;

static int format_flag(int argc, char **argv, int *i, void *ctx)
{
    const char *v;
    int m = cli_opt_value(argc, argv, i, "--format", &v);
    if (m <= 0)
        return m;
    if (strcmp(v, "csv") != 0 && strcmp(v, "json") != 0) {
        cli_bad("unknown export format '%s' (csv or json)", v);
        return -1;
    }
    export_format_t *f = ctx;
    if (f->given) {
        cli_bad("--format given twice ('%s', then '%s'): give it once", f->format, v);
        return -1;
    }
    f->format = v;
    f->given = true;
    return 1;
}

int cli_export(int argc, char **argv)
{
    int64_t id = 0;
    const char *db = STORE_DEFAULT_DB;
    export_format_t fmt = {.format = "csv"};
    int rc = id_and_db(argc, argv, "export", &id, &db, format_flag, &fmt);
    const char *format = fmt.format;
    if (rc != CLI_OK)
        return rc;
    store_t *st;
    if ((rc = open_store(db, &st)) != CLI_OK)
        return rc;
    char err[256];
    json_t *e = NULL;
    int got = store_experiment_get(st, id, &e, err, sizeof err);
    json_decref(e);
    if (got >= 0)
        got = strcmp(format, "csv") == 0
                  ? store_samples_write_csv(st, id, stdout, err, sizeof err)
                  : store_samples_write_json(st, id, stdout, err, sizeof err);
    store_close(st);
    if (got == STORE_NOT_FOUND)
        return cli_bad("no experiment %" PRId64 " in %s", id, db);
    if (got < 0) {
        fprintf(stderr, "hilbench: export %" PRId64 ": %s\n", id, err);
        return CLI_FAILED;
    }
    if (fflush(stdout) == EOF) {
        fprintf(stderr, "hilbench: export %" PRId64 ": cannot write the output\n", id);
        return CLI_FAILED;
    }
    return CLI_OK;
}

static void print_scenario(const scenario_t *sc)
{
    printf("%s\n  %s\n  airframe %s, %s, default duration %g s\n", sc->name, sc->description,
           sc->default_airframe, sc->closed_loop ? "closed loop" : "open loop",
           sc->default_duration_s);
    for (int i = 0; sc->params[i].key; i++) {
        const scenario_param_t *p = &sc->params[i];
        char dflt[48];
        snprintf(dflt, sizeof dflt, "%g%s%s", p->default_value, p->unit[0] ? " " : "", p->unit);
        printf("    %-12s %-10s %s (%g..%g%s)\n", p->key, dflt, p->description, p->min, p->max,
               p->integer ? ", whole" : "");
    }
    if (sc->closed_loop)
        printf("    (and any flight gain, e.g. --set ATC_RAT_RLL_P=0.03; a run's gains: show ID)\n");
}

int cli_scenarios(int argc, char **argv)
{
    bool as_json = false;
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i]))
            return cli_help("scenarios");
        if (strcmp(argv[i], "--json") == 0 && as_json)
            return cli_bad("--json given twice: give it once");
        else if (strcmp(argv[i], "--json") == 0)
            as_json = true;
        else
            return cli_bad("unknown option '%s' for scenarios (see hilbench --help)", argv[i]);
    }
    if (as_json) {
        json_t *arr = json_array();
        for (int i = 0; scenario_table[i]; i++)
            json_array_append_new(arr, scenario_to_json(scenario_table[i]));
        json_dumpf(arr, stdout, JSON_INDENT(2));
        fputc('\n', stdout);
        json_decref(arr);
        return CLI_OK;
    }
    for (int i = 0; scenario_table[i]; i++) {
        if (i) putchar('\n');
        print_scenario(scenario_table[i]);
    }
    return CLI_OK;
}

/* The built-in airframes, one a line: name, mass, description. */
static int list_airframes(void)
{
    for (const char *const *n = airframe_builtin_names; *n; n++) {
        airframe_t af;
        char err[256];
        if (airframe_load(*n, &af, err, sizeof err) != 0)
            return cli_bad("%s", err);
        printf("%-8s %5.3g kg  %s\n", af.name, af.mass_kg, af.description);
    }
    return CLI_OK;
}

int cli_airframe(int argc, char **argv)
{
    for (int i = 1; i < argc && i < 3; i++)
        if (cli_is_help(argv[i]))
            return cli_help("airframe");
    if (argc >= 2 && strcmp(argv[1], "list") == 0) {
        if (argc != 2)
            return cli_bad("airframe list takes no argument ('%s')", argv[2]);
        return list_airframes();
    }
    if (argc < 2 || strcmp(argv[1], "show") != 0)
        return cli_bad("usage: hilbench airframe list | airframe show NAME|FILE");
    if (argc != 3)
        return cli_bad("airframe show takes one airframe name or file (built in: "
                       "hilbench airframe list)");
    airframe_t af;
    char err[256];
    if (airframe_load(argv[2], &af, err, sizeof err) != 0)
        return cli_bad("%s", err);
    char *text = airframe_to_json(&af);
    if (!text)
        return cli_bad("out of memory");
    puts(text);
    free(text);
    return CLI_OK;
}
