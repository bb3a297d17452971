/* mhd_lazy.c — libmicrohttpd, loaded when the daemon first calls it.
 *
 * Only `serve` uses the HTTP library, but a program linked with it loads it, GnuTLS
 * and the eight libraries GnuTLS needs (p11-kit, nettle, gmp, ...) and runs their
 * constructors at every start: 4-7 ms of each `hilbench sim` or `hilbench list`, a
 * tenth of the 60 s hover benchmark. So build/hilbench is linked with --as-needed
 * (mk/exp.mk) and these definitions of the functions the server calls, with
 * <microhttpd.h>'s prototypes, stand in for the library's: the first call opens
 * libmicrohttpd with dlopen and each call forwards to the library's own function.
 * tests/cli/test_cli_lazy_http.sh checks that hilbench does not need the library at
 * start and still serves. A function the server starts to use and that is missing
 * here links from -lmicrohttpd as before, and that test then fails.
 *
 * If the library cannot be loaded, MHD_start_daemon says why on stderr and returns
 * NULL, as it does when it cannot listen; nothing else is called without a daemon. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>

#include <microhttpd.h>

#define MHD_SONAME "libmicrohttpd.so.12"

/* One pointer per function, named as the function. */
#define MHD_LAZY_FUNCS(X)                                                           \
    X(MHD_start_daemon_va) X(MHD_stop_daemon) X(MHD_queue_response)                 \
    X(MHD_suspend_connection) X(MHD_resume_connection) X(MHD_get_connection_values) \
    X(MHD_lookup_connection_value) X(MHD_create_response_from_buffer)               \
    X(MHD_create_response_from_callback) X(MHD_create_response_from_fd)             \
    X(MHD_create_response_from_pipe) X(MHD_add_response_header)                     \
    X(MHD_destroy_response) X(MHD_get_connection_info)

static struct {
#define MHD_LAZY_FIELD(name) __typeof__(name) *name;
    MHD_LAZY_FUNCS(MHD_LAZY_FIELD)
} lib;
static int lib_ok;
static pthread_once_t lib_once = PTHREAD_ONCE_INIT;

static void lib_load(void)
{
    void *h = dlopen(MHD_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "hilbench: cannot load the HTTP library: %s\n", dlerror());
        return;
    }
#define MHD_LAZY_SYM(name)                                                          \
    if (!(*(void **)&lib.name = dlsym(h, #name))) {                                 \
        fprintf(stderr, "hilbench: %s has no %s\n", MHD_SONAME, #name);             \
        return;                                                                     \
    }
    MHD_LAZY_FUNCS(MHD_LAZY_SYM)
    lib_ok = 1;
}

static int loaded(void)
{
    pthread_once(&lib_once, lib_load);
    return lib_ok;
}

struct MHD_Daemon *MHD_start_daemon(unsigned int flags, uint16_t port,
                                    MHD_AcceptPolicyCallback apc, void *apc_cls,
                                    MHD_AccessHandlerCallback dh, void *dh_cls, ...)
{
    if (!loaded())
        return NULL;
    va_list ap;
    va_start(ap, dh_cls);
    struct MHD_Daemon *d = lib.MHD_start_daemon_va(flags, port, apc, apc_cls, dh, dh_cls, ap);
    va_end(ap);
    return d;
}

struct MHD_Daemon *MHD_start_daemon_va(unsigned int flags, uint16_t port,
                                       MHD_AcceptPolicyCallback apc, void *apc_cls,
                                       MHD_AccessHandlerCallback dh, void *dh_cls,
                                       va_list ap)
{
    return loaded() ? lib.MHD_start_daemon_va(flags, port, apc, apc_cls, dh, dh_cls, ap)
                    : NULL;
}

/* The rest are only reached through a daemon, so the library is there. */
void MHD_stop_daemon(struct MHD_Daemon *daemon)
{
    if (loaded())
        lib.MHD_stop_daemon(daemon);
}

enum MHD_Result MHD_queue_response(struct MHD_Connection *connection,
                                   unsigned int status_code, struct MHD_Response *response)
{
    return loaded() ? lib.MHD_queue_response(connection, status_code, response) : MHD_NO;
}

void MHD_suspend_connection(struct MHD_Connection *connection)
{
    if (loaded())
        lib.MHD_suspend_connection(connection);
}

void MHD_resume_connection(struct MHD_Connection *connection)
{
    if (loaded())
        lib.MHD_resume_connection(connection);
}

int MHD_get_connection_values(struct MHD_Connection *connection, enum MHD_ValueKind kind,
                              MHD_KeyValueIterator iterator, void *iterator_cls)
{
    return loaded() ? lib.MHD_get_connection_values(connection, kind, iterator, iterator_cls)
                    : 0;
}

/* Variadic in the header, but no connection info type of libmicrohttpd 0.9 reads an
 * argument after info_type (the server asks only for the client address). */
const union MHD_ConnectionInfo *MHD_get_connection_info(struct MHD_Connection *connection,
                                                        enum MHD_ConnectionInfoType info_type,
                                                        ...)
{
    return loaded() ? lib.MHD_get_connection_info(connection, info_type) : NULL;
}

const char *MHD_lookup_connection_value(struct MHD_Connection *connection,
                                        enum MHD_ValueKind kind, const char *key)
{
    return loaded() ? lib.MHD_lookup_connection_value(connection, kind, key) : NULL;
}

struct MHD_Response *MHD_create_response_from_buffer(size_t size, void *buffer,
                                                     enum MHD_ResponseMemoryMode mode)
{
    return loaded() ? lib.MHD_create_response_from_buffer(size, buffer, mode) : NULL;
}

struct MHD_Response *MHD_create_response_from_callback(uint64_t size, size_t block_size,
                                                       MHD_ContentReaderCallback crc,
                                                       void *crc_cls,
                                                       MHD_ContentReaderFreeCallback crfc)
{
    return loaded() ? lib.MHD_create_response_from_callback(size, block_size, crc, crc_cls,
                                                            crfc)
                    : NULL;
}

struct MHD_Response *MHD_create_response_from_fd(size_t size, int fd)
{
    return loaded() ? lib.MHD_create_response_from_fd(size, fd) : NULL;
}

struct MHD_Response *MHD_create_response_from_pipe(int fd)
{
    return loaded() ? lib.MHD_create_response_from_pipe(fd) : NULL;
}

enum MHD_Result MHD_add_response_header(struct MHD_Response *response, const char *header,
                                        const char *content)
{
    return loaded() ? lib.MHD_add_response_header(response, header, content) : MHD_NO;
}

void MHD_destroy_response(struct MHD_Response *response)
{
    if (loaded())
        lib.MHD_destroy_response(response);
}
