/* flaky_dns.c — an LD_PRELOAD shim for test_cli_queue_device.sh: getaddrinfo of
 * "flaky.example" resolves as 127.0.0.1, but fails (EAI_AGAIN: a lookup that failed
 * for a moment) while the file $FLAKY_DNS_FAIL_FILE exists. Every other name goes to
 * the real getaddrinfo. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <netdb.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef int (*gai_fn)(const char *, const char *, const struct addrinfo *, struct addrinfo **);

int getaddrinfo(const char *node, const char *service, const struct addrinfo *hints,
                struct addrinfo **res)
{
    gai_fn real = (gai_fn)dlsym(RTLD_NEXT, "getaddrinfo");
    if (node && !strcmp(node, "flaky.example")) {
        const char *fail = getenv("FLAKY_DNS_FAIL_FILE");
        if (fail && access(fail, F_OK) == 0)
            return EAI_AGAIN;
        node = "127.0.0.1";
    }
    return real(node, service, hints, res);
}
