/* pwm.c — motor outputs on Timers 1 and 4 (see pwm.h). */
#include "pwm.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "profile.h"

#define PWM_TOP 4081u /* 2,000,000 / 490 */

static volatile uint16_t pending_ocr[PWM_CHANNELS];
static uint16_t written_us[PWM_CHANNELS];

static uint16_t ocr_for(uint16_t pulse_us)
{
    if (pulse_us > PWM_TOP / 2u)
        pulse_us = PWM_TOP / 2u; /* a pulse cannot outlast the period */
    if (pulse_us == 0)
        pulse_us = 1;
    return (uint16_t)(2u * pulse_us - 1u);
}

/* simavr 1.6 notices an OCR change only when its low byte changes (a 16-bit write
 * commits the high byte after it compares), so 1999 -> 2511 (both 0x..CF) would never
 * reach its pin. Writing v ^ 1 first makes the last write always change the low byte.
 * On the chip the OCRs are double-buffered in mode 14, so the pin never sees v ^ 1. */
#define SET_OCR(reg, v) do { reg = (uint16_t)((v) ^ 1u); reg = (v); } while (0)

ISR(TIMER1_OVF_vect)
{
    PROF_ISR_ENTER();
    SET_OCR(OCR1B, pending_ocr[0]);
    SET_OCR(OCR1A, pending_ocr[1]);
    SET_OCR(OCR4C, pending_ocr[2]);
    SET_OCR(OCR4B, pending_ocr[3]);
    TIMSK1 &= (uint8_t)~_BV(TOIE1); /* nothing more to copy until the next write */
    PROF_ISR_EXIT();
}

void pwm_init(void)
{
    for (uint8_t i = 0; i < PWM_CHANNELS; i++) {
        written_us[i] = PWM_MIN_US;
        pending_ocr[i] = ocr_for(PWM_MIN_US);
    }
    /* Non-inverting on A/B (Timer1) and B/C (Timer4), mode 14: WGM 1110. */
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM11);
    TCCR4A = _BV(COM4B1) | _BV(COM4C1) | _BV(WGM41);
    TCCR1B = _BV(WGM13) | _BV(WGM12); /* mode set, clock still stopped */
    TCCR4B = _BV(WGM43) | _BV(WGM42);
    ICR1 = ICR4 = PWM_TOP;
    TCNT1 = TCNT4 = 0;
    OCR1B = OCR1A = OCR4C = OCR4B = ocr_for(PWM_MIN_US);
    DDRB |= _BV(PB5) | _BV(PB6);
    DDRH |= _BV(PH4) | _BV(PH5);
    /* Start both within a few cycles of each other, so the overflow of Timer1 is also
     * the start of Timer4's period. */
    TCCR4B |= _BV(CS41);
    TCCR1B |= _BV(CS11);
}

void pwm_write_us(uint8_t channel, uint16_t pulse_us)
{
    if (channel >= PWM_CHANNELS)
        return;
    written_us[channel] = pulse_us;
    uint16_t ocr = ocr_for(pulse_us);
    uint8_t sreg = SREG;
    cli();
    pending_ocr[channel] = ocr;
    TIMSK1 |= _BV(TOIE1);
    SREG = sreg;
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
