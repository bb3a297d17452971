/* store_readonly.c — reading a store that cannot be written: a read-only mount, a
 * copy on a CD, a directory this user may not write.
 *
 * A WAL database is read through its wal-index, FILE-shm, which a reader makes when
 * it is missing; where nothing can be made SQLite opens the file only in the ways its
 * rules for read-only WAL databases allow, tried here in order:
 *  1. mode=ro, when FILE-shm is there (SQLite reads a read-only one through a private
 *     copy in memory); never without one, which SQLite would make as this user's
 *     (with a -wal) beside a store another user owns, breaking the owner's next run;
 *  2. no FILE-shm, and no write-ahead log (or an empty one):
 *     immutable=1, the database file alone, which is then the whole store;
 *  3. no FILE-shm, and a write-ahead log with frames in it (the
 *     runs' last commits, at least their ends): immutable=1 would not read the log,
 *     so the file is opened mode=ro through a VFS whose shared memory answers
 *     SQLITE_READONLY_CANTINIT, the VFS result that tells SQLite the wal-index is
 *     unusable: SQLite then builds the index in this process's memory from the log
 *     itself, as it does for a read-only FILE-shm no writer keeps.
 * In 2 and 3 the reader takes no lock a writer would see, so a writer that could
 * reach the same file another way would not know of it: the open says so in the
 * store's warning. Writes on such a store are refused before they touch it. */
#include "store_internal.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define NOSHM_VFS "hilbench-noshm"

/* ---- the VFS without shared memory -------------------------------------------- */

typedef struct noshm_file {
    sqlite3_file base;  /* base.pMethods is noshm_io */
    sqlite3_file *real; /* the default VFS's file, right after this struct */
} noshm_file_t;

static sqlite3_vfs *g_real;
static sqlite3_vfs g_noshm;

#define NREAL(f) (((noshm_file_t *)(f))->real)
#define NRM(f) (NREAL(f)->pMethods)

static int n_close(sqlite3_file *f) { return NRM(f)->xClose(NREAL(f)); }
static int n_read(sqlite3_file *f, void *buf, int n, sqlite3_int64 off)
{
    return NRM(f)->xRead(NREAL(f), buf, n, off);
}
static int n_write(sqlite3_file *f, const void *buf, int n, sqlite3_int64 off)
{
    (void)f, (void)buf, (void)n, (void)off;
    return SQLITE_READONLY;
}
static int n_truncate(sqlite3_file *f, sqlite3_int64 size)
{
    (void)f, (void)size;
    return SQLITE_READONLY;
}
static int n_sync(sqlite3_file *f, int flags) { return NRM(f)->xSync(NREAL(f), flags); }
static int n_size(sqlite3_file *f, sqlite3_int64 *size)
{
    return NRM(f)->xFileSize(NREAL(f), size);
}
static int n_lock(sqlite3_file *f, int level) { return NRM(f)->xLock(NREAL(f), level); }
static int n_unlock(sqlite3_file *f, int level) { return NRM(f)->xUnlock(NREAL(f), level); }
static int n_reserved(sqlite3_file *f, int *out)
{
    return NRM(f)->xCheckReservedLock(NREAL(f), out);
}
static int n_control(sqlite3_file *f, int op, void *arg)
{
    return NRM(f)->xFileControl(NREAL(f), op, arg);
}
static int n_sector(sqlite3_file *f) { return NRM(f)->xSectorSize(NREAL(f)); }
static int n_device(sqlite3_file *f) { return NRM(f)->xDeviceCharacteristics(NREAL(f)); }

/* The shared memory that cannot be: every map is "unusable", so SQLite keeps its
 * wal-index in heap memory; its locks guard only this connection's own index. */
static int n_shm_map(sqlite3_file *f, int page, int size, int extend, void volatile **out)
{
    (void)f, (void)page, (void)size, (void)extend;
    *out = NULL;
    return SQLITE_READONLY_CANTINIT;
}
static int n_shm_lock(sqlite3_file *f, int offset, int n, int flags)
{
    (void)f, (void)offset, (void)n, (void)flags;
    return SQLITE_OK;
}
static void n_shm_barrier(sqlite3_file *f) { (void)f; }
static int n_shm_unmap(sqlite3_file *f, int delete_flag)
{
    (void)f, (void)delete_flag;
    return SQLITE_OK;
}
static int n_fetch(sqlite3_file *f, sqlite3_int64 off, int n, void **out)
{
    if (NRM(f)->iVersion < 3) {
        *out = NULL;
        return SQLITE_OK;
    }
    return NRM(f)->xFetch(NREAL(f), off, n, out);
}
static int n_unfetch(sqlite3_file *f, sqlite3_int64 off, void *p)
{
    return NRM(f)->iVersion < 3 ? SQLITE_OK : NRM(f)->xUnfetch(NREAL(f), off, p);
}

static const sqlite3_io_methods noshm_io = {
    3,        n_close,   n_read,     n_write,       n_truncate,  n_sync,
    n_size,   n_lock,    n_unlock,   n_reserved,    n_control,   n_sector,
    n_device, n_shm_map, n_shm_lock, n_shm_barrier, n_shm_unmap, n_fetch,
    n_unfetch};

static int n_open(sqlite3_vfs *vfs, const char *name, sqlite3_file *f, int flags,
                  int *out_flags)
{
    (void)vfs;
    noshm_file_t *nf = (noshm_file_t *)f;
    nf->real = (sqlite3_file *)(nf + 1);
    nf->real->pMethods = NULL;
    if (flags & (SQLITE_OPEN_MAIN_DB | SQLITE_OPEN_WAL)) {
        flags &= ~(SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
        flags |= SQLITE_OPEN_READONLY;
    }
    int rc = g_real->xOpen(g_real, name, nf->real, flags, out_flags);
    f->pMethods = nf->real->pMethods ? &noshm_io : NULL;
    return rc;
}

static pthread_once_t g_noshm_once = PTHREAD_ONCE_INIT;
static bool g_noshm_ok;

static void noshm_install(void)
{
    if (!(g_real = sqlite3_vfs_find(NULL)))
        return;
    g_noshm = *g_real;
    g_noshm.pNext = NULL;
    g_noshm.zName = NOSHM_VFS;
    g_noshm.szOsFile = (int)sizeof(noshm_file_t) + g_real->szOsFile;
    g_noshm.xOpen = n_open;
    g_noshm_ok = sqlite3_vfs_register(&g_noshm, 0) == SQLITE_OK;
}

/* ---- where the store cannot be written ---------------------------------------- */

static bool cannot_write(const char *path)
{
    return access(path, W_OK) != 0 && (errno == EROFS || errno == EACCES || errno == EPERM);
}

/* The directory part of file ("." for a bare name). */
static void dir_of(const char *file, char *out, size_t len)
{
    const char *slash = strrchr(file, '/');
    if (!slash)
        snprintf(out, len, ".");
    else if (slash == file)
        snprintf(out, len, "/");
    else
        snprintf(out, len, "%.*s", (int)(slash - file), file);
}

int store_read_only_place(const char *file, char *what, size_t len)
{
    char dir[4096];
    dir_of(file, dir, sizeof dir);
    if (cannot_write(dir)) {
        int e = errno;
        snprintf(what, len, "its directory %s is read-only (%s)", dir, strerror(e));
        return 1;
    }
    if (cannot_write(file)) {
        int e = errno;
        snprintf(what, len, "the file is read-only (%s)", strerror(e));
        return 1;
    }
    return 0;
}

/* ---- opening ------------------------------------------------------------------- */

static int64_t file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 ? (int64_t)sb.st_size : -1;
}

/* A URI for path with query (mode=ro, immutable=1): every byte that is not plainly
 * safe in a URI path is %-escaped. */
static int make_uri(const char *path, const char *query, char *out, size_t len)
{
    size_t n = (size_t)snprintf(out, len, "file:");
    for (const unsigned char *p = (const unsigned char *)path; *p && n + 4 < len; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') ||
            (*p >= '0' && *p <= '9') || strchr("/-_.~", *p))
            out[n++] = (char)*p;
        else
            n += (size_t)snprintf(out + n, len - n, "%%%02X", *p);
    }
    if (n + strlen(query) + 2 >= len)
        return -1;
    snprintf(out + n, len - n, "?%s", query);
    return 0;
}

/* Opens uri (vfs may be NULL) read-only and reads the schema once, which is when
 * SQLite first needs the wal-index: the SQLite result. */
static int try_open(const char *uri, const char *vfs, sqlite3 **out)
{
    *out = NULL;
    int rc = sqlite3_open_v2(uri, out, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, vfs);
    /* temporary tables and sorts in memory: the no-shm VFS refuses every write */
    if (rc == SQLITE_OK)
        rc = sqlite3_exec(*out, "PRAGMA temp_store = MEMORY", NULL, NULL, NULL);
    if (rc == SQLITE_OK)
        rc = sqlite3_exec(*out, "SELECT count(*) FROM sqlite_schema", NULL, NULL, NULL);
    if (rc != SQLITE_OK) {
        sqlite3_close(*out);
        *out = NULL;
    }
    return rc;
}

int store_open_read_only(store_t *st, const char *file, const char *place, char *err,
                         size_t errlen)
{
    char wal[4096], shm[4096];
    snprintf(wal, sizeof wal, "%s-wal", file);
    snprintf(shm, sizeof shm, "%s-shm", file);
    char query[16] = "mode=ro";
    const char *vfs = NULL;
    if (make_uri(file, query, st->ro_uri, sizeof st->ro_uri) != 0)
        return store_fail(err, errlen, STORE_BAD_INPUT, "cannot open %s: the path is too long",
                          st->path);
    /* Without a -shm, mode=ro is not tried: in a directory this process may write (a
     * store another user owns, in a shared folder) SQLite would make the -shm and
     * -wal as this user's, which the owner's next run then cannot write. */
    int rc = file_size(shm) >= 0 ? try_open(st->ro_uri, NULL, &st->db) : SQLITE_CANTOPEN;
    /* CANTOPEN: no -shm can be made; READONLY: nor a -wal, where there is none */
    if (((rc & 0xff) == SQLITE_CANTOPEN || (rc & 0xff) == SQLITE_READONLY) &&
        file_size(shm) < 0) {
        int64_t wal_bytes = file_size(wal);
        if (wal_bytes <= 0) {
            make_uri(file, "immutable=1", st->ro_uri, sizeof st->ro_uri);
        } else {
            pthread_once(&g_noshm_once, noshm_install);
            if (!g_noshm_ok)
                return store_fail(err, errlen, STORE_ERR, "cannot read %s: %s, and the "
                                  "reader without a wal-index could not be set up",
                                  st->path, place);
            vfs = NOSHM_VFS;
        }
        rc = try_open(st->ro_uri, vfs, &st->db);
        if (rc == SQLITE_OK)
            snprintf(st->warning, sizeof st->warning,
                     "%s is read-only (%s) and has no %s-shm: it is read %s", st->path,
                     place, st->path,
                     vfs ? "with its write-ahead log indexed in this process's memory, "
                           "without the locks that keep a read consistent: a run another "
                           "process writes to it meanwhile may be read half-way"
                         : "from the database file alone (it has no write-ahead log), so "
                           "a run another process writes to it meanwhile is not seen");
    }
    if (rc != SQLITE_OK) {
        if ((rc & 0xff) == SQLITE_NOTADB)
            return store_fail(err, errlen, STORE_BAD_INPUT,
                              "%s is not a database (not an SQLite file)", st->path);
        return store_fail(err, errlen, STORE_BAD_INPUT, "cannot read %s (%s): %s", st->path,
                          place, sqlite3_errstr(rc));
    }
    st->read_only = true;
    snprintf(st->ro_vfs, sizeof st->ro_vfs, "%s", vfs ? vfs : "");
    snprintf(st->ro_place, sizeof st->ro_place, "%s", place);
    return STORE_OK;
}

int store_connect_read_only(const store_t *st, sqlite3 **out, char *err, size_t errlen)
{
    int rc = sqlite3_open_v2(st->ro_uri, out, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI |
                             SQLITE_OPEN_NOMUTEX, st->ro_vfs[0] ? st->ro_vfs : NULL);
    if (rc != SQLITE_OK) {
        rc = store_sqlite_fail(*out, rc, st->path, err, errlen);
        sqlite3_close(*out);
        *out = NULL;
        return rc;
    }
    store_set_busy(*out, NULL);
    sqlite3_exec(*out, "PRAGMA temp_store = MEMORY", NULL, NULL, NULL);
    return STORE_OK;
}

int store_refuse_write(const store_t *st, char *err, size_t errlen)
{
    return store_fail(err, errlen, STORE_BAD_INPUT,
                      "cannot write to the store %s: %s (it can be read: list, show, "
                      "export; a run needs a store it can write)", st->path, st->ro_place);
}
