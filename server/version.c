/* version.c — the version string compiled in by mk/exp.mk (-DHILBENCH_VERSION), or a
 * fallback when the build had no git. */
#include "version.h"

#ifndef HILBENCH_VERSION
#define HILBENCH_VERSION "0.1.0-unknown"
#endif

const char *hilbench_version(void)
{
    return HILBENCH_VERSION;
}
