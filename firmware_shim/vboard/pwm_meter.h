/* pwm_meter.h — the motor pulse widths as an ESC would measure them.
 *
 * Listens to the pin IRQs of the four APM 2.6 motor outputs (CH1 PB6, CH2 PB5,
 * CH3 PH5, CH4 PH4) and times each high pulse from its rising to its falling edge in
 * CPU cycles. Every pulse counts, from one timer tick to more than a whole period:
 * nothing is filtered, so a glitch on the pins (a stretched or a runt pulse) shows as
 * the width it is (a width near the 2,041 µs period is a real width: ESCs take up to
 * 2,000 µs). The OCR double buffer that the vboard adds to simavr (ocr_buffer.h) is
 * what keeps the simulated pins free of such glitches, as the chip's own does. */
#ifndef PWM_METER_H
#define PWM_METER_H

#include <simavr/sim_avr.h>
#include <stdbool.h>
#include <stdint.h>

#define PWM_CHANNELS 4

typedef struct pwm_channel {
    avr_cycle_count_t rise_cycle;      /* of the pulse in progress, 0 if none */
    avr_cycle_count_t last_rise_cycle; /* of the last accepted pulse */
    uint32_t width_cycles;             /* of the last accepted pulse, 0 if none */
    uint32_t period_cycles;            /* rise to rise of the last two pulses, 0 if none */
    uint32_t reported_cycles;          /* width last reported as a change */
    uint64_t pulses;
} pwm_channel_t;

typedef struct pwm_meter pwm_meter_t;

/* on_change(ctx, channel 0..3, rise cycle, width in cycles) on a new width. */
typedef void (*pwm_change_fn)(void *ctx, int channel, avr_cycle_count_t rise_cycle,
                              uint32_t width_cycles);

pwm_meter_t *pwm_meter_attach(avr_t *avr, pwm_change_fn on_change, void *ctx);
const pwm_channel_t *pwm_meter_channel(const pwm_meter_t *m, int channel);
void pwm_meter_free(pwm_meter_t *m);

#endif
