/* pwm.h — the four motor outputs of the APM 2.6, as ESC pulses at 490 Hz.
 *
 * CH1 OC1B/PB6, CH2 OC1A/PB5, CH3 OC4C/PH5, CH4 OC4B/PH4. Timers 1 and 4 run fast
 * PWM mode 14 (ICR as TOP) at clk/8, so a tick is 0.5 µs, ICR = 4081 gives 490 Hz, and
 * a pulse of w µs is OCR = 2w - 1. A new width is written straight into the OCR from
 * the control step. In mode 14 the chip double-buffers OCR and copies it into the
 * compare unit at BOTTOM (ATmega2560 datasheet, Table 17-2), so the write never cuts
 * or stretches a pulse, and the first pulse that carries it starts at the next BOTTOM,
 * 0 to 2.04 ms after the write. (Copying from the overflow interrupt, as an earlier
 * version did, is always late on the chip: TOV is set at TOP and the buffer is copied
 * at BOTTOM one tick, 8 cycles, later, before the interrupt can get to the write, so
 * the width waited a whole extra period, 2.04 to 4.08 ms from the control step.)
 * simavr 1.6 has no OCR buffer; the virtual board adds the chip's
 * (firmware_shim/vboard/ocr_buffer.h). */
#ifndef PWM_H
#define PWM_H

#include <stdint.h>

#define PWM_CHANNELS 4
#define PWM_MIN_US 1000u /* what every output shows at boot and when disarmed */
#define PWM_MAX_US 2000u

void pwm_init(void);                           /* all outputs at PWM_MIN_US */
void pwm_write_us(uint8_t channel, uint16_t pulse_us); /* channel 0..3 */
void pwm_write_all_us(const uint16_t pulse_us[PWM_CHANNELS]);
uint16_t pwm_read_us(uint8_t channel);         /* what was last written */

#endif
