/* mavlink_parse.c — the byte-at-a-time frame parser and its link-quality counters.
 *
 * A state machine over the header, payload, CRC and (for signed v2 frames) the
 * signature. It stores only payloads of known messages (no more than the largest of
 * them), checks lengths as soon as the id is known, and after any rejection starts
 * again at the current byte if that byte is a magic, so it resynchronises after
 * garbage without buffering it. A frame of an unknown id cannot be checked (its
 * CRC_EXTRA is unknown), so its header is believed only when it names a sender whose
 * sequence is tracked and the next sequence number or one of the few after it (a
 * false magic in garbage matches that about once in millions): then its sequence
 * number counts and, for its length, CRC and signature, the parser skips: it still
 * hunts for a magic (those bytes count as garbage), and a candidate of a known id
 * found there, from any sender, is read and must pass its CRC like any other (so a
 * real frame behind an unknown header with a damaged length, or behind a frame cut
 * short by a board reset, is not lost, whether or not its sender is tracked yet); one
 * refused in its header there is part of the skipped frame, not counted. Any other
 * unknown id is counted and the parser hunts for a magic at once, the rest of that
 * frame counting as garbage. A candidate refused in its header (unknown id, length,
 * flags) gives back the header bytes it took
 * after its magic, which are scanned again, the skip wound back to where it stood: a
 * false magic (say the last CRC byte of a frame of an unknown id) right before a real
 * frame would otherwise swallow that frame's header. Those are at most 9 bytes, too
 * few to hold a whole frame (the shortest, v1 PARAM_REQUEST_LIST, is 10 bytes from its
 * magic on), so the rescan never completes one. Everything dropped
 * is counted in p->stats. */
#include "mavlink.h"
#include "mavlink_crc_step.h"

#include <string.h>

enum {
    ST_IDLE,
    ST_LEN,
    ST_INCOMPAT,
    ST_COMPAT,
    ST_SEQ,
    ST_SYSID,
    ST_COMPID,
    ST_MSGID0,
    ST_MSGID1,
    ST_MSGID2,
    ST_PAYLOAD,
    ST_CRC1,
    ST_CRC2,
    ST_SIGNATURE
};

/* Adds n to a counter; one copy of the 32-bit add, which is long on the AVR. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void count(uint32_t *counter, uint8_t n)
{
    *counter += n;
}

void mavlink_parser_init(mavlink_parser_t *p)
{
    memset(p, 0, sizeof(*p));
    p->state = ST_IDLE;
}

static void start_frame(mavlink_parser_t *p, uint8_t byte)
{
    if (byte == MAVLINK_V1_MAGIC || byte == MAVLINK_V2_MAGIC) {
        p->frame.version = byte == MAVLINK_V1_MAGIC ? 1 : 2;
        p->frame.incompat_flags = 0;
        p->frame.compat_flags = 0;
        p->crc = MAVLINK_CRC_INIT;
        p->hdr_n = 0;
        p->skip_mark = p->skip;
        p->state = ST_LEN;
    } else {
        count(&p->stats.garbage_bytes, 1);
        p->state = ST_IDLE;
    }
}

/* A rejected candidate: the byte that condemned it may itself start a frame. */
static void reject(mavlink_parser_t *p, uint32_t *counter, uint8_t byte)
{
    if (counter)
        count(counter, 1);
    p->state = ST_IDLE;
    if (byte == MAVLINK_V1_MAGIC || byte == MAVLINK_V2_MAGIC)
        start_frame(p, byte);
}

enum { RESCAN_PENDING = 1, RESCAN_ACTIVE = 2 };

/* A candidate refused in its header: the bytes it took after its magic (p->hdr) are
 * scanned again (mavlink_parse_byte does it, see rescan), the skip as it stood after
 * the magic. A candidate whose magic lay inside a skipped frame was part of it: not
 * counted. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void reject_header(mavlink_parser_t *p, uint32_t *counter)
{
    p->state = ST_IDLE;
    if (!p->skip_mark)
        count(counter, 1);
    p->skip = p->skip_mark;
    p->rescan |= RESCAN_PENDING;
}

/* The slot tracking the frame's sender, else the first free one (slots are taken in
 * order and never given back, so no used one comes after it), else NULL. */
static mavlink_seq_track_t *sender_slot(mavlink_parser_t *p)
{
    const mavlink_frame_t *f = &p->frame;
    for (mavlink_seq_track_t *t = p->senders; t < p->senders + MAVLINK_MAX_SENDERS; t++)
        if (!t->used || (t->sysid == f->sysid && t->compid == f->compid))
            return t;
    return NULL;
}

/* Frames missing, mod 256, between the sender's last sequence number and this one. */
static uint8_t seq_gap(const mavlink_parser_t *p, const mavlink_seq_track_t *t)
{
    return (uint8_t)(p->frame.seq - t->last_seq - 1);
}

/* Counts the frame's sequence number on its sender's slot t (see mavlink.h for how a
 * gap counts: 0..127 lost, 128..255 a duplicate or a restart, counted from). */
static void count_sequence(mavlink_parser_t *p, mavlink_seq_track_t *t)
{
    const mavlink_frame_t *f = &p->frame;
    if (!t) {
        count(&p->stats.untracked, 1);
        return;
    }
    if (t->used) {
        uint8_t gap = seq_gap(p, t);
        if (!(gap & 0x80)) {
            count(&t->lost, gap);
            count(&p->stats.seq_lost, gap);
        }
    } else {
        t->used = 1;
        t->sysid = f->sysid;
        t->compid = f->compid;
    }
    t->last_seq = f->seq;
}

/* A header of an unknown id is taken for a real frame, to be skipped, when it names a
 * tracked sender and a sequence number at most this far past that sender's last. */
#define UNKNOWN_SKIP_MAX_GAP 3

/* A header of an unknown id: skip the frame (its length, CRC and signature) and count
 * its sequence number if it is in sequence for a tracked sender; false if not. */
static bool start_skip(mavlink_parser_t *p)
{
    const mavlink_frame_t *f = &p->frame;
    mavlink_seq_track_t *t = sender_slot(p);
    if (!t || !t->used || seq_gap(p, t) > UNKNOWN_SKIP_MAX_GAP)
        return false;
    count_sequence(p, t);
    /* + 1: a byte is inside the skip while p->skip is not 0 after its own decrement */
    p->skip = (uint16_t)(f->len + MAVLINK_CRC_LEN + 1 +
                         (f->incompat_flags ? MAVLINK_SIGNATURE_LEN : 0));
    p->state = ST_IDLE;
    return true;
}

static bool sender_tracked(mavlink_parser_t *p)
{
    const mavlink_seq_track_t *t = sender_slot(p);
    return t && t->used;
}

/* The id is complete: look it up and check the length against what the spec allows
 * (v1: the base length, or the full one as node-mavlink sends it, nothing between;
 * v2: up to full, shorter payloads being truncated zeros). An unknown id in sequence
 * starts a skip. Inside a skipped frame a known id's header from any sender starts a
 * frame, which its CRC then confirms or refuses (a new sender's frames behind an
 * unknown frame cut short must arrive); one refused in its header there is part of
 * the skipped frame and not counted. */
static void header_done(mavlink_parser_t *p)
{
    mavlink_msg_info_t info;
    mavlink_frame_t *f = &p->frame;
    uint32_t *refused = &p->stats.unknown_ids;
    if (!mavlink_msg_info(f->msgid, &info)) {
        if (start_skip(p)) {
            count(refused, 1);
            return;
        }
    } else {
        refused = &p->stats.bad_frames;
        bool ok = f->version == 2 ? f->len <= info.full_len
                                  : f->len == info.base_len || f->len == info.full_len;
        /* inside a skip, an untracked sender's frame must end inside it too (a real one
         * behind a cut frame does; a false start in a whole one would run on into the
         * next real frame), and the skip goes on until its CRC has passed */
        if (ok && p->skip_mark) {
            if (sender_tracked(p))
                p->skip = 0;
            else if ((uint16_t)(f->len + MAVLINK_CRC_LEN) >= p->skip)
                ok = false;
        }
        if (ok) {
            p->crc_extra = info.crc_extra;
            p->full_len = info.full_len;
            p->idx = 0;
            p->state = f->len ? ST_PAYLOAD : ST_CRC1;
            return;
        }
    }
    reject_header(p, refused);
}

/* The second CRC byte: decide the frame's fate. */
static const mavlink_frame_t *frame_done(mavlink_parser_t *p, uint8_t byte)
{
    mavlink_frame_t *f = &p->frame;
    bool is_signed = (f->incompat_flags & MAVLINK_INCOMPAT_SIGNED) != 0;
    uint16_t crc = mavlink_crc_step(p->crc, p->crc_extra);
    if (crc != (uint16_t)(p->crc_lo | ((uint16_t)byte << 8))) {
        /* one begun inside a skipped frame was (most likely) part of it: not counted,
         * and the skip goes on (its payload bytes did not count it down) */
        if (p->skip)
            p->skip = (uint16_t)(p->skip - f->len);
        reject(p, p->skip_mark ? NULL : &p->stats.crc_errors, byte);
        return NULL;
    }
    /* A good CRC: the frame arrived, signed or not, so its sequence number counts
     * (a skipped signed frame is not a lost one), and any skip is over. */
    p->skip = 0;
    count_sequence(p, sender_slot(p));
    if (is_signed) { /* signing is not used: consume the signature, drop the frame */
        count(&p->stats.signed_frames, 1);
        p->idx = MAVLINK_SIGNATURE_LEN;
        p->state = ST_SIGNATURE;
        return NULL;
    }
    memset(f->payload + f->len, 0, (size_t)(p->full_len - f->len));
    count(&p->stats.frames, 1);
    p->state = ST_IDLE;
    return f;
}

/* Every state but the payload; kept out of line so that the payload bytes (most of
 * the traffic) do not pay for its register saves on the AVR. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static const mavlink_frame_t *parse_other(mavlink_parser_t *p, uint8_t byte)
{
    mavlink_frame_t *f = &p->frame;
    if (p->skip)
        p->skip--;
    if (p->state != ST_IDLE && p->state < ST_CRC1) {
        p->crc = mavlink_crc_step(p->crc, byte);
        p->hdr[p->hdr_n++] = byte; /* the header states: at most 9 bytes */
    }
    switch (p->state) {
    case ST_IDLE:
        start_frame(p, byte);
        break;
    case ST_LEN:
        f->len = byte;
        p->state = f->version == 2 ? ST_INCOMPAT : ST_SEQ;
        break;
    case ST_INCOMPAT:
        f->incompat_flags = byte;
        if (byte & (uint8_t)~MAVLINK_INCOMPAT_SIGNED)
            reject_header(p, &p->stats.bad_frames); /* the spec: drop unknown flags */
        else
            p->state = ST_COMPAT;
        break;
    case ST_COMPAT:
        f->compat_flags = byte;
        p->state = ST_SEQ;
        break;
    case ST_SEQ:
        f->seq = byte;
        p->state = ST_SYSID;
        break;
    case ST_SYSID:
        f->sysid = byte;
        p->state = ST_COMPID;
        break;
    case ST_COMPID:
        f->compid = byte;
        p->state = ST_MSGID0;
        break;
    case ST_MSGID0:
        f->msgid = byte;
        if (f->version == 1)
            header_done(p);
        else
            p->state = ST_MSGID1;
        break;
    case ST_MSGID1:
        p->state = ST_MSGID2;
        break;
    case ST_MSGID2: /* the id's first two bytes are in p->hdr */
        f->msgid = (uint32_t)byte << 16 | (uint16_t)((uint16_t)p->hdr[7] << 8 | p->hdr[6]);
        header_done(p);
        break;
    case ST_CRC1:
        p->crc_lo = byte;
        p->state = ST_CRC2;
        break;
    case ST_CRC2:
        return frame_done(p, byte);
    case ST_SIGNATURE:
        if (--p->idx == 0)
            p->state = ST_IDLE;
        break;
    default:
        p->state = ST_IDLE;
        break;
    }
    return NULL;
}

/* The bytes a refused header took after its magic, again; a candidate refused among
 * them gives back its own, from the byte after its magic (each such magic lies
 * further on, so this ends). RESCAN_ACTIVE keeps mavlink_parse_byte from starting
 * another rescan inside this one. Out of line, like parse_other, for the payload
 * bytes' sake. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void rescan(mavlink_parser_t *p)
{
    uint8_t buf[sizeof p->hdr];
    uint8_t n = p->hdr_n, start = 0;
    memcpy(buf, p->hdr, n);
    for (uint8_t i = 0; i < n;) {
        p->rescan = RESCAN_ACTIVE;
        if (p->state == ST_IDLE)
            start = i;
        (void)mavlink_parse_byte(p, buf[i++]);
        if (p->rescan & RESCAN_PENDING)
            i = (uint8_t)(start + 1);
    }
    p->rescan = 0;
}

const mavlink_frame_t *mavlink_parse_byte(mavlink_parser_t *p, uint8_t byte)
{
    const mavlink_frame_t *done = NULL;
    if (p->state != ST_PAYLOAD) {
        done = parse_other(p, byte);
        if (p->rescan == RESCAN_PENDING)
            rescan(p);
        return done;
    }
    p->crc = mavlink_crc_step(p->crc, byte);
    p->frame.payload[p->idx] = byte;
    if (++p->idx == p->frame.len)
        p->state = ST_CRC1;
    return NULL;
}
