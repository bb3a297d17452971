/* test_store_schema.c — db/schema.sql agrees with server/sample.h and with the copy
 * embedded in the binary; a new store gets WAL, its page size and the schema version;
 * a store whose samples table lacks a sample.h column is refused with a clear line. */
#include "check.h"
#include "store.h"
#include "test_sqlite.h"

#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

extern const char store_schema_sql[]; /* server/store_schema.c */

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    if (buf)
        buf[n] = '\0';
    fclose(f);
    return buf;
}

static void test_file_matches_sample_h(void)
{
    char *text = read_file("db/schema.sql");
    CHECK(text != NULL, "db/schema.sql readable (run from the repository root)");
    if (!text)
        return;
    CHECK(strcmp(text, store_schema_sql) == 0, "the embedded schema is db/schema.sql");
    sqlite3 *db;
    sqlite3_open(":memory:", &db);
    char *msg = NULL;
    CHECK(sqlite3_exec(db, text, NULL, NULL, &msg) == SQLITE_OK, "schema applies: %s",
          msg ? msg : "");
    sqlite3_free(msg);
    CHECK(query_int(db, "PRAGMA user_version") == STORE_SCHEMA_VERSION,
          "schema.sql sets user_version %d", STORE_SCHEMA_VERSION);
    sqlite3_stmt *s;
    sqlite3_prepare_v2(db, "SELECT name, type FROM pragma_table_info('samples') ORDER BY cid",
                       -1, &s, NULL);
    int i = -2, mismatches = 0;
    while (sqlite3_step(s) == SQLITE_ROW) {
        const char *name = (const char *)sqlite3_column_text(s, 0);
        const char *type = (const char *)sqlite3_column_text(s, 1);
        if (i == -2) {
            CHECK(strcmp(name, "sample_key") == 0, "first column sample_key, got %s", name);
        } else if (i == -1) {
            CHECK(strcmp(name, "experiment_id") == 0, "then experiment_id, got %s", name);
        } else if (i >= SAMPLE_NCOLS || strcmp(name, sample_column_names[i]) != 0 ||
                   strcmp(type, "REAL") != 0) {
            mismatches++;
            printf("column %d: schema.sql has %s %s, sample.h has %s\n", i, name, type,
                   i < SAMPLE_NCOLS ? sample_column_names[i] : "(nothing)");
        }
        i++;
    }
    sqlite3_finalize(s);
    CHECK(mismatches == 0 && i == SAMPLE_NCOLS,
          "samples columns = sample.h's %d in order (%d columns, %d mismatches)",
          SAMPLE_NCOLS, i, mismatches);
    if (mismatches || i != SAMPLE_NCOLS) {
        /* What schema.sql should say, generated from sample.h (plus a migration). */
        printf("samples columns from sample.h:\n");
        for (int c = 0; c < SAMPLE_NCOLS; c++)
            printf("    %s REAL%s\n", sample_column_names[c], c + 1 < SAMPLE_NCOLS ? "," : "");
    }
    sqlite3_close(db);
    free(text);
}

static void test_new_store_settings(const char *dir)
{
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/new.db", dir);
    store_t *st = NULL;
    CHECK(store_open(&st, path, err, sizeof err) == 0, "open: %s", err);
    store_close(st);
    char reserve[160];
    snprintf(reserve, sizeof reserve, "%s-reserve", path);
    CHECK(access(reserve, F_OK) == 0, "a ballast file kept beside the store");
    CHECK(store_open(&st, path, err, sizeof err) == 0, "reopen: %s", err);
    store_close(st);
    sqlite3 *db;
    sqlite3_open(path, &db);
    sqlite3_stmt *s;
    sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &s, NULL);
    sqlite3_step(s);
    CHECK(strcmp((const char *)sqlite3_column_text(s, 0), "wal") == 0, "WAL mode");
    sqlite3_finalize(s);
    CHECK(query_int(db, "PRAGMA page_size") == 16384, "page size");
    CHECK(query_int(db, "PRAGMA user_version") == STORE_SCHEMA_VERSION, "user_version");
    CHECK(query_int(db, "PRAGMA application_id") == 0x48494C42, "application id");

    /* A vocabulary change without a migration: refused, not a crash later. */
    char *msg = NULL;
    int rc = sqlite3_exec(db, "ALTER TABLE samples DROP COLUMN wall_s", NULL, NULL, &msg);
    CHECK(rc == SQLITE_OK, "drop column: %s", msg ? msg : "");
    sqlite3_free(msg);
    sqlite3_close(db);
    rc = store_open(&st, path, err, sizeof err);
    CHECK(rc < 0 && strstr(err, "migration") != NULL, "stale samples table refused: %s", err);
    CHECK(strchr(err, '\n') == NULL, "one line");
}


/* Every example query in db/queries.sql runs on a real store and finds run 1. */
static void test_example_queries(const char *dir)
{
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/queries.db", dir);
    store_t *st = NULL;
    if (store_open(&st, path, err, sizeof err))
        return;
    store_experiment_spec_t spec = {.scenario = "step-roll", .board = "none",
                                    .mode = "realtime", .rate_hz = 250, .duration_s = 2};
    int64_t id = 0;
    store_experiment_create(st, &spec, &id, err, sizeof err);
    store_experiment_set_status(st, id, STORE_RUNNING, NULL, err, sizeof err);
    store_writer_t *w;
    store_writer_start(st, id, 0, &w, err, sizeof err);
    sample_t smp;
    for (int i = 0; i < 500; i++) {
        sample_clear(&smp);
        smp.t_s = i * 0.004;
        smp.roll_rad = smp.est_roll_rad = smp.pitch_rad = smp.est_pitch_rad = 0.01 * i;
        smp.latency_ms = 10 + i % 7;
        store_writer_push_wait(w, &smp);
    }
    store_writer_finish(w, NULL, err, sizeof err);
    json_t *m = json_pack("{s:f,s:f,s:f}", "rise_time_s", 0.2, "overshoot_pct", 8.0,
                          "settling_time_s", 0.9);
    store_experiment_set_metrics(st, id, m, err, sizeof err);
    json_decref(m);
    store_experiment_set_status(st, id, STORE_DONE, NULL, err, sizeof err);
    int64_t id2 = 0; /* and one that did not finish */
    store_experiment_create(st, &spec, &id2, err, sizeof err);
    store_experiment_set_status(st, id2, STORE_FAILED, "no heartbeat", err, sizeof err);
    store_close(st);
    CHECK(id == 1, "the example run is run 1");

    char *text = read_file("db/queries.sql");
    CHECK(text != NULL, "db/queries.sql readable");
    if (!text)
        return;
    sqlite3 *db;
    sqlite3_open(path, &db);
    const char *sql = text;
    int n_queries = 0;
    while (sql && *sql) {
        sqlite3_stmt *s = NULL;
        const char *tail = NULL;
        int rc = sqlite3_prepare_v2(db, sql, -1, &s, &tail);
        if (rc != SQLITE_OK) {
            CHECK(0, "query %d: %s", n_queries + 1, sqlite3_errmsg(db));
            break;
        }
        if (!s) /* only comments or blanks left */
            break;
        int rows = 0, sr;
        while ((sr = sqlite3_step(s)) == SQLITE_ROW)
            rows++;
        n_queries++;
        CHECK(sr == SQLITE_DONE, "query %d runs: %s", n_queries, sqlite3_errmsg(db));
        CHECK(rows > 0, "query %d finds the example run", n_queries);
        sqlite3_finalize(s);
        sql = tail;
    }
    CHECK(n_queries >= 10, "%d example queries", n_queries);
    sqlite3_close(db);
    free(text);
}

int main(void)
{
    char dir[64] = "/tmp/hilbench-schema-XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    test_file_matches_sample_h();
    test_new_store_settings(dir);
    test_example_queries(dir);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
