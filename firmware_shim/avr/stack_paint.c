/* stack_paint.c — paint free SRAM at reset and measure what is left (see .h). */
#include "stack_paint.h"

#include <avr/io.h>

extern uint8_t _end;          /* end of .bss, from the linker */
extern uint8_t __stack;       /* RAMEND */

/* .init3 runs after the runtime has set SP and cleared r1 but before .data and .bss are
 * initialised (they are written afterwards): naked, no calls, so nothing is on the stack. */
void stack_paint(void) __attribute__((naked, used, section(".init3")));
void stack_paint(void)
{
    uint8_t *p = &_end;
    while (p <= &__stack)
        *p++ = STACK_PAINT_BYTE;
}

uint16_t stack_free_bytes(void)
{
    const uint8_t *p = &_end;
    uint16_t n = 0;
    while (p <= &__stack && *p == STACK_PAINT_BYTE) {
        p++;
        n++;
    }
    return n;
}
