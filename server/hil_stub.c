/* hil_stub.c — stands in for the HIL runner until it lands (branch link replaces this
 * file; mk/exp.mk leaves it out of the build as soon as another file in server/ defines
 * hil_execute). Board specs are checked for syntax so bad input is still refused. */
#include "hil.h"

#include <stdio.h>
#include <string.h>

int hil_board_spec_check(const char *spec, char *err, size_t errlen)
{
    if (strcmp(spec, "virtual") == 0 || (strncmp(spec, "serial:/", 8) == 0 && spec[8]) ||
        (strncmp(spec, "tcp:", 4) == 0 && strchr(spec + 4, ':')))
        return 0;
    snprintf(err, errlen,
             "unknown board '%s' (use none, virtual, serial:/dev/PATH[@BAUD] or tcp:HOST:PORT)",
             spec);
    return -1;
}

int hil_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                experiment_result_t *result)
{
    (void)sinks;
    memset(result, 0, sizeof *result);
    result->status = EXP_FAILED;
    snprintf(result->reason, sizeof result->reason, "board %.200s not supported yet", req->board);
    return -1;
}
