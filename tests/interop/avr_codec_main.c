/* avr_codec_main.c — the codec's shared workload on the ATmega2560, for simavr.
 *
 * Runs vectors_run() (avr_codec_vectors.h) and writes its two byte streams to the
 * general-purpose I/O registers GPIOR1 (frames) and GPIOR2 (decoded payloads), where
 * the host checker (avr_codec_check.c) collects them; GPIOR0 = 1 marks the end, after
 * the delivered-frame count (low byte, high byte) on GPIOR2. Then cli; sleep. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "avr_codec_vectors.h"

static void emit_frame(uint8_t b)
{
    GPIOR1 = b;
}

static void emit_decoded(uint8_t b)
{
    GPIOR2 = b;
}

int main(void)
{
    uint16_t delivered = vectors_run(emit_frame, emit_decoded);
    GPIOR2 = (uint8_t)delivered;
    GPIOR2 = (uint8_t)(delivered >> 8);
    GPIOR0 = 1;
    cli();
    sleep_mode();
    for (;;) {
    }
}
