/* avr_codec_check.c — the codec built for the ATmega2560 against the host build.
 *
 * The codec is one source compiled twice; this test proves both builds agree. It runs
 * build/avr/codec_vectors.elf (avr_codec_main.c, avr-gcc -Os) on simavr, collects
 * the frames it encodes and the payloads it decodes, and compares them byte for byte
 * with the same workload (avr_codec_vectors.h) run by the host build: every message,
 * v1 and v2, zero and pseudo-random values. This covers what only the AVR build does:
 * tables read from flash with pgm_read, avr-libc's CRC, 8-bit int and 32-bit double
 * arithmetic. Prints "N passed, N failed" last. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sim_avr.h>
#include <sim_elf.h>

#include "avr_codec_vectors.h"
#include "check.h"

#define GPIOR0_ADDR 0x3E /* data-space addresses on the ATmega2560 */
#define GPIOR1_ADDR 0x4A
#define GPIOR2_ADDR 0x4B
#define CAP (1 << 16)

typedef struct {
    uint8_t bytes[CAP];
    size_t n;
} stream_t;

static stream_t avr_frames, avr_decoded, host_frames, host_decoded;
static int avr_done;

static void push(stream_t *s, uint8_t b)
{
    if (s->n < CAP)
        s->bytes[s->n] = b;
    s->n++;
}

static void on_write(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)avr;
    (void)param;
    if (addr == GPIOR1_ADDR)
        push(&avr_frames, v);
    else if (addr == GPIOR2_ADDR)
        push(&avr_decoded, v);
    else if (addr == GPIOR0_ADDR && v == 1)
        avr_done = 1;
}

static void host_frame(uint8_t b)
{
    push(&host_frames, b);
}

static void host_dec(uint8_t b)
{
    push(&host_decoded, b);
}

static int run_avr(const char *path)
{
    static elf_firmware_t fw;
    if (elf_read_firmware(path, &fw))
        return -1;
    avr_t *avr = avr_make_mcu_by_name("atmega2560");
    if (!avr)
        return -1;
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr_register_io_write(avr, GPIOR0_ADDR, on_write, NULL);
    avr_register_io_write(avr, GPIOR1_ADDR, on_write, NULL);
    avr_register_io_write(avr, GPIOR2_ADDR, on_write, NULL);
    for (long i = 0; i < 400000000L && !avr_done; i++) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed)
            break;
    }
    return avr_done ? 0 : -1;
}

static size_t first_difference(const stream_t *a, const stream_t *b)
{
    size_t n = a->n < b->n ? a->n : b->n;
    for (size_t i = 0; i < n && i < CAP; i++)
        if (a->bytes[i] != b->bytes[i])
            return i;
    return n;
}

int main(int argc, char **argv)
{
    const char *elf = argc > 1 ? argv[1] : "build/avr/codec_vectors.elf";
    CHECK(run_avr(elf) == 0, "%s ran to its end marker on simavr", elf);
    uint16_t delivered = vectors_run(host_frame, host_dec);
    unsigned expected = mavlink_msg_count() * 2u * 4u;
    CHECK(delivered == expected, "host delivered %u of %u frames", delivered, expected);
    /* the AVR's decoded stream ends with its own delivered count */
    CHECK(avr_decoded.n >= 2, "AVR decoded stream present");
    uint16_t avr_delivered = 0;
    if (avr_decoded.n >= 2) {
        avr_delivered = (uint16_t)(avr_decoded.bytes[avr_decoded.n - 2] |
                                   avr_decoded.bytes[avr_decoded.n - 1] << 8);
        avr_decoded.n -= 2;
    }
    CHECK(avr_delivered == expected, "AVR delivered %u of %u frames", avr_delivered, expected);
    CHECK(avr_frames.n == host_frames.n && first_difference(&avr_frames, &host_frames) == host_frames.n,
          "AVR frames (%zu bytes) equal host frames (%zu bytes), first difference at %zu",
          avr_frames.n, host_frames.n, first_difference(&avr_frames, &host_frames));
    CHECK(avr_decoded.n == host_decoded.n &&
              first_difference(&avr_decoded, &host_decoded) == host_decoded.n,
          "AVR decoded payloads (%zu bytes) equal host's (%zu bytes), first difference at %zu",
          avr_decoded.n, host_decoded.n, first_difference(&avr_decoded, &host_decoded));
    printf("avr-codec: %u frames, %zu frame bytes and %zu decoded bytes compared, AVR vs host\n",
           expected, host_frames.n, host_decoded.n);
    return check_summary();
}
