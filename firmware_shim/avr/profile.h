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
    PROF_FLIGHT = 1,    /* entering flight_step (the stage hooks take over at once) */
    PROF_LINK = 2,      /* dispatching MAVLink frames, commands, parameters */
    PROF_ISR = 3,       /* any interrupt handler */
    PROF_POLL = 4,      /* board_poll: failsafe tick, heartbeat, queued replies */
    PROF_PARSE = 5,     /* mavlink_parse_byte */
    PROF_DECODE = 6,    /* decoding a HIL_SENSOR payload */
    PROF_ENCODE = 7,    /* encoding and queueing the SERVO_OUTPUT_RAW answer */
    /* 20..24: FLIGHT_STAGE_HOOK(0..4) inside flight_step (see mk/firmware.mk):
     * 20 dt + estimator, 21 controller, 22 mixer, 23 supervisor, 24 flight_tick */
    PROF_STAGE_BASE = 20,
    PROF_PWM_WRITE = 40 /* 40 + channel: the moment a new width is handed to the timer */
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
