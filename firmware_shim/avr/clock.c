/* clock.c — Timer5 time base (see clock.h). */
#include "clock.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "profile.h"

static volatile uint16_t overflows; /* high 16 bits of a 32-bit count of 0.5 µs ticks */
static volatile uint16_t ms_high;   /* overflows of `overflows`, for 71+ minute uptimes */

ISR(TIMER5_OVF_vect)
{
    PROF_ISR_ENTER();
    if (++overflows == 0)
        ms_high++;
    PROF_ISR_EXIT();
}

void clock_init(void)
{
    TCCR5A = 0;
    TCCR5B = _BV(CS51); /* normal mode, clk/8 */
    TCNT5 = 0;
    TIFR5 = _BV(TOV5);
    TIMSK5 = _BV(TOIE5);
}

/* Ticks of 0.5 µs as 48 bits; an overflow pending while interrupts are off counts. */
static uint64_t ticks(void)
{
    uint8_t sreg = SREG;
    cli();
    uint16_t hi = overflows, top = ms_high;
    uint16_t lo = TCNT5;
    if ((TIFR5 & _BV(TOV5)) && lo < 0x8000u) {
        if (++hi == 0)
            top++;
    }
    SREG = sreg;
    return ((uint64_t)top << 32) | ((uint32_t)hi << 16) | lo;
}

uint32_t clock_us(void) { return (uint32_t)(ticks() >> 1); }

/* 16-tick units keep the division 32-bit (cheap on the AVR) for 9.5 hours. */
uint32_t clock_ms(void) { return (uint32_t)(ticks() >> 4) / 125u; }
