/* fuzz_mavlink.c — libFuzzer target for the parser and the payload unpacker.
 *
 * Any input goes through fuzz_check_input() (fuzz_checks.h); a violated expectation
 * aborts, which libFuzzer reports as a crash like any sanitizer finding. */
#include <stdlib.h>

#include "fuzz_checks.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!fuzz_check_input(data, size))
        abort();
    return 0;
}
