/* test_sqlite.h — small helpers the store tests share for looking into a database
 * directly with SQLite, beside the store's own API. */
#ifndef HILBENCH_TEST_SQLITE_H
#define HILBENCH_TEST_SQLITE_H

#include <sqlite3.h>

/* The first column of the first row of sql as an integer; -1 when there is none. */
static inline long long query_int(sqlite3 *db, const char *sql)
{
    sqlite3_stmt *s;
    long long v = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
}

#endif
