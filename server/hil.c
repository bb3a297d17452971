/* hil.c — the HIL runner: one experiment on a board (virtual, serial:, tcp:).
 *
 * The run reads as its life cycle:
 *     open the board (start the vboard child, or open the port: a real board resets)
 *     wait for its HEARTBEAT, streaming sensor frames at rest all along
 *     read its build id and MAVLink version; push the gains (PARAM_SET), read them back
 *     calibrate the level, then arm (closed-loop scenarios)
 *     the step loop: lockstep, or real time on its own thread (hil_loop.c)
 *     disarm, stop the stream, store the link metrics and the board's messages
 * Anything that fails before the loop starts is a `failed` run; anything during it
 * is `aborted`; either way the reason is stored and the rows so far are kept. The
 * plant, sensors, scenario and recording are the run context's (run.h), the same
 * pieces board `none` uses. The set-up fails when the board answers nothing for
 * HIL_SILENT_MS ("board silent during set-up"), or takes longer than HIL_SETUP_MAX_S
 * plus three times its priming plus 30 ms a primed frame (three round trips of a
 * frame at 115200 baud: a lockstep priming at 1000 Hz is 10,000 of them). Test hooks: HILBENCH_LINK_CORRUPT=RATE flips a bit in
 * that fraction of the bytes crossing the link, both ways; HILBENCH_SETUP_MAX_S sets
 * the set-up's limit. */
#include "hil_internal.h"

#include <limits.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stddef.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include <unistd.h>

#include "decimal.h"
#include "sil.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int ms_until(int64_t deadline_ns)
{
    int64_t left = deadline_ns - now_ns();
    return left <= 0 ? 0 : (int)((left + 999999) / 1000000);
}

int hil_board_spec_check(const char *spec, char *err, size_t errlen)
{
    bool is_virtual;
    link_spec_t ls;
    link_error_t e;
    if (hil_board_spec_parse(spec, &is_virtual, &ls, &e) == 0)
        return 0;
    snprintf(err, errlen, "%s", e.msg);
    return -1;
}

uint64_t hil_frame_time_us(const hil_run_t *h, long g)
{
    if (h->setup_dt_us == h->dt_us)
        return HIL_T0_US + (uint64_t)llround((double)g * h->dt_us);
    if (g <= h->step_base) /* set-up frames: at the set-up rate */
        return HIL_T0_US + (uint64_t)llround((double)g * h->setup_dt_us);
    return HIL_T0_US + (uint64_t)llround((double)h->step_base * h->setup_dt_us +
                                         (double)(g - h->step_base) * h->dt_us);
}

void hil_link_lost(hil_run_t *h)
{
    char why[256];
    link_error_t e = link_last_error(h->board.link);
    h->link_dead = true;
    /* the pty closes as the vboard dies: give its exit a moment, to say what happened */
    bool alive = hil_board_alive(&h->board, why, sizeof why);
    for (int i = 0; alive && h->board.child && i < 30; i++) {
        usleep(10000);
        alive = hil_board_alive(&h->board, why, sizeof why);
    }
    h->link_stalled = alive && e.kind == LINK_ERR_TIMEOUT;
    if (!alive)
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
    else if (h->link_stalled)
        snprintf(h->reason, sizeof h->reason,
                 "link lost: the board stopped reading its link (%.200s)", e.msg);
    else
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", e.msg);
}

int hil_retry_ms(const hil_run_t *h)
{
    if (!(h->answer_ms >= 0))
        return HIL_RETRY_MS;
    double ms = 4.0 * h->answer_ms;
    return ms < HIL_RETRY_MIN_MS ? HIL_RETRY_MIN_MS : ms > HIL_RETRY_MS ? HIL_RETRY_MS : (int)ms;
}

static void note_answer_ms(hil_run_t *h, double ms)
{
    h->answer_ms = isnan(h->answer_ms) ? ms : 0.9 * h->answer_ms + 0.1 * ms;
}

double hil_link_bytes_per_s(const hil_run_t *h)
{
    link_kind_t kind = link_kind(h->board.link);
    if (kind == LINK_KIND_TCP || kind == LINK_KIND_PIPE)
        return 1e9;
    double baud = h->s.board_baud > 0 ? (double)h->s.board_baud
                  : h->board.is_virtual ? LINK_DEFAULT_BAUD : h->board.baud;
    return h->board.is_virtual ? baud / 11.0 : baud / 10.0;
}

bool hil_gps_due(hil_run_t *h, uint64_t t_us)
{
    /* from step 0 on (the wind-down too), slots of run time, step 0's frame their zero:
     * board `none` takes its GPS by the same slots (sil.c), so both fly on the GPS of
     * the same steps' frames */
    if (h->step_base != LONG_MAX)
        t_us -= hil_frame_time_us(h, h->step_base);
    long slot = (long)(t_us / 100000);
    if (slot == h->gps_slot)
        return false;
    h->gps_slot = slot;
    return true;
}

/* Whether an echo names a set-up frame sent so far (set-up frames are at their own
 * spacing from frame 0 on). */
static bool setup_echo_sent(const hil_run_t *h, uint32_t echo)
{
    int32_t d = (int32_t)(echo - (uint32_t)hil_frame_time_us(h, 0));
    if (d < 0)
        return false;
    long g = lround((double)d / h->setup_dt_us);
    return g < h->frame_index && (uint32_t)hil_frame_time_us(h, g) == echo;
}

/* Each answer during the set-up, as it is parsed: one naming a set-up frame sent is
 * the board alive; one naming none is counted (with its echo, for the reason). */
static void on_setup_answer(void *ctx, const hil_answer_t *a)
{
    hil_run_t *h = ctx;
    if (setup_echo_sent(h, a->echo)) {
        h->setup_matched++;
    } else {
        h->setup_wrong_echoes++;
        h->setup_wrong_echo = a->echo;
    }
}

static void stage(hil_run_t *h, const char *what);

/* Set-up: a board that answered no frame it was sent for HIL_SILENT_MS since its
 * heartbeat is silent (a frozen process, a bridge that lost its board, or answers
 * whose echo names no frame: those are no sign that the frames are flown); a set-up
 * past its allowance has stalled. Either fails the run: 0 while neither, -1 with
 * h->reason. Not after the run: the disarm's own attempts are bounded, and it keeps
 * the reason. */
static int setup_alive(hil_run_t *h)
{
    int64_t now = now_ns();
    if (!h->setup_heard_ns || h->setup_matched != h->setup_answers) {
        h->setup_answers = h->setup_matched;
        h->setup_heard_ns = now;
    }
    if (h->winding_down || !h->s.have_heartbeat)
        return 0;
    if (h->setup_deadline_ns && now > h->setup_deadline_ns && h->step_base == LONG_MAX) {
        snprintf(h->reason, sizeof h->reason,
                 "the set-up took more than %.0f s (%.90s): the board answers, but too slowly",
                 h->setup_limit_s,
                 h->stage[0] ? h->stage : "setting up");
        return -1;
    }
    if (now - h->setup_heard_ns < (int64_t)HIL_SILENT_MS * 1000000)
        return 0;
    char why[256];
    if (!hil_board_alive(&h->board, why, sizeof why)) {
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
        return -1;
    }
    h->board_silent = true;
    if (h->setup_wrong_echoes)
        snprintf(h->reason, sizeof h->reason,
                 "board silent during set-up (%.90s): it answers, but for %d s no answer "
                 "named a sensor frame it was sent (wrong echo, e.g. time_usec %" PRIu32
                 "): is it firmware_shim?",
                 h->stage[0] ? h->stage : "setting up", HIL_SILENT_MS / 1000,
                 h->setup_wrong_echo);
    else if (h->setup_matched == 0)
        /* a heartbeat, and never an answer: another firmware (ArduCopter put back) */
        snprintf(h->reason, sizeof h->reason,
                 "board silent during set-up (%.90s): it sends heartbeats but answered no "
                 "sensor frame in %d s: is it firmware_shim, not ArduCopter? (make flash PORT=...)",
                 h->stage[0] ? h->stage : "setting up", HIL_SILENT_MS / 1000);
    else
        snprintf(h->reason, sizeof h->reason,
                 "board silent during set-up (%.90s): no answer to a sensor frame for %d s",
                 h->stage[0] ? h->stage : "setting up", HIL_SILENT_MS / 1000);
    return -1;
}

int hil_setup_frame(hil_run_t *h)
{
    if (setup_alive(h) != 0)
        return -1;
    long g = h->frame_index++;
    uint64_t t = hil_frame_time_us(h, g);
    long per_s = lround(1e6 / h->setup_dt_us) > 0 ? lround(1e6 / h->setup_dt_us) : 1;
    uint64_t bytes_before = link_counters(h->board.link).bytes_written;
    hil_hold(&h->s); /* with any command sent just before: one burst */
    if ((g % per_s == 0 && hil_send_heartbeat(&h->s) != 0) ||
        (hil_gps_due(h, t) && hil_send_gps(&h->s, &h->rest, t) != 0) ||
        hil_send_sensor(&h->s, &h->rest, t) != 0 || hil_flush(&h->s) != 0) {
        hil_link_lost(h);
        return -1;
    }
    /* lockstep: wait for the answer (briefly while the board may still be booting);
     * real time: one step period, whatever comes, but at least 100 frames a second so
     * that a slow run still passes the board's arming check (ARM_MIN_FRAMES in 100 ms
     * of its own clock); the frames' times still advance by one step each */
    int period_ms = (int)ceil(h->setup_dt_us / 1000.0);
    /* ...and in real time no faster than the link carries the burst: a run above the
     * link's capacity would otherwise start with a backlog of a second of frames,
     * which the steps (that only keep it from growing) never drain */
    int link_ms = (int)ceil((double)(link_counters(h->board.link).bytes_written - bytes_before) *
                            1000.0 / hil_link_bytes_per_s(h));
    if (period_ms > 10)
        period_ms = 10;
    if (link_ms > period_ms)
        period_ms = link_ms;
    bool side = h->board.side_fd >= 0;
    int wait_ms = h->draining ? HIL_DRAIN_MS : h->realtime ? period_ms
                  : side ? HIL_SIDE_SAFETY_MS : h->s.have_answer ? hil_retry_ms(h) : 100;
    int64_t sent = now_ns(), deadline = sent + (int64_t)wait_ms * 1000000;
    int64_t give_up = sent + (int64_t)HIL_RETRY_MS * 1000000;
    int resends = 0;
    hil_board_side_mark(&h->board);
    for (;;) {
        bool answered = h->s.have_answer && h->s.last.echo == (uint32_t)t;
        if (answered && !h->realtime && !side)
            note_answer_ms(h, (double)(h->s.last.rx_ns - sent) * 1e-6);
        /* lockstep: done when answered, or with the side channel when the board went
         * idle after it (answered or not: the next input then finds it idle) */
        bool idle = side && hil_board_side_done(&h->board);
        /* lockstep: an unanswered frame (lost on the link, or its answer) is resent
         * when the board went idle without answering (up to HIL_SETUP_RESENDS times)
         * or, without the side channel, every hil_retry_ms until HIL_RETRY_MS have
         * passed, so that a lossy link still gives the board nearly every set-up
         * frame, one after another: its estimator settles on the priming as on board
         * none, and its arming check finds the frames it wants. Giving up only after
         * HIL_RETRY_MS keeps a slow answer (a loaded machine) from changing how many
         * frames the set-up takes. */
        bool resend = !h->realtime && h->s.have_answer &&
                      (side ? resends < HIL_SETUP_RESENDS : now_ns() < give_up);
        if ((!h->realtime && (answered || (idle && !resend))) || (h->draining && answered))
            return 0;
        if (setup_alive(h) != 0)
            return -1;
        int left = ms_until(deadline);
        if (resend && (side ? idle : left == 0)) {
            resends++;
            if (hil_send_sensor(&h->s, &h->rest, t) != 0) {
                hil_link_lost(h);
                return -1;
            }
            sent = now_ns();
            deadline = sent + (int64_t)wait_ms * 1000000;
            hil_board_side_mark(&h->board);
            continue;
        }
        if (left == 0)
            return 0;
        /* wake for the silence check too (a frozen vboard never goes idle) */
        int silent_left = h->s.have_heartbeat && !h->winding_down
                              ? ms_until(h->setup_heard_ns + (int64_t)HIL_SILENT_MS * 1000000)
                              : left;
        if (hil_wait_io(h, left < silent_left + 1 ? left : silent_left + 1) < 0) {
            hil_link_lost(h);
            return -1;
        }
    }
}

static void record_baud(hil_run_t *h);

int hil_wait_io(hil_run_t *h, int timeout_ms)
{
    struct pollfd p[2] = { { link_fd(h->board.link), POLLIN, 0 },
                           { h->board.side_fd, POLLIN, 0 } };
    int n = h->board.side_fd >= 0 ? 2 : 1;
    if (poll(p, (nfds_t)n, timeout_ms) > 0 && n == 2 && p[1].revents)
        hil_board_side_read(&h->board);
    int r = hil_pump(&h->s, 0) < 0 ? -1 : 0;
    if (!h->messages_deferred)
        hil_store_messages(h);
    /* the board's baud as soon as it says it in the set-up (its text may come late, or
     * be lost and come again): the provenance the run's row gets as it begins, and the
     * warning, then, not only at the end; the step loops take it from the link budget */
    if (h->s.board_baud != h->baud_recorded && h->step_base == LONG_MAX &&
        !h->messages_deferred && h->rc.provenance)
        record_baud(h);
    return r;
}

typedef bool (*setup_cond_t)(const hil_run_t *h, const void *arg);

/* Stream at-rest frames until cond holds, for at most max_frames frames and timeout_ms:
 * 1, 0 on timeout, -1 link lost or stopped. A budget in frames rather than wall time
 * keeps a lockstep set-up the same byte stream however fast this machine is. */
static int setup_until_n(hil_run_t *h, setup_cond_t cond, const void *arg, long max_frames,
                         int timeout_ms)
{
    int64_t deadline = now_ns() + (int64_t)timeout_ms * 1000000;
    for (long n = 0; !cond(h, arg); n++) {
        if (now_ns() >= deadline || n >= max_frames)
            return 0;
        if (!h->winding_down && run_stop_flagged(&h->rc)) {
            run_stop_requested(&h->rc, h->reason, sizeof h->reason); /* its words */
            return -1;
        }
        char why[256];
        if (!hil_board_alive(&h->board, why, sizeof why)) {
            snprintf(h->reason, sizeof h->reason, "%.250s", why);
            return -1;
        }
        if (hil_setup_frame(h) != 0)
            return -1;
    }
    return 1;
}

static int setup_until(hil_run_t *h, setup_cond_t cond, const void *arg, int timeout_ms)
{
    return setup_until_n(h, cond, arg, LONG_MAX, timeout_ms);
}

/* The frames to wait for a reply on the given attempt: doubling from 10, up to 160. */
static long backoff_frames(int attempt)
{
    return 10L << (attempt < 4 ? attempt : 4);
}

/* ---- the handshake -------------------------------------------------------------- */

static bool have_heartbeat(const hil_run_t *h, const void *arg)
{
    (void)arg;
    return h->s.have_heartbeat;
}

/* Only listen, up to quiet_ms, for the board's first heartbeat: 1 heard, 0 not,
 * -1 link lost or stopped. */
static int listen_for_heartbeat(hil_run_t *h, int quiet_ms)
{
    int64_t end = now_ns() + (int64_t)quiet_ms * 1000000;
    while (!h->s.have_heartbeat && now_ns() < end) {
        if (run_stop_flagged(&h->rc)) {
            run_stop_requested(&h->rc, h->reason, sizeof h->reason);
            return -1;
        }
        char why[256];
        if (!hil_board_alive(&h->board, why, sizeof why)) {
            snprintf(h->reason, sizeof h->reason, "%.250s", why);
            return -1;
        }
        if (hil_wait_io(h, 50) < 0) {
            hil_link_lost(h);
            return -1;
        }
    }
    return h->s.have_heartbeat;
}

static int wait_heartbeat(hil_run_t *h)
{
    int allowance_s = h->board.resets_on_open ? HIL_HEARTBEAT_S_SERIAL : HIL_HEARTBEAT_S;
    int64_t t0 = now_ns();
    if (h->board.resets_on_open && listen_for_heartbeat(h, HIL_BOOT_QUIET_S * 1000) < 0)
        return -1;
    int left_ms = allowance_s * 1000 - (int)((now_ns() - t0) / 1000000);
    int r = setup_until(h, have_heartbeat, NULL, left_ms > 0 ? left_ms : 0);
    if (r == 0) {
        uint64_t bytes_in = link_counters(h->board.link).bytes_read;
        hil_quiet_t quiet = hil_quiet_kind(&h->s, bytes_in);
        const char *hint = h->board.is_virtual
                               ? "the firmware in the virtual board is not answering"
                           : quiet == HIL_QUIET_GARBAGE && !h->board.is_serial
                               ? "bytes came but no MAVLink frame parses: wrong baud rate on "
                                 "the bridge's serial side? (firmware_shim runs 115200 on USB, "
                                 "57600 on a radio, or its build's BAUD)"
                           : quiet == HIL_QUIET_GARBAGE
                               ? "bytes came but no MAVLink frame parses: wrong baud rate? "
                                 "(firmware_shim runs 115200 on USB, 57600 on a radio, or its "
                                 "build's BAUD: serial:PATH@BAUD)"
                           : !h->board.is_serial && quiet == HIL_QUIET_NO_HEARTBEAT
                               ? "MAVLink frames came but no HEARTBEAT: is the bridge connected "
                                 "to a board running firmware_shim?"
                           : !h->board.is_serial && !h->board.resets_on_open
                               ? "not a byte came back: is the bridge connected to a board "
                                 "running firmware_shim at its baud? (one its connect resets "
                                 "needs tcp:HOST:PORT,reset)"
                           : !h->board.is_serial
                               ? "not a byte came back: is the bridge connected to a board "
                                 "running firmware_shim at its baud?"
                           : quiet == HIL_QUIET_NO_HEARTBEAT
                               ? "MAVLink frames came but no HEARTBEAT: is it firmware_shim? "
                                 "(make flash PORT=...)"
                               : "not a byte came: is firmware_shim flashed on it (make flash "
                                 "PORT=...), the right port and baud rate?";
        /* whole: the longest hint (about 150 characters) fits with a 60-character board
         * name in the 256 of h->reason; a hint cut mid-word reads as another one */
        snprintf(h->reason, sizeof h->reason, "no heartbeat from %.60s within %d s: %s",
                 h->rc.req.board, allowance_s, hint);
        return -1;
    }
    if (r < 0)
        return -1;
    if (h->s.armed) {
        /* something else armed it (a ground station, a run on another bench): sensor
         * frames would fly it, so none more. The way out disarms it, as any armed board. */
        snprintf(h->reason, sizeof h->reason,
                 "the board was already armed when the run began (its heartbeat says so): "
                 "it was sent a disarm; find what armed it, then start the run again");
        return -1;
    }
    stage(h, "reading its build id");
    /* A build id usually follows the first heartbeat; give it a few frames, then ask
     * again (MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: firmware_shim repeats its text),
     * as a corrupted link may have lost the text. */
    for (int ask = 0; ask < 3 && !h->s.build_id[0]; ask++) {
        if (ask > 0) {
            float p[7] = { 1, 0, 0, 0, 0, 0, 0 };
            hil_hold(&h->s);
            if (hil_send_command(&h->s, HIL_MAV_CMD_REQUEST_CAPABILITIES, p, 0) != 0) {
                hil_link_lost(h);
                return -1;
            }
        }
        for (int i = 0; i < 10 && !h->s.build_id[0]; i++)
            if (hil_setup_frame(h) != 0)
                return -1;
    }
    return 0;
}

/* The list is complete, or has stopped coming: no new PARAM_VALUE for HIL_LIST_QUIET
 * times the longest gap between its values so far, in frames, and at least
 * HIL_LIST_QUIET_MIN frames (some were lost on the link, or its tail never comes), or
 * for HIL_LIST_QUIET_MS of wall time. A board that lists slowly (one value every few
 * frames, as firmware_shim does while armed) is so waited for to the end, not asked
 * again, which would restart its list each time; a gap counted in frames keeps a
 * lockstep set-up the same byte stream. Complete is not enough: a repeated request
 * restarts the board's list, whose tail would still be on the link, with the old
 * values, when the PARAM_SETs begin; so the list must also have ended (its last index
 * after its first) since the request. */
#define HIL_LIST_QUIET 4
#define HIL_LIST_QUIET_MIN 25
#define HIL_LIST_QUIET_MS 3000
typedef struct list_wait {
    uint64_t seen;
    long quiet_frames, max_gap;
    int64_t heard_ns; /* the newest value's wall time (the request's at first) */
    uint64_t ends_before;
} list_wait_t;

static bool params_complete(const hil_run_t *h)
{
    return h->s.param_count >= 0 && json_object_size(h->s.params) >= (size_t)h->s.param_count;
}

static bool params_settled(const hil_run_t *h, const void *arg)
{
    list_wait_t *w = (list_wait_t *)arg;
    if (params_complete(h) && h->s.param_list_ends > w->ends_before)
        return true;
    if (h->s.param_values != w->seen) {
        w->seen = h->s.param_values;
        if (w->quiet_frames > w->max_gap)
            w->max_gap = w->quiet_frames;
        w->quiet_frames = 0;
        w->heard_ns = now_ns();
        return false;
    }
    long limit = HIL_LIST_QUIET * w->max_gap;
    if (limit < HIL_LIST_QUIET_MIN)
        limit = HIL_LIST_QUIET_MIN;
    bool wall_quiet = now_ns() - w->heard_ns > (int64_t)HIL_LIST_QUIET_MS * 1000000;
    /* before the board's first value ever, only the wall-time bound: how long its
     * list takes to begin is the first gap, not yet known */
    return (++w->quiet_frames > limit && h->s.param_values > 0) || wall_quiet;
}

#define HIL_PARAM_ATTEMPTS 10
#define HIL_LIST_ROUNDS 3

typedef struct param_wait { uint64_t mismatched_before; } param_wait_t;

static bool param_answered(const hil_run_t *h, const void *arg)
{
    const param_wait_t *w = arg;
    return h->s.param_watch.matched > 0 || h->s.param_watch.mismatched > w->mismatched_before;
}

/* Two values as text, with enough digits to tell them apart (a value a few ULPs off
 * the one asked reads the same at %g). */
static void two_values(char *a, char *b, size_t len, float x, float y)
{
    snprintf(a, len, "%g", (double)x);
    snprintf(b, len, "%g", (double)y);
    if (strcmp(a, b) == 0) {
        snprintf(a, len, "%.9g", (double)x);
        snprintf(b, len, "%.9g", (double)y);
    }
}

/* PARAM_SET one gain and check the value the board reports back; resent, waiting
 * longer each time, while no PARAM_VALUE for it comes (either frame may be lost).
 * A PARAM_VALUE that confirms the value sent (hil_param_confirms: the same float to a
 * few ULPs, or the same whole number on an integer parameter) confirms it, and the
 * value as the board said it is the one recorded; one with another value may be an
 * older answer still on the link, so the value is asked again, and the board is
 * said to have kept another value only when two PARAM_SETs in a row are answered
 * with the same other value and none with the value sent. */
static int set_param(hil_run_t *h, const char *name, float want)
{
    int r = 0;
    uint64_t texts_before = h->s.texts;
    int same_other = 0; /* PARAM_SETs in a row answered with `other` */
    float other = 0.0f;
    hil_param_watch(&h->s, name, want);
    for (int attempt = 0; attempt < HIL_PARAM_ATTEMPTS && h->s.param_watch.matched == 0; attempt++) {
        param_wait_t w = { h->s.param_watch.mismatched };
        hil_hold(&h->s);
        if (hil_send_param_set(&h->s, name, want) != 0) {
            hil_link_lost(h);
            r = -1;
            break;
        }
        r = setup_until_n(h, param_answered, &w, backoff_frames(attempt), 1000);
        if (r < 0 || h->s.param_watch.matched > 0)
            break;
        if (r == 1) {
            same_other = same_other > 0 && h->s.param_watch.other == other ? same_other + 1 : 1;
            other = h->s.param_watch.other;
            if (same_other >= 2)
                break;
        }
    }
    bool matched = h->s.param_watch.matched > 0;
    float got = h->s.param_watch.got;
    bool other_whole = hil_param_type_is_integer(h->s.param_watch.other_type);
    hil_param_watch(&h->s, NULL, 0.0f);
    if (r < 0)
        return -1;
    if (matched) {
        /* the confirmed value as the board holds it, whatever older answer the
         * dictionary last took in */
        json_object_set_new(h->s.params, name, json_real(got));
        return 0;
    }
    char a[32], b[32];
    if (same_other >= 2) {
        two_values(a, b, sizeof a, other, want);
        snprintf(h->reason, sizeof h->reason, "the board kept %.16s = %s, not %s as asked (%s)",
                 name, a, b,
                 other_whole && nearbyintf(want) != want
                     ? "an integer parameter on the board: it holds whole numbers"
                     : "out of its range?");
        return -1;
    }
    bool said = h->s.texts > texts_before; /* what it said since the PARAM_SET */
    snprintf(h->reason, sizeof h->reason, "the board did not confirm %.16s = %g%s%.60s%s",
             name, (double)want, said ? " (it said: " : "", said ? h->s.last_text : "",
             said ? ")" : "");
    return -1;
}

/* The board gets the gains board `none` would fly with (defaults, the run's --set
 * gains, hover thrust from the airframe, declination from the sensors' field): list
 * what it has, set what differs, and record its confirmed values as the provenance. */
static int sync_gains(hil_run_t *h)
{
    char err[256];
    sil_t *sil = sil_new(h->rc.gain_overrides, &h->rc.af, &h->rc.sensors_cfg, err, sizeof err);
    if (!sil) {
        snprintf(h->reason, sizeof h->reason, "%.250s", err);
        return -1;
    }
    json_t *want = sil_gains_json(sil);
    sil_free(sil);
    /* the list again while values are missing (lost on the link); what still is
     * missing then is set, and its PARAM_VALUE read, one by one below */
    int r = 0;
    long max_gap = 0; /* the board's pace, kept from one request to the next */
    for (int round = 0; round < HIL_LIST_ROUNDS && r >= 0 && !params_complete(h); round++) {
        list_wait_t w = { h->s.param_values, 0, max_gap, now_ns(), h->s.param_list_ends };
        hil_hold(&h->s);
        /* bounded by params_settled's quiet, and the set-up's own allowance */
        r = hil_send_param_request_list(&h->s) == 0 ? setup_until(h, params_settled, &w, INT_MAX)
                                                     : (hil_link_lost(h), -1);
        max_gap = w.max_gap;
    }
    const char *name;
    json_t *v;
    json_object_foreach(want, name, v) {
        if (r < 0)
            break;
        json_t *have = json_object_get(h->s.params, name);
        float target = (float)json_number_value(v);
        if (!have || !hil_param_confirms(target, (float)json_number_value(have),
                                         hil_param_type(&h->s, name)))
            r = set_param(h, name, target) == 0 ? 1 : -1;
    }
    json_decref(want);
    if (r < 0)
        return -1;
    run_set_provenance(&h->rc, "gains", json_deep_copy(h->s.params));
    return 0;
}

/* The estimator's slow states settle on seconds of frames at rest before arming, as
 * on a real board and as board `none` does (sil.c): frames from the run's own sensor
 * models, so the noise the run then sees is the same as `none`'s. */
static int first_setpoint(hil_run_t *h);

_Static_assert(sizeof(sensor_frame_t) == offsetof(sensor_frame_t, acc_ms2) + 18 * sizeof(double),
               "sensor_frame_t: doubles from acc_ms2 on");

/* sum += f / n, field by field (the time is not summed: the sum keeps f's). */
static void frame_add(sensor_frame_t *sum, const sensor_frame_t *f, long n)
{
    double *d = &sum->acc_ms2[0];
    const double *x = &f->acc_ms2[0];
    size_t count = (sizeof *f - offsetof(sensor_frame_t, acc_ms2)) / sizeof(double);
    for (size_t i = 0; i < count; i++)
        d[i] += x[i] / (double)n;
    sum->time_us = f->time_us;
}

/* Also sends the first setpoint at every sixth of the way through: MAVLink confirms
 * no setpoint, and a copy lost on a corrupted link (47 and 61 bytes: 38 and 46 % of
 * them at 1 % of bytes corrupted) would leave the board without its target. In the priming, not after it, so that the frames
 * before arming stay as many, and as noisy, as board `none` sees (quiet extra frames
 * there moved the board's altitude estimate by centimetres). */
/* HILBENCH_PRIME_S, when it is a plain decimal of seconds in (0, HIL_PRIME_ENV_MAX_S]
 * (empty: unset, as the other hooks). Anything else (abc, nan, 0x10, -1, 0, 1e308) is
 * ignored, and said once on stderr as the store's hooks do, so a mistyped test
 * neither runs with no priming nor waits for ever. */
#define HIL_PRIME_ENV_MAX_S 3600.0
static bool prime_from_env(double *prime_s)
{
    static atomic_bool warned;
    const char *env = getenv("HILBENCH_PRIME_S");
    if (!env || !*env)
        return false;
    double v;
    if (decimal_parse(env, &v) == DECIMAL_OK && v > 0 && v <= HIL_PRIME_ENV_MAX_S) {
        *prime_s = v;
        return true;
    }
    if (!atomic_exchange(&warned, true))
        fprintf(stderr, "hilbench: warning: HILBENCH_PRIME_S='%.40s' is not a number of "
                        "seconds, more than 0 and at most %.0f: ignored\n",
                env, HIL_PRIME_ENV_MAX_S);
    return false;
}

static double prime_seconds(const hil_run_t *h)
{
    double prime_s;
    return prime_from_env(&prime_s) ? prime_s : h->realtime ? HIL_PRIME_RT_S : HIL_PRIME_S;
}

/* The link's baud: the board's own word when it gave it (firmware_shim's build text
 * says its UART's rate, which over a pty or a bridge need not be the spec's), else the
 * spec's; the virtual board's default is the firmware's USB rate. 0 on tcp:. */
static long link_baud(const hil_run_t *h)
{
    bool has_baud = h->board.is_virtual || (h->board.is_serial && h->board.baud > 0) ||
                    link_kind(h->board.link) == LINK_KIND_PTY;
    if (!has_baud)
        return 0;
    if (h->s.board_baud > 0)
        return h->s.board_baud;
    return h->board.is_virtual ? LINK_DEFAULT_BAUD : h->board.baud;
}

/* Once: a serial board whose stated baud is not its spec's (a pty to a BAUD=N virtual
 * board, a bridge whose far side runs another rate). Its word is the link budget. */
static void check_stated_baud(hil_run_t *h)
{
    if (h->baud_warned || !h->board.is_serial || h->s.board_baud <= 0 ||
        h->s.board_baud == h->board.baud)
        return;
    h->baud_warned = true;
    char note[300];
    snprintf(note, sizeof note,
             "the board says its UART runs at %ld baud, the spec %d: the link budget and "
             "link_baud use the board's %ld (on a USB port say serial:PATH@%ld)",
             h->s.board_baud, h->board.baud, h->s.board_baud, h->s.board_baud);
    run_say_warning(&h->rc, note);
    hil_event(h, NAN, "warning", note);
}

/* The run's conditions the request does not say: the link's baud (serial, and the
 * virtual board's simulated USB rate; a tcp: link has none) and the priming length,
 * with where it came from when HILBENCH_PRIME_S set it. */
static void record_baud(hil_run_t *h)
{
    long baud = link_baud(h);
    check_stated_baud(h);
    run_set_provenance(&h->rc, "link_baud", baud > 0 ? json_integer(baud) : json_null());
    h->baud_recorded = h->s.board_baud;
}

static void record_link_and_priming(hil_run_t *h)
{
    record_baud(h);
    run_set_provenance(&h->rc, "prime_s", json_real(prime_seconds(h)));
    double prime_s;
    if (prime_from_env(&prime_s))
        run_set_provenance(&h->rc, "prime_s_from", json_string("HILBENCH_PRIME_S"));
}

static int prime(hil_run_t *h)
{
    double prime_s = prime_seconds(h);
    long frames = lround(prime_s * 1e6 / h->setup_dt_us);
    sensor_frame_t mean = { 0 };
    int r = 0;
    for (long i = 0; i < frames && r == 0; i++) {
        sensors_synth(h->rc.sensors, &h->rc.plant, &h->rest);
        if (i > 0 && i % (frames / 6 > 0 ? frames / 6 : 1) == 0 && i < frames)
            r = first_setpoint(h);
        r = r == 0 ? hil_setup_frame(h) : r;
        if (run_stop_flagged(&h->rc)) {
            run_stop_requested(&h->rc, h->reason, sizeof h->reason);
            r = -1;
        }
        frame_add(&mean, &h->rest, frames);
    }
    /* The frames up to arming (the calibration, the arm exchange) carry the mean of the
     * primed ones: board `none` calibrates its level and arms on the sensor model's
     * frames, biases and all, and noise-free frames taught the board other trims (0.4
     * deg apart); one primed frame repeated pulled its attitude by that frame's noise
     * (0.005 rad). The mean draws no more noise, so the steps' noise stays `none`'s. */
    if (r == 0 && frames > 0)
        h->rest = mean;
    return r;
}

typedef struct ack_wait { uint16_t command; uint64_t acks_before; } ack_wait_t;

static bool ack_seen(const hil_run_t *h, const void *arg)
{
    const ack_wait_t *w = arg;
    return h->s.acks > w->acks_before && h->s.ack_command == w->command;
}

static const char *mav_result_name(int r)
{
    static const char *const names[] = { "accepted", "temporarily rejected", "denied",
                                         "unsupported", "failed", "in progress", "cancelled" };
    return r >= 0 && r < 7 ? names[r] : "unknown result";
}

#define HIL_COMMAND_ATTEMPTS 8
#define HIL_BURST_FRAMES HIL_ARM_MAX_FRAMES

/* HIL_BURST_FRAMES at-rest sensor frames, held to go out with what follows (a
 * command): the board's arming check wants ARM_MIN_FRAMES frames in its last 100 ms,
 * which frames answered one at a time may not give when the link loses half of them
 * (1 % of bytes corrupted loses half the 72-byte frames); back to back, at the link's
 * byte rate, 100 ms holds about 14. 0, or -1 when the link failed.
 *
 * Where the board's clock is its own (real time, or a board other than the --fast
 * virtual one) and the link is faster than the board flies frames, the burst goes no
 * faster than HIL_BOARD_FRAME_MS a frame: its receive ring (256 bytes on
 * firmware_shim, three frames) overflows otherwise. At 500000 baud the link brings a
 * frame in 1.4 ms and the AVR flies one in 3.8 ms: back to back, the ring dropped the
 * bytes behind it, the arm command among them (4,369 bytes in one failed set-up at
 * 200 Hz). Paced by time, not by the board's answers, so that a lossy link (half the
 * answers lost at 1 % of bytes corrupted) does not spread the burst beyond the
 * board's 100 ms window; at 115200 baud (the link slower than the board) it goes back
 * to back as before. */
#define HIL_BOARD_FRAME_MS 4.5 /* firmware_shim flies a frame in ~3.8 ms at 16 MHz */

static int burst_frames(hil_run_t *h)
{
    /* a sensor frame and its share of GPS, on the wire */
    double link_frame_ms = 80.0 * 1000.0 / hil_link_bytes_per_s(h);
    bool paced = (h->realtime || !h->board.is_virtual) && link_frame_ms < HIL_BOARD_FRAME_MS;
    int64_t next = now_ns();
    for (int i = 0; i < HIL_BURST_FRAMES; i++) {
        if (paced && i > 0) {
            if (hil_flush(&h->s) != 0)
                return -1;
            next += (int64_t)(HIL_BOARD_FRAME_MS * 1e6);
            while (now_ns() < next)
                if (hil_wait_io(h, ms_until(next)) < 0)
                    return -1;
            hil_hold(&h->s);
        }
        uint64_t t = hil_frame_time_us(h, h->frame_index++);
        /* the stream's GPS at 10 Hz of frame time goes on through a burst */
        if ((hil_gps_due(h, t) && hil_send_gps(&h->s, &h->rest, t) != 0) ||
            hil_send_sensor(&h->s, &h->rest, t) != 0)
            return -1;
    }
    return 0;
}

/* COMMAND_LONG until its COMMAND_ACK: 0 accepted, 1 refused or unanswered (reason
 * set), -1 link lost. */
static int hil_command(hil_run_t *h, uint16_t command, const float param[7], const char *what)
{
    int r = 0;
    uint64_t texts_before = h->s.texts;
    /* resent when unanswered (the command or its ACK lost), and when "temporarily
     * rejected" (a corrupted link can leave the board a frame short of its arming
     * check): then after more frames of the stream, more each time, and each resend
     * behind a burst, unanswered or not: frames answered one at a time in --fast give
     * the board's clock more than 100 ms per few frames that got through, and an
     * unanswered arm without a burst was mostly refused the next time (1 % of bytes
     * corrupted failed the set-up in 2 of 16 runs) */
    for (int attempt = 0; attempt < HIL_COMMAND_ATTEMPTS; attempt++) {
        ack_wait_t w = { command, h->s.acks };
        hil_hold(&h->s);
        if ((attempt > 0 && burst_frames(h) != 0) ||
            hil_send_command(&h->s, command, param, h->confirmation++) != 0) {
            hil_link_lost(h);
            return -1;
        }
        r = setup_until_n(h, ack_seen, &w, backoff_frames(attempt), 1000);
        if (r < 0)
            return -1;
        if (r == 1 && h->s.ack_result != 1 /* MAV_RESULT_TEMPORARILY_REJECTED */)
            break;
        for (long i = 0; r == 1 && i < backoff_frames(attempt); i++)
            if (hil_setup_frame(h) != 0)
                return -1;
    }
    if (r == 0) {
        snprintf(h->reason, sizeof h->reason, "the board did not answer the %s command", what);
        return 1;
    }
    if (h->s.ack_result != 0) {
        bool said = h->s.texts > texts_before; /* what it said since the command */
        snprintf(h->reason, sizeof h->reason, "the board refused to %.10s: %.30s%s%.60s%s", what,
                 mav_result_name(h->s.ack_result), said ? " (" : "", said ? h->s.last_text : "",
                 said ? ")" : "");
        return 1;
    }
    return 0;
}

/* Arming moves the board's altitude zero to here: the session drops the estimate it
 * had when the ACK arrives (hil_session.c), so the rows take only those that follow. */
static int arm(hil_run_t *h, bool on)
{
    float p[7] = { on ? 1.0f : 0.0f, 0, 0, 0, 0, 0, 0 };
    return hil_command(h, HIL_MAV_CMD_ARM_DISARM, p, on ? "arm" : "disarm");
}

/* ---- the level calibration ----------------------------------------------------- */

#define HIL_MAV_CMD_PREFLIGHT_CALIBRATION 241
#define HIL_LEVEL_TEXT "level calibrated: trim"

static bool trims_given(const hil_run_t *h)
{
    for (int i = 0; i < h->rc.req.n_params; i++)
        if (strncasecmp(h->rc.req.params[i].key, "AHRS_TRIM_", 10) == 0)
            return true;
    return false;
}

typedef struct text_wait { size_t messages_before; double x_deg, y_deg; } text_wait_t;

/* "level calibrated: trim x -1.50 y 0.25 deg", said since the command. */
static bool level_text_seen(const hil_run_t *h, const void *arg)
{
    text_wait_t *w = (text_wait_t *)arg;
    for (size_t i = w->messages_before; i < h->s.n_messages; i++)
        if (sscanf(h->s.messages[i].text, HIL_LEVEL_TEXT " x %lf y %lf deg", &w->x_deg,
                   &w->y_deg) == 2)
            return true;
    return false;
}

void hil_event(hil_run_t *h, double t_s, const char *kind, const char *message)
{
    if (!h->rc.store || !h->rc.id)
        return;
    /* through the run's writer once it runs: stored with its next batch, so the step
     * loop (a lockstep one answers the board from this thread) never waits on the
     * disk or on another connection's lock */
    if (h->rc.writer && store_writer_event(h->rc.writer, t_s, kind, message) == STORE_OK)
        return;
    char err[128];
    store_event_add(h->rc.store, h->rc.id, t_s, kind, message, err, sizeof err);
}

static void warn_event(hil_run_t *h, const char *message) { hil_event(h, NAN, "warning", message); }

/* As board `none` does (sil.c), the level is calibrated at rest after the priming
 * stream and before arming, unless the run sets the trims: the accelerometer's bias is
 * otherwise a level error the estimator cannot see. The command goes out in the burst
 * of the next at-rest frame, so the stream never pauses. Older firmware answers
 * UNSUPPORTED: a warning, and the board flies on its own trims. The trims it reports
 * go into the provenance (the gains, and level_trim_x/y_deg as it said them). */
static int calibrate_level(hil_run_t *h)
{
    if (trims_given(h)) {
        run_set_provenance(&h->rc, "level_calibration", json_string("skipped: the run sets AHRS_TRIM"));
        return 0;
    }
    text_wait_t w = { h->s.n_messages, NAN, NAN };
    float p[7] = { 0, 0, 0, 0, 2.0f /* param5: level */, 0, 0 };
    /* the text with the trims may be lost on the link: calibrating again at rest finds
     * the same trims, so the command is simply repeated */
    for (int attempt = 0; attempt < 3 && isnan(w.x_deg); attempt++) {
        int r = hil_command(h, HIL_MAV_CMD_PREFLIGHT_CALIBRATION, p, "calibrate");
        if (r < 0)
            return -1;
        if (r == 1 && h->s.acks && h->s.ack_command == HIL_MAV_CMD_PREFLIGHT_CALIBRATION &&
            h->s.ack_result == 3 /* MAV_RESULT_UNSUPPORTED */) {
            h->reason[0] = '\0';
            warn_event(h, "the board does not support the level calibration (older firmware?): "
                          "it flies with the accelerometer level it has, unlike board none");
            run_set_provenance(&h->rc, "level_calibration", json_string("unsupported by the board"));
            return 0;
        }
        if (r != 0)
            return -1;
        run_set_provenance(&h->rc, "level_calibration", json_string("accepted"));
        /* a fixed count of frames for the text (it trails the ACK by its bytes' time on
         * the UART), whenever it comes: lockstep runs stay identical frame for frame */
        for (int i = 0; i < 10; i++)
            if (hil_setup_frame(h) != 0)
                return -1;
        if (setup_until_n(h, level_text_seen, &w, 40, 1000) < 0)
            return -1;
    }
    if (isnan(w.x_deg)) {
        warn_event(h, "the board calibrated its level but did not say the trims");
        return 0;
    }
    run_set_provenance(&h->rc, "level_trim_x_deg", json_real(w.x_deg));
    run_set_provenance(&h->rc, "level_trim_y_deg", json_real(w.y_deg));
    /* the gains as confirmed before now hold the old trims: the board's new ones
     * (to its text's 0.01 deg) */
    json_object_set_new(h->s.params, "AHRS_TRIM_X", json_real(w.x_deg * M_PI / 180.0));
    json_object_set_new(h->s.params, "AHRS_TRIM_Y", json_real(w.y_deg * M_PI / 180.0));
    run_set_provenance(&h->rc, "gains", json_deep_copy(h->s.params));
    return 0;
}

/* ---- around the loop --------------------------------------------------------------- */

static void rest_from_plant(hil_run_t *h)
{
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = false;
    sensors_t *quiet = sensors_new(&cfg);
    if (quiet) {
        sensors_synth(quiet, &h->rc.plant, &h->rest);
        sensors_free(quiet);
    }
}

static void corruption_hook(hil_run_t *h)
{
    const char *c = getenv("HILBENCH_LINK_CORRUPT");
    double rate = c ? strtod(c, NULL) : 0;
    if (rate > 0 && rate < 1) {
        link_set_corruption(h->board.link, rate, h->rc.req.seed);
        json_object_set_new(h->rc.extra_metrics, "link_corrupt_rate", json_real(rate));
    }
}

/* A motor test was sent (open loop): the board drives a motor until the test's
 * timeout unless it is disarmed, which ends the test. */
static bool motor_test_sent(const hil_run_t *h)
{
    return h->motor_test_sent; /* even one to 1000 us: the test holds until its timeout */
}

/* Disarm and stop the stream, on every way out once the board answered: a board that
 * was armed or given a motor test is disarmed until it says so; one that went silent
 * is sent the disarm once, without waiting seconds more for an answer that is not
 * coming (its own sensor-timeout failsafe stops it too). */
/* A disarm a real board did not confirm is said, since its motors may still turn (the
 * virtual board has none, and is stopped after the run). Its own failsafe disarms it
 * once the sensor stream stops, if its firmware still runs. */
static void unconfirmed_disarm(hil_run_t *h)
{
    if (h->board.is_virtual)
        return;
    const char *note = "the board did not confirm the disarm: it may still be armed until "
                       "its failsafe (the sensor stream has stopped); check it before "
                       "going near the propellers";
    run_say_warning(&h->rc, note);
    warn_event(h, note);
}

static bool overrun_text_seen(const hil_run_t *h, const void *arg)
{
    return h->s.overrun_texts > *(const uint64_t *)arg;
}

/* After the run, the board's own count of the bytes its receive ring dropped (said in
 * the text that follows its build id, which firmware_shim repeats when asked): what
 * came faster than it flew it, which the server cannot see (a command lost that way
 * is just unanswered). Its change since its first text is the run's; the count is
 * 16 bits on the board. rx_overruns_run stays -1 when a text is missing. */
static void ask_rx_overruns(hil_run_t *h)
{
    if (h->s.overrun_texts == 0)
        return; /* not firmware_shim, or its text was lost: nothing to compare with */
    uint64_t before = h->s.overrun_texts;
    float p[7] = { 1, 0, 0, 0, 0, 0, 0 };
    hil_hold(&h->s);
    h->asked_texts_from = atomic_load_explicit(&h->s.n_messages, memory_order_acquire);
    h->s.build_asked = true; /* the build text it answers with is no reboot */
    if (hil_send_command(&h->s, HIL_MAV_CMD_REQUEST_CAPABILITIES, p, 0) != 0 ||
        setup_until_n(h, overrun_text_seen, &before, 20, 500) != 1)
        return;
    /* a rebooted board counts from 0 again: from its first text after the reboot */
    long base = h->rebooted ? h->s.board_rx_overruns_repeat : h->s.board_rx_overruns_first;
    if (base >= 0)
        h->rx_overruns_run = (h->s.board_rx_overruns - base) & 0xffff;
}

static void wind_down(hil_run_t *h, bool armed)
{
    h->rx_overruns_run = -1;
    bool spinning = armed || h->s.armed || motor_test_sent(h);
    if (h->link_dead) {
        /* a board that stopped reading (a write deadline passed; not a link that closed
         * or vanished) may read again: one disarm, bounded by the write deadline */
        if (spinning && h->link_stalled) {
            float p[7] = { 0 };
            hil_discard(&h->s);
            if (hil_send_command(&h->s, HIL_MAV_CMD_ARM_DISARM, p, h->confirmation++) == 0)
                hil_flush(&h->s);
        }
        /* a link that closed or vanished: nothing more can be sent or heard; the
         * board's failsafe disarms it once the stream stops (the reason says so) */
        if (spinning && h->link_stalled)
            unconfirmed_disarm(h);
        return;
    }
    char keep[256];
    snprintf(keep, sizeof keep, "%s", h->reason);
    h->realtime = false;    /* answered frames from here on */
    h->winding_down = true; /* a stopped run still disarms */
    /* what is held was never sent, and should not be now: an arm command queued
     * behind a burst when the stop came would go out after the last look at it */
    hil_discard(&h->s);
    if (h->board_silent) { /* armed or not (it may have armed unheard): one disarm */
        float p[7] = { 0 };
        hil_send_command(&h->s, HIL_MAV_CMD_ARM_DISARM, p, h->confirmation++);
        if (spinning) /* not waited for: a silent board confirms nothing */
            unconfirmed_disarm(h);
    } else if (spinning && arm(h, false) != 0) {
        unconfirmed_disarm(h); /* no more frames: its failsafe is what stops it now */
    } else {
        ask_rx_overruns(h);
    }
    hil_flush(&h->s);
    snprintf(h->reason, sizeof h->reason, "%s", keep);
    if (h->rx_overruns_run > 0 && keep[0]) {
        char more[96];
        snprintf(more, sizeof more, " (the board dropped %ld bytes it received: they came "
                 "faster than it flew them)", h->rx_overruns_run);
        strncat(h->reason, more, sizeof h->reason - strlen(h->reason) - 1);
    }
}

/* The board says its build id, and its memory line after it, at boot, again at the
 * first heartbeat it hears, and once more when asked at the end (for its overrun
 * count): a run's events hold the build id once, and a memory line after a repeat only
 * when it came during the steps (t_s known), where its figures are the run's. A build
 * id said again during the steps, unasked, is the board rebooting (a watchdog, a
 * brown-out) or starting a session again after lost heartbeats (board_gave_up in
 * hil_loop.c tells which): that one is kept, with its memory line. */
static bool repeated_boot_text(hil_run_t *h, const hil_message_t *m, size_t index)
{
    bool after_repeat = h->after_repeat;
    h->after_repeat = false;
    bool asked_or_setup = isnan(m->t_s) || (h->asked_texts_from && index >= h->asked_texts_from);
    if (h->s.build_id[0] && strcmp(m->text, h->s.build_id) == 0) {
        if (!h->build_text_stored || !asked_or_setup) {
            h->build_text_stored = true;
            return false;
        }
        h->after_repeat = true;
        return true;
    }
    return after_repeat && isnan(m->t_s) && strncmp(m->text, "sram free", 9) == 0;
}

void hil_store_messages(hil_run_t *h)
{
    if (!h->rc.store || !h->rc.id)
        return;
    size_t n = atomic_load_explicit(&h->s.n_messages, memory_order_acquire);
    for (; h->messages_stored < n; h->messages_stored++) {
        const hil_message_t *m = &h->s.messages[h->messages_stored];
        if (!repeated_boot_text(h, m, h->messages_stored))
            hil_event(h, m->t_s, "board", m->text);
    }
}

/* At the end: the messages not stored yet, and how many did not fit. */
static void store_board_messages(hil_run_t *h)
{
    if (!h->rc.store || !h->rc.id)
        return;
    hil_store_messages(h);
    if (h->s.messages_dropped) {
        char note[96];
        snprintf(note, sizeof note, "%llu more board messages not kept (only the first %d are)",
                 (unsigned long long)h->s.messages_dropped, HIL_MAX_MESSAGES);
        warn_event(h, note);
    }
}

/* A real-time run whose board could not keep up flew on stale motor values, and its
 * figures are not the scenario's: more than HIL_WARN_LOST_FRAC of its frames never
 * answered, more than HIL_WARN_HELD_FRAC of its steps held (above half the link's
 * capacity answers come a step late, pipelined, which is normal: each step still
 * applies a fresh one), or a median latency over HIL_WARN_LATENCY_PERIODS periods (a
 * board or link too slow for the rate: answers queue). The run stays done (it ran
 * every step and its rows say what happened; a latency that grows without bound ends
 * with its frames lost, the same warning), and a warning says so, on stderr and among
 * its events. Only a run that ended done: an aborted one says why in its reason (a
 * board gone silent has its frames lost and its steps held, and "lower --rate" would
 * be the wrong advice). Step 0 is left out of the held fraction (it can only fly the
 * set-up's answer), and a run of under HIL_WARN_MIN_S of steps has too few to say. */
#define HIL_WARN_LOST_FRAC 0.2
#define HIL_WARN_HELD_FRAC 0.5
#define HIL_WARN_LATENCY_PERIODS 5.0
#define HIL_WARN_MIN_S 1.0

static void warn_not_kept_up(hil_run_t *h, exp_status_t status)
{
    long steps = h->rc.step;
    if (!h->realtime || status != EXP_DONE || steps <= 0 ||
        (double)steps * h->rc.step_dt_s < HIL_WARN_MIN_S - 1e-9)
        return;
    double p50_ms = hil_hist_quantile(&h->st.latency_ms, 0.5);
    double period_ms = 1000.0 / h->rc.rate_hz;
    uint64_t held_after_0 = h->st.held_steps - (h->step0_held && h->st.held_steps ? 1 : 0);
    bool lost = (double)h->st.frames_lost > HIL_WARN_LOST_FRAC * (double)h->st.frames_sent;
    bool held = (double)held_after_0 > HIL_WARN_HELD_FRAC * (double)(steps - 1);
    bool slow = isfinite(p50_ms) && p50_ms > HIL_WARN_LATENCY_PERIODS * period_ms;
    if (!lost && !held && !slow)
        return;
    char lat[96];
    if (isfinite(p50_ms))
        snprintf(lat, sizeof lat, "latency p50 %.1f ms (%.1f periods of %.1f ms)", p50_ms,
                 p50_ms / period_ms, period_ms);
    else
        snprintf(lat, sizeof lat, "no frame answered");
    char note[320];
    snprintf(note, sizeof note,
             "the board did not keep up in real time: %llu of %llu frames lost, %llu of %ld "
             "steps after the first held, %s: the motors flew on stale answers; lower "
             "--rate or use --lockstep",
             (unsigned long long)h->st.frames_lost, (unsigned long long)h->st.frames_sent,
             (unsigned long long)held_after_0, steps - 1, lat);
    run_say_warning(&h->rc, note);
    warn_event(h, note);
}

/* A serial run is warned up front when its rate is above the link's capacity
 * (link_budget); a tcp: link has no figure to warn by, so a real-time run there is
 * warned afterwards when the bound on frames in flight (hil_loop.c) skipped more than
 * HIL_WARN_SKIPPED_FRAC of its steps: the board, or its bridge's serial side, took
 * fewer frames than offered, and the rate it took is the one to ask for. */
#define HIL_WARN_SKIPPED_FRAC 0.05

static void warn_tcp_skipped(hil_run_t *h, exp_status_t status)
{
    long steps = h->rc.step;
    if (!h->realtime || status != EXP_DONE || hil_link_bytes_per_s(h) < 1e8 || steps <= 0 ||
        (double)steps * h->rc.step_dt_s < HIL_WARN_MIN_S - 1e-9 ||
        (double)h->frames_skipped <= HIL_WARN_SKIPPED_FRAC * (double)steps)
        return;
    double taken_hz = h->rc.rate_hz * (double)(steps - (long)h->frames_skipped) / (double)steps;
    char note[320];
    snprintf(note, sizeof note,
             "the board took fewer frames than offered over tcp: %llu of %ld steps not sent "
             "(frames_skipped: too many frames unanswered), about %.0f of %g a second; "
             "use --rate %.0f or less",
             (unsigned long long)h->frames_skipped, steps, taken_hz, h->rc.rate_hz,
             floor(taken_hz));
    run_say_warning(&h->rc, note);
    warn_event(h, note);
}

static void link_metrics(hil_run_t *h, exp_status_t status)
{
    warn_not_kept_up(h, status);
    warn_tcp_skipped(h, status);
    json_t *o = h->rc.extra_metrics;
    const mavlink_stats_t *ps = hil_rx_stats(&h->s);
    hil_stats_to_json(&h->st, h->realtime, o);
    json_object_set_new(o, "crc_errors", json_integer(ps->crc_errors));
    json_object_set_new(o, "bad_frames", json_integer(ps->bad_frames));
    json_object_set_new(o, "board_seq_lost", json_integer(ps->seq_lost));
    /* the text that says the board's baud may come after the set-up looked */
    if (h->s.board_baud > 0 && link_baud(h) > 0) {
        check_stated_baud(h);
        run_set_provenance(&h->rc, "link_baud", json_integer(link_baud(h)));
    }
    if (h->rx_overruns_run >= 0)
        json_object_set_new(o, "board_rx_overruns", json_integer(h->rx_overruns_run));
    if (h->rx_overruns_run > 0 && status == EXP_DONE) { /* a run that ended says it in its reason */
        char note[200];
        snprintf(note, sizeof note, "the board dropped %ld bytes it received (they came faster "
                 "than it flew them): frames or commands were lost on the board; lower --rate",
                 h->rx_overruns_run);
        run_say_warning(&h->rc, note);
        warn_event(h, note);
    }
    link_counters_t c = link_counters(h->board.link);
    json_object_set_new(o, "link_bytes_in", json_integer((json_int_t)c.bytes_read));
    json_object_set_new(o, "link_bytes_out", json_integer((json_int_t)c.bytes_written));
    if (c.bytes_corrupted)
        json_object_set_new(o, "link_bytes_corrupted", json_integer((json_int_t)c.bytes_corrupted));
}

/* A board that booted again during the steps (hil_loop.c ends the run with the
 * reason) keeps the run's firmware_build as the set-up read it: the build whose gains
 * were confirmed; one that came back as another build says which, in the provenance.
 * A build text said again that the run went on through (no sign of a reboot after
 * it: firmware_shim says it when the server's heartbeats were lost for 3 s) is a
 * note, beside the board's text among the events. */
static void note_build_repeats(hil_run_t *h)
{
    if (!h->s.build_repeats)
        return;
    if (strcmp(h->s.repeat_text, h->s.build_id) != 0)
        run_set_provenance(&h->rc, "firmware_build_after_reboot", json_string(h->s.repeat_text));
    if (h->rebooted)
        return;
    char note[240];
    snprintf(note, sizeof note, "the board said its build id again during the run, unasked "
             "(%llu time%s, the last at t = %.3f s), and flew on: it heard no server heartbeat "
             "for a while (lost on the link: firmware_shim then says it), or it rebooted as "
             "the run ended", (unsigned long long)h->s.build_repeats,
             h->s.build_repeats == 1 ? "" : "s", h->s.repeat_t_s);
    hil_event(h, NAN, "note", note);
}

/* The run's first setpoint goes out before arming: the frames between arming and the
 * first step then already fly it (the altitude hold computes its thrust on every
 * second frame; without this a first step that falls between would hold the idle
 * thrust of the set-up). */
static int first_setpoint(hil_run_t *h)
{
    exp_setpoint_t sp;
    h->rc.sc->setpoint(&h->rc.sv, 0.0, &sp);
    hil_hold(&h->s);
    if (hil_send_setpoint(&h->s, sp.roll_rad, sp.pitch_rad, sp.yaw_rad, sp.thrust, sp.alt_hold,
                          sp.alt_m - h->alt_ref_m,
                          (uint32_t)(hil_frame_time_us(h, h->frame_index) / 1000),
                          HIL_SP_BOTH) != 0) {
        hil_link_lost(h);
        return -1;
    }
    h->sp_last = sp;
    h->sp_sent = true;
    h->sp_sent_step = 0;
    return 0;
}

/* Real time: the set-up's burst (the parameter list, the arm exchange) may still be
 * queued in the link; a few frames that each wait for their answer empty it, so the
 * run's first steps do not inherit its latency. The board is armed by now: no frame
 * waits longer than HIL_DRAIN_MS, well inside its 100 ms failsafe (an answer slow on a
 * loaded machine, waited for as in lockstep, up to 250 ms, once let the board fail
 * safe before step 0). */
static int drain(hil_run_t *h)
{
    if (!h->realtime)
        return 0;
    h->draining = true;
    int r = 0, clear = 0;
    /* until two frames in a row are answered within the wait: the link is empty (a
     * burst back to back at 115200 queues ~100 ms; each frame sent meanwhile feeds the
     * board, so its failsafe does not see a pause) */
    for (int i = 0; i < HIL_DRAIN_FRAMES && r == 0 && clear < 2; i++) {
        long g = h->frame_index;
        r = hil_setup_frame(h);
        bool answered = h->s.have_answer && h->s.last.echo == (uint32_t)hil_frame_time_us(h, g);
        clear = answered ? clear + 1 : 0;
    }
    h->draining = false;
    return r;
}

/* Armed, no output goes below MOT_PWM_MIN as the board confirmed it, so answers
 * below it on every motor mean a disarmed board; with MOT_PWM_MIN at 1000 an armed
 * idle looks the same, and only the board's text and heartbeat can tell. */
static void watch_idle(hil_run_t *h)
{
    double min_us = json_number_value(json_object_get(h->s.params, "MOT_PWM_MIN"));
    h->s.idle_below_us = h->rc.sc->closed_loop && min_us > 1000.0 ? min_us : 0;
}

/* What the set-up does now: in its failure messages and, when stderr is a terminal
 * (`run` shows nothing else until the progress bar), said there. */
static void stage(hil_run_t *h, const char *what)
{
    snprintf(h->stage, sizeof h->stage, "%s", what);
    if (h->rc.hooks.on_stage) /* the live view and GET /api/experiments/ID show it */
        h->rc.hooks.on_stage(h->rc.hooks.ctx, what);
    /* test hook: a stop that lands as this stage begins (the races around arming) */
    const char *stop_at = getenv("HILBENCH_TEST_STOP_AT_STAGE");
    if (stop_at && *stop_at && !strcmp(stop_at, what) && h->rc.hooks.stop)
        atomic_store(h->rc.hooks.stop, true);
    if (isatty(STDERR_FILENO))
        fprintf(stderr, "hilbench: setting up the board (%s): %s...\n", h->rc.req.board, what);
}

/* Real time on a serial link sends, however many steps it skips for want of room
 * (hil_loop.c), a sensor frame at least every HIL_SKIP_MAX_GAP_MS (the board fails
 * safe after 100 ms without one), HIL_GPS at 10 Hz, a heartbeat a second and the
 * setpoint's refresh (both its messages) once a second: below about 24 kbaud that
 * alone is more than the link carries, and the queue, and every answer's latency,
 * would grow for the whole run. Such a run is refused before arming (a failed run
 * naming the least baud; lockstep has no such floor). */
static double realtime_least_Bps(const hil_run_t *h)
{
    double rate_hz = h->rc.rate_hz;
    /* the frame goes at the first step at least HIL_SKIP_MAX_GAP_MS after the last */
    double steps_apart = ceil(HIL_SKIP_MAX_GAP_MS * 1e-3 * rate_hz - 1e-9);
    double frames_hz = rate_hz / (steps_apart > 1 ? steps_apart : 1);
    double gps_hz = rate_hz < 10.0 ? rate_hz : 10.0;
    double setpoint_Bps = h->rc.sc->closed_loop
                              ? HIL_SP_ATTITUDE_FRAME_BYTES + HIL_SP_POSITION_FRAME_BYTES : 0;
    return frames_hz * HIL_SENSOR_FRAME_BYTES + gps_hz * HIL_GPS_FRAME_BYTES +
           HIL_HEARTBEAT_FRAME_BYTES + setpoint_Bps;
}

/* 0, or -1 with h->reason: real time on a link too slow for its least stream. */
static int realtime_link_fits(hil_run_t *h)
{
    double link_Bps = hil_link_bytes_per_s(h);
    if (!h->realtime || link_Bps >= 1e8) /* tcp: no baud (hil_loop.c bounds it otherwise) */
        return 0;
    double least_Bps = realtime_least_Bps(h);
    if (least_Bps <= link_Bps)
        return 0;
    double bits = h->board.is_virtual ? 11.0 : 10.0; /* as hil_link_bytes_per_s reckons */
    long least_baud = (long)ceil(least_Bps * bits);
    static const long standard[] = { 38400, 57600, 115200, 230400, 460800, 500000, 921600 };
    long next = 0;
    for (size_t i = 0; i < sizeof standard / sizeof standard[0] && !next; i++)
        if (standard[i] >= least_baud)
            next = standard[i];
    snprintf(h->reason, sizeof h->reason,
             "the link is too slow for real time: even skipping steps it sends %.0f B/s (a "
             "sensor frame every %d ms for the board's failsafe, GPS, heartbeat, setpoint), "
             "%ld baud carries %.0f: it needs %ld baud or more (%ld); run it --lockstep",
             least_Bps, HIL_SKIP_MAX_GAP_MS, lround(link_Bps * bits), link_Bps, least_baud, next);
    return -1;
}

/* Before the steps: the link's byte rate (the board's own baud when it said it), and in
 * real time a warning when the run's frames need more than it carries: the steps
 * whose frame would queue are then not sent (hil_loop.c), so the figures stay honest,
 * but the run is not the one asked for; and a link too slow for real time at all
 * refused (realtime_link_fits: again here, as the board's word on its baud may have
 * come after the set-up's first look). 0, or -1 with h->reason. */
static int link_budget(hil_run_t *h)
{
    if (realtime_link_fits(h) != 0)
        return -1;
    h->link_Bps = h->link_Bps_nominal = hil_link_bytes_per_s(h);
    memset(&h->rate_m, 0, sizeof h->rate_m);
    double extra = 10.0 * HIL_GPS_FRAME_BYTES + HIL_HEARTBEAT_FRAME_BYTES;
    double need = h->rc.rate_hz * HIL_SENSOR_FRAME_BYTES + extra;
    if (h->link_Bps < 1e8) /* not tcp */
        json_object_set_new(h->rc.extra_metrics, "link_capacity_hz",
                            json_real(floor((h->link_Bps - extra) / HIL_SENSOR_FRAME_BYTES)));
    if (!h->realtime || need <= h->link_Bps)
        return 0;
    char note[320];
    snprintf(note, sizeof note,
             "real time at %g Hz needs about %.0f B/s to the board, more than the link's "
             "%.0f B/s (at most about %.0f sensor frames a second): a step whose frame would "
             "wait behind unsent bytes is not sent (counted in frames_skipped and, unless an "
             "answer came, held_steps; not a deadline miss); use --rate %.0f or less",
             h->rc.rate_hz, need, h->link_Bps, floor((h->link_Bps - extra) / HIL_SENSOR_FRAME_BYTES),
             floor((h->link_Bps - extra) / HIL_SENSOR_FRAME_BYTES));
    run_say_warning(&h->rc, note);
    warn_event(h, note);
    return 0;
}

/* The run's row goes to running and its writer starts before the last stage of the
 * set-up, not between it and the first step: these are disk writes (20-30 ms here,
 * well over 100 ms on a busy disk), and an armed board whose sensor stream pauses for
 * its failsafe timeout (FS_TIMEOUT_MS, 100 ms) disarms itself. The stream before
 * arming has no such limit (the board counts the frames' own clock to arm). */
static int begin_run(hil_run_t *h)
{
    watch_idle(h);
    if (link_budget(h) != 0)
        return -1;
    char err[256];
    if (run_begin(&h->rc, err, sizeof err) != 0) {
        snprintf(h->reason, sizeof h->reason, "%s", err);
        return -1;
    }
    hil_store_messages(h);
    h->messages_deferred = true; /* until the loop begins (the board's "armed" waits) */
    return 0;
}

/* A run stopped during its set-up ends for that stop ("stopped", "stopped: the server
 * shut down"), whatever the stage it cut short said; that stage's text follows. */
static void stop_reason_first(hil_run_t *h)
{
    char why[60]; /* "stopped", "stopped: the server shut down" */
    run_stop_requested(&h->rc, why, sizeof why);
    if (!strncmp(h->reason, why, strlen(why)))
        return;
    char full[sizeof h->reason];
    snprintf(full, sizeof full, "%s (during the set-up: %.170s)", why, h->reason);
    snprintf(h->reason, sizeof h->reason, "%s", full);
}

/* Everything before the first step; 0, or -1 with h->reason (a failed run). */
static int set_up(hil_run_t *h, bool *armed)
{
    link_error_t e;
    const char *limit = getenv("HILBENCH_SETUP_MAX_S"); /* test hook */
    h->setup_limit_s = limit && strtod(limit, NULL) > 0 ? strtod(limit, NULL)
                                                         : HIL_SETUP_MAX_S + 3.0 * prime_seconds(h) +
                                                               0.03 * prime_seconds(h) * 1e6 / h->setup_dt_us;
    h->setup_deadline_ns = now_ns() + (int64_t)(h->setup_limit_s * 1e9);
    stage(h, h->board.is_virtual || !strcmp(h->rc.req.board, "virtual")
                 ? "starting the virtual board" : "opening the link");
    if (hil_board_open(&h->board, h->rc.req.board, !h->realtime, h->rc.hooks.stop, &e) != 0) {
        snprintf(h->reason, sizeof h->reason, "%s", e.msg);
        return -1;
    }
    hil_session_init(&h->s, h->board.link);
    h->s.on_answer = on_setup_answer; /* the step loop puts its own in place */
    h->s.on_answer_ctx = h;
    corruption_hook(h);
    rest_from_plant(h);
    stage(h, h->board.resets_on_open ? "waiting for its heartbeat (a board the port reset boots in ~2 s)"
                                     : "waiting for its heartbeat");
    if (wait_heartbeat(h) != 0)
        return -1;
    run_set_provenance(&h->rc, "firmware_build",
                       h->s.build_id[0] ? json_string(h->s.build_id) : json_null());
    run_set_provenance(&h->rc, "mavlink_version", json_integer(h->s.version));
    run_set_provenance(&h->rc, "board_link", json_string(link_kind_name(link_kind(h->board.link))));
    record_link_and_priming(h);
    if (realtime_link_fits(h) != 0) /* before its gains, priming and arming */
        return -1;
    stage(h, "reading and setting its gains");
    if (sync_gains(h) != 0)
        return -1;
    if (!h->rc.sc->closed_loop) {
        if (begin_run(h) != 0)
            return -1;
        stage(h, "streaming sensor frames before the motor test");
        /* open loop: no estimator to settle, but the board takes a motor test only
         * with a sensor stream coming in (ARM_MIN_FRAMES in 100 ms) */
        for (int i = 0; i < 50; i++) {
            if (run_stop_flagged(&h->rc)) { /* stopped here: during the set-up, as it is */
                run_stop_requested(&h->rc, h->reason, sizeof h->reason);
                return -1;
            }
            if (hil_setup_frame(h) != 0)
                return -1;
        }
    } else {
        h->alt_ref_m = plant_alt_m(&h->rc.plant); /* at rest from here to arming */
        char priming[64];
        snprintf(priming, sizeof priming, "priming its estimator at rest for %.3g s of frames",
                 prime_seconds(h));
        stage(h, priming);
        if (prime(h) != 0)
            return -1;
        stage(h, "calibrating its level");
        if (calibrate_level(h) != 0)
            return -1;
        if (first_setpoint(h) != 0 || begin_run(h) != 0)
            return -1;
        stage(h, "arming");
        if (h->realtime)
            hil_setup_boost(h, true);
        /* the pause begin_run made may have emptied the board's 100 ms window of
         * frames, when its clock is its own (a --fast virtual board's is not: its
         * lockstep run stays the same byte stream, whatever the disk took) */
        if ((h->realtime || !h->board.is_virtual) && burst_frames(h) != 0) {
            hil_link_lost(h);
            return -1;
        }
        /* from here on the board may be armed, whatever comes of the command (stopped
         * before it went out, unanswered, its ACK still unread): every way out disarms */
        *armed = true;
        if (arm(h, true) != 0)
            return -1;
    }
    return drain(h);
}

int hil_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                experiment_result_t *result)
{
    hil_run_t *h = calloc(1, sizeof *h);
    char err[256];
    if (!h || hil_stats_init(&h->st) != 0) {
        free(h);
        return experiment_result_failed(result, 0, "out of memory");
    }
    if (run_open(&h->rc, req, sinks, err, sizeof err) != 0) {
        int64_t id = h->rc.id;
        run_close(&h->rc, err);
        hil_stats_free(&h->st);
        free(h);
        return experiment_result_failed(result, id, err);
    }
    h->realtime = req->mode == EXP_MODE_REALTIME;
    h->rc.realtime = h->realtime;
    h->dt_us = 1e6 / h->rc.rate_hz;
    /* set-up frames are not steps: at a low run rate they go at HIL_SETUP_MIN_HZ, so
     * that the board's arming check (ARM_MIN_FRAMES in 100 ms of the frames' clock)
     * passes; from step 0 on the frames' times advance by the run's step */
    h->setup_dt_us = h->rc.rate_hz >= HIL_SETUP_MIN_HZ ? h->dt_us : 1e6 / HIL_SETUP_MIN_HZ;
    h->step_base = LONG_MAX; /* until the loop starts */
    h->answer_ms = NAN;
    h->gps_slot = -1;
    h->best_step = -1;
    bool armed = false;
    int rcode;
    if (h->realtime)
        hil_rt_lock(h);
    if (h->realtime)
        (void)hil_realtime_prepare(h); /* out of memory: the loop tries again and says so */
    if (set_up(h, &armed) != 0) {
        hil_setup_boost(h, false);
        if (h->board.link)
            wind_down(h, armed);
        store_board_messages(h);
        int64_t id = h->rc.id;
        bool stopped = run_stop_flagged(&h->rc);
        if (stopped)
            stop_reason_first(h);
        if (stopped)
            run_close_stopped(&h->rc, h->reason);
        else
            run_close(&h->rc, h->reason);
        rcode = experiment_result_failed(result, id, h->reason);
        if (stopped)
            result->status = EXP_ABORTED;
    } else {
        run_clock_start(&h->rc);
        h->step_base = h->frame_index;
        h->messages_deferred = false;
        exp_status_t status = h->realtime ? hil_realtime_loop(h) : hil_lockstep_loop(h);
        /* the rest frames after the run carry the last state the board saw */
        h->rest = h->rc.frame;
        /* the next frame time after the newest frame sent (rc.step may already be the
         * next step, never sent: skipping its time would show the board a gap) */
        h->frame_index = h->step_base + h->st.newest_step + 1;
        bool was_rt = h->realtime;
        wind_down(h, armed);
        h->realtime = was_rt;
        link_metrics(h, status);
        note_build_repeats(h);
        store_board_messages(h);
        rcode = run_finish(&h->rc, status, status == EXP_DONE ? NULL : h->reason, result);
        run_close(&h->rc, NULL);
    }
    hil_realtime_release(h);
    hil_rt_unlock(h);
    if (h->board.link)
        hil_session_free(&h->s);
    hil_board_close(&h->board);
    hil_board_forget(&h->board);
    hil_stats_free(&h->st);
    free(h);
    return rcode;
}
