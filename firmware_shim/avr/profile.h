/* profile.h — region markers for the cycle benchmarks (HIL_PROFILE builds only).
 *
 * The profile ELF writes a region number to PORTK whenever it enters a region; the
 * vboard (--marks) reports each write with its exact cycle, and tests/bench sums the
 * time spent in each. Interrupt handlers save the region they interrupted and restore
 * it, so ISR time is counted apart. Normal builds compile all of this to nothing: on a
 * real APM 2.6, PORTK is the analog input header and must not be driven. */
#ifndef PROFILE_H
#define PROFILE_H

enum profile_region {
    PROF_IDLE = 0,      /* the main loop found nothing to do */
    PROF_FLIGHT = 1,    /* flight_step and flight_tick after a sensor frame */
    PROF_LINK = 2,      /* parsing, dispatching and encoding MAVLink */
    PROF_ISR = 3,       /* any interrupt handler */
    PROF_PWM_WRITE = 4, /* a pulse marking the moment new widths are written */
    PROF_ESTIMATE = 5,  /* stage regions, used by the stage benchmark */
    PROF_CONTROL = 6,
    PROF_MIX = 7,
    PROF_SUPERVISE = 8,
    PROF_PARSE = 9,
    PROF_DECODE = 10,
    PROF_ENCODE = 11,
    PROF_STEP = 12,
    PROF_DONE = 0xFF
};

#ifdef HIL_PROFILE
#include <avr/io.h>
#define PROF_INIT() do { DDRK = 0xFF; PORTK = PROF_IDLE; } while (0)
#define PROF_SET(r) (PORTK = (uint8_t)(r))
#define PROF_ISR_ENTER() uint8_t prof_saved_ = PORTK; PORTK = PROF_ISR
#define PROF_ISR_EXIT() (PORTK = prof_saved_)
#else
#define PROF_INIT() ((void)0)
#define PROF_SET(r) ((void)0)
#define PROF_ISR_ENTER() ((void)0)
#define PROF_ISR_EXIT() ((void)0)
#endif

#endif
