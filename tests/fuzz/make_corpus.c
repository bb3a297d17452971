/* make_corpus.c — writes the fuzzer's seed corpus: valid frames from the codec itself.
 *
 * One file per message and version with a random-valued frame, one with an all-zero
 * message (v2 truncated to a single byte), a signed v2 frame with its 13 signature
 * bytes, and a mixed stream of every frame back to back with a little garbage between
 * them, so the fuzzer starts from inputs that reach every parser state.
 * Usage: make_corpus DIR */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mavlink/mavlink.h"
#include "mavlink/mavlink_names.h"

static uint32_t rng = 2026;
static uint8_t rnd8(void)
{
    rng = rng * 1664525u + 1013904223u;
    return (uint8_t)(rng >> 24);
}

static int write_file(const char *dir, const char *name, const uint8_t *data, size_t n)
{
    char path[512];
    snprintf(path, sizeof(path), "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, n, f) != n) {
        fprintf(stderr, "make_corpus: cannot write %s\n", path);
        if (f)
            fclose(f);
        return -1;
    }
    return fclose(f);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: make_corpus DIR\n");
        return 2;
    }
    static uint8_t stream[65536];
    size_t sn = 0;
    int files = 0;
    for (uint8_t m = 0; m < mavlink_msg_count(); m++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at(m, &info);
        const char *name = mavlink_msg_name_by_id(info.msgid)->name;
        for (int version = 1; version <= 2; version++) {
            for (int zero = 0; zero <= 1; zero++) {
                union { uint64_t a; uint8_t b[256]; } msg;
                uint8_t payload[MAVLINK_MAX_PAYLOAD_LEN], frame[MAVLINK_MAX_FRAME_LEN + 16];
                for (unsigned i = 0; i < info.full_len; i++)
                    payload[i] = zero ? 0 : rnd8();
                mavlink_unpack_payload(info.msgid, payload, info.full_len, msg.b);
                mavlink_sender_t tx = {(uint8_t)version, 1, 1, rnd8()};
                size_t n = mavlink_encode(&tx, info.msgid, msg.b, frame);
                char fname[96];
                snprintf(fname, sizeof(fname), "%s_v%d%s", name, version, zero ? "_zero" : "");
                if (write_file(argv[1], fname, frame, n))
                    return 1;
                files++;
                memcpy(stream + sn, frame, n);
                sn += n;
                stream[sn++] = rnd8(); /* garbage between frames */
            }
        }
    }
    /* a signed v2 HIL_SENSOR: flag set, CRC over the header with the flag, signature */
    uint8_t payload[MAVLINK_MAX_PAYLOAD_LEN], frame[MAVLINK_MAX_FRAME_LEN + 16];
    for (unsigned i = 0; i < MAVLINK_MSG_HIL_SENSOR_FULL_LEN; i++)
        payload[i] = rnd8();
    mavlink_header_t h = {2, MAVLINK_INCOMPAT_SIGNED, 0, 7, 1, 1, MAVLINK_MSG_ID_HIL_SENSOR};
    size_t n = mavlink_frame_raw(frame, &h, payload, MAVLINK_MSG_HIL_SENSOR_FULL_LEN, 108);
    for (int i = 0; i < MAVLINK_SIGNATURE_LEN; i++)
        frame[n++] = rnd8();
    if (write_file(argv[1], "HIL_SENSOR_v2_signed", frame, n) ||
        write_file(argv[1], "mixed_stream", stream, sn))
        return 1;
    printf("make_corpus: %d frames, a signed frame and a %zu-byte stream in %s\n", files, sn,
           argv[1]);
    return 0;
}
