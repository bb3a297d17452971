/* cli_sinks.c — opening what sim and run write to (the store, the CSV output) so that
 * bad input leaves nothing behind.
 *
 * The CSV file is opened first, without truncating it, so an unwritable path fails
 * before the store creates anything. The missing parent directories of both and a
 * CSV file this call made are noted and, on failure, removed (a directory only if it
 * is empty again). The store's own files are never removed here: another process may
 * be creating or using the same store at this moment, and store_open builds a new
 * store under a name of its own and leaves nothing behind when it fails. An existing
 * CSV file is truncated only once both are open. */
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_NEW_PATHS 64

typedef struct new_paths {
    char *path[MAX_NEW_PATHS];
    bool is_dir[MAX_NEW_PATHS];
    int n;
} new_paths_t;

static void note_if_missing(new_paths_t *np, const char *path, bool is_dir)
{
    struct stat sb;
    if (np->n == MAX_NEW_PATHS || lstat(path, &sb) == 0 || errno != ENOENT)
        return;
    if ((np->path[np->n] = strdup(path)))
        np->is_dir[np->n++] = is_dir;
}

/* The parent directories of path that do not exist (outermost first). */
static void note_parent_dirs(new_paths_t *np, const char *path)
{
    char *dir = strdup(path);
    if (!dir)
        return;
    char *slash = strrchr(dir, '/');
    if (slash && slash != dir) {
        *slash = '\0';
        for (char *p = dir + 1; *p; p++) {
            if (*p != '/')
                continue;
            *p = '\0';
            note_if_missing(np, dir, true);
            *p = '/';
        }
        note_if_missing(np, dir, true);
    }
    free(dir);
}

/* Removes what was noted and now exists, files before the directories holding them. */
static void remove_new(new_paths_t *np)
{
    for (int i = np->n - 1; i >= 0; i--)
        if (!np->is_dir[i])
            unlink(np->path[i]);
    for (int i = np->n - 1; i >= 0; i--)
        if (np->is_dir[i])
            rmdir(np->path[i]); /* fails, as it should, if someone else put a file there */
}

static void free_new(new_paths_t *np)
{
    for (int i = 0; i < np->n; i++)
        free(np->path[i]);
    np->n = 0;
}

/* Opens path for writing without truncating it: an existing file keeps its contents
 * until the run is sure to start. A file made here is noted only if this call made it
 * (O_EXCL), so a failure never removes one someone else made meanwhile. */
static int open_csv_file(const char *path, new_paths_t *np, int *fd)
{
    *fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (*fd >= 0 && np->n < MAX_NEW_PATHS && (np->path[np->n] = strdup(path)))
        np->is_dir[np->n++] = false;
    if (*fd < 0 && errno == EEXIST)
        *fd = open(path, O_WRONLY | O_CREAT | O_CLOEXEC, 0666);
    if (*fd < 0)
        return cli_bad("cannot write %s: %s", path, strerror(errno));
    struct stat sb;
    if (fstat(*fd, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        close(*fd);
        *fd = -1;
        return cli_bad("cannot write %s: it is a directory", path);
    }
    return CLI_OK;
}

/* Empties a regular file (a FIFO or a device has nothing to truncate) and wraps it. */
static FILE *start_csv_file(int fd, const char *path)
{
    struct stat sb;
    if (fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) && ftruncate(fd, 0) != 0) {
        cli_bad("cannot write %s: %s", path, strerror(errno));
        return NULL;
    }
    FILE *f = fdopen(fd, "w");
    if (!f)
        cli_bad("cannot write %s: %s", path, strerror(errno));
    return f;
}

/* The CSV file would be the store or one of the files beside it (the same name, a
 * link): truncating and writing it would destroy stored runs. The CSV file exists by
 * now (open_csv_file creates it), so a name that does not exist yet as a side file
 * (no -journal in WAL mode, a -reserve released) is caught too: it is the CSV file
 * itself under another spelling, with the same device and inode. NULL if none. */
static const char *store_file_named(int fd, const char *db)
{
    static const struct { const char *suffix, *what; } files[] = {
        {"", "the store itself"},
        {"-wal", "the store's write-ahead log"},
        {"-shm", "the store's shared-memory index"},
        {"-journal", "the store's rollback journal"},
        {"-reserve", "the store's reserve (ballast) file"},
    };
    struct stat a, b;
    if (fstat(fd, &a) != 0)
        return NULL;
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char side[4096];
        if (snprintf(side, sizeof side, "%s%s", db, files[i].suffix) >= (int)sizeof side)
            continue;
        if (stat(side, &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino)
            return files[i].what;
    }
    return NULL;
}

/* The first bytes of a file that SQLite wrote: a database's header or a write-ahead
 * log's magic (big-endian 0x377f0682 or 0x377f0683). NULL if neither. */
static const char *sqlite_bytes(int fd)
{
    unsigned char head[16];
    ssize_t n = pread(fd, head, sizeof head, 0);
    if (n == (ssize_t)sizeof head && memcmp(head, "SQLite format 3", 16) == 0)
        return "an SQLite database";
    if (n >= 4 && head[0] == 0x37 && head[1] == 0x7f && head[2] == 0x06 &&
        (head[3] == 0x82 || head[3] == 0x83))
        return "an SQLite write-ahead log";
    return NULL;
}

static const char *sqlite_file(const char *path)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0)
        return NULL;
    struct stat sb;
    const char *what = fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) ? sqlite_bytes(fd) : NULL;
    close(fd);
    return what;
}

/* A name that is a side file of some database (X-wal, X-shm, X-journal with X an
 * SQLite file): caught by its name, before the CSV is opened, because creating such a
 * file beside a database that is not open would hand SQLite an empty log. NULL if not. */
static const char *side_file_of_database(const char *csv)
{
    static const struct { const char *suffix, *what; } sides[] = {
        {"-wal", "the write-ahead log of the database"},
        {"-shm", "the shared-memory index of the database"},
        {"-journal", "the rollback journal of the database"},
    };
    size_t len = strlen(csv);
    for (size_t i = 0; i < sizeof sides / sizeof sides[0]; i++) {
        size_t sl = strlen(sides[i].suffix);
        char base[4096];
        if (len <= sl || len - sl >= sizeof base || strcmp(csv + len - sl, sides[i].suffix))
            continue;
        memcpy(base, csv, len - sl);
        base[len - sl] = '\0';
        if (sqlite_file(base))
            return sides[i].what;
    }
    return NULL;
}

/* A run's own ballast beside the store (DB-reserve-ID), by its name: true if csv is
 * one. */
static bool run_ballast_named(const char *csv, const char *db)
{
    char prefix[4096];
    if (snprintf(prefix, sizeof prefix, "%s-reserve-", db) >= (int)sizeof prefix)
        return false;
    size_t n = strlen(prefix);
    return strncmp(csv, prefix, n) == 0 && csv[n] &&
           strspn(csv + n, "0123456789") == strlen(csv + n);
}

/* The CSV file must not be a store or any SQLite file: truncating it would destroy
 * what it holds. db is always the store's path (--db or the default), with or without
 * --no-db: the default store is still there to be destroyed. */
static int check_csv_target(const char *csv, const char *db)
{
    const char *what = side_file_of_database(csv);
    if (what)
        return cli_bad("--csv %s is %s beside it: name another file", csv, what);
    if (run_ballast_named(csv, db))
        return cli_bad("--csv %s is a run's reserve (ballast) file beside the store (%s): "
                       "name another file", csv, db);
    int fd = open(csv, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0)
        return CLI_OK; /* missing (made later) or unreadable (open_csv_file says why) */
    struct stat sb;
    const char *clash = fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) ? store_file_named(fd, db)
                                                                   : NULL;
    what = clash || !S_ISREG(sb.st_mode) ? NULL : sqlite_bytes(fd);
    close(fd);
    if (clash)
        return cli_bad("--csv %s is %s (%s): name another file", csv, clash, db);
    if (what)
        return cli_bad("--csv %s is %s: name another file", csv, what);
    return CLI_OK;
}

int cli_open_sinks(const char *db, bool no_db, const char *csv, const atomic_bool *stop,
                   store_t **st, FILE **out)
{
    new_paths_t np = {.n = 0};
    bool csv_file = csv && strcmp(csv, "-") != 0;
    int fd = -1, rc = CLI_OK;
    char err[256];
    *st = NULL;
    *out = csv && !csv_file ? stdout : NULL;
    if (csv_file && (rc = check_csv_target(csv, db)) == CLI_OK)
        rc = open_csv_file(csv, &np, &fd);
    /* again on the open file: a name made by open_csv_file may be a store's side file
     * under another spelling (a link, ./) */
    const char *clash = rc == CLI_OK && csv_file ? store_file_named(fd, db) : NULL;
    if (clash)
        rc = cli_bad("--csv %s is %s (%s): name another file", csv, clash, db);
    /* --csv - into a file that is the store (`>> var/hilbench.db`): the same damage */
    struct stat out_sb;
    const char *sqlite_out = NULL;
    if (rc == CLI_OK && csv && !csv_file && fstat(STDOUT_FILENO, &out_sb) == 0 &&
        S_ISREG(out_sb.st_mode)) {
        if ((clash = store_file_named(STDOUT_FILENO, db)) != NULL)
            rc = cli_bad("--csv - writes to standard output, which is %s (%s): send it "
                         "elsewhere", clash, db);
        else if ((sqlite_out = sqlite_file("/proc/self/fd/1")) != NULL) /* opened to read: >> is write-only */
            rc = cli_bad("--csv - writes to standard output, which is %s: send it elsewhere",
                         sqlite_out);
    }
    if (rc == CLI_OK && !no_db) {
        note_parent_dirs(&np, db);
        int got = store_open_watched(st, db, STORE_OPEN_RUN, stop, err, sizeof err);
        if (got < 0 && stop && atomic_load(stop)) {
            fprintf(stderr, "hilbench: stopped while opening the store (%s)\n", err);
            rc = CLI_FAILED;
        } else if (got < 0) {
            rc = cli_store_fail(got, err);
        }
        else if (stop && atomic_load(stop)) {
            /* ^C as the open ended: no run is begun */
            fprintf(stderr, "hilbench: stopped while opening the store (%s)\n", db);
            rc = CLI_FAILED;
        } else if (store_open_warning(*st))
            fprintf(stderr, "hilbench: warning: %s\n", store_open_warning(*st));
    }
    if (rc == CLI_OK && csv_file && !(*out = start_csv_file(fd, csv)))
        rc = CLI_BAD_INPUT;
    if (rc != CLI_OK) {
        if (fd >= 0 && !*out)
            close(fd);
        store_close(*st);
        *st = NULL;
        *out = NULL;
        remove_new(&np);
    }
    free_new(&np);
    return rc;
}
