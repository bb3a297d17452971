/* test_store_nocreate.c — opening with STORE_OPEN_NOCREATE (what list, show and export
 * do) writes nothing: a missing file and a 0-byte file are both STORE_NOT_FOUND, the
 * 0-byte file stays 0 bytes and nothing appears beside it (-wal, -shm, -reserve);
 * without the flag (sim, run, serve) the same empty file becomes a store. */
#include "check.h"

#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "store.h"

static char dir[] = "/tmp/hb-store-nocreate-XXXXXX";

static long size_of(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

static long beside(const char *db, const char *suffix)
{
    char p[256];
    snprintf(p, sizeof p, "%s%s", db, suffix);
    return size_of(p);
}

int main(void)
{
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    char missing[128], empty[128];
    snprintf(missing, sizeof missing, "%s/missing.db", dir);
    snprintf(empty, sizeof empty, "%s/empty.db", dir);
    FILE *f = fopen(empty, "w");
    if (f)
        fclose(f);

    store_t *st = NULL;
    char err[256] = "";
    CHECK(store_open_flags(&st, missing, STORE_OPEN_NOCREATE, err, sizeof err) == STORE_NOT_FOUND &&
              !st,
          "missing file: not found (%s)", err);
    CHECK(size_of(missing) == -1, "and not created");

    int rc = store_open_flags(&st, empty, STORE_OPEN_NOCREATE, err, sizeof err);
    CHECK(rc == STORE_NOT_FOUND && !st, "0-byte file: not found, got %d (%s)", rc, err);
    CHECK(size_of(empty) == 0, "the 0-byte file stays 0 bytes (%ld)", size_of(empty));
    CHECK(beside(empty, "-wal") == -1 && beside(empty, "-shm") == -1 &&
              beside(empty, "-reserve") == -1,
          "nothing beside it (wal %ld, shm %ld, reserve %ld)", beside(empty, "-wal"),
          beside(empty, "-shm"), beside(empty, "-reserve"));
    store_close(st);

    st = NULL;
    rc = store_open(&st, empty, err, sizeof err);
    CHECK(rc == STORE_OK && st, "without NOCREATE the empty file becomes a store: %s", err);
    store_close(st);
    st = NULL;
    rc = store_open_flags(&st, empty, STORE_OPEN_NOCREATE, err, sizeof err);
    CHECK(rc == STORE_OK && st, "and then opens with NOCREATE: %s", err);
    store_close(st);

    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
