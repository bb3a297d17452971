/* store_list.c — listing experiments with filters, metric thresholds, sort and paging.
 *
 * The query text is assembled from fixed fragments only: values are always bound
 * parameters, a sort column comes from a whitelist, and a metric name (one of those
 * runs store, metric_names below) reaches SQL only as the bound json_extract path. So
 * nothing a user types becomes SQL, and a misspelt metric is an error rather than a
 * filter that silently matches nothing. Numbers are plain decimal (decimal.h). The
 * total ignores limit and offset, for paging. */
#include "store_internal.h"

#include "decimal.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define LIST_DEFAULT_LIMIT 50
#define LIST_MAX_LIMIT 1000
#define LIST_MAX_STATUSES 8 /* distinct statuses in a status filter (there are six) */

static const char *const sort_columns[] = {
    "id", "scenario", "airframe", "board", "mode", "status", "rate_hz", "duration_s",
    "seed", "progress", "created_at", "started_at", "finished_at", NULL,
};

/* Every metric a run stores: DESIGN.md's list, then what the HIL runner adds (its
 * link counters, server/hil*.c) and run.c's rows_dropped. A metric added there must
 * be added here to be filtered or sorted on. */
static const char *const metric_names[] = {
    "rise_time_s", "overshoot_pct", "settling_time_s", "steady_state_error", "rms_error",
    "step_error", "link_rate_hz", "frames_sent", "frames_received", "frames_lost", "crc_errors",
    "held_steps", "latency_p50_ms", "latency_p99_ms", "jitter_p99_us", "deadline_misses",
    "wall_s",
    "latency_max_ms", "jitter_p50_us", "jitter_max_us", "answers_duplicate",
    "answers_unmatched", "sensor_retries", "bad_frames", "board_seq_lost", "board_rx_overruns",
    "link_bytes_in", "link_bytes_out", "link_bytes_corrupted", "link_corrupt_rate",
    "live_rows_dropped", "sched_fifo", "mlockall", "rows_dropped", "rows_lost",
    "frames_skipped", "link_capacity_hz", "link_measured_Bps", NULL,
};

void store_list_query_init(store_list_query_t *q)
{
    memset(q, 0, sizeof *q);
    q->since = q->until = NAN;
    snprintf(q->sort, sizeof q->sort, "id");
    q->descending = true;
    q->limit = LIST_DEFAULT_LIMIT;
}

static bool is_metric_name(const char *s)
{
    for (int i = 0; metric_names[i]; i++)
        if (strcmp(metric_names[i], s) == 0)
            return true;
    return false;
}

static int unknown_metric(const char *name, char *err, size_t errlen)
{
    return store_fail(err, errlen, STORE_BAD_INPUT,
                      "unknown metric '%.64s' (rise_time_s, overshoot_pct, settling_time_s, "
                      "steady_state_error, rms_error, wall_s, link_rate_hz, frames_lost, "
                      "latency_p99_ms, ...)", name);
}

static bool is_sort_column(const char *s)
{
    for (int i = 0; sort_columns[i]; i++)
        if (strcmp(sort_columns[i], s) == 0)
            return true;
    return false;
}

static int parse_number(const char *text, double *out)
{
    return decimal_parse(text, out) == DECIMAL_OK ? STORE_OK : STORE_BAD_INPUT;
}

/* Reads exactly n digits at *p into *out and advances *p. */
static bool take_digits(const char **p, int n, int *out)
{
    int v = 0;
    for (int i = 0; i < n; i++) {
        if ((*p)[i] < '0' || (*p)[i] > '9')
            return false;
        v = v * 10 + ((*p)[i] - '0');
    }
    *p += n;
    *out = v;
    return true;
}

static bool take_char(const char **p, char c)
{
    if (**p != c)
        return false;
    (*p)++;
    return true;
}

static int days_in_month(int year, int month)
{
    static const int days[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    return month == 2 && leap ? 29 : days[month - 1];
}

/* YYYY-MM-DD[(T| )HH:MM[:SS[.digits]]][Z], every field in range for its calendar
 * (2026-02-30 and 2026-13-01 are refused, not rolled over), UTC. */
static int parse_iso(const char *text, double *unix_s_out, bool *date_only)
{
    const char *p = text;
    int y, mo, d, h = 0, mi = 0, sec = 0;
    double frac = 0;
    if (!take_digits(&p, 4, &y) || !take_char(&p, '-') || !take_digits(&p, 2, &mo) ||
        !take_char(&p, '-') || !take_digits(&p, 2, &d))
        return STORE_BAD_INPUT;
    if (y < 1 || mo < 1 || mo > 12 || d < 1 || d > days_in_month(y, mo))
        return STORE_BAD_INPUT;
    *date_only = *p == '\0';
    if (*p == 'T' || *p == ' ') {
        p++;
        if (!take_digits(&p, 2, &h) || !take_char(&p, ':') || !take_digits(&p, 2, &mi))
            return STORE_BAD_INPUT;
        if (take_char(&p, ':')) {
            if (!take_digits(&p, 2, &sec))
                return STORE_BAD_INPUT;
            if (take_char(&p, '.')) {
                double scale = 0.1;
                if (*p < '0' || *p > '9')
                    return STORE_BAD_INPUT;
                for (; *p >= '0' && *p <= '9'; p++, scale *= 0.1)
                    frac += (*p - '0') * scale;
            }
        }
        if (h > 23 || mi > 59 || sec > 59)
            return STORE_BAD_INPUT;
        take_char(&p, 'Z');
    }
    if (*p)
        return STORE_BAD_INPUT;
    struct tm tm = {.tm_year = y - 1900, .tm_mon = mo - 1, .tm_mday = d, .tm_hour = h,
                    .tm_min = mi, .tm_sec = sec};
    *unix_s_out = (double)timegm(&tm) + frac;
    return STORE_OK;
}

int store_parse_time(const char *text, double *unix_s_out, bool *date_only_out)
{
    bool date_only = false;
    if (!text)
        return STORE_BAD_INPUT;
    if (parse_number(text, unix_s_out) != STORE_OK &&
        parse_iso(text, unix_s_out, &date_only) != STORE_OK)
        return STORE_BAD_INPUT;
    if (date_only_out)
        *date_only_out = date_only;
    return STORE_OK;
}

/* since and until bound created_at, both inclusive. A date alone means its whole day:
 * since=D from D's first instant, until=D up to (not including) the next day's. */
static int set_time_bound(store_list_query_t *q, const char *key, const char *value,
                          char *err, size_t errlen)
{
    bool is_since = key[0] == 's', date_only = false;
    double t;
    if (!*value) {
        *(is_since ? &q->since : &q->until) = NAN;
        q->until_exclusive = is_since ? q->until_exclusive : false;
        return STORE_OK;
    }
    if (store_parse_time(value, &t, &date_only))
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s: '%.40s' is not a valid date or time; use YYYY-MM-DD, "
                          "YYYY-MM-DDTHH:MM[:SS[.fff]][Z] (UTC; a space for the T is "
                          "fine) or unix seconds", key, value);
    if (is_since) {
        q->since = t;
    } else {
        q->until = date_only ? t + 86400.0 : t;
        q->until_exclusive = date_only;
    }
    /* a range that holds no instant is a mistake (the two swapped), not "no runs" */
    if (!isnan(q->since) && !isnan(q->until) &&
        (q->until < q->since || (q->until_exclusive && q->until <= q->since)))
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s: '%.40s' makes until earlier than since: no run can lie "
                          "between them (swapped?)", key, value);
    return STORE_OK;
}

static int copy_field(char *dst, size_t len, const char *key, const char *value,
                      char *err, size_t errlen)
{
    if (strlen(value) >= len)
        return store_fail(err, errlen, STORE_BAD_INPUT, "%s is too long", key);
    memcpy(dst, value, strlen(value) + 1);
    return STORE_OK;
}

static int check_status_list(const char *value, char *err, size_t errlen)
{
    char buf[128];
    snprintf(buf, sizeof buf, "%s", value);
    char *save = NULL;
    int n = 0;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save), n++) {
        store_status_t s;
        if (store_status_parse(tok, &s))
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "unknown status '%s' (queued, running, done, aborted, "
                              "failed, interrupted)", tok);
    }
    if (n == 0)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "status needs one or more of queued, running, done, aborted, "
                          "failed, interrupted (comma-separated)");
    return STORE_OK;
}

static int set_metric_bound(store_list_query_t *q, const char *name, bool is_min,
                            const char *value, char *err, size_t errlen)
{
    if (!is_metric_name(name))
        return unknown_metric(name, err, errlen);
    double v;
    decimal_result_t r = decimal_parse(value, &v);
    if (r != DECIMAL_OK)
        return store_fail(err, errlen, STORE_BAD_INPUT, "%s_%s needs a number: '%.64s' %s",
                          is_min ? "min" : "max", name, value, decimal_result_str(r));
    store_metric_filter_t *f = NULL;
    for (int i = 0; i < q->n_metrics; i++)
        if (strcmp(q->metrics[i].name, name) == 0)
            f = &q->metrics[i];
    if (!f) {
        if (q->n_metrics == STORE_MAX_METRIC_FILTERS)
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "at most %d metric filters", STORE_MAX_METRIC_FILTERS);
        f = &q->metrics[q->n_metrics++];
        snprintf(f->name, sizeof f->name, "%s", name);
        f->min = f->max = NAN;
    }
    if (is_min)
        f->min = v;
    else
        f->max = v;
    return STORE_OK;
}

static int set_count(int64_t *dst, const char *key, const char *value, int64_t lo,
                     int64_t hi, char *err, size_t errlen)
{
    char *end;
    errno = 0;
    long long v = strtoll(value, &end, 10);
    bool digits = *value && strspn(value, "0123456789") == strlen(value);
    if (!digits || *end || errno || v < lo || v > hi)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "%s must be a whole number from %lld to %lld, not '%s'", key,
                          (long long)lo, (long long)hi, value);
    *dst = v;
    return STORE_OK;
}

int store_list_query_set(store_list_query_t *q, const char *key, const char *value,
                         char *err, size_t errlen)
{
    if (!key || !value)
        return store_fail(err, errlen, STORE_BAD_INPUT, "filter without a key or value");
    if (strcmp(key, "scenario") == 0)
        return copy_field(q->scenario, sizeof q->scenario, key, value, err, errlen);
    if (strcmp(key, "board") == 0)
        return copy_field(q->board, sizeof q->board, key, value, err, errlen);
    if (strcmp(key, "status") == 0) {
        int rc = copy_field(q->status, sizeof q->status, key, value, err, errlen);
        return rc || !value[0] ? rc : check_status_list(value, err, errlen);
    }
    if (strcmp(key, "since") == 0 || strcmp(key, "until") == 0)
        return set_time_bound(q, key, value, err, errlen);
    if (strcmp(key, "sort") == 0) {
        const char *name = strncmp(value, "metrics.", 8) == 0 ? value + 8 : value;
        if (!is_sort_column(value) && !is_metric_name(name))
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "cannot sort by '%.64s' (a column such as id, created_at, "
                              "scenario, or a metric such as rms_error)", value);
        return copy_field(q->sort, sizeof q->sort, key, value, err, errlen);
    }
    if (strcmp(key, "order") == 0) {
        if (strcmp(value, "asc") && strcmp(value, "desc"))
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "order must be asc or desc, not '%s'", value);
        q->descending = value[0] == 'd';
        return STORE_OK;
    }
    if (strcmp(key, "limit") == 0)
        return set_count(&q->limit, key, value, 1, LIST_MAX_LIMIT, err, errlen);
    if (strcmp(key, "offset") == 0)
        return set_count(&q->offset, key, value, 0, INT64_MAX / 2, err, errlen);
    if (strncmp(key, "min_", 4) == 0 || strncmp(key, "max_", 4) == 0)
        return set_metric_bound(q, key + 4, key[1] == 'i', value, err, errlen);
    return store_fail(err, errlen, STORE_BAD_INPUT,
                      "unknown filter '%s' (scenario, status, board, since, until, sort, "
                      "order, limit, offset, min_METRIC, max_METRIC)", key);
}

/* ---- building and running the query ------------------------------------------- */

typedef struct {
    char sql[2048];
    size_t len;
    /* Bound values in placeholder order. */
    int n;
    struct { bool is_text; const char *text; double num; } v[96];
} query_t;

static void add_sql(query_t *b, const char *s)
{
    size_t n = strlen(s);
    if (b->len + n < sizeof b->sql) {
        memcpy(b->sql + b->len, s, n + 1);
        b->len += n;
    }
}

static void add_text(query_t *b, const char *t)
{
    b->v[b->n].is_text = true;
    b->v[b->n++].text = t;
}

static void add_num(query_t *b, double d)
{
    b->v[b->n].is_text = false;
    b->v[b->n++].num = d;
}

static void add_where(query_t *b, const store_list_query_t *q, char paths[][96],
                      char statuses[][16])
{
    add_sql(b, " FROM experiments WHERE 1");
    if (q->scenario[0]) {
        add_sql(b, " AND scenario = ?");
        add_text(b, q->scenario);
    }
    if (q->board[0]) {
        add_sql(b, " AND board = ?");
        add_text(b, q->board);
    }
    if (q->status[0]) {
        /* A row the caller's queue runs already counts as running, not queued. */
        if (q->n_running_ids > 0) {
            add_sql(b, " AND (CASE WHEN status = 'queued' AND id IN (");
            for (int i = 0; i < q->n_running_ids && i < STORE_LIST_MAX_RUNNING_IDS; i++) {
                add_sql(b, i ? ", ?" : "?");
                add_num(b, (double)q->running_ids[i]);
            }
            add_sql(b, ") THEN 'running' ELSE status END) IN (");
        } else {
            add_sql(b, " AND status IN (");
        }
        char buf[128];
        snprintf(buf, sizeof buf, "%s", q->status);
        char *save = NULL;
        int n = 0;
        /* Each status once: check_status_list let only the six names through, so
         * the distinct ones always fit. */
        for (char *t = strtok_r(buf, ",", &save); t && n < LIST_MAX_STATUSES;
             t = strtok_r(NULL, ",", &save)) {
            bool again = false;
            for (int i = 0; i < n; i++)
                again |= strcmp(statuses[i], t) == 0;
            if (again)
                continue;
            snprintf(statuses[n], 16, "%s", t);
            add_sql(b, n ? ", ?" : "?");
            add_text(b, statuses[n]);
            n++;
        }
        add_sql(b, ")");
    }
    if (!isnan(q->since)) {
        add_sql(b, " AND created_at >= ?");
        add_num(b, q->since);
    }
    if (!isnan(q->until)) {
        add_sql(b, q->until_exclusive ? " AND created_at < ?" : " AND created_at <= ?");
        add_num(b, q->until);
    }
    for (int i = 0; i < q->n_metrics; i++) {
        const store_metric_filter_t *f = &q->metrics[i];
        snprintf(paths[i], 96, "$.%s", f->name);
        if (!isnan(f->min)) {
            add_sql(b, " AND json_extract(metrics, ?) >= ?");
            add_text(b, paths[i]);
            add_num(b, f->min);
        }
        if (!isnan(f->max)) {
            add_sql(b, " AND json_extract(metrics, ?) <= ?");
            add_text(b, paths[i]);
            add_num(b, f->max);
        }
    }
}

static int prepare_bound(sqlite3 *db, const query_t *b, sqlite3_stmt **out, char *err,
                         size_t errlen)
{
    int rc = sqlite3_prepare_v2(db, b->sql, -1, out, NULL);
    if (rc != SQLITE_OK)
        return store_sqlite_fail(db, rc, "list query", err, errlen);
    for (int i = 0; i < b->n; i++) {
        if (b->v[i].is_text)
            sqlite3_bind_text(*out, i + 1, b->v[i].text, -1, SQLITE_STATIC);
        else
            sqlite3_bind_double(*out, i + 1, b->v[i].num);
    }
    return STORE_OK;
}

static int run_count(sqlite3 *db, const query_t *where, int64_t *total, char *err,
                     size_t errlen)
{
    query_t b = *where;
    memmove(b.sql + 16, b.sql, b.len + 1);
    memcpy(b.sql, "SELECT count(*) ", 16);
    sqlite3_stmt *s = NULL;
    int rc = prepare_bound(db, &b, &s, err, errlen);
    if (!rc) {
        int sr = sqlite3_step(s);
        if (sr == SQLITE_ROW)
            *total = sqlite3_column_int64(s, 0);
        else
            rc = store_sqlite_fail(db, sr, "count", err, errlen);
    }
    sqlite3_finalize(s);
    return rc;
}

/* Runs missing a metric sort after those that have it, in either order. */
static void add_order(query_t *b, const store_list_query_t *q, char *path, size_t plen)
{
    const char *dir = q->descending ? " DESC" : " ASC";
    const char *sort = q->sort[0] ? q->sort : "id";
    add_sql(b, " ORDER BY ");
    if (is_sort_column(sort)) {
        add_sql(b, sort);
        add_sql(b, " IS NULL, ");
        add_sql(b, sort);
    } else {
        const char *name = strncmp(sort, "metrics.", 8) == 0 ? sort + 8 : sort;
        snprintf(path, plen, "$.%s", name);
        add_sql(b, "json_extract(metrics, ?) IS NULL, json_extract(metrics, ?)");
        add_text(b, path);
        add_text(b, path);
    }
    add_sql(b, dir);
    add_sql(b, ", id");
    add_sql(b, dir);
    add_sql(b, " LIMIT ? OFFSET ?");
    add_num(b, (double)(q->limit > 0 ? q->limit : LIST_DEFAULT_LIMIT));
    add_num(b, (double)(q->offset > 0 ? q->offset : 0));
}

int store_experiment_list(store_t *st, const store_list_query_t *q, json_t **items_out,
                          int64_t *total_out, char *err, size_t errlen)
{
    *items_out = NULL;
    const char *sort = q->sort[0] ? q->sort : "id";
    const char *metric = strncmp(sort, "metrics.", 8) == 0 ? sort + 8 : sort;
    if (!is_sort_column(sort) && !is_metric_name(metric))
        return store_fail(err, errlen, STORE_BAD_INPUT, "cannot sort by '%s'", sort);
    if (q->status[0] && check_status_list(q->status, err, errlen))
        return STORE_BAD_INPUT;
    for (int i = 0; i < q->n_metrics; i++)
        if (!is_metric_name(q->metrics[i].name))
            return unknown_metric(q->metrics[i].name, err, errlen);

    query_t where = {0};
    char paths[STORE_MAX_METRIC_FILTERS][96], statuses[LIST_MAX_STATUSES][16], sort_path[96];
    add_where(&where, q, paths, statuses);
    query_t b = where;
    b.len = 0;
    b.sql[0] = '\0';
    add_sql(&b, "SELECT " STORE_EXP_COLUMNS);
    add_sql(&b, where.sql);
    add_order(&b, q, sort_path, sizeof sort_path);

    pthread_mutex_lock(&st->lock);
    int rc = store_exec(st->db, "BEGIN", err, errlen);
    if (!rc)
        rc = run_count(st->db, &where, total_out, err, errlen);
    sqlite3_stmt *s = NULL;
    if (!rc)
        rc = prepare_bound(st->db, &b, &s, err, errlen);
    if (!rc) {
        json_t *items = json_array();
        int sr;
        while ((sr = sqlite3_step(s)) == SQLITE_ROW)
            json_array_append_new(items, store_row_json(s));
        if (sr != SQLITE_DONE) {
            json_decref(items);
            rc = store_sqlite_fail(st->db, sr, "list", err, errlen);
        } else {
            *items_out = items;
        }
    }
    sqlite3_finalize(s);
    sqlite3_exec(st->db, "COMMIT", NULL, NULL, NULL);
    pthread_mutex_unlock(&st->lock);
    return rc;
}
