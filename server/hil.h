/* hil.h — the HIL runner's entry points, called by experiment.c for every board but
 * `none`. Owner: the HIL runner (branch link), which implements them on the run
 * context (run.h); until it lands, hil_stub.c answers "not supported yet". */
#ifndef HILBENCH_HIL_H
#define HILBENCH_HIL_H

#include <stddef.h>

#include "experiment.h"

/* The most ARM_MIN_FRAMES a board can be given. Its arming check counts the frames
 * that reached it in the 100 ms before the arm command; the set-up sends the command
 * behind a burst of this many frames back to back (hil.c), and at the APM's 115200
 * baud (the virtual board's too) 100 ms carries about 15 of the 72-byte frames: more
 * (the table allows 16, which board `none` can be given) would never arm. */
#define HIL_ARM_MAX_FRAMES 14

/* Is spec a board this build can name (virtual, serial:PATH[@BAUD], tcp:HOST:PORT)?
 * Syntax only, nothing is opened. Returns 0, or -1 with a one-line reason. */
int hil_board_spec_check(const char *spec, char *err, size_t errlen);

/* Run a validated request on its board (req->board != "none"): same contract as
 * experiment_execute (sinks, result, 0 = done). */
int hil_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                experiment_result_t *result);

#endif
