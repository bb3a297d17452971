/* board_check_stub.c — stands in for `hilbench board check` until the HIL runner's
 * version lands (mk/exp.mk leaves this file out once another file defines
 * board_check_main). */
#include "board_check.h"

#include <stdio.h>

int board_check_main(int argc, char **argv)
{
    fprintf(stderr, "hilbench: board check %s: not supported yet in this build\n",
            argc > 1 ? argv[1] : "");
    return 1;
}
