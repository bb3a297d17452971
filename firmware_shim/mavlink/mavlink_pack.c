/* mavlink_pack.c — payloads to and from typed structs, and frames around payloads.
 *
 * One walk over the table's field descriptors serves both directions, moving each
 * field as bytes between its struct member and its little-endian wire position, so
 * no unaligned word access happens on any host and the code stays small on the AVR. The frame side
 * applies the spec's length rules: v1 sends the base fields only, v2 sends
 * extensions and drops trailing zeros but never the first byte. */
#include "mavlink.h"

#include <string.h>

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
#define HOST_BIG_ENDIAN_ 1
#else
#define HOST_BIG_ENDIAN_ 0
#endif

/* Moves one field (count elements of size bytes) between struct and wire. On a
 * little-endian target (the AVR, x86, ARM) struct and wire bytes are in the same
 * order and array elements are contiguous, so a field is one memcpy; a big-endian
 * host reverses each element. unpack: wire bytes at or past avail read as zero. */
static void move_field(uint8_t *member, uint8_t *wire, uint8_t size, uint8_t count,
                       uint8_t avail, bool to_wire)
{
    uint8_t n = (uint8_t)(size * count);
    if (!HOST_BIG_ENDIAN_) {
        if (to_wire) {
            memcpy(wire, member, n);
        } else {
            uint8_t have = avail < n ? avail : n;
            memcpy(member, wire, have);
            memset(member + have, 0, (size_t)(n - have));
        }
        return;
    }
    for (uint8_t i = 0; i < n; i++) {
        uint8_t *host = member + (i - i % size) + (size - 1 - i % size);
        if (to_wire)
            wire[i] = *host;
        else
            *host = i < avail ? wire[i] : 0;
    }
}

/* to_wire: struct -> payload (len ignored); else payload -> struct, with payload
 * bytes at or past len read as zero (v2 truncation, short v1 reads). */
static void walk_fields(const mavlink_msg_info_t *info, uint8_t *msg, uint8_t *payload,
                        uint8_t len, bool to_wire)
{
    uint8_t pos = 0;
    for (uint8_t f = 0; f < info->n_fields; f++) {
        mavlink_field_t field;
        mavlink_msg_field(info, f, &field);
        uint8_t size = mavlink_type_size(field.type);
        uint8_t avail = len > pos ? (uint8_t)(len - pos) : 0;
        move_field(msg + field.offset, payload + pos, size, field.count, avail, to_wire);
        pos = (uint8_t)(pos + size * field.count);
    }
}

uint8_t mavlink_pack_payload(uint32_t msgid, const void *msg, uint8_t *payload)
{
    mavlink_msg_info_t info;
    if (!mavlink_msg_info(msgid, &info))
        return 0;
    /* walk_fields only reads the struct in this direction */
    walk_fields(&info, (uint8_t *)(uintptr_t)msg, payload, 0, true);
    return info.full_len;
}

bool mavlink_unpack_payload(uint32_t msgid, const uint8_t *payload, uint8_t len, void *msg)
{
    mavlink_msg_info_t info;
    if (!mavlink_msg_info(msgid, &info))
        return false;
    walk_fields(&info, (uint8_t *)msg, (uint8_t *)(uintptr_t)payload, len, false);
    return true;
}

size_t mavlink_frame_raw(uint8_t *out, const mavlink_header_t *h, const uint8_t *payload,
                         uint8_t len, uint8_t crc_extra)
{
    size_t n = 0;
    if ((h->version != 1 && h->version != 2) || (h->version == 1 && h->msgid > 0xFF) ||
        h->msgid > 0xFFFFFF)
        return 0;
    if (h->version == 1) {
        out[n++] = MAVLINK_V1_MAGIC;
        out[n++] = len;
        out[n++] = h->seq;
        out[n++] = h->sysid;
        out[n++] = h->compid;
        out[n++] = (uint8_t)h->msgid;
    } else {
        out[n++] = MAVLINK_V2_MAGIC;
        out[n++] = len;
        out[n++] = h->incompat_flags;
        out[n++] = h->compat_flags;
        out[n++] = h->seq;
        out[n++] = h->sysid;
        out[n++] = h->compid;
        out[n++] = (uint8_t)h->msgid;
        out[n++] = (uint8_t)(h->msgid >> 8);
        out[n++] = (uint8_t)(h->msgid >> 16);
    }
    if (len && out + n != payload) /* memmove with a NULL payload, even of 0 bytes, is undefined */
        memmove(out + n, payload, len);
    n += len;
    uint16_t crc = mavlink_crc_buffer(MAVLINK_CRC_INIT, out + 1, n - 1);
    crc = mavlink_crc_accumulate(crc, crc_extra);
    out[n++] = (uint8_t)(crc & 0xFF);
    out[n++] = (uint8_t)(crc >> 8);
    return n;
}

size_t mavlink_encode(mavlink_sender_t *tx, uint32_t msgid, const void *msg, uint8_t *out)
{
    mavlink_msg_info_t info;
    if ((tx->version != 1 && tx->version != 2) || !mavlink_msg_info(msgid, &info))
        return 0;
    uint8_t header_len = tx->version == 1 ? MAVLINK_V1_HEADER_LEN : MAVLINK_V2_HEADER_LEN;
    uint8_t *payload = out + header_len;
    walk_fields(&info, (uint8_t *)(uintptr_t)msg, payload, 0, true);
    uint8_t len = info.base_len;
    if (tx->version == 2) {
        len = info.full_len;
        while (len > 1 && payload[len - 1] == 0)
            len--;
    }
    mavlink_header_t h = {tx->version, 0, 0, tx->seq, tx->sysid, tx->compid, msgid};
    tx->seq++;
    return mavlink_frame_raw(out, &h, payload, len, info.crc_extra);
}

bool mavlink_decode(const mavlink_frame_t *frame, uint32_t msgid, void *msg)
{
    if (frame->msgid != msgid)
        return false;
    return mavlink_unpack_payload(msgid, frame->payload, frame->len, msg);
}
