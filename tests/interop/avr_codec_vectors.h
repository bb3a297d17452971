/* avr_codec_vectors.h — one deterministic workload for the codec, run on both targets.
 *
 * Included by the ATmega2560 program (avr_codec_main.c, run on simavr) and by the
 * host checker (avr_codec_check.c), so the same source produces both byte streams:
 * for every message, v1 and v2, four value sets (all zeros, then pseudo-random
 * payload bytes), the encoded frame goes to emit_frame; then the frame is parsed
 * back, decoded, re-packed, and the frame's version, length and full payload go to
 * emit_decoded. The host checks the AVR's streams byte for byte against its own. */
#ifndef AVR_CODEC_VECTORS_H
#define AVR_CODEC_VECTORS_H

#include <stdint.h>
#include <string.h>

#include "mavlink/mavlink.h"

static uint32_t vectors_rng;

static uint8_t vectors_rnd8(void)
{
    vectors_rng = vectors_rng * 1664525u + 1013904223u;
    return (uint8_t)(vectors_rng >> 24);
}

static mavlink_parser_t vectors_parser;
static uint8_t vectors_frame[MAVLINK_MAX_FRAME_LEN];
static uint8_t vectors_payload[MAVLINK_MAX_PAYLOAD_LEN];
static union {
    uint64_t align;
    uint8_t bytes[96];
} vectors_msg;

/* Returns the number of frames the parser delivered (one per frame encoded). */
static uint16_t vectors_run(void (*emit_frame)(uint8_t), void (*emit_decoded)(uint8_t))
{
    uint16_t delivered = 0;
    vectors_rng = 20261213u;
    mavlink_parser_init(&vectors_parser);
    mavlink_sender_t tx = {1, 42, 7, 0};
    for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at(m, &info);
        for (uint8_t version = 1; version <= 2; version++) {
            for (uint8_t k = 0; k < 4; k++) {
                for (uint8_t i = 0; i < info.full_len; i++)
                    vectors_payload[i] = k ? vectors_rnd8() : 0;
                mavlink_unpack_payload(info.msgid, vectors_payload, info.full_len,
                                       vectors_msg.bytes);
                tx.version = version;
                uint8_t n = (uint8_t)mavlink_encode(&tx, info.msgid, vectors_msg.bytes,
                                                    vectors_frame);
                for (uint8_t i = 0; i < n; i++)
                    emit_frame(vectors_frame[i]);
                for (uint8_t i = 0; i < n; i++) {
                    const mavlink_frame_t *f = mavlink_parse_byte(&vectors_parser, vectors_frame[i]);
                    if (!f)
                        continue;
                    delivered++;
                    memset(vectors_msg.bytes, 0xA5, sizeof(vectors_msg.bytes));
                    mavlink_decode(f, f->msgid, vectors_msg.bytes);
                    mavlink_pack_payload(f->msgid, vectors_msg.bytes, vectors_payload);
                    emit_decoded(f->version);
                    emit_decoded(f->len);
                    for (uint8_t j = 0; j < info.full_len; j++)
                        emit_decoded(vectors_payload[j]);
                }
            }
        }
    }
    return delivered;
}

#endif
