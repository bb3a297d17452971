/* test_store_schema.c — db/schema.sql agrees with server/sample.h and with the copy
 * embedded in the binary; a new store gets WAL, its page size and the schema version;
 * a store whose samples table lacks a sample.h column is refused with a clear line. */
#include "check.h"
#include "store.h"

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

static long long query_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s;
    long long v = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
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
    int i = -1, mismatches = 0;
    while (sqlite3_step(s) == SQLITE_ROW) {
        const char *name = (const char *)sqlite3_column_text(s, 0);
        const char *type = (const char *)sqlite3_column_text(s, 1);
        if (i < 0) {
            CHECK(strcmp(name, "sample_key") == 0, "first column sample_key, got %s", name);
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

int main(void)
{
    char dir[64] = "/tmp/hilbench-schema-XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    test_file_matches_sample_h();
    test_new_store_settings(dir);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
