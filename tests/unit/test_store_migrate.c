/* test_store_migrate.c — experiment ids are never reused, on a new store and on one
 * made at schema version 1: such a store opens, is migrated to the current version
 * and keeps every row of every table (experiments with their ids, samples,
 * sample_blocks, events) and a researcher's view, without the samples table being
 * copied (its b-tree root page stays where it was); the migrated experiments table is
 * the one a new store gets; the next id follows the highest one any table has seen. */
#include "check.h"
#include "store.h"
#include "test_sqlite.h"

#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

extern const char store_schema_sql[]; /* server/store_schema.c */

static char dir[64];
static char err[256];

#define V1_EXPERIMENTS 4
#define V1_ROWS_PER_RUN 50000

/* Every row of a query as one string of quoted values (malloc'd). */
static char *query_dump(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s;
    size_t cap = 1 << 16, len = 0;
    char *out = calloc(1, cap);
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) != SQLITE_OK)
        return out;
    while (sqlite3_step(s) == SQLITE_ROW) {
        for (int c = 0; c < sqlite3_column_count(s); c++) {
            const char *t = (const char *)sqlite3_column_text(s, c);
            size_t n = t ? strlen(t) : 4;
            while (len + n + 3 > cap)
                out = realloc(out, cap *= 2);
            len += (size_t)snprintf(out + len, cap - len, "%s|", t ? t : "NULL");
        }
        out[len++] = '\n';
        out[len] = '\0';
    }
    sqlite3_finalize(s);
    return out;
}

/* The experiments table's CREATE text without comments, quotes, blanks and its name. */
static char *table_sql_normalised(sqlite3 *db)
{
    char *sql = query_dump(db, "SELECT sql FROM sqlite_schema WHERE name = 'experiments'");
    char *out = calloc(1, strlen(sql) + 1), *o = out;
    for (const char *p = sql; *p; p++) {
        if (p[0] == '-' && p[1] == '-') {
            while (*p && *p != '\n')
                p++;
            if (!*p)
                break;
            continue;
        }
        if (*p == '"' || *p == ' ' || *p == '\n' || *p == '|')
            continue;
        *o++ = *p;
    }
    free(sql);
    return out;
}

/* Schema version 1 is db/schema.sql without AUTOINCREMENT, at user_version 1 (the
 * only differences version 2 made). */
static char *schema_v1(void)
{
    char *text = strdup(store_schema_sql);
    char *a = strstr(text, "PRIMARY KEY AUTOINCREMENT");
    CHECK(a && !strstr(a + 1, "PRIMARY KEY AUTOINCREMENT"), "schema.sql has one AUTOINCREMENT");
    if (a)
        memmove(a + 11, a + 25, strlen(a + 25) + 1);
    char *v = strstr(text, "PRAGMA user_version = 2;");
    CHECK(v != NULL, "schema.sql is version 2");
    if (v)
        v[22] = '1';
    return text;
}

static void exec_ok(sqlite3 *db, const char *sql)
{
    char *msg = NULL;
    int rc = sqlite3_exec(db, sql, NULL, NULL, &msg);
    CHECK(rc == SQLITE_OK, "%.60s: %s", sql, msg ? msg : "");
    sqlite3_free(msg);
}

/* A version 1 store with V1_EXPERIMENTS finished runs, their samples, blocks and
 * events, orphan events of a run 9 whose row is gone, and a view of the user's. */
static void make_v1_store(const char *path)
{
    sqlite3 *db;
    CHECK(sqlite3_open(path, &db) == SQLITE_OK, "open %s", path);
    exec_ok(db, "PRAGMA page_size = 16384; PRAGMA journal_mode = WAL;");
    char *v1 = schema_v1();
    exec_ok(db, v1);
    free(v1);
    exec_ok(db, "BEGIN");
    for (int id = 1; id <= V1_EXPERIMENTS; id++) {
        char sql[1024];
        snprintf(sql, sizeof sql,
                 "INSERT INTO experiments (id, scenario, airframe, board, mode, rate_hz, "
                 "duration_s, seed, props_off, status, reason, progress, n_samples, "
                 "created_at, started_at, finished_at, params, metrics) VALUES (%d, "
                 "'hover', 'x525', 'serial:/dev/ttyACM0', 'realtime', 250, 200, %d, 1, "
                 "'done', 'done', 1, %d, 1.8e9 + %d, 1.8e9 + %d.5, 1.8e9 + %d.9, "
                 "'{\"settle_s\":1}', '{\"rms_error\":0.0%d}')",
                 id, id * 7, V1_ROWS_PER_RUN, id, id, id, id);
        exec_ok(db, sql);
        snprintf(sql, sizeof sql,
                 "WITH RECURSIVE n(i) AS (SELECT 0 UNION ALL SELECT i + 1 FROM n WHERE "
                 "i < %d) INSERT INTO samples (sample_key, experiment_id, t_s, alt_m, "
                 "pwm1_us) SELECT (%d << 32) + i, %d, i / 250.0, i * 1e-3, 1000 + i %% 1000 "
                 "FROM n", V1_ROWS_PER_RUN - 1, id, id);
        exec_ok(db, sql);
        snprintf(sql, sizeof sql,
                 "INSERT INTO sample_blocks VALUES (%d, 0, 64, 0, 0.252, x'00', x'01', x'00');"
                 "INSERT INTO events (experiment_id, at, t_s, kind, message) VALUES "
                 "(%d, 1.8e9, NULL, 'status', 'running'), (%d, 1.8e9, 200, 'status', 'done')",
                 id, id, id);
        exec_ok(db, sql);
    }
    exec_ok(db, "INSERT INTO events (experiment_id, at, kind, message) VALUES "
                "(9, 1.8e9, 'note', 'a run whose row is gone');"
                "CREATE VIEW my_done AS SELECT id, scenario FROM experiments "
                "WHERE status = 'done'; COMMIT");
    CHECK(query_int(db, "PRAGMA user_version") == 1, "the old store is version 1");
    sqlite3_close(db);
}

static const char *const dumps[] = {
    "SELECT * FROM experiments ORDER BY id",
    "SELECT count(*), sum(sample_key), total(t_s), total(alt_m), total(pwm1_us), "
    "count(x_m) FROM samples",
    "SELECT * FROM sample_blocks ORDER BY experiment_id",
    "SELECT * FROM events ORDER BY id",
    "SELECT * FROM my_done ORDER BY id",
    NULL,
};

static store_t *open_path(const char *path)
{
    store_t *st = NULL;
    int rc = store_open(&st, path, err, sizeof err);
    CHECK(rc == STORE_OK, "open %s: %s", path, err);
    return st;
}

static int64_t create(store_t *st)
{
    store_experiment_spec_t spec = {.scenario = "paper-fig4", .airframe = "paper",
                                    .board = "none", .mode = "lockstep", .rate_hz = 250,
                                    .duration_s = 1, .seed = 1};
    int64_t id = -1;
    int rc = store_experiment_create(st, &spec, &id, err, sizeof err);
    CHECK(rc == STORE_OK && id > 0, "create: %s", err);
    return id;
}

static void finish_and_delete(store_t *st, int64_t id)
{
    CHECK(store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err) ==
              STORE_OK, "start %lld: %s", (long long)id, err);
    CHECK(store_experiment_set_status(st, id, STORE_DONE, NULL, err, sizeof err) ==
              STORE_OK, "finish %lld: %s", (long long)id, err);
    CHECK(store_experiment_delete(st, id, err, sizeof err) == STORE_OK, "delete %lld: %s",
          (long long)id, err);
}

/* The reviewer's case: the newest run deleted, the next one must not get its id. */
static void test_new_store_never_reuses(void)
{
    char path[128];
    snprintf(path, sizeof path, "%s/new.db", dir);
    store_t *st = open_path(path);
    if (!st)
        return;
    int64_t a = create(st), b = create(st), c = create(st);
    CHECK(a == 1 && b == 2 && c == 3, "ids 1, 2, 3 (got %lld %lld %lld)", (long long)a,
          (long long)b, (long long)c);
    finish_and_delete(st, c);
    int64_t d = create(st);
    CHECK(d == 4, "after deleting the newest (3) the next id is 4, got %lld", (long long)d);
    store_close(st);
    st = open_path(path); /* and after a reopen */
    finish_and_delete(st, d);
    int64_t e = create(st);
    CHECK(e == 5, "after deleting 4 and reopening the next id is 5, got %lld", (long long)e);
    store_close(st);
}

static void test_v1_store_migrates(void)
{
    char path[128], fresh[128];
    snprintf(path, sizeof path, "%s/v1.db", dir);
    snprintf(fresh, sizeof fresh, "%s/fresh.db", dir);
    make_v1_store(path);

    sqlite3 *db;
    sqlite3_open(path, &db);
    char *before[8];
    for (int i = 0; dumps[i]; i++)
        before[i] = query_dump(db, dumps[i]);
    long long samples_root =
        query_int(db, "SELECT rootpage FROM sqlite_schema WHERE name = 'samples'");
    sqlite3_close(db);

    store_t *st = open_path(path);
    if (!st)
        return;
    store_close(st);

    sqlite3_open(path, &db);
    CHECK(query_int(db, "PRAGMA user_version") == STORE_SCHEMA_VERSION,
          "migrated to version %d", STORE_SCHEMA_VERSION);
    for (int i = 0; dumps[i]; i++) {
        char *after = query_dump(db, dumps[i]);
        CHECK(strcmp(before[i], after) == 0 && strlen(after) > 0,
              "unchanged by the migration: %s", dumps[i]);
        free(before[i]);
        free(after);
    }
    CHECK(query_int(db, "SELECT count(*) FROM samples") ==
              (long long)V1_EXPERIMENTS * V1_ROWS_PER_RUN, "every sample row kept");
    CHECK(query_int(db, "SELECT rootpage FROM sqlite_schema WHERE name = 'samples'") ==
              samples_root, "the samples table was not copied (same root page)");
    char *integrity = query_dump(db, "PRAGMA integrity_check");
    CHECK(strcmp(integrity, "ok|\n") == 0, "integrity_check: %s", integrity);
    free(integrity);

    store_t *nst = open_path(fresh);
    store_close(nst);
    sqlite3 *ndb;
    sqlite3_open(fresh, &ndb);
    char *want = table_sql_normalised(ndb), *got = table_sql_normalised(db);
    CHECK(strstr(got, "AUTOINCREMENT") && strcmp(want, got) == 0,
          "the migrated experiments table is a new store's:\n  new      %s\n  migrated %s",
          want, got);
    free(want);
    free(got);
    const char *indexes = "SELECT name, sql FROM sqlite_schema WHERE type = 'index' AND "
                          "tbl_name = 'experiments' ORDER BY name";
    char *wi = query_dump(ndb, indexes), *gi = query_dump(db, indexes);
    CHECK(strcmp(wi, gi) == 0 && strstr(gi, "experiments_by_status"),
          "the same indexes as a new store:\n%s---\n%s", wi, gi);
    free(wi);
    free(gi);
    sqlite3_close(ndb);
    sqlite3_close(db);

    /* The orphan events of run 9 count as a seen id: the next run is 10; deleting the
     * newest of the migrated runs does not hand its id out again either. */
    st = open_path(path);
    if (!st)
        return;
    int64_t next = create(st);
    CHECK(next == 10, "first id after the migration is 10 (orphan events of 9), got %lld",
          (long long)next);
    finish_and_delete(st, next);
    CHECK(store_experiment_delete(st, V1_EXPERIMENTS, err, sizeof err) == STORE_OK,
          "delete migrated run %d: %s", V1_EXPERIMENTS, err);
    int64_t after = create(st);
    CHECK(after == 11, "and after deleting 10 the next is 11, got %lld", (long long)after);
    json_t *e = NULL;
    CHECK(store_experiment_get(st, 3, &e, err, sizeof err) == STORE_OK &&
              json_integer_value(json_object_get(e, "seed")) == 21 &&
              json_is_true(json_object_get(e, "props_off")),
          "a migrated run reads back whole: %s", err);
    json_decref(e);
    store_close(st);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/hilbench-migrate-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    test_new_store_never_reuses();
    test_v1_store_migrates();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        printf("could not remove %s\n", dir);
    return check_summary();
}
