/* serve_stub.c — stands in for `hilbench serve` until server/serve.c lands (mk/exp.mk
 * leaves this file out once another file defines serve_main). */
#include "serve.h"

#include <stdio.h>

int serve_main(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    fprintf(stderr, "hilbench: serve: not supported yet in this build\n");
    return 1;
}
