/* pwm.c — motor outputs on Timers 1 and 4 (see pwm.h). */
#include "pwm.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#define PWM_TOP 4081u /* 2,000,000 / 490 */

static uint16_t written_us[PWM_CHANNELS];

static uint16_t ocr_for(uint16_t pulse_us)
{
    if (pulse_us > PWM_TOP / 2u)
        pulse_us = PWM_TOP / 2u; /* a pulse cannot outlast the period */
    if (pulse_us == 0)
        pulse_us = 1;
    return (uint16_t)(2u * pulse_us - 1u);
}

/* A 16-bit register is written high byte first, through the timer's TEMP byte, and
 * committed with the low byte: no interrupt may write the same timer's 16-bit
 * registers in between (none does; the section is kept atomic all the same). */
static void set_ocr(uint8_t channel, uint16_t ocr)
{
    uint8_t sreg = SREG;
    cli();
    switch (channel) {
    case 0: OCR1B = ocr; break;
    case 1: OCR1A = ocr; break;
    case 2: OCR4C = ocr; break;
    default: OCR4B = ocr; break;
    }
    SREG = sreg;
}

void pwm_init(void)
{
    /* The widths first, while the timers are still in normal mode, where OCR is not
     * buffered and takes the value at once. */
    for (uint8_t i = 0; i < PWM_CHANNELS; i++) {
        written_us[i] = PWM_MIN_US;
        set_ocr(i, ocr_for(PWM_MIN_US));
    }
    /* Non-inverting on A/B (Timer1) and B/C (Timer4), mode 14: WGM 1110. */
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM11);
    TCCR4A = _BV(COM4B1) | _BV(COM4C1) | _BV(WGM41);
    TCCR1B = _BV(WGM13) | _BV(WGM12); /* mode set, clock still stopped */
    TCCR4B = _BV(WGM43) | _BV(WGM42);
    ICR1 = ICR4 = PWM_TOP;
    TCNT1 = TCNT4 = 0;
    DDRB |= _BV(PB5) | _BV(PB6);
    DDRH |= _BV(PH4) | _BV(PH5);
    /* Start both within a few cycles of each other, so the two timers' periods begin
     * together. */
    TCCR4B |= _BV(CS41);
    TCCR1B |= _BV(CS11);
}

void pwm_write_us(uint8_t channel, uint16_t pulse_us)
{
    if (channel >= PWM_CHANNELS)
        return;
    written_us[channel] = pulse_us;
    set_ocr(channel, ocr_for(pulse_us));
}

void pwm_write_all_us(const uint16_t pulse_us[PWM_CHANNELS])
{
    for (uint8_t i = 0; i < PWM_CHANNELS; i++)
        pwm_write_us(i, pulse_us[i]);
}

uint16_t pwm_read_us(uint8_t channel)
{
    return channel < PWM_CHANNELS ? written_us[channel] : 0;
}
