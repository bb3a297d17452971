/* bench_mavlink_avr_main.c — the smallest AVR program that uses all of the codec.
 *
 * Built twice for the ATmega2560 (mk/codec.mk): with WITH_CODEC=1 it encodes every
 * message of the table into one frame buffer and feeds a parser byte by byte,
 * decoding whatever arrives; with WITH_CODEC=0 it keeps the same skeleton without
 * the codec. avr-size of the difference is what the codec adds to a firmware image
 * (tests/bench/bench_mavlink_avr.sh). Volatile I/O keeps the compiler from dropping
 * any of it. Never run; only measured. */
#include <stdint.h>

#if WITH_CODEC
#include "mavlink/mavlink.h"

static mavlink_parser_t parser;                  /* the one parser */
static uint8_t frame_buf[MAVLINK_MAX_FRAME_LEN]; /* the one send buffer */
static union {
    uint8_t bytes[1];
#define MAVLINK_PROBE_MEMBER_(NAME, name, id, crc) mavlink_##name##_t name;
    MAVLINK_MESSAGES(MAVLINK_PROBE_MEMBER_)
} msg;
#endif

volatile uint8_t probe_in;
volatile uint8_t probe_out;

int main(void)
{
#if WITH_CODEC
    mavlink_sender_t tx = {1, 1, 1, 0};
    mavlink_parser_init(&parser);
    for (;;) {
        tx.version = probe_in & 1 ? 2 : 1;
        for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
            mavlink_msg_info_t info;
            mavlink_msg_info_at(m, &info);
            uint8_t n = (uint8_t)mavlink_encode(&tx, info.msgid, &msg, frame_buf);
            for (uint8_t i = 0; i < n; i++)
                probe_out = frame_buf[i];
        }
        const mavlink_frame_t *f = mavlink_parse_byte(&parser, probe_in);
        if (f && mavlink_decode(f, f->msgid, &msg))
            probe_out = msg.bytes[0];
    }
#else
    for (;;)
        probe_out = probe_in;
#endif
}
