/* store_downsample.c — columnar samples for plots, downsampled with extremes kept.
 *
 * A plot of a one-hour run (900,000 rows) needs about 2,000 points, and its spikes
 * must not vanish. The rows are cut into at most max_points / 2 buckets of W
 * consecutive rows; each bucket gives, per field, its minimum and its maximum in the
 * order they occurred, placed at the bucket's first and last t_s. Reading every row
 * would take longer than the 100 ms a page can wait, so when a bucket spans whole
 * summary blocks (64 rows, written by the writer) the buckets are built from the
 * blocks alone, and only the rows no block covers yet (the tail of a running run)
 * are read one by one. W is a whole number of blocks then, so blocks never straddle
 * buckets. Small runs (or max_points large against the row count) read the rows. */
#include "store_internal.h"

#include "minmax_buckets.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int nf;                 /* fields besides t_s */
    int col[SAMPLE_NCOLS];  /* their sample column indexes */
    int64_t nb, width;      /* buckets, rows per bucket */
    int64_t *n;             /* rows per bucket */
    double *t_first, *t_last;
    mm_cell_t *cell;        /* [bucket * nf + f]; order keys 2 * seq (+1: the later extreme) */
} buckets_t;

int store_samples_fields(const char *fields, int *col, int *nf, char *err, size_t errlen)
{
    *nf = 0;
    bool seen[SAMPLE_NCOLS] = {false};
    seen[0] = true; /* t_s: always first, as the x column */
    if (!fields || !*fields) {
        for (int c = 1; c < SAMPLE_NCOLS; c++)
            col[(*nf)++] = c;
        return STORE_OK;
    }
    const char *p = fields;
    while (*p) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        while (len && *p == ' ') { p++; len--; }
        while (len && p[len - 1] == ' ') len--;
        char name[64];
        /* One rule for every empty item, wherever it is: ",alt_m", "alt_m,,roll_rad"
         * and "alt_m," alike. */
        if (len == 0 || (comma && !comma[1]))
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "the field list '%.200s' has an empty item (a comma at its "
                              "start or end, or two in a row): give names separated by "
                              "single commas", fields);
        if (len >= sizeof name)
            return store_fail(err, errlen, STORE_BAD_INPUT, "unknown field '%.*s...' (fields "
                              "are sample columns such as t_s, alt_m, roll_rad, pwm1_us)",
                              40, p);
        memcpy(name, p, len);
        name[len] = '\0';
        int c = sample_column_index(name);
        if (c < 0)
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "unknown field '%s' (fields are sample columns such as "
                              "t_s, alt_m, roll_rad, pwm1_us)", name);
        if (!seen[c]) {
            seen[c] = true;
            col[(*nf)++] = c;
        }
        if (!comma)
            break;
        p = comma + 1;
    }
    return STORE_OK;
}

static int buckets_alloc(buckets_t *b, int64_t nb, int64_t width)
{
    b->nb = nb;
    b->width = width;
    size_t cells = (size_t)nb * (size_t)(b->nf ? b->nf : 1);
    b->n = calloc((size_t)nb, sizeof *b->n);
    b->t_first = malloc((size_t)nb * sizeof(double));
    b->t_last = malloc((size_t)nb * sizeof(double));
    b->cell = malloc(cells * sizeof *b->cell);
    if (!b->n || !b->t_first || !b->t_last || !b->cell)
        return STORE_ERR;
    for (size_t i = 0; i < cells; i++)
        mm_cell_reset(&b->cell[i]);
    return STORE_OK;
}

static void buckets_free(buckets_t *b)
{
    free(b->n); free(b->t_first); free(b->t_last);
    free(b->cell);
}

static int64_t bucket_of(const buckets_t *b, int64_t seq)
{
    int64_t i = seq / b->width;
    return i < b->nb ? i : b->nb - 1;
}

/* One unit (a row or a block) of n_rows rows starting at seq, into its bucket. */
static void bucket_add(buckets_t *b, int64_t seq, int64_t n_rows, double t_first,
                       double t_last, const double *mins, const double *maxs,
                       const unsigned char *min_first)
{
    int64_t i = bucket_of(b, seq);
    if (b->n[i] == 0)
        b->t_first[i] = t_first;
    b->t_last[i] = t_last;
    b->n[i] += n_rows;
    for (int f = 0; f < b->nf; f++) {
        size_t k = (size_t)i * (size_t)b->nf + (size_t)f;
        int64_t kmin = 2 * seq + (min_first && !min_first[f]);
        int64_t kmax = 2 * seq + (min_first && min_first[f]);
        mm_cell_add(&b->cell[k], mins[f], kmin, maxs[f], kmax);
    }
}

static double le_double(const unsigned char *blob, int len, int col)
{
    if (!blob || (col + 1) * 8 > len)
        return NAN;
    uint64_t bits = 0;
    for (int k = 7; k >= 0; k--)
        bits = bits << 8 | blob[col * 8 + k];
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

static sqlite3_stmt *prepare(sqlite3 *db, const char *sql, char *err, size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = sqlite3_prepare_v2(db, sql, -1, &s, NULL);
    if (rc != SQLITE_OK)
        store_sqlite_fail(db, rc, "prepare", err, errlen);
    return s;
}

static const char SQL_BLOCKS[] =
    "SELECT seq_first, n_rows, t_first, t_last, min_values, max_values, min_first "
    "FROM sample_blocks WHERE experiment_id = ?1 ORDER BY seq_first";

/* Adds the blocks that cover rows 0.. contiguously; returns the first row not covered. */
static int add_blocks(sqlite3 *db, int64_t id, buckets_t *b, int64_t n_rows,
                      int64_t *covered, char *err, size_t errlen)
{
    *covered = 0;
    sqlite3_stmt *s = prepare(db, SQL_BLOCKS, err, errlen);
    if (!s)
        return STORE_ERR;
    sqlite3_bind_int64(s, 1, id);
    double mins[SAMPLE_NCOLS], maxs[SAMPLE_NCOLS];
    unsigned char first[SAMPLE_NCOLS];
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
        int64_t seq = sqlite3_column_int64(s, 0), n = sqlite3_column_int64(s, 1);
        if (seq != *covered || seq + n > n_rows || n <= 0)
            break;
        const unsigned char *bmin = sqlite3_column_blob(s, 4);
        int lmin = sqlite3_column_bytes(s, 4);
        const unsigned char *bmax = sqlite3_column_blob(s, 5);
        int lmax = sqlite3_column_bytes(s, 5);
        const unsigned char *bfirst = sqlite3_column_blob(s, 6);
        int lfirst = sqlite3_column_bytes(s, 6);
        for (int f = 0; f < b->nf; f++) {
            int c = b->col[f];
            mins[f] = le_double(bmin, lmin, c);
            maxs[f] = le_double(bmax, lmax, c);
            first[f] = c < lfirst ? bfirst[c] : 1;
        }
        double t0 = sqlite3_column_type(s, 2) == SQLITE_NULL ? NAN : sqlite3_column_double(s, 2);
        double t1 = sqlite3_column_type(s, 3) == SQLITE_NULL ? NAN : sqlite3_column_double(s, 3);
        bucket_add(b, seq, n, t0, t1, mins, maxs, first);
        *covered = seq + n;
    }
    int out = rc == SQLITE_ROW || rc == SQLITE_DONE
                  ? STORE_OK
                  : store_sqlite_fail(db, rc, "read sample blocks", err, errlen);
    sqlite3_finalize(s);
    return out;
}

/* SELECT sample_key, t_s, <fields> over rows [from, ...) of the run. */
static int prepare_rows(sqlite3 *db, const buckets_t *b, int64_t id, int64_t from,
                        sqlite3_stmt **out, char *err, size_t errlen)
{
    char sql[4096];
    size_t n = (size_t)snprintf(sql, sizeof sql, "SELECT sample_key, t_s");
    for (int f = 0; f < b->nf; f++)
        n += (size_t)snprintf(sql + n, sizeof sql - n, ", %s", sample_column_names[b->col[f]]);
    snprintf(sql + n, sizeof sql - n,
             " FROM samples WHERE sample_key BETWEEN ?1 AND ?2 ORDER BY sample_key");
    int rc = sqlite3_prepare_v2(db, sql, -1, out, NULL);
    if (rc != SQLITE_OK)
        return store_sqlite_fail(db, rc, "read samples", err, errlen);
    sqlite3_bind_int64(*out, 1, STORE_KEY(id, from));
    sqlite3_bind_int64(*out, 2, STORE_KEY_LAST(id));
    return STORE_OK;
}

static double column_or_nan(sqlite3_stmt *s, int i)
{
    return sqlite3_column_type(s, i) == SQLITE_NULL ? NAN : sqlite3_column_double(s, i);
}

static int add_rows(sqlite3 *db, int64_t id, buckets_t *b, int64_t from, char *err,
                    size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = prepare_rows(db, b, id, from, &s, err, errlen);
    if (rc)
        return rc;
    double v[SAMPLE_NCOLS];
    int sr;
    while ((sr = sqlite3_step(s)) == SQLITE_ROW) {
        int64_t seq = sqlite3_column_int64(s, 0) & 0xffffffffLL;
        double t = column_or_nan(s, 1);
        for (int f = 0; f < b->nf; f++)
            v[f] = column_or_nan(s, f + 2);
        bucket_add(b, seq, 1, t, t, v, v, NULL);
    }
    sqlite3_finalize(s);
    return sr == SQLITE_DONE ? STORE_OK
                             : store_sqlite_fail(db, sr, "read samples", err, errlen);
}

static json_t *num(double x)
{
    return isfinite(x) ? json_real(x) : json_null();
}

/* Every row as it is (no downsampling). */
static int all_rows(sqlite3 *db, int64_t id, const buckets_t *b, json_t **arrays,
                    int64_t *points, char *err, size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = prepare_rows(db, b, id, 0, &s, err, errlen);
    if (rc)
        return rc;
    int sr;
    *points = 0;
    while ((sr = sqlite3_step(s)) == SQLITE_ROW) {
        for (int f = 0; f <= b->nf; f++)
            json_array_append_new(arrays[f], num(column_or_nan(s, f + 1)));
        (*points)++;
    }
    sqlite3_finalize(s);
    return sr == SQLITE_DONE ? STORE_OK
                             : store_sqlite_fail(db, sr, "read samples", err, errlen);
}

static void emit_buckets(const buckets_t *b, json_t **arrays, int64_t *points)
{
    *points = 0;
    for (int64_t i = 0; i < b->nb; i++) {
        if (b->n[i] == 0)
            continue;
        bool two = b->n[i] > 1;
        json_array_append_new(arrays[0], num(b->t_first[i]));
        if (two)
            json_array_append_new(arrays[0], num(b->t_last[i]));
        for (int f = 0; f < b->nf; f++) {
            size_t k = (size_t)i * (size_t)b->nf + (size_t)f;
            double first, second;
            mm_cell_points(&b->cell[k], &first, &second);
            json_array_append_new(arrays[f + 1], num(first));
            if (two)
                json_array_append_new(arrays[f + 1], num(second));
        }
        *points += two ? 2 : 1;
    }
}

static const char SQL_NROWS[] = "SELECT n_samples FROM experiments WHERE id = ?1";

static int run_rows(sqlite3 *db, int64_t id, int64_t *n, char *err, size_t errlen)
{
    sqlite3_stmt *s = prepare(db, SQL_NROWS, err, errlen);
    if (!s)
        return STORE_ERR;
    sqlite3_bind_int64(s, 1, id);
    int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) {
        *n = sqlite3_column_int64(s, 0);
        rc = STORE_OK;
    } else if (rc == SQLITE_DONE) {
        rc = store_fail(err, errlen, STORE_NOT_FOUND, "no experiment %lld", (long long)id);
    } else {
        rc = store_sqlite_fail(db, rc, "read experiment", err, errlen);
    }
    sqlite3_finalize(s);
    return rc;
}

static int downsample(sqlite3 *db, int64_t id, buckets_t *b, int64_t n_rows,
                      int64_t max_points, json_t **arrays, int64_t *points, char *err,
                      size_t errlen)
{
    int64_t nb = max_points / 2;
    int64_t n_blocks = (n_rows + STORE_BLOCK_ROWS - 1) / STORE_BLOCK_ROWS;
    bool use_blocks = n_blocks > nb;
    int64_t width = use_blocks ? ((n_blocks + nb - 1) / nb) * STORE_BLOCK_ROWS
                               : (n_rows + nb - 1) / nb;
    if (buckets_alloc(b, (n_rows + width - 1) / width, width))
        return store_fail(err, errlen, STORE_ERR, "out of memory for %lld buckets",
                          (long long)nb);
    int64_t covered = 0;
    int rc = use_blocks ? add_blocks(db, id, b, n_rows, &covered, err, errlen) : STORE_OK;
    if (!rc)
        rc = add_rows(db, id, b, covered, err, errlen);
    if (!rc)
        emit_buckets(b, arrays, points);
    return rc;
}

int store_samples_columns(store_t *st, int64_t id, const char *fields,
                          int64_t max_points, json_t **out, char *err, size_t errlen)
{
    *out = NULL;
    buckets_t b;
    memset(&b, 0, sizeof b);
    int rc = store_samples_fields(fields, b.col, &b.nf, err, errlen);
    if (rc)
        return rc;
    if (max_points < 0 || max_points == 1)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          "max_points must be 0 (every row) or at least 2");
    json_t *arrays[SAMPLE_NCOLS + 1];
    for (int f = 0; f <= b.nf; f++)
        arrays[f] = json_array();
    int64_t n_rows = 0, points = 0;
    bool downsampled = false;
    /* A connection of its own: a long read (every row of a long run) must not hold
     * the store's lock; the read transaction makes count, blocks and rows agree. */
    sqlite3 *db = NULL;
    rc = store_reader_get(st, &db, err, errlen);
    if (!rc)
        rc = store_exec(db, "BEGIN", err, errlen);
    if (!rc)
        rc = run_rows(db, id, &n_rows, err, errlen);
    if (!rc) {
        downsampled = max_points > 0 && n_rows > max_points;
        rc = downsampled ? downsample(db, id, &b, n_rows, max_points, arrays, &points, err,
                                      errlen)
                         : all_rows(db, id, &b, arrays, &points, err, errlen);
    }
    if (db)
        sqlite3_exec(db, "COMMIT", NULL, NULL, NULL);
    store_reader_put(st, db);
    buckets_free(&b);
    if (rc) {
        for (int f = 0; f <= b.nf; f++)
            json_decref(arrays[f]);
        return rc;
    }
    json_t *o = json_object(), *names = json_array(), *cols = json_object();
    for (int f = 0; f <= b.nf; f++) {
        const char *name = sample_column_names[f ? b.col[f - 1] : 0];
        json_array_append_new(names, json_string(name));
        json_object_set_new(cols, name, arrays[f]);
    }
    json_object_set_new(o, "id", json_integer(id));
    json_object_set_new(o, "rows", json_integer(n_rows));
    json_object_set_new(o, "points", json_integer(points));
    json_object_set_new(o, "downsampled", json_boolean(downsampled));
    json_object_set_new(o, "fields", names);
    json_object_set_new(o, "columns", cols);
    *out = o;
    return STORE_OK;
}

/* ---- the rows after a point, for a live view of a run another process writes ---- */

/* Rows seq >= from_seq, read once into rows[nrow * (nf + 1)] (t_s first). */
static int rows_since(sqlite3 *db, int64_t id, const buckets_t *b, int64_t from_seq,
                      double **rows, int64_t *nrow, int64_t *last_seq, char *err,
                      size_t errlen)
{
    sqlite3_stmt *s = NULL;
    int rc = prepare_rows(db, b, id, from_seq, &s, err, errlen);
    if (rc)
        return rc;
    size_t width = (size_t)b->nf + 1, cap = 0;
    int sr;
    while ((sr = sqlite3_step(s)) == SQLITE_ROW) {
        if ((size_t)*nrow == cap) {
            cap = cap ? cap * 2 : 256;
            double *p = realloc(*rows, cap * width * sizeof(double));
            if (!p) {
                sqlite3_finalize(s);
                return store_fail(err, errlen, STORE_ERR, "out of memory for live rows");
            }
            *rows = p;
        }
        *last_seq = sqlite3_column_int64(s, 0) & 0xffffffffLL;
        for (size_t f = 0; f < width; f++)
            (*rows)[(size_t)*nrow * width + f] = column_or_nan(s, (int)f + 1);
        (*nrow)++;
    }
    sqlite3_finalize(s);
    return sr == SQLITE_DONE ? STORE_OK
                             : store_sqlite_fail(db, sr, "read samples", err, errlen);
}

int store_samples_since(store_t *st, int64_t id, const char *fields, int64_t from_seq,
                        int64_t max_rows, json_t **out, int64_t *next_seq, char *err,
                        size_t errlen)
{
    *out = NULL;
    *next_seq = from_seq;
    buckets_t b;
    memset(&b, 0, sizeof b);
    int rc = store_samples_fields(fields, b.col, &b.nf, err, errlen);
    if (rc)
        return rc;
    if (max_rows < 2 || from_seq < 0)
        return store_fail(err, errlen, STORE_BAD_INPUT,
                          max_rows < 2 ? "max_rows must be at least 2 (a bucket's minimum "
                                         "and maximum)"
                                       : "from_seq must be 0 or more");
    double *rows = NULL;
    int64_t nrow = 0, last_seq = from_seq - 1;
    sqlite3 *db = NULL;
    rc = store_reader_get(st, &db, err, errlen);
    if (!rc)
        rc = rows_since(db, id, &b, from_seq, &rows, &nrow, &last_seq, err, errlen);
    store_reader_put(st, db);
    if (rc) {
        free(rows);
        return rc;
    }
    /* More rows than max_rows: min/max buckets, as the stored samples downsample. */
    size_t width = (size_t)b.nf + 1;
    size_t cap = nrow < max_rows ? (size_t)nrow : (size_t)max_rows;
    double *points = cap ? malloc(cap * width * sizeof *points) : NULL;
    if (cap && !points) {
        free(rows);
        return store_fail(err, errlen, STORE_ERR, "out of memory for live rows");
    }
    size_t np = mm_rows_to_points(rows, (size_t)nrow, width, (size_t)max_rows, points);
    json_t *names = json_array(), *cols = json_object();
    for (size_t f = 0; f < width; f++) {
        const char *name = sample_column_names[f ? b.col[f - 1] : 0];
        json_t *col = json_array();
        for (size_t i = 0; i < np; i++)
            json_array_append_new(col, num(points[i * width + f]));
        json_array_append_new(names, json_string(name));
        json_object_set_new(cols, name, col);
    }
    free(points);
    free(rows);
    *next_seq = last_seq + 1;
    *out = json_pack("{s:I,s:o,s:o}", "rows", (json_int_t)nrow, "fields", names, "columns",
                     cols);
    return STORE_OK;
}
