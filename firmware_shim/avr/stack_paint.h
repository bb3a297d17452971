/* stack_paint.h — how much SRAM the firmware has never touched.
 *
 * At reset, before the C runtime runs, everything between the end of .bss and the
 * stack pointer is filled with 0xC5. Whatever is still 0xC5 above .bss later is SRAM
 * that neither the stack nor anything else ever reached: the high-water mark. */
#ifndef STACK_PAINT_H
#define STACK_PAINT_H

#include <stdint.h>

#define STACK_PAINT_BYTE 0xC5

uint16_t stack_free_bytes(void); /* never-touched bytes between .bss and the stack */

#endif
