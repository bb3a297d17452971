/* pwm.h — the four motor outputs of the APM 2.6, as ESC pulses at 490 Hz.
 *
 * CH1 OC1B/PB6, CH2 OC1A/PB5, CH3 OC4C/PH5, CH4 OC4B/PH4. Timers 1 and 4 run fast
 * PWM mode 14 (ICR as TOP) at clk/8, so a tick is 0.5 µs, ICR = 4081 gives 490 Hz, and
 * a pulse of w µs is OCR = 2w - 1. New widths are copied into the OCRs from the
 * Timer1 overflow interrupt, at the start of a period: the hardware double-buffers
 * OCR in this mode anyway, simavr does not, and a mid-period write there could miss a
 * compare match and stretch one pulse over a whole period. */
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
