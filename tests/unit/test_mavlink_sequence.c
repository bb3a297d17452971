/* test_mavlink_sequence.c — sequence numbers, and frames of ids the codec does not know.
 *
 * A clean stream from one sender alternating ATTITUDE with frames of an id not in the
 * table (33, GLOBAL_POSITION_INT, 28 random payload bytes, so false magics abound in
 * it), v1, v2 and v2 with the unknown frames signed: every ATTITUDE must arrive, in
 * order, with nothing counted lost or bad and exactly one unknown id per unknown
 * frame. Then the corner cases of skipping: an unknown header with a damaged length,
 * a frame cut short by a board reset, an unknown frame from a sender not tracked yet,
 * a false magic inside an unknown frame naming an untracked sender. Then the gap
 * arithmetic: duplicates and restarts (any step back, or forward by more than 128)
 * count nothing lost, forward gaps up to 127 count as lost. */
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "mavlink/mavlink.h"

#define N_EACH 10000
#define UNKNOWN_ID 33
#define UNKNOWN_LEN 28

static uint64_t rng = 0x243F6A8885A308D3ull;
static uint8_t rnd8(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint8_t)(rng >> 24);
}

static size_t attitude(mavlink_sender_t *tx, uint8_t *out)
{
    mavlink_attitude_t a;
    uint8_t raw[MAVLINK_MSG_ATTITUDE_FULL_LEN];
    for (unsigned i = 0; i < sizeof raw; i++)
        raw[i] = rnd8();
    mavlink_unpack_payload(MAVLINK_MSG_ID_ATTITUDE, raw, sizeof raw, &a);
    return mavlink_encode_attitude(tx, &a, out);
}

/* A frame of an unknown id from tx (its sequence advanced), signed or not, payload
 * and signature random. */
static size_t unknown(mavlink_sender_t *tx, bool is_signed, uint8_t len, uint8_t *out)
{
    uint8_t payload[255];
    for (unsigned i = 0; i < len; i++)
        payload[i] = rnd8();
    mavlink_header_t h = {tx->version, is_signed ? MAVLINK_INCOMPAT_SIGNED : 0, 0,
                          tx->seq++, tx->sysid, tx->compid, UNKNOWN_ID};
    size_t n = mavlink_frame_raw(out, &h, payload, len, 104);
    if (is_signed)
        for (int i = 0; i < MAVLINK_SIGNATURE_LEN; i++)
            out[n++] = rnd8();
    return n;
}

static void mixed(uint8_t version, bool is_signed)
{
    static uint8_t stream[2 * N_EACH * 64];
    size_t n = 0;
    unsigned magics_inside = 0;
    mavlink_sender_t tx = {version, 1, 1, 0};
    for (int i = 0; i < N_EACH; i++) {
        n += attitude(&tx, stream + n);
        size_t m = unknown(&tx, is_signed, UNKNOWN_LEN, stream + n);
        for (size_t k = 1; k < m; k++)
            magics_inside += stream[n + k] == MAVLINK_V1_MAGIC || stream[n + k] == MAVLINK_V2_MAGIC;
        n += m;
    }
    static mavlink_parser_t p;
    mavlink_parser_init(&p);
    unsigned good = 0, wrong = 0;
    uint8_t want_seq = 0;
    for (size_t i = 0; i < n; i++) {
        const mavlink_frame_t *f = mavlink_parse_byte(&p, stream[i]);
        if (!f)
            continue;
        if (f->msgid == MAVLINK_MSG_ID_ATTITUDE && f->seq == want_seq)
            good++;
        else
            wrong++;
        want_seq = (uint8_t)(f->seq + 2);
    }
    const mavlink_stats_t *s = &p.stats;
    const char *what = version == 1 ? "v1" : is_signed ? "v2 signed" : "v2";
    printf("%s: %u of %d ATTITUDE delivered in order (%u magics inside the unknown frames); "
           "seq_lost %u, bad_frames %u, crc_errors %u, unknown_ids %u, signed %u\n",
           what, good, N_EACH, magics_inside, s->seq_lost, s->bad_frames, s->crc_errors,
           s->unknown_ids, s->signed_frames);
    CHECK(magics_inside > N_EACH / 10, "%s: the unknown frames hold false magics (%u)", what,
          magics_inside);
    CHECK(good == N_EACH && wrong == 0 && s->frames == N_EACH,
          "%s: every ATTITUDE delivered in order (%u, %u wrong)", what, good, wrong);
    CHECK(s->seq_lost == 0, "%s: seq_lost %u", what, s->seq_lost);
    CHECK(s->bad_frames == 0 && s->crc_errors == 0 && s->signed_frames == 0,
          "%s: bad_frames %u, crc_errors %u, signed %u", what, s->bad_frames, s->crc_errors,
          s->signed_frames);
    CHECK(s->unknown_ids == N_EACH, "%s: unknown_ids %u == %d", what, s->unknown_ids, N_EACH);
    CHECK(p.senders[0].used && p.senders[0].lost == 0 && !p.senders[1].used,
          "%s: one sender tracked, nothing lost", what);
}

/* Feeds n bytes; returns the frames delivered, their sequence numbers in seqs. */
static int feed(mavlink_parser_t *p, const uint8_t *b, size_t n, uint8_t *seqs, int cap)
{
    int k = 0;
    for (size_t i = 0; i < n; i++) {
        const mavlink_frame_t *f = mavlink_parse_byte(p, b[i]);
        if (f && k < cap)
            seqs[k] = f->seq;
        k += f != NULL;
    }
    return k;
}

static void skipping_corners(void)
{
    uint8_t b[1024], seqs[8];
    mavlink_parser_t p;

    for (uint8_t v = 1; v <= 2; v++) {
        /* an unknown header whose length was damaged upwards (200 instead of 28): the
         * next frame from the tracked sender starts inside the skip and still counts */
        mavlink_sender_t tx = {v, 1, 1, 10};
        size_t n = attitude(&tx, b);
        size_t u = unknown(&tx, false, UNKNOWN_LEN, b + n);
        b[n + 1] = 200;
        n += u;
        n += attitude(&tx, b + n);
        mavlink_parser_init(&p);
        int k = feed(&p, b, n, seqs, 8);
        CHECK(k == 2 && seqs[1] == 12 && p.stats.seq_lost == 0 && p.stats.unknown_ids == 1,
              "v%u: frame after an unknown header with a damaged length (%d, lost %u)", v, k,
              p.stats.seq_lost);

        /* an unknown frame cut short by a board reset; the board starts again at seq 0 */
        tx.seq = 40;
        n = attitude(&tx, b);
        n += unknown(&tx, false, 100, b + n) - 80;
        tx.seq = 0;
        n += attitude(&tx, b + n);
        n += attitude(&tx, b + n);
        mavlink_parser_init(&p);
        k = feed(&p, b, n, seqs, 8);
        CHECK(k == 3 && seqs[1] == 0 && seqs[2] == 1 && p.stats.seq_lost == 0,
              "v%u: frames after a reset mid unknown frame (%d, lost %u)", v, k, p.stats.seq_lost);

        /* a sender not tracked yet: its unknown frame cannot be believed, so it is hunted
         * through (counted once), and its next good frame starts its tracking */
        mavlink_sender_t other = {v, 7, 7, 3};
        n = unknown(&other, false, UNKNOWN_LEN, b);
        for (size_t i = 1; i < n; i++) /* no false start in it */
            if (b[i] == MAVLINK_V1_MAGIC || b[i] == MAVLINK_V2_MAGIC)
                b[i] = 0;
        n += attitude(&other, b + n);
        mavlink_parser_init(&p);
        for (size_t i = 0; i < n; i++)
            mavlink_parse_byte(&p, b[i]);
        CHECK(p.stats.frames == 1 && p.stats.unknown_ids == 1 && p.senders[0].sysid == 7 &&
                  p.senders[0].last_seq == 4,
              "v%u: unknown frame from an untracked sender hunted through", v);

        /* inside a skipped frame, a false start naming an untracked sender with a
         * valid-looking ATTITUDE header is read, fails its CRC and is not counted */
        tx.seq = 90;
        n = attitude(&tx, b);
        size_t at = n;
        n += unknown(&tx, false, 60, b + n);
        uint8_t fake[MAVLINK_MAX_FRAME_LEN];
        mavlink_sender_t stranger = {v, 9, 9, 0};
        size_t nf = attitude(&stranger, fake);
        memcpy(b + at + (v == 1 ? 6 : 10) + 4, fake, v == 1 ? 6 : 10); /* its header only */
        n += attitude(&tx, b + n);
        mavlink_parser_init(&p);
        k = feed(&p, b, n, seqs, 8);
        CHECK(nf > 0 && k == 2 && seqs[1] == 92 && p.stats.bad_frames == 0 &&
                  p.stats.crc_errors == 0 && p.stats.unknown_ids == 1 && p.stats.seq_lost == 0,
              "v%u: false start inside a skipped frame refused quietly (%d)", v, k);

        /* P1: an unknown frame (len 255) from a tracked sender cut after 12 bytes, then
         * a new sender's frames: all arrive (the skip would cover them) */
        mavlink_sender_t a = {v, 1, 1, 0}, bb = {v, 2, 1, 0};
        n = 0;
        for (int i = 0; i < 3; i++)
            n += attitude(&a, b + n);
        unknown(&a, false, 255, b + n);
        n += 12;
        for (int i = 0; i < 10; i++)
            n += attitude(&bb, b + n);
        mavlink_parser_init(&p);
        k = feed(&p, b, n, seqs, 8);
        CHECK(k == 13 && p.stats.crc_errors == 0 && p.stats.seq_lost == 0,
              "v%u P1: a new sender's 10 frames after a cut unknown frame: %d of 13 arrive", v, k);

        /* P4: the same with every sender slot taken: an untracked sender's frames */
        mavlink_parser_init(&p);
        n = 0;
        for (uint8_t id = 10; id < 10 + MAVLINK_MAX_SENDERS; id++) {
            mavlink_sender_t x = {v, id, 1, 0};
            n += attitude(&x, b + n);
        }
        mavlink_sender_t x = {v, 10, 1, 1};
        unknown(&x, false, 255, b + n);
        n += 12;
        a.seq = 0;
        for (int i = 0; i < 10; i++)
            n += attitude(&a, b + n);
        k = feed(&p, b, n, seqs, 8);
        CHECK(k == MAVLINK_MAX_SENDERS + 10 && p.stats.untracked == 10,
              "v%u P4: an untracked 5th sender's 10 frames after a cut unknown frame: %d of %d "
              "arrive", v, k, MAVLINK_MAX_SENDERS + 10);
    }
}

/* Sends ATTITUDE frames with these sequence numbers; returns seq_lost. */
static uint32_t lost_for(const uint8_t *seq, int n, int *delivered)
{
    uint8_t b[MAVLINK_MAX_FRAME_LEN];
    mavlink_parser_t p;
    mavlink_parser_init(&p);
    *delivered = 0;
    for (int i = 0; i < n; i++) {
        mavlink_sender_t tx = {2, 1, 1, seq[i]};
        size_t len = attitude(&tx, b);
        for (size_t k = 0; k < len; k++)
            *delivered += mavlink_parse_byte(&p, b[k]) != NULL;
    }
    return p.stats.seq_lost;
}

static void gaps(void)
{
    static const struct {
        const char *what;
        uint8_t seq[4];
        int n;
        uint32_t lost;
    } cases[] = {
        {"in order", {5, 6, 7}, 3, 0},
        {"the same frame twice", {5, 5}, 2, 0},
        {"three times, then on", {5, 5, 5, 6}, 4, 0},
        {"a restart, 100 then 0", {100, 0, 1}, 3, 0},
        /* a byte link does not reorder: a step back is a restart, counted from */
        {"a step back restarts the count", {10, 11, 9, 12}, 4, 2},
        {"5 lost", {10, 16}, 2, 5},
        {"wrapping: 254, 1", {254, 1}, 2, 2},
        {"127 lost", {0, 128}, 2, 127},
        {"a jump of 129 counts as a restart", {0, 129}, 2, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int delivered;
        uint32_t lost = lost_for(cases[i].seq, cases[i].n, &delivered);
        CHECK(lost == cases[i].lost && delivered == cases[i].n, "%s: %u lost (want %u), %d delivered",
              cases[i].what, lost, cases[i].lost, delivered);
    }
}

int main(void)
{
    mixed(1, false);
    mixed(2, false);
    mixed(2, true);
    skipping_corners();
    gaps();
    return check_summary();
}
