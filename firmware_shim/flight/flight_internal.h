/* flight_internal.h — what the flight stages tell each other that callers never need. */
#ifndef FLIGHT_INTERNAL_H
#define FLIGHT_INTERNAL_H

#include "flight.h"

/* flight_step's sensor-time check: a gap in the frames' own clock longer than the
 * failsafe timeout (frames lost on the link) fails safe too. */
void flight_supervise_gap(flight_t *f, uint32_t gap_us);

#endif
