/* main.c — placeholder entry point until the CLI lands (issue 2). */
#include <stdio.h>
int main(void)
{
    fprintf(stderr, "hilbench: not built yet\n");
    return 2;
}
