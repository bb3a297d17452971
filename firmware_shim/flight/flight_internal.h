/* flight_internal.h — what the flight stages tell each other that callers never need.
 *
 * A note for the AVR build: avr-gcc 5.4 (Debian's) has miscompiled code here that
 * reached deep into flight_t through one pointer (a field over 63 bytes in, a reload
 * clobbered Z; flight_arm crashed on simavr). Helpers that take the sub-struct they
 * work on keep the offsets small; tests/bench/flight_cycles runs every path on simavr
 * to catch a recurrence. */
#ifndef FLIGHT_INTERNAL_H
#define FLIGHT_INTERNAL_H

#include "flight.h"

/* flight_step's sensor-time check: a gap in the frames' own clock longer than the
 * failsafe timeout (frames lost on the link) fails safe too. */
void flight_supervise_gap(flight_t *f, uint32_t gap_us);

/* The first frame's controller and mixer, if they are still to run (flight.c). */
void flight_run_deferred(flight_t *f);

/* Arming: the altitude here is the new zero (flight_estimator.c). */
void flight_altest_zero(flight_altest_t *e);

#endif
