/* test_mavlink_codec.c — the codec against the spec: table facts, framing, parsing.
 *
 * CRC_EXTRA is recomputed from the field names and types (as the MAVLink generator
 * does) and compared with the table; lengths are compared with common.xml's; every
 * message round-trips through encode -> parser -> decode in v1 and v2 with random
 * values; and the parser's rules are exercised one by one: v2 truncation and
 * zero-extension, v1 frames carrying extensions, lengths out of range, bad CRCs,
 * unknown ids, signed frames, unknown incompat flags, garbage, sequence gaps. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mavlink/mavlink.h"
#include "mavlink/mavlink_names.h"

static uint32_t rng_state = 12345;
static uint8_t rnd8(void)
{
    rng_state = rng_state * 1103515245u + 12345u;
    return (uint8_t)(rng_state >> 16);
}

static uint16_t crc_str(uint16_t crc, const char *s)
{
    return mavlink_crc_buffer(crc, (const uint8_t *)s, strlen(s));
}

static void test_crc_extra(void)
{
    for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at(m, &info);
        const mavlink_msg_name_t *names = mavlink_msg_name_by_id(info.msgid);
        CHECK(names != NULL, "names for msg %u", info.msgid);
        if (!names)
            continue;
        uint16_t crc = crc_str(MAVLINK_CRC_INIT, names->name);
        crc = crc_str(crc, " ");
        for (uint8_t i = 0; i < info.n_fields; i++) {
            mavlink_field_t f;
            mavlink_msg_field(&info, i, &f);
            if (names->fields[i].extension)
                break;
            crc = crc_str(crc, names->fields[i].xml_type);
            crc = crc_str(crc, " ");
            crc = crc_str(crc, names->fields[i].name);
            crc = crc_str(crc, " ");
            if (f.count > 1 || f.type == MAVLINK_TYPE_CHAR)
                crc = mavlink_crc_accumulate(crc, f.count);
        }
        uint8_t extra = (uint8_t)((crc & 0xFF) ^ (crc >> 8));
        CHECK(extra == info.crc_extra, "%s: CRC_EXTRA computed %u, table %u", names->name,
              extra, info.crc_extra);
    }
}

/* Lengths as common.xml gives them (id, base, with extensions). */
static const struct { uint32_t id; uint8_t base, full; } spec_lengths[] = {
    {0, 9, 9},     {1, 31, 43},   {2, 12, 12},   {21, 2, 2},    {22, 25, 25},
    {23, 23, 23},  {30, 28, 28},  {32, 28, 28},  {36, 21, 37},  {69, 11, 30},
    {76, 33, 33},  {77, 3, 10},   {82, 39, 51},  {84, 53, 53},  {93, 81, 81},
    {107, 64, 65}, {111, 16, 18}, {113, 36, 39}, {115, 64, 64}, {253, 51, 54},
};

static void test_table(void)
{
    size_t n = sizeof(spec_lengths) / sizeof(spec_lengths[0]);
    CHECK(mavlink_msg_count() == n, "message count %u", mavlink_msg_count());
    uint32_t prev = 0;
    for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at(m, &info);
        CHECK(m == 0 || info.msgid > prev, "table sorted at %u", info.msgid);
        prev = info.msgid;
        CHECK(m < n && info.msgid == spec_lengths[m].id, "id %u", info.msgid);
        CHECK(m < n && info.base_len == spec_lengths[m].base, "base len of %u: %u",
              info.msgid, info.base_len);
        CHECK(m < n && info.full_len == spec_lengths[m].full, "full len of %u: %u",
              info.msgid, info.full_len);
        /* wire order: base fields never grow in element size; sizes add up */
        const mavlink_msg_name_t *names = mavlink_msg_name_by_id(info.msgid);
        unsigned total = 0, last_size = 8;
        for (uint8_t i = 0; i < info.n_fields; i++) {
            mavlink_field_t f;
            mavlink_msg_field(&info, i, &f);
            unsigned size = mavlink_type_size(f.type);
            if (!names->fields[i].extension) {
                CHECK(size <= last_size, "%s.%s out of wire order", names->name,
                      names->fields[i].name);
                last_size = size;
            }
            CHECK(f.offset + size * f.count <= info.struct_size, "%s.%s offset",
                  names->name, names->fields[i].name);
            total += size * f.count;
        }
        CHECK(total == info.full_len, "%s: fields add to %u", names->name, total);
        mavlink_msg_info_t found;
        CHECK(mavlink_msg_info(info.msgid, &found) && found.msgid == info.msgid,
              "lookup %u", info.msgid);
    }
    mavlink_msg_info_t none;
    CHECK(!mavlink_msg_info(3, &none), "id 3 unknown");
    CHECK(!mavlink_msg_info(0x10000, &none), "id 65536 unknown");
    CHECK(MAVLINK_MAX_PAYLOAD_LEN == 81, "max payload %u", (unsigned)MAVLINK_MAX_PAYLOAD_LEN);
    CHECK(sizeof(mavlink_parser_t) <= 200, "parser is %u bytes", (unsigned)sizeof(mavlink_parser_t));
}

/* Feeds bytes; copies out every frame delivered (at most max). */
static int feed(mavlink_parser_t *p, const uint8_t *bytes, size_t n, mavlink_frame_t *out, int max)
{
    int got = 0;
    for (size_t i = 0; i < n; i++) {
        const mavlink_frame_t *f = mavlink_parse_byte(p, bytes[i]);
        if (f && got < max)
            out[got] = *f;
        if (f)
            got++;
    }
    return got;
}

static void random_msg(const mavlink_msg_info_t *info, uint8_t *msg)
{
    uint8_t payload[MAVLINK_MAX_PAYLOAD_LEN];
    for (unsigned i = 0; i < info->full_len; i++)
        payload[i] = rnd8();
    memset(msg, 0, info->struct_size);
    mavlink_unpack_payload(info->msgid, payload, info->full_len, msg);
}

static void test_roundtrip(void)
{
    for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at(m, &info);
        for (int version = 1; version <= 2; version++) {
            for (int rep = 0; rep < 50; rep++) {
                uint8_t msg[256], back[256], frame[MAVLINK_MAX_FRAME_LEN];
                uint8_t want[MAVLINK_MAX_PAYLOAD_LEN], got[MAVLINK_MAX_PAYLOAD_LEN];
                random_msg(&info, msg);
                if (rep == 1) /* an all-zero message: v2 keeps one byte */
                    memset(msg, 0, info.struct_size);
                mavlink_sender_t tx = {(uint8_t)version, 7, 9, (uint8_t)rep};
                size_t n = mavlink_encode(&tx, info.msgid, msg, frame);
                size_t hdr = version == 1 ? MAVLINK_V1_HEADER_LEN : MAVLINK_V2_HEADER_LEN;
                CHECK(n == hdr + frame[1] + 2, "frame length");
                if (version == 1)
                    CHECK(frame[1] == info.base_len, "v1 len of %u", info.msgid);
                else
                    CHECK(frame[1] >= 1 && frame[1] <= info.full_len &&
                              (frame[1] == 1 || frame[hdr + frame[1] - 1] != 0),
                          "v2 truncation of %u", info.msgid);
                CHECK(tx.seq == (uint8_t)(rep + 1), "seq advanced");
                mavlink_parser_t p;
                mavlink_parser_init(&p);
                mavlink_frame_t f;
                CHECK(feed(&p, frame, n, &f, 1) == 1, "msg %u v%d parsed", info.msgid, version);
                CHECK(f.version == version && f.msgid == info.msgid && f.sysid == 7 &&
                          f.compid == 9 && f.seq == rep,
                      "header of %u", info.msgid);
                memset(back, 0xAA, sizeof(back));
                CHECK(mavlink_decode(&f, info.msgid, back), "decode");
                CHECK(!mavlink_decode(&f, info.msgid == 0 ? 1 : 0, back), "wrong id refused");
                mavlink_decode(&f, info.msgid, back);
                mavlink_pack_payload(info.msgid, msg, want);
                mavlink_pack_payload(info.msgid, back, got);
                if (version == 1) /* no extensions in v1: they read as zero */
                    memset(want + info.base_len, 0, info.full_len - info.base_len);
                CHECK(memcmp(want, got, info.full_len) == 0, "values of %u v%d", info.msgid,
                      version);
            }
        }
    }
}

static size_t make_hil_sensor(uint8_t *frame, int version, uint8_t seq)
{
    mavlink_hil_sensor_t s;
    memset(&s, 0, sizeof(s));
    s.time_usec = 123456789012ull;
    s.xacc = 1.5f;
    s.zacc = -9.80665f;
    s.abs_pressure = 1013.25f;
    s.fields_updated = 0x1FFF;
    s.id = 3;
    mavlink_sender_t tx = {(uint8_t)version, 255, 190, seq};
    return mavlink_encode_hil_sensor(&tx, &s, frame);
}

static void test_lengths_and_flags(void)
{
    uint8_t frame[300];
    mavlink_frame_t f;
    mavlink_parser_t p;
    mavlink_hil_sensor_t s;

    /* v1 with extension bytes (as node-mavlink sends): allowed, extensions decoded */
    uint8_t payload[MAVLINK_MAX_PAYLOAD_LEN];
    memset(&s, 0, sizeof(s));
    s.xacc = 2.0f;
    s.id = 5;
    mavlink_pack_payload(MAVLINK_MSG_ID_HIL_SENSOR, &s, payload);
    mavlink_header_t h1 = {1, 0, 0, 0, 1, 1, MAVLINK_MSG_ID_HIL_SENSOR};
    size_t n = mavlink_frame_raw(frame, &h1, payload, 65, 108);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 1, "65-byte v1 HIL_SENSOR accepted");
    memset(&s, 0, sizeof(s));
    CHECK(mavlink_decode_hil_sensor(&f, &s) && s.id == 5 && s.xacc == 2.0f, "extension read");

    /* v1 shorter than the base length: not allowed */
    n = mavlink_frame_raw(frame, &h1, payload, 63, 108);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.bad_frames == 1, "63-byte v1 rejected");

    /* v1 between the base and the full length, or beyond the full: not allowed */
    mavlink_header_t h1s = {1, 0, 0, 0, 1, 1, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW};
    memset(payload, 0, sizeof payload);
    n = mavlink_frame_raw(frame, &h1s, payload, 25, 222);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.bad_frames == 1, "25-byte v1 SERVO_OUTPUT_RAW");
    n = mavlink_frame_raw(frame, &h1s, payload, 38, 222);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.bad_frames == 1, "38-byte v1 SERVO_OUTPUT_RAW");
    n = mavlink_frame_raw(frame, &h1s, payload, 37, 222);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 1, "37-byte (full) v1 SERVO_OUTPUT_RAW accepted");

    /* v2 longer than the full length (a newer common.xml's extensions): accepted as
     * MAVLink asks of an older receiver, the CRC over every byte, the extra ones
     * ignored; up to MAVLINK_MAX_PAYLOAD_LEN, the bytes the parser keeps */
    mavlink_header_t h2 = {2, 0, 0, 0, 1, 1, MAVLINK_MSG_ID_HEARTBEAT};
    mavlink_heartbeat_t hb_in, hb_out;
    memset(&hb_in, 0, sizeof hb_in);
    hb_in.custom_mode = 0x01020304;
    hb_in.type = 5;
    hb_in.system_status = 8;
    hb_in.mavlink_version = 3;
    uint8_t longer[MAVLINK_MAX_PAYLOAD_LEN];
    memset(longer, 0xA5, sizeof longer);
    mavlink_pack_payload(MAVLINK_MSG_ID_HEARTBEAT, &hb_in, longer);
    n = mavlink_frame_raw(frame, &h2, longer, 15, 50);
    mavlink_parser_init(&p);
    memset(&hb_out, 0, sizeof hb_out);
    CHECK(feed(&p, frame, n, &f, 1) == 1 && f.len == 15 && mavlink_decode_heartbeat(&f, &hb_out) &&
              memcmp(&hb_out, &hb_in, sizeof hb_in) == 0 && p.stats.bad_frames == 0,
          "15-byte v2 HEARTBEAT (6 bytes of newer extensions) accepted, fields intact");
    frame[MAVLINK_V2_HEADER_LEN + 12] ^= 1; /* an extra byte is under the CRC too */
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.crc_errors == 1,
          "a damaged extra byte fails the CRC");
    n = mavlink_frame_raw(frame, &h2, longer, MAVLINK_MAX_PAYLOAD_LEN, 50);
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 1 && f.len == MAVLINK_MAX_PAYLOAD_LEN,
          "%zu-byte v2 HEARTBEAT accepted", MAVLINK_MAX_PAYLOAD_LEN);
    static uint8_t big[MAVLINK_V2_HEADER_LEN + 255 + MAVLINK_CRC_LEN], big_payload[255];
    memcpy(big_payload, longer, sizeof longer);
    n = mavlink_frame_raw(big, &h2, big_payload, MAVLINK_MAX_PAYLOAD_LEN + 1, 50);
    mavlink_parser_init(&p);
    CHECK(feed(&p, big, n, &f, 1) == 0 && p.stats.bad_frames == 1,
          "v2 HEARTBEAT longer than the parser keeps: a bad frame");

    /* v2 empty payload (node-mavlink's truncation): zero-extended, all fields zero */
    n = mavlink_frame_raw(frame, &h2, payload, 0, 50);
    mavlink_parser_init(&p);
    mavlink_heartbeat_t hb = {1, 2, 3, 4, 5, 6};
    CHECK(feed(&p, frame, n, &f, 1) == 1 && mavlink_decode_heartbeat(&f, &hb) &&
              hb.custom_mode == 0 && hb.mavlink_version == 0,
          "empty v2 payload zero-extended");

    /* v2 truncated: trailing fields read as zero */
    memset(&s, 0, sizeof(s));
    s.xacc = 1.0f;
    s.temperature = 20.0f;
    mavlink_sender_t tx2 = {2, 1, 1, 0};
    n = mavlink_encode_hil_sensor(&tx2, &s, frame);
    CHECK(frame[1] == 60, "HIL_SENSOR truncated after temperature: len %u", frame[1]);
    mavlink_parser_init(&p);
    memset(&s, 0x55, sizeof(s));
    CHECK(feed(&p, frame, n, &f, 1) == 1 && mavlink_decode_hil_sensor(&f, &s) &&
              s.temperature == 20.0f && s.fields_updated == 0 && s.id == 0,
          "truncated v2 zero-extended");

    /* ...also right after a full frame through the same parser (its tail must not
     * show through: the parser zero-extends), and the unpacker alone reads bytes past
     * len as zero whatever the buffer holds there */
    mavlink_hil_sensor_t full;
    memset(&full, 0, sizeof full);
    full.temperature = 25.0f;
    full.fields_updated = 0xffffffffu;
    full.id = 7;
    uint8_t full_frame[MAVLINK_MAX_FRAME_LEN];
    size_t n_full = mavlink_encode_hil_sensor(&tx2, &full, full_frame);
    mavlink_parser_init(&p);
    CHECK(feed(&p, full_frame, n_full, &f, 1) == 1, "full HIL_SENSOR first");
    CHECK(feed(&p, frame, n, &f, 1) == 1, "then the truncated one, same parser");
    bool tail_zero = true;
    for (uint8_t i = f.len; i < MAVLINK_MSG_HIL_SENSOR_FULL_LEN; i++)
        tail_zero &= f.payload[i] == 0;
    memset(&s, 0x55, sizeof(s));
    CHECK(tail_zero && mavlink_decode_hil_sensor(&f, &s) && s.temperature == 20.0f &&
              s.fields_updated == 0 && s.id == 0,
          "truncated after a full frame: zero-extended, not the last frame's tail "
          "(fields_updated %x id %u)", (unsigned)s.fields_updated, s.id);
    uint8_t dirty[MAVLINK_MAX_PAYLOAD_LEN];
    memset(dirty, 0xAA, sizeof dirty);
    memcpy(dirty, f.payload, f.len);
    memset(&s, 0x55, sizeof(s));
    CHECK(mavlink_unpack_payload(MAVLINK_MSG_ID_HIL_SENSOR, dirty, f.len, &s) &&
              s.temperature == 20.0f && s.fields_updated == 0 && s.id == 0,
          "unpack reads past len as zero whatever the buffer holds");

    /* an empty payload may be given as NULL */
    n = mavlink_frame_raw(frame, &h2, NULL, 0, 50);
    mavlink_parser_init(&p);
    CHECK(n == MAVLINK_V2_HEADER_LEN + MAVLINK_CRC_LEN && feed(&p, frame, n, &f, 1) == 1 && f.len == 0,
          "frame_raw with a NULL empty payload: a valid empty frame (%u bytes)", (unsigned)n);

    /* frame_raw refuses what no frame can carry */
    mavlink_header_t hv = {3, 0, 0, 0, 1, 1, 0};
    CHECK(mavlink_frame_raw(frame, &hv, payload, 9, 50) == 0, "version 3 refused");
    mavlink_header_t hid = {1, 0, 0, 0, 1, 1, 300};
    CHECK(mavlink_frame_raw(frame, &hid, payload, 9, 50) == 0, "id 300 in v1 refused");
    hid.version = 2;
    CHECK(mavlink_frame_raw(frame, &hid, payload, 9, 50) == 21, "id 300 in v2 framed");
    mavlink_sender_t bad_tx = {0, 1, 1, 0};
    mavlink_heartbeat_t hb0 = {0, 0, 0, 0, 0, 3};
    CHECK(mavlink_encode_heartbeat(&bad_tx, &hb0, frame) == 0 && bad_tx.seq == 0,
          "encode refuses version 0");
    CHECK(mavlink_encode(&tx2, 3, &hb0, frame) == 0, "encode refuses an unknown id");

    /* bad CRC */
    n = make_hil_sensor(frame, 1, 0);
    frame[10] ^= 0x01;
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.crc_errors == 1, "bad CRC counted");

    /* unknown incompat flag */
    n = make_hil_sensor(frame, 2, 0);
    frame[2] = 0x02;
    mavlink_parser_init(&p);
    CHECK(feed(&p, frame, n, &f, 1) == 0 && p.stats.bad_frames == 1, "incompat 0x02 dropped");
}

static void test_stream(void)
{
    uint8_t stream[2000];
    size_t n = 0;
    uint8_t frame[300];
    mavlink_frame_t got[8];
    mavlink_parser_t p;

    for (int i = 0; i < 37; i++) /* garbage without magics */
        stream[n++] = (uint8_t)(i * 7 % 250);
    /* a stray magic whose "header" names HEARTBEAT with a length it cannot have */
    static const uint8_t stray[] = {MAVLINK_V1_MAGIC, 3, 1, 2, 3, 0, 9, 9};
    memcpy(stream + n, stray, sizeof(stray));
    n += sizeof(stray);
    n += make_hil_sensor(stream + n, 1, 10);
    /* unknown id 200, v1, 40 bytes: skipped (its bytes count as garbage) */
    mavlink_header_t hu = {1, 0, 0, 3, 1, 1, 200};
    uint8_t junk[40];
    memset(junk, 0x55, sizeof(junk));
    n += mavlink_frame_raw(stream + n, &hu, junk, sizeof(junk), 0);
    /* a signed v2 frame: CRC good, signature consumed, frame skipped */
    size_t m = make_hil_sensor(frame, 2, 11);
    frame[2] = MAVLINK_INCOMPAT_SIGNED;
    mavlink_header_t hs = {2, MAVLINK_INCOMPAT_SIGNED, 0, 11, 255, 190, MAVLINK_MSG_ID_HIL_SENSOR};
    m = mavlink_frame_raw(frame, &hs, frame + MAVLINK_V2_HEADER_LEN, frame[1], 108);
    memcpy(stream + n, frame, m);
    n += m;
    memset(stream + n, MAVLINK_V1_MAGIC, MAVLINK_SIGNATURE_LEN);
    n += MAVLINK_SIGNATURE_LEN;
    n += make_hil_sensor(stream + n, 2, 12);
    n += make_hil_sensor(stream + n, 1, 20); /* 7 frames lost by sequence */

    mavlink_parser_init(&p);
    int k = feed(&p, stream, n, got, 8);
    CHECK(k == 3, "3 frames from the stream, got %d", k);
    CHECK(k >= 3 && got[0].seq == 10 && got[1].seq == 12 && got[2].seq == 20, "in order");
    CHECK(k >= 3 && got[1].version == 2 && got[2].version == 1, "versions reported");
    CHECK(p.stats.frames == 3, "frames %u", p.stats.frames);
    CHECK(p.stats.unknown_ids == 1, "unknown ids %u", p.stats.unknown_ids);
    CHECK(p.stats.signed_frames == 1, "signed %u", p.stats.signed_frames);
    /* the signed frame (seq 11) was skipped, not lost: only the 7 count */
    CHECK(p.stats.seq_lost == 7, "seq lost %u", p.stats.seq_lost);
    /* the 37; the stray's 2 left after its header (refused: its 5 header bytes are
     * scanned again, and count nowhere a second time); the unknown id's 40 payload
     * bytes and 2 CRC bytes (its header, likewise, not) */
    CHECK(p.stats.garbage_bytes == 37 + 2 + 40 + 2, "garbage %u", p.stats.garbage_bytes);
    CHECK(p.stats.bad_frames == 1, "stray candidate rejected: %u", p.stats.bad_frames);

    /* senders tracked separately; a fifth is untracked */
    mavlink_parser_init(&p);
    for (int s = 0; s < 5; s++) {
        mavlink_heartbeat_t hb = {0, 2, 3, 4, 5, 3};
        mavlink_sender_t tx = {1, (uint8_t)(s + 1), 1, 0};
        size_t len = mavlink_encode_heartbeat(&tx, &hb, frame);
        feed(&p, frame, len, got, 1);
        tx.seq = 5;
        len = mavlink_encode_heartbeat(&tx, &hb, frame);
        feed(&p, frame, len, got, 1);
    }
    CHECK(p.stats.seq_lost == 4 * 4, "per-sender gaps %u", p.stats.seq_lost);
    CHECK(p.senders[0].lost == 4 && p.senders[3].sysid == 4, "sender table");
    CHECK(p.stats.untracked == 2, "untracked %u", p.stats.untracked);
}

int main(void)
{
    test_crc_extra();
    test_table();
    test_roundtrip();
    test_lengths_and_flags();
    test_stream();
    return check_summary();
}
