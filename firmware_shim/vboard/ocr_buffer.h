/* ocr_buffer.h — the output-compare double buffer of the ATmega2560's 16-bit timers,
 * which simavr 1.6 does not have.
 *
 * On the chip, in fast PWM mode 14 a write to OCRnx goes to a buffer that the timer
 * copies into the compare register at BOTTOM (datasheet, Table 17-2 "Update of OCRnx
 * at BOTTOM"), so a pulse always carries one whole width. simavr applies the write at
 * once and re-times the compare within the running period: a shorter width written
 * while the pulse is still high (but past the new width) stretches that pulse over the
 * period, and a longer one written after the pulse ended starts a runt pulse mid-period.
 * This module sits in front of simavr's OCR write handlers of Timers 1 and 4 (the
 * motor outputs) and does what the chip does: a 16-bit write goes through the timer's
 * TEMP byte (high byte first, committed with the low byte), and while the timer runs
 * in fast PWM the committed value waits for the next BOTTOM, where it reaches
 * simavr's timer a cycle or a few later (between instructions), before any pin edge
 * of the new period but its rise. In any other mode, or with the clock stopped, the
 * write goes through at once, as on the chip. */
#ifndef VBOARD_OCR_BUFFER_H
#define VBOARD_OCR_BUFFER_H

#include <simavr/sim_avr.h>

/* on_write(ctx, timer '1' or '4', comparator 0..2 (A..C), value, cycle): each 16-bit
 * OCR write the firmware commits, at the cycle of its low byte. */
typedef void (*ocr_write_fn)(void *ctx, char timer, int comp, uint16_t value,
                             avr_cycle_count_t cycle);

typedef struct ocr_buffer ocr_buffer_t;

ocr_buffer_t *ocr_buffer_attach(avr_t *avr, ocr_write_fn on_write, void *ctx);
void ocr_buffer_free(ocr_buffer_t *b);

#endif
