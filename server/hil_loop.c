/* hil_loop.c — the HIL step loops: lockstep, and real time on a dedicated thread.
 *
 * One step, either way: sense (run context), send the setpoint when it changed (and
 * once a second as a refresh), HIL_GPS at 10 Hz and HEARTBEAT at 1 Hz of simulated time,
 * the HIL_SENSOR frame; take the board's SERVO_OUTPUT_RAW; motor PWM through the ESC
 * curve into the plant; record; advance.
 *
 * Lockstep waits for the answer to this step's own frame (resending the same frame,
 * which the board answers again without a second flight step, every 250 ms; silent
 * for 2 s is an abort, the vboard's side channel or not; a step answered before the
 * board died keeps its row). An open-loop run on a board
 * fails when the board refuses one of its motor tests. Real time releases steps at absolute times (clock_nanosleep
 * on CLOCK_MONOTONIC), applies the newest answer that has arrived, and holds the
 * previous values when none came since the last step (a held step: no fresh answer
 * applied, step 0 included); a step whose frame would wait behind more than about a
 * frame of unsent bytes (a rate above the link's capacity) is not sent at all: in
 * frames_skipped (and held unless an answer came), not a deadline miss, so that the
 * latency stays that of the link and not of a growing queue (on tcp:, which has no
 * byte rate to model, the bound on frames in flight alone does it); a step's GPS and
 * heartbeat wait a few steps for room rather than push the next frame out. Jitter is the
 * wake-up lateness against the release as it was due (a stall counts in full); a
 * deadline miss is a step whose work ended after the next release; after a stall
 * longer than a period the missed releases are skipped (each a miss), not run back to
 * back. A closed-loop run ends aborted when the board fails
 * safe or disarms by itself: its motors idle from then on. The real-time thread
 * touches only the plant, the link and the store's non-blocking queue: rows for the
 * live hooks and the CSV go through a ring to the calling thread, which does that
 * I/O. */
#include "hil_internal.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* ---- matching answers to steps ---------------------------------------------------- */

#define ECHO_NONE (-1)
#define ECHO_SETUP (-2)

/* Which step an echo names (relative to the newest, so 32-bit wrap does not matter). */
static long echo_step(const hil_run_t *h, uint32_t echo)
{
    long newest = h->st.newest_step;
    if (newest < 0)
        return ECHO_SETUP;
    uint32_t t_new = (uint32_t)hil_frame_time_us(h, h->step_base + newest);
    int32_t delta = (int32_t)(echo - t_new);
    long k = newest + lround((double)delta / h->dt_us);
    if (k < 0 && h->setup_dt_us != h->dt_us) { /* set-up frames at their own spacing */
        int32_t d0 = (int32_t)(echo - (uint32_t)hil_frame_time_us(h, h->step_base));
        long g = h->step_base + lround((double)d0 / h->setup_dt_us);
        return g >= 0 && g <= h->step_base && (uint32_t)hil_frame_time_us(h, g) == echo
                   ? ECHO_SETUP : ECHO_NONE;
    }
    if (k > newest || k < -h->step_base ||
        (uint32_t)hil_frame_time_us(h, h->step_base + k) != echo)
        return ECHO_NONE;
    return k < 0 ? ECHO_SETUP : k;
}

/* Real time: the link's byte rate as the board's answers show it. An answer whose
 * latency is more than a sensor frame's byte time above the lowest yet had bytes queued
 * ahead of its frame: the link was busy. Between two such answers (steps k1 < k2, at
 * t1 and t2) the board read the bytes written after k1's frames up to k2's, which
 * over t2 - t1 is what the link carries (or what the board reads: the slower, the
 * budget either way). Busy intervals are gathered to 0.1 s, a sample, smoothed (a
 * quarter each), within a factor of two of the baud's figure: a pty or simavr at
 * "115200" carries 11 bits a byte, a bridge may carry more than its nominal rate.
 * An interval whose own rate is outside that factor is a stall (a pty's worker
 * thread held bytes back) or its catch-up, not the link's pace. A link that keeps up
 * gives no sample; its figure rises instead when a step was not
 * sent for want of room while the answers came at the floor (link_rate_unused). */
#define RATE_SAMPLE_S 0.1
#define RATE_GAIN 0.25
#define RATE_RISE 1.01

static double rate_margin_ms(const hil_run_t *h)
{
    return HIL_SENSOR_FRAME_BYTES * 1000.0 / h->link_Bps_nominal;
}

static void rate_set(hil_run_t *h, double r)
{
    double lo = 0.5 * h->link_Bps_nominal, hi = 2.0 * h->link_Bps_nominal;
    h->link_Bps = r < lo ? lo : r > hi ? hi : r;
}

/* The lowest latency a board can answer in: its sensor frame's and its answer's byte
 * times (SERVO_OUTPUT_RAW, 29 bytes in v1) at half the nominal rate (a link may carry
 * less than its baud says), and a slack for the board's step and a pty's delivery. The
 * floor of the answers is taken no higher, so a queue that is there from the first
 * answer (a board slower than its link, a backlog built in the set-up) still shows as
 * one instead of becoming the floor. */
#define HIL_ANSWER_BYTES 29
#define HIL_FLOOR_SLACK_MS 10.0

/* A tcp: link has no baud to reckon it by (a bridge to a serial board, a peer): its
 * floor is taken at most HIL_TCP_FLOOR_CAP_MS and HIL_TCP_FLOOR_CAP_PERIODS periods.
 * 30 ms is a bridge's serial side down to about 38400 baud (a sensor frame and its
 * answer, 101 bytes, in 26 ms) and the board's step; the periods are a board that
 * answers on its next tick and a bridge that forwards on a timer of its own (socat,
 * ser2net), which make a floor that grows with the period, not with a queue. Above
 * the cap the floor is a queue (a board slower than the offered rate from the first
 * answer on), and taking it as the floor would keep that queue for good. */
#define HIL_TCP_FLOOR_CAP_MS 30.0
#define HIL_TCP_FLOOR_CAP_PERIODS 2.0

static bool link_unmetered(const hil_run_t *h) { return h->link_Bps_nominal >= 1e8; }

static double latency_floor_cap_ms(const hil_run_t *h)
{
    if (link_unmetered(h))
        return HIL_TCP_FLOOR_CAP_MS + HIL_TCP_FLOOR_CAP_PERIODS * h->rc.step_dt_s * 1e3;
    return (HIL_SENSOR_FRAME_BYTES + HIL_ANSWER_BYTES) * 1000.0 /
               (0.5 * h->link_Bps_nominal) + HIL_FLOOR_SLACK_MS;
}

static void link_rate_answer(hil_run_t *h, long k, int64_t t_ns, double lat_ms)
{
    if (!h->realtime || k < 0)
        return;
    if (!h->rate_m.anchored || lat_ms < h->rate_m.floor_ms)
        h->rate_m.floor_ms = lat_ms;
    double cap_ms = latency_floor_cap_ms(h);
    if (h->rate_m.floor_ms > cap_ms)
        h->rate_m.floor_ms = cap_ms;
    if (link_unmetered(h)) { /* tcp: the floor alone (too_many_in_flight), no byte rate */
        if (h->rate_m.probe_k >= 0 && k >= h->rate_m.probe_k) {
            /* the answer to a frame that went out with none in flight (or to one
             * after it): no queue ahead of it but the board's own, the floor uncapped */
            if (!h->rate_m.floor_known || lat_ms < h->rate_m.floor_ms)
                h->rate_m.floor_ms = lat_ms;
            h->rate_m.floor_known = true;
        }
        h->rate_m.anchored = true;
        h->rate_m.k = k;
        h->rate_m.t_ns = t_ns;
        h->rate_m.lat_ms = lat_ms;
        return;
    }
    double busy_ms = h->rate_m.floor_ms + rate_margin_ms(h);
    if (h->rate_m.anchored && k > h->rate_m.k && k - h->rate_m.k < 256) {
        uint64_t from = h->bytes_after[h->rate_m.k % 256], to = h->bytes_after[k % 256];
        double secs = (double)(t_ns - h->rate_m.t_ns) * 1e-9;
        double own = secs > 0 ? (double)(to - from) / secs : 0; /* this interval's rate */
        /* busy by the answers' latency and by the server's own figure (a latency
         * that a pty's late delivery made is not a backlog: the board then reads at
         * the offered rate, not the link's) */
        if (h->rate_m.lat_ms > busy_ms && lat_ms > busy_ms && to > from &&
            h->queued_bytes > HIL_SENSOR_FRAME_BYTES &&
            own > 0.5 * h->link_Bps_nominal && own < 2.0 * h->link_Bps_nominal) {
            h->rate_m.bytes += (double)(to - from);
            h->rate_m.secs += secs;
        } else {
            /* not busy throughout, or a stall (a pty's kernel worker held the bytes
             * back, then the catch-up): start again */
            h->rate_m.bytes = h->rate_m.secs = 0;
        }
        if (h->rate_m.secs >= RATE_SAMPLE_S) {
            double sample = h->rate_m.bytes / h->rate_m.secs;
            rate_set(h, h->rate_m.samples++ == 0 ? sample
                                                 : (1 - RATE_GAIN) * h->link_Bps + RATE_GAIN * sample);
            h->rate_m.bytes = h->rate_m.secs = 0;
        }
    }
    h->rate_m.anchored = true;
    h->rate_m.k = k;
    h->rate_m.t_ns = t_ns;
    h->rate_m.lat_ms = lat_ms;
}

/* A step not sent for want of room while the newest answer came at the floor: the
 * model was short of the link, which had room; the figure rises 1 %. */
static void link_rate_unused(hil_run_t *h)
{
    if (h->rate_m.anchored && h->link_Bps_nominal < 1e8 &&
        h->rate_m.lat_ms < h->rate_m.floor_ms + 0.25 * rate_margin_ms(h))
        rate_set(h, h->link_Bps * RATE_RISE);
}

static void on_answer(void *ctx, const hil_answer_t *a)
{
    hil_run_t *h = ctx;
    long k = echo_step(h, a->echo);
    if (k == ECHO_SETUP) {
        h->setup_answers_late++; /* not the run's, but a board alive (if far behind) */
        return;
    }
    double lat = hil_stats_answer(&h->st, k, a->rx_ns);
    if (isfinite(lat) && k > h->best_step) {
        link_rate_answer(h, k, a->rx_ns, lat);
        h->best_step = k;
        h->best = *a;
        h->best_latency_ms = lat;
    }
}

/* ---- one step's pieces ------------------------------------------------------------- */

/* Equal, NaN included (an altitude-hold setpoint has no thrust): a setpoint that never
 * compared equal would go out every step and take the link's capacity. */
static bool same_value(double a, double b) { return a == b || (isnan(a) && isnan(b)); }

/* Which of the setpoint's two messages a change from *was to *sp needs: the attitude
 * target carries roll, pitch, yaw and (without altitude hold) the thrust, and leaving
 * altitude hold; the position target the altitude, and entering it. Only those go
 * out: a step-roll sends 47 bytes, not 108, in the step it changes (both at once, with
 * the GPS and heartbeat of a full second, would not fit a 100 Hz period on the link). */
static int changed_parts(const exp_setpoint_t *sp, const exp_setpoint_t *was)
{
    int parts = 0;
    if (!same_value(sp->roll_rad, was->roll_rad) || !same_value(sp->pitch_rad, was->pitch_rad) ||
        !same_value(sp->yaw_rad, was->yaw_rad) || (!sp->alt_hold && was->alt_hold) ||
        (!sp->alt_hold && !same_value(sp->thrust, was->thrust)))
        parts |= HIL_SP_ATTITUDE;
    if (sp->alt_hold && (!was->alt_hold || !same_value(sp->alt_m, was->alt_m)))
        parts |= HIL_SP_POSITION;
    return parts;
}

/* Setpoints (closed loop) or motor tests (open-loop PWM) for this step. A change (its
 * messages that changed) goes before the step's sensor frame (the board flies it from
 * this step on, as board none does). An unchanged setpoint is refreshed once a second
 * of steps, half a second after the change (MAVLink confirms no setpoint: a copy lost
 * to corruption is repaired within the second): one of its two messages a step, after
 * the sensor frame, on a step without GPS or a waiting extra, and in real time only
 * while the step's bytes leave the next step's frame room on the link (h->step_room):
 * a refresh must never delay the next sensor frame. A refresh that found no room
 * waits for the next step that has it. */
static int refresh_parts(hil_run_t *h, const exp_setpoint_t *sp, long k)
{
    long per_s = lround(h->rc.rate_hz) > 0 ? lround(h->rc.rate_hz) : 1;
    /* per_s / 2 is a GPS step at the usual rates (100 Hz: every 10th): the attitude
     * part then goes a step later, the position part the step after */
    if (k != h->sp_sent_step && (k - h->sp_sent_step) % per_s == per_s / 2)
        h->sp_refresh = sp->alt_hold ? HIL_SP_BOTH : HIL_SP_ATTITUDE;
    int parts = h->sp_refresh & HIL_SP_ATTITUDE ? HIL_SP_ATTITUDE : h->sp_refresh & HIL_SP_POSITION;
    int bytes = parts == HIL_SP_ATTITUDE ? HIL_SP_ATTITUDE_FRAME_BYTES : HIL_SP_POSITION_FRAME_BYTES;
    if (!parts || h->step_gps || h->gps_late || h->hb_late ||
        (double)(h->s.out_len + (size_t)bytes) > h->step_room)
        return 0;
    return parts;
}

static int step_commands(hil_run_t *h, uint64_t t_us, bool refresh_pass)
{
    run_ctx_t *rc = &h->rc;
    long k = rc->step;
    if (rc->sc->closed_loop) {
        const exp_setpoint_t *sp = &rc->sp;
        int parts = h->sp_sent ? changed_parts(sp, &h->sp_last) : HIL_SP_BOTH;
        bool changed = parts != 0;
        if (refresh_pass) {
            if (changed || !(parts = refresh_parts(h, sp, k)))
                return 0;
        } else if (!changed) {
            return 0;
        }
        if (hil_send_setpoint(&h->s, sp->roll_rad, sp->pitch_rad, sp->yaw_rad, sp->thrust,
                              sp->alt_hold, sp->alt_m - h->alt_ref_m, (uint32_t)(t_us / 1000),
                              parts) != 0)
            return -1;
        if (changed) {
            h->sp_last = *sp;
            h->sp_sent = true;
            h->sp_sent_step = k;
            h->sp_refresh = 0; /* the next refresh counts from the change */
        } else {
            h->sp_refresh &= ~parts;
        }
    } else if (rc->open.kind == EXP_OPEN_PWM_US && !refresh_pass) {
        /* the board's motor test lasts at most HIL_MOTOR_TEST_MAX_S: a longer run
         * renews the running test halfway through each */
        double run_s = (double)k * rc->step_dt_s;
        double left_s = (double)(rc->n_steps - k) * rc->step_dt_s + 2.0;
        if (left_s > HIL_MOTOR_TEST_MAX_S)
            left_s = HIL_MOTOR_TEST_MAX_S;
        for (int m = 0; m < HIL_MAX_MOTORS; m++) {
            bool renew = h->test_motor == m && run_s - h->test_sent_s >= HIL_MOTOR_TEST_MAX_S / 2;
            if (rc->open.value[m] == h->test_pwm[m] && !renew)
                continue;
            /* MAV_CMD_DO_MOTOR_TEST: instance, throttle type PWM, value, timeout, count;
             * the board tests by output, the one that drives airframe motor m */
            float p[7] = { (float)(rc->output_of_motor[m] + 1), 1.0f, (float)rc->open.value[m],
                           (float)left_s, 1.0f, 0, 0 };
            h->motor_test_sent = true; /* before: a send that fails half way counts */
            h->texts_at_test = h->s.texts;
            if (hil_send_command(&h->s, HIL_MAV_CMD_MOTOR_TEST, p, 0) != 0)
                return -1;
            h->test_pwm[m] = rc->open.value[m];
            h->test_motor = m;
            h->test_sent_s = run_s;
        }
    }
    return 0;
}

/* Real time: a step's one-off extras (HIL_GPS, HEARTBEAT) go out only while the
 * step's bytes leave the next step's sensor frame room on the link (h->step_room);
 * otherwise the extra waits for the next step with room, HIL_EXTRA_WAIT steps at most
 * (then it goes anyway: the link is over its capacity and the skip is honest). So the
 * step where a setpoint change, GPS and heartbeat coincide does not push the next
 * step's frame out. Lockstep has no budget: the same frames in the same steps as
 * board none. */
#define HIL_EXTRA_WAIT 5

static bool extra_fits(hil_run_t *h, int bytes, int *late)
{
    if ((double)(h->s.out_len + (size_t)bytes) <= h->step_room || *late >= HIL_EXTRA_WAIT) {
        *late = 0;
        return true;
    }
    (*late)++;
    return false;
}

static int send_extras(hil_run_t *h, long k, uint64_t t)
{
    long per_s = lround(h->rc.rate_hz) > 0 ? lround(h->rc.rate_hz) : 1;
    if ((k % per_s == 0 || h->hb_late) && extra_fits(h, HIL_HEARTBEAT_FRAME_BYTES, &h->hb_late) &&
        hil_send_heartbeat(&h->s) != 0)
        return -1;
    if ((h->step_gps || h->gps_late) && extra_fits(h, HIL_GPS_FRAME_BYTES, &h->gps_late) &&
        hil_send_gps(&h->s, &h->rc.frame, t) != 0)
        return -1;
    return 0;
}

static int send_step(hil_run_t *h, long k, bool retry)
{
    long g = h->step_base + k;
    uint64_t t = hil_frame_time_us(h, g);
    h->step_gps = !retry && hil_gps_due(h, t);
    /* the step's frames in one burst, the sensor frame as early as it can be: what
     * changed first, then the frame, then what only needs to arrive before the next */
    hil_hold(&h->s);
    if (!retry && step_commands(h, t, false) != 0)
        return -1;
    if (hil_send_sensor(&h->s, &h->rc.frame, t) != 0)
        return -1;
    if (!retry && (step_commands(h, t, true) != 0 || send_extras(h, k, t) != 0))
        return -1;
    if (hil_flush(&h->s) != 0)
        return -1;
    hil_stats_sent(&h->st, k, now_ns());
    return 0;
}

/* The board's answer (or, before any, motors off) into the plant and the row. */
static void apply(hil_run_t *h, const hil_answer_t *a, bool held, double latency_ms)
{
    run_ctx_t *rc = &h->rc;
    double off[HIL_MAX_MOTORS] = { 1000, 1000, 1000, 1000 };
    /* A held step keeps the newest answer applied to a run frame, not whatever was
     * parsed last (a late answer to an older frame, or one that matched none); before
     * the first, the at-rest answer of the set-up. */
    if (!a && h->best_step >= 0)
        a = &h->best;
    const double *pwm = a ? a->pwm_us : h->s.have_answer ? h->s.last.pwm_us : off;
    if (rc->sc->closed_loop || rc->open.kind == EXP_OPEN_PWM_US)
        run_command_outputs(rc, pwm); /* channels are quad X outputs */
    else
        run_command_rotor(rc, rc->open.value); /* open loop on rotor speeds: the board
                                                  only answers, for the link figures */
    rc->sample.held = held ? 1.0 : 0.0;
    rc->sample.latency_ms = latency_ms;
    const hil_answer_t *est = a ? a : h->s.have_answer ? &h->s.last : NULL;
    if (est && est->have_attitude) {
        rc->sample.est_roll_rad = est->att_roll_rad;
        rc->sample.est_pitch_rad = est->att_pitch_rad;
        rc->sample.est_yaw_rad = est->att_yaw_rad;
    }
    if (est && est->have_alt) /* the board's zero is where it armed */
        rc->sample.est_alt_m = est->est_alt_m + h->alt_ref_m;
}

static void begin_loop(hil_run_t *h)
{
    for (int m = 0; m < HIL_MAX_MOTORS; m++)
        h->test_pwm[m] = 1000; /* what the board drives unless told otherwise */
    h->test_motor = -1;
    h->acks_seen = h->s.acks;
    h->s.on_answer = on_answer;
    h->s.on_answer_ctx = h;
    h->s.failsafe = false; /* only what the board says from the first step on */
    h->s.disarm_said = false;
    h->s.idle_answers = 0;
    h->disarms_at_start = h->s.disarms;
    h->step_room = INFINITY; /* real time sets it each step */
    h->gps_late = h->hb_late = 0;
    h->sp_refresh = 0;
    /* test hook (HILBENCH_TEST_KILL_BOARD_AT_STEP=N): the virtual board is killed as
     * soon as a step from N on is answered but the board has not yet said it went
     * idle, the moment a crash loses the most (test_hil_virtual.sh) */
    const char *kill_at = getenv("HILBENCH_TEST_KILL_BOARD_AT_STEP");
    h->test_kill_step = kill_at && *kill_at ? atol(kill_at) : -1;
}

static void test_kill_board(hil_run_t *h, long k)
{
    if (h->test_kill_step < 0 || k < h->test_kill_step || !h->board.child)
        return;
    kill(h->board.child, SIGKILL);
    h->test_kill_step = -1;
}

/* A closed-loop run flies armed: a board that failed safe (its sensor-timeout
 * failsafe, say, after this process stalled) or disarmed by itself drives its motors
 * at idle from then on, and the rest of the run would record a fall, not the
 * scenario. True, with h->reason, when that happened: the board said so (STATUSTEXT),
 * its answers say so (HIL_IDLE_ANSWERS in a row below MOT_PWM_MIN), or its heartbeat
 * does. The session latches these as it parses; the real-time thread only reads. */
static bool board_gave_up(hil_run_t *h)
{
    /* A build text said again unasked (hil_session.h) is a reboot when it names
     * another build, or when the board then stopped without a word and flew nothing
     * since: disarmed (its answers all off, or its heartbeat) with no failsafe or
     * disarm text (a fresh boot says neither), or, open loop, a running motor test
     * gone from its answers. Otherwise it was a session restarted after lost
     * heartbeats, and the run goes on. */
    bool repeat = h->s.build_repeats > 0;
    bool other_build = repeat && strcmp(h->s.repeat_text, h->s.build_id) != 0;
    bool still = repeat && !h->s.repeat_flew;
    bool off = h->s.off_after_repeat >= HIL_IDLE_ANSWERS;
    bool closed = h->rc.sc->closed_loop;
    bool silent_disarm = closed && still && !h->s.failsafe && !h->s.disarm_said &&
                         (off || h->s.disarms != h->disarms_at_start);
    bool test_gone = !closed && still && off && h->test_motor >= 0 &&
                     h->test_pwm[h->test_motor] > 1000;
    if (other_build || silent_disarm || test_gone) {
        h->rebooted = true;
        snprintf(h->reason, sizeof h->reason,
                 "the board rebooted during the run at t = %.3f s (it said \"%.50s\" "
                 "unasked): it came back disarmed, with its power-on gains",
                 h->s.repeat_t_s, h->s.repeat_text);
        return true;
    }
    if (!closed)
        return false;
    if (h->s.failsafe)
        snprintf(h->reason, sizeof h->reason, "the board failed safe: %s", h->s.failsafe_text);
    else if (h->s.disarm_said)
        snprintf(h->reason, sizeof h->reason, "the board disarmed itself: %s", h->s.disarm_text);
    else if (h->s.idle_answers >= HIL_IDLE_ANSWERS)
        snprintf(h->reason, sizeof h->reason,
                 "the board disarmed itself: every motor below MOT_PWM_MIN (%.0f us) in %d "
                 "answers in a row", h->s.idle_below_us, HIL_IDLE_ANSWERS);
    else if (h->s.disarms != h->disarms_at_start)
        snprintf(h->reason, sizeof h->reason, "the board disarmed itself");
    else
        return false;
    return true;
}

/* An open-loop run on a board is its motor tests: one the board refused (a pulse
 * outside 1000..MOT_PWM_CEIL, a motor it does not have) means the run records a motor
 * that never moved. True, with h->reason, when an ACK since the last call refused one
 * (the only commands a run sends while it steps). Read-only on the session. */
static bool motor_test_refused(hil_run_t *h)
{
    if (h->s.acks == h->acks_seen)
        return false;
    h->acks_seen = h->s.acks;
    if (h->s.ack_command != HIL_MAV_CMD_MOTOR_TEST || h->s.ack_result == 0)
        return false;
    static const char *const names[] = { "accepted", "temporarily rejected", "denied",
                                         "unsupported", "failed" };
    int r = h->s.ack_result;
    bool said = h->s.texts > h->texts_at_test; /* since the newest test went out */
    snprintf(h->reason, sizeof h->reason, "the board refused the motor test: %s%s%.60s%s",
             r < 5 ? names[r] : "refused", said ? " (it said: " : "",
             said ? h->s.last_text : "", said ? ")" : "");
    return true;
}

/* ---- lockstep ---------------------------------------------------------------------- */

/* The first half of every step, in both loops: the sensors and setpoints of step k
 * from the plant, and its frames onto the link. -1 when the link failed (noted). */
static int sense_and_send(hil_run_t *h, long k)
{
    run_ctx_t *rc = &h->rc;
    h->s.clock_t_s = (double)k * rc->step_dt_s;
    run_sense(rc);
    run_targets(rc);
    if (send_step(h, k, false) != 0) {
        hil_link_lost(h);
        return -1;
    }
    return 0;
}

/* Silent for HIL_SILENT_MS since the step's frame went out: its answer never came, or
 * (the vboard's side channel) it came but the board never finished the step. */
static exp_status_t silent(hil_run_t *h, long k)
{
    char why[256];
    if (!hil_board_alive(&h->board, why, sizeof why)) {
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
        return EXP_ABORTED;
    }
    h->board_silent = true;
    if (h->best_step < k && h->st.answers_unmatched > h->unmatched_at_step)
        snprintf(h->reason, sizeof h->reason,
                 "board silent: no answer to the sensor frame of t = %.3f s for %d s "
                 "(%" PRIu64 " answers with a wrong echo came meanwhile)",
                 run_time_s(&h->rc), HIL_SILENT_MS / 1000,
                 h->st.answers_unmatched - h->unmatched_at_step);
    else if (h->best_step < k)
        snprintf(h->reason, sizeof h->reason,
                 "board silent: no answer to the sensor frame of t = %.3f s for %d s",
                 run_time_s(&h->rc), HIL_SILENT_MS / 1000);
    else
        snprintf(h->reason, sizeof h->reason,
                 "board silent: the virtual board answered the sensor frame of t = %.3f s "
                 "but did not finish its step for %d s (its simulator stopped or hung)",
                 run_time_s(&h->rc), HIL_SILENT_MS / 1000);
    return EXP_ABORTED;
}

static exp_status_t wait_answer(hil_run_t *h, long k)
{
    /* With the vboard's side channel a frame is resent when the board went idle
     * without answering it (lost in the link): the byte stream, and so the run, does
     * not depend on how fast this machine is. Without one, after hil_retry_ms. */
    bool side = h->board.side_fd >= 0;
    int64_t retry_ns = (int64_t)(side ? HIL_SIDE_SAFETY_MS : hil_retry_ms(h)) * 1000000;
    int64_t silent_ns = (int64_t)HIL_SILENT_MS * 1000000;
    int64_t t0 = now_ns(), retry_at = t0 + retry_ns;
    h->unmatched_at_step = h->st.answers_unmatched;
    hil_board_side_mark(&h->board);
    /* done when answered and, with the side channel, the board has gone idle after it
     * (the next frame then finds it idle, as --fast takes input only then) */
    while (h->best_step < k || (side && !hil_board_side_done(&h->board))) {
        if (h->best_step >= k)
            test_kill_board(h, k);
        int64_t now = now_ns();
        if (now - t0 >= silent_ns)
            return silent(h, k);
        if (now >= retry_at || (hil_board_side_done(&h->board) && h->best_step < k)) {
            char why[256];
            if (!hil_board_alive(&h->board, why, sizeof why)) {
                snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
                return EXP_ABORTED;
            }
            if (send_step(h, k, true) != 0) {
                hil_link_lost(h);
                return EXP_ABORTED;
            }
            hil_board_side_mark(&h->board);
            retry_at = now + retry_ns;
            continue;
        }
        int64_t until = retry_at < t0 + silent_ns ? retry_at : t0 + silent_ns;
        int left = (int)((until - now + 999999) / 1000000);
        if (hil_wait_io(h, left) < 0) {
            hil_link_lost(h);
            return EXP_ABORTED;
        }
    }
    return EXP_DONE;
}

static double wall_since_s(const struct timespec *t0)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - t0->tv_sec) + (double)(now.tv_nsec - t0->tv_nsec) * 1e-9;
}

exp_status_t hil_lockstep_loop(hil_run_t *h)
{
    run_ctx_t *rc = &h->rc;
    begin_loop(h);
    exp_status_t status = EXP_DONE;
    while (!run_done(rc)) {
        if (run_stop_requested(rc, h->reason, sizeof h->reason)) {
            status = EXP_ABORTED;
            break;
        }
        long k = rc->step;
        if (sense_and_send(h, k) != 0) {
            status = EXP_ABORTED;
            break;
        }
        status = wait_answer(h, k);
        /* the answer came, and then the board died before its side channel said it
         * had gone idle: the step was flown and answered, so its row is kept */
        bool answered_then_lost = status != EXP_DONE && h->best_step >= k;
        if (status == EXP_DONE && board_gave_up(h))
            status = EXP_ABORTED;
        else if (status == EXP_DONE && motor_test_refused(h))
            status = EXP_FAILED;
        if (status != EXP_DONE && !answered_then_lost)
            break;
        apply(h, &h->best, false, h->best_latency_ms);
        run_record(rc);
        run_advance(rc);
        if (status != EXP_DONE)
            break;
    }
    /* wall_s runs to where the run was judged over: the 2 s a silent board was waited
     * for are the steps' time, not the teardown's (run_advance set it at the last step) */
    if (status != EXP_DONE && rc->step > 0)
        rc->steps_wall_s = wall_since_s(&rc->wall0);
    h->s.on_answer = NULL; /* answers after the run are not the run's */
    hil_stats_close(&h->st);
    if (status == EXP_DONE && run_stop_requested(rc, h->reason, sizeof h->reason))
        status = EXP_ABORTED; /* a sink failed on the last row */
    return status;
}

/* ---- real time --------------------------------------------------------------------- */

#define LIVE_RING 2048
#define PROGRESS_NONE UINT64_MAX /* not a double the run reports (a NaN pattern) */

typedef struct live_ring {
    sample_t rows[LIVE_RING];
    atomic_uint head, tail; /* head: next write (RT thread), tail: next read */
    atomic_ulong dropped;
} live_ring_t;

typedef struct rt_job {
    hil_run_t *h;
    live_ring_t *ring;
    experiment_hooks_t user_hooks; /* the caller's, called from the calling thread */
    FILE *csv;
    exp_status_t status;
    atomic_bool finished;
    atomic_uint_fast64_t progress_bits; /* the newest progress, PROGRESS_NONE when passed on */
    bool fifo, locked;
    char sched_note[160];
} rt_job_t;

static void rt_on_sample(void *ctx, const sample_t *s)
{
    live_ring_t *r = ((rt_job_t *)ctx)->ring;
    unsigned head = atomic_load_explicit(&r->head, memory_order_relaxed);
    unsigned tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    if (head - tail >= LIVE_RING) {
        atomic_fetch_add(&r->dropped, 1);
        return;
    }
    r->rows[head % LIVE_RING] = *s;
    atomic_store_explicit(&r->head, head + 1, memory_order_release);
}

/* The caller's progress hook may write to a terminal: the stepping thread only stores
 * the figure, the calling thread passes it on (drain_live). */
static void rt_progress(void *ctx, double p)
{
    rt_job_t *j = ctx;
    uint64_t bits;
    memcpy(&bits, &p, sizeof bits);
    atomic_store_explicit(&j->progress_bits, bits, memory_order_relaxed);
}

static void pass_progress(rt_job_t *j)
{
    uint64_t bits = atomic_exchange_explicit(&j->progress_bits, PROGRESS_NONE, memory_order_relaxed);
    if (bits == PROGRESS_NONE || !j->user_hooks.on_progress)
        return;
    double p;
    memcpy(&p, &bits, sizeof p);
    j->user_hooks.on_progress(j->user_hooks.ctx, p);
}

/* The calling thread's share: the rows' I/O. */
static void drain_live(rt_job_t *j)
{
    live_ring_t *r = j->ring;
    unsigned tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
    unsigned head = atomic_load_explicit(&r->head, memory_order_acquire);
    char line[SAMPLE_NCOLS * 26 + 2];
    for (; tail != head; tail++) {
        const sample_t *s = &r->rows[tail % LIVE_RING];
        if (j->user_hooks.on_sample)
            j->user_hooks.on_sample(j->user_hooks.ctx, s);
        if (j->csv) {
            store_csv_row(s, line, sizeof line);
            if (fputs(line, j->csv) == EOF && !j->h->rc.sink_error[0])
                snprintf(j->h->rc.sink_error, sizeof j->h->rc.sink_error,
                         "cannot write the CSV output");
        }
    }
    atomic_store_explicit(&r->tail, tail, memory_order_release);
}

/* Sleep to just before t_ns, then spin the rest: a timer wake-up is tens to hundreds
 * of microseconds late, the spin is not. How early to wake adapts to how late the
 * timer has been: on a busy machine wake-ups are quick (~30 µs), on an idle VM whose
 * cores halt they are slower (hundreds of µs, measured), so a fixed margin is either
 * too short there or wasted here. The margin is twice the worst lateness of the last
 * 64 wake-ups plus 50 µs, between 150 µs and 2 ms (2 % to 20 % of a core at 100 Hz);
 * a wake-up later than the margin raises it at once, a quiet window lowers it. */
#define SPIN_MIN_NS 150000
#define SPIN_MAX_NS 2000000
#define SPIN_WINDOW 64

typedef struct spin {
    int64_t margin_ns;    /* wake this long before the release */
    int64_t worst_ns;     /* worst timer lateness in this window */
    int n;                /* wake-ups in this window */
} spin_t;

static int64_t spin_margin_for(int64_t late_ns)
{
    int64_t m = 2 * late_ns + 50000;
    return m < SPIN_MIN_NS ? SPIN_MIN_NS : m > SPIN_MAX_NS ? SPIN_MAX_NS : m;
}

static void sleep_until(spin_t *sp, int64_t t_ns)
{
    int64_t early = t_ns - sp->margin_ns;
    if (now_ns() < early) {
        struct timespec ts = { .tv_sec = early / 1000000000, .tv_nsec = early % 1000000000 };
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        int64_t late = now_ns() - early;
        if (late > sp->worst_ns)
            sp->worst_ns = late;
        if (spin_margin_for(late) > sp->margin_ns)
            sp->margin_ns = spin_margin_for(late);
        if (++sp->n == SPIN_WINDOW) {
            sp->margin_ns = spin_margin_for(sp->worst_ns);
            sp->worst_ns = 0;
            sp->n = 0;
        }
    }
    while (now_ns() < t_ns) {
    }
}

/* Real time: alive means answering the frames sent (a set-up frame's late answer too:
 * a board far behind is slow, not silent, and is warned about as such); an answer whose
 * echo names none, or a repeat of an old one, is no sign of that and would hold stale
 * motors for good. The counts at the last sign of life, for the reason. */
typedef struct silence {
    uint64_t alive, unmatched, duplicates;
    int64_t heard_ns;
} silence_t;

static uint64_t signs_of_life(const hil_run_t *h)
{
    return h->st.frames_received + h->setup_answers_late;
}

static void silence_heard(const hil_run_t *h, silence_t *w)
{
    *w = (silence_t){signs_of_life(h), h->st.answers_unmatched, h->st.answers_duplicate,
                     now_ns()};
}

/* true when HIL_SILENT_MS passed without a sign of life: h->reason says how */
static bool silence_watch(hil_run_t *h, silence_t *w)
{
    if (signs_of_life(h) != w->alive) {
        silence_heard(h, w);
        return false;
    }
    if (now_ns() - w->heard_ns <= (int64_t)HIL_SILENT_MS * 1000000)
        return false;
    char why[256];
    if (!hil_board_alive(&h->board, why, sizeof why)) {
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
        return true;
    }
    h->board_silent = true;
    uint64_t wrong = h->st.answers_unmatched - w->unmatched;
    uint64_t repeats = h->st.answers_duplicate - w->duplicates;
    if (wrong)
        snprintf(h->reason, sizeof h->reason,
                 "board silent: no answer named a sensor frame sent for %d s "
                 "(%" PRIu64 " answers with a wrong echo)", HIL_SILENT_MS / 1000, wrong);
    else if (repeats)
        snprintf(h->reason, sizeof h->reason,
                 "board silent: no new answer for %d s (%" PRIu64 " repeats of answers "
                 "already given)", HIL_SILENT_MS / 1000, repeats);
    else
        snprintf(h->reason, sizeof h->reason, "board silent: no answer for %d s",
                 HIL_SILENT_MS / 1000);
    return true;
}

/* Collect answers as they come, until shortly before the next release (before the
 * spin, with 300 µs for the last read to end). */
static int collect_until(hil_run_t *h, const spin_t *sp, int64_t release_ns)
{
    for (;;) {
        int64_t left = release_ns - now_ns() - sp->margin_ns - 300000;
        int ms = (int)(left / 1000000);
        if (ms < 1)
            return 0;
        if (hil_pump(&h->s, ms) < 0)
            return -1;
    }
}

/* Real time: would this step's frame queue behind more than about a frame of bytes
 * still unsent on the link? Between answers the model drains what was written at the
 * link's byte rate (measured: link_rate_answer). The newest answer says where the
 * board was: it had read the bytes up to its frame's when it began to answer, which
 * its lowest latency less the frame's byte time (p) before the answer came; since
 * then the link carried at most its rate. So the bytes written after that frame, less
 * that rate over the time since, is the backlog when the link stayed busy, and an
 * upper bound otherwise (an idle link carried them all sooner, and the figure is then
 * at most 0). The model's figure stands, bounded by the bytes written after the
 * answered frame, unless the answer's is a frame more: then the answer's, so a queue
 * that built up before the rate was known is drained (the estimate rises as well as
 * falls). A rate above the link's
 * capacity then skips frames (frames_skipped; a link figure, not a deadline miss)
 * instead of queueing them until the latency is seconds. */
#define HIL_BACKLOG_BYTES (1.5 * HIL_SENSOR_FRAME_BYTES)

static bool link_backlogged(hil_run_t *h, int64_t now)
{
    if (h->link_Bps >= 1e8)
        return false;
    double q = h->queued_bytes - (double)(now - h->queued_at_ns) * 1e-9 * h->link_Bps;
    long newest = h->st.newest_step;
    if (h->rate_m.anchored && h->rate_m.k > newest - 256) {
        double p_s = h->rate_m.floor_ms * 1e-3 - HIL_SENSOR_FRAME_BYTES / h->link_Bps;
        double after = (double)(link_counters(h->board.link).bytes_written -
                                h->bytes_after[h->rate_m.k % 256]);
        double q_ans = after - h->link_Bps * ((double)(now - h->rate_m.t_ns) * 1e-9 +
                                              (p_s > 0 ? p_s : 0));
        /* the answer's bound as before; its figure over the model's only when it is a
         * frame more (the lowest latency makes it a little high: the board's own step
         * time varies), so a link the model follows is not cut short */
        q = q_ans > q + HIL_SENSOR_FRAME_BYTES ? q_ans : after < q ? after : q;
    }
    h->queued_bytes = q > 0 ? q : 0;
    h->queued_at_ns = now;
    return h->queued_bytes > HIL_BACKLOG_BYTES;
}

/* A bound on the frames sent and not yet answered, whatever the byte model says: the
 * answers' floor (at most latency_floor_cap_ms) in periods, and a few more. A board
 * slower than its link (the AVR's step at 500000 baud, a peer that takes its time)
 * reads a queue the byte model cannot see; once one is there from the first answer,
 * only the answers' own count shows it. Steps beyond it are skipped as those the link
 * has no room for are, so the latency stays that of the board. On serial the floor
 * is the cap the baud gives, and the bound counts steps since the newest answered
 * one: a backstop behind the byte model, which keeps the link's rate.
 * A tcp: link has no byte model at all (a bridge to a 115200 board queued frames in
 * the bridge: p50 ~150 ms at 150 Hz, growing), so the bound is all there is, and it
 * must keep the board's rate as well as its latency: it counts the frames sent and
 * not yet answered (a count of steps, skipped ones included, held a bridge to the
 * virtual board to ~35 of the ~135 frames a second it carries), at most the answers'
 * own lowest latency plus HIL_FLOOR_SLACK_MS for a peer's or bridge's scheduling, in
 * periods, and the spare: a board that keeps up has a few periods and that slack in
 * hand, and is not skipped unless it stalls longer than that; one slower than the
 * offered rate holds that many frames in its input (its latency: the window times
 * its own step). The floor must not have the set-up's backlog in it (a slow board
 * still holds it at step 0): after the first answer one frame goes at a time until a
 * frame sent with none in flight is answered (rate_m.probe_k), whose latency is the
 * floor; before the first answer the window is the cap's (latency_floor_cap_ms),
 * which also bounds the floor learned. */
#define HIL_IN_FLIGHT_SPARE 3 /* periods of a pty's or a loaded host's stall let through */

static bool too_many_in_flight(const hil_run_t *h, long k)
{
    if (!h->realtime)
        return false; /* (before the first answer best_step is -1: step 0 counts) */
    double period_ms = h->rc.step_dt_s * 1e3;
    if (!link_unmetered(h))
        return k - h->best_step > (long)ceil(latency_floor_cap_ms(h) / period_ms) + HIL_IN_FLIGHT_SPARE;
    if (h->best_step >= 0 && k - h->best_step > 255)
        return true; /* nothing answered for 256 steps: the forced frames go on */
    uint64_t answered = h->best_step >= 0 ? h->frames_upto[h->best_step % 256] : 0;
    uint64_t in_flight = h->run_frames - answered;
    if (!h->rate_m.floor_known) {
        /* until a frame sent with none in flight is answered: one at a time after the
         * first answer (the set-up's backlog, which a slow board still holds, drains
         * and the floor is learned without it); before it, the cap's window */
        if (h->best_step < 0)
            return in_flight > (uint64_t)ceil((latency_floor_cap_ms(h) + HIL_FLOOR_SLACK_MS) /
                                              period_ms) + HIL_IN_FLIGHT_SPARE;
        return in_flight > 0;
    }
    double cap_ms = latency_floor_cap_ms(h);
    double floor_ms = (h->rate_m.floor_ms < cap_ms ? h->rate_m.floor_ms : cap_ms) + HIL_FLOOR_SLACK_MS;
    return in_flight > (uint64_t)ceil(floor_ms / period_ms) + HIL_IN_FLIGHT_SPARE;
}

static void link_wrote(hil_run_t *h, long k, uint64_t before)
{
    h->last_frame_ns = now_ns();
    h->run_frames++;
    uint64_t after = link_counters(h->board.link).bytes_written;
    h->queued_bytes += (double)(after - before);
    h->bytes_after[k % 256] = after;
}

/* The answers to the frames still in flight when the steps end (done, stopped, the
 * board given up on: not a link that failed) count for loss and latency: without
 * them every stopped run showed a frame or two "lost" that the board answered. */
static void late_answers(hil_run_t *h)
{
    int64_t drain_end = now_ns() + 200000000;
    while (h->best_step < h->rc.step - 1 && now_ns() < drain_end)
        if (hil_pump(&h->s, 10) < 0)
            break;
}

static exp_status_t rt_steps(hil_run_t *h)
{
    run_ctx_t *rc = &h->rc;
    int64_t period = llround(1e9 / rc->rate_hz);
    int64_t release = now_ns() + period;
    h->queued_bytes = 0;
    h->queued_at_ns = now_ns();
    h->run_frames = 0;
    h->rate_m.probe_k = -1;
    h->rate_m.floor_known = false;
    long applied = h->best_step;
    silence_t watch;
    silence_heard(h, &watch);
    spin_t spin = { .margin_ns = SPIN_MIN_NS };
    while (!run_done(rc)) {
        sleep_until(&spin, release);
        int64_t woke = now_ns();
        /* the lateness against the release as it was due: a stall is jitter in full */
        hil_hist_add(&h->st.jitter_us, (double)(woke - release) / 1000.0);
        if (woke - release >= period) {
            /* the thread stalled past whole periods: those releases are gone (each a
             * deadline miss); resume at the latest, not with a burst of late steps */
            int64_t missed = (woke - release) / period;
            release += missed * period;
            h->st.deadline_misses += (uint64_t)missed;
        }
        if (run_stop_requested(rc, h->reason, sizeof h->reason)) {
            late_answers(h);
            return EXP_ABORTED;
        }
        if (hil_pump(&h->s, 0) < 0) {
            hil_link_lost(h);
            return EXP_ABORTED;
        }
        if (board_gave_up(h)) {
            late_answers(h);
            return EXP_ABORTED;
        }
        if (motor_test_refused(h))
            return EXP_FAILED;
        long k = rc->step;
        int64_t now = now_ns();
        /* never so long without a frame that the board's 100 ms failsafe comes near */
        bool skip = (link_backlogged(h, now) || too_many_in_flight(h, k)) &&
                    now - h->last_frame_ns < HIL_SKIP_MAX_GAP_MS * 1000000;
        /* what this step may write and leave the next step's check below the limit */
        h->step_room = h->link_Bps >= 1e8 ? INFINITY
                       : HIL_BACKLOG_BYTES - h->queued_bytes - 4.0 +
                             (double)(release + period - now) * 1e-9 * h->link_Bps;
        uint64_t before = link_counters(h->board.link).bytes_written;
        if (skip) {
            /* the link is still busy: not a deadline miss (the step's own work is
             * done in time), a held step and frames_skipped (DESIGN.md) */
            h->s.clock_t_s = (double)k * rc->step_dt_s;
            run_sense(rc);
            run_targets(rc);
            h->frames_skipped++;
            link_rate_unused(h);
            long per_s = lround(rc->rate_hz) > 0 ? lround(rc->rate_hz) : 1;
            if (k % per_s == 0 && !h->hb_late)
                h->hb_late = 1; /* its heartbeat goes with a later step */
        } else if (sense_and_send(h, k) != 0) {
            return EXP_ABORTED;
        } else {
            /* tcp: a frame that goes with none in flight, after the first answer, is
             * the probe whose answer says the floor (too_many_in_flight) */
            if (link_unmetered(h) && !h->rate_m.floor_known && h->rate_m.probe_k < 0 &&
                h->best_step >= 0 && k - h->best_step <= 255 &&
                h->run_frames == h->frames_upto[h->best_step % 256])
                h->rate_m.probe_k = k;
            link_wrote(h, k, before);
        }
        h->frames_upto[k % 256] = h->run_frames;
        /* held: no fresh answer applied this step (step 0 flies the set-up's at-rest
         * answer, a skipped step may still apply one that came) */
        bool fresh = h->best_step > applied;
        apply(h, fresh ? &h->best : NULL, !fresh, fresh ? h->best_latency_ms : NAN);
        h->st.held_steps += !fresh;
        if (k == 0)
            h->step0_held = !fresh;
        applied = h->best_step;
        run_record(rc);
        run_advance(rc);
        release += period;
        if (now_ns() > release)
            h->st.deadline_misses++;
        if (collect_until(h, &spin, release) != 0) {
            hil_link_lost(h);
            return EXP_ABORTED;
        }
        if (silence_watch(h, &watch))
            return EXP_ABORTED;
    }
    late_answers(h);
    return EXP_DONE;
}

static void *rt_main(void *arg)
{
    rt_job_t *j = arg;
    j->status = rt_steps(j->h);
    atomic_store(&j->finished, true);
    return NULL;
}

/* SCHED_FIFO where permitted, otherwise an ordinary thread (and say so). */
static int start_rt_thread(rt_job_t *j, pthread_t *t)
{
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    struct sched_param sp = { .sched_priority = sched_get_priority_min(SCHED_FIFO) + 40 };
    pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
    pthread_attr_setschedparam(&attr, &sp);
    int e = pthread_create(t, &attr, rt_main, j);
    pthread_attr_destroy(&attr);
    if (e == 0) {
        j->fifo = true;
        return 0;
    }
    snprintf(j->sched_note, sizeof j->sched_note,
             "SCHED_FIFO not permitted (%s): the real-time thread runs SCHED_OTHER",
             strerror(e));
    return pthread_create(t, NULL, rt_main, j);
}

/* mlockall is per process and the daemon may run real-time runs on two boards at
 * once: the lock is counted, the last run out unlocks. */
static pthread_mutex_t mem_lock_mu = PTHREAD_MUTEX_INITIALIZER;
static int mem_lock_users;

/* Whether locking all memory, future mappings included, leaves room to allocate: with
 * CAP_IPC_LOCK (bit 14 of CapEff) or no RLIMIT_MEMLOCK. Without either, mlockall can
 * succeed while the process is small, and then every allocation past the limit (8 MiB
 * for an ordinary user) fails: the run would die of "out of memory". */
static bool may_lock_all(void)
{
    struct rlimit rl; /* unlimited, or at least 1 GiB: more than the daemon maps */
    if (getrlimit(RLIMIT_MEMLOCK, &rl) == 0 &&
        (rl.rlim_cur == RLIM_INFINITY || rl.rlim_cur >= ((rlim_t)1 << 30)))
        return true;
    FILE *f = fopen("/proc/self/status", "r");
    if (!f)
        return false;
    char line[256];
    unsigned long long cap_eff = 0;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "CapEff: %llx", &cap_eff) == 1)
            break;
    fclose(f);
    return (cap_eff >> 14) & 1; /* CAP_IPC_LOCK */
}

void hil_rt_lock(hil_run_t *h)
{
    pthread_mutex_lock(&mem_lock_mu);
    if (mem_lock_users > 0 || (may_lock_all() && mlockall(MCL_CURRENT | MCL_FUTURE) == 0)) {
        mem_lock_users++;
        h->mem_locked = true;
    }
    pthread_mutex_unlock(&mem_lock_mu);
}

void hil_rt_unlock(hil_run_t *h)
{
    if (!h->mem_locked)
        return;
    pthread_mutex_lock(&mem_lock_mu);
    if (--mem_lock_users == 0)
        munlockall();
    pthread_mutex_unlock(&mem_lock_mu);
    h->mem_locked = false;
}

/* Real time, from the arm exchange to step 0 the set-up's own thread carries the
 * stream to an armed board, whose failsafe fires after 100 ms without a frame: on a
 * loaded machine an ordinary thread was once kept off the CPU that long (the run
 * aborted "failsafe" before its first step). Raised to SCHED_FIFO there, below the
 * real-time thread, where permitted (silently not: the real-time thread says so). */
void hil_setup_boost(hil_run_t *h, bool on)
{
    if (on && !h->boosted) {
        struct sched_param sp = { .sched_priority = sched_get_priority_min(SCHED_FIFO) + 30 };
        h->boosted = pthread_getschedparam(pthread_self(), &h->saved_policy, &h->saved_param) == 0 &&
                     pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    } else if (!on && h->boosted) {
        pthread_setschedparam(pthread_self(), h->saved_policy, &h->saved_param);
        h->boosted = false;
    }
}

#define HIL_RT_NOTE_LEN 512 /* the store writer keeps 383 chars of an event */

/* Said on stderr and kept with the run as the real-time thread starts: the jitter
 * figures depend on it, and a user watching a long run should know at once. */
static void sched_warning(hil_run_t *h, const rt_job_t *j)
{
    if (!j->sched_note[0] && j->locked)
        return;
    bool fifo = j->fifo, locked = j->locked;
    char exe[256];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    snprintf(exe + (n > 0 ? n : 0), sizeof exe - (size_t)(n > 0 ? n : 0), "%s",
             n > 0 ? "" : "hilbench");
    /* what a user can do about it: the capabilities on the binary, or the limits PAM
     * gives a login (the capability the kernel checks for each, or the limit) */
    char note[HIL_RT_NOTE_LEN];
    snprintf(note, sizeof note,
             "%s%s%s. To allow %s: sudo setcap %s+ep %.120s, or %s for your user in "
             "/etc/security/limits.conf (then log in again)",
             j->sched_note, j->sched_note[0] && !locked ? "; " : "",
             locked ? "" : "mlockall not permitted: memory may page",
             !fifo && !locked ? "them" : "it",
             !fifo && !locked ? "cap_sys_nice,cap_ipc_lock" : !fifo ? "cap_sys_nice" : "cap_ipc_lock",
             exe,
             !fifo && !locked ? "rtprio 99 and memlock unlimited"
                              : !fifo ? "rtprio 99" : "memlock unlimited");
    if (j->user_hooks.on_warning) /* the loop's own hooks are in place meanwhile */
        j->user_hooks.on_warning(j->user_hooks.ctx, note);
    else
        fprintf(stderr, "hilbench: warning: %s\n", note);
    hil_event(h, NAN, "warning", note);
}

int hil_realtime_prepare(hil_run_t *h)
{
    static live_ring_t ring_zero;
    if (!h->rt_ring && (h->rt_ring = malloc(sizeof ring_zero)) != NULL)
        *(live_ring_t *)h->rt_ring = ring_zero; /* every page touched now */
    return h->rt_ring ? 0 : -1;
}

void hil_realtime_release(hil_run_t *h)
{
    free(h->rt_ring);
    h->rt_ring = NULL;
}

exp_status_t hil_realtime_loop(hil_run_t *h)
{
    if (hil_realtime_prepare(h) != 0) {
        hil_setup_boost(h, false);
        snprintf(h->reason, sizeof h->reason, "out of memory");
        return EXP_ABORTED;
    }
    live_ring_t *ring = h->rt_ring;
    rt_job_t j = { .h = h, .ring = ring, .user_hooks = h->rc.hooks, .csv = h->rc.csv,
                  .progress_bits = PROGRESS_NONE };
    begin_loop(h);
    h->rc.hooks.on_sample = rt_on_sample;
    h->rc.hooks.on_progress = rt_progress;
    h->rc.hooks.ctx = &j;
    h->rc.csv = NULL;
    j.locked = h->mem_locked;
    h->s.no_alloc = true; /* the thread parses the board's frames: no allocation there */
    pthread_t t;
    h->board.log_later = true; /* no disk on the real-time thread */
    bool exited_before = h->board.exited;
    /* back to ordinary before the thread is made: one made without SCHED_FIFO (not
     * permitted at its priority) must not inherit the set-up's */
    hil_setup_boost(h, false);
    int started = start_rt_thread(&j, &t);
    if (started != 0) {
        snprintf(h->reason, sizeof h->reason, "cannot start the real-time thread");
        j.status = EXP_ABORTED;
    } else {
        sched_warning(h, &j); /* as the steps begin, not after they end */
        while (!atomic_load(&j.finished)) {
            drain_live(&j);
            pass_progress(&j);
            hil_store_messages(h);
            usleep(5000);
        }
        pthread_join(t, NULL);
        drain_live(&j);
        pass_progress(&j);
    }
    h->s.no_alloc = false;
    h->board.log_later = false;
    /* the board died during the steps: its reason with the log's last line now */
    if (h->board.exited && !exited_before && strncmp(h->reason, "link lost: the virtual board", 28) == 0) {
        char why[256];
        hil_board_exit_why(&h->board, why, sizeof why);
        snprintf(h->reason, sizeof h->reason, "link lost: %.200s", why);
    }
    h->rc.hooks = j.user_hooks;
    h->rc.csv = j.csv;
    h->s.on_answer = NULL;
    hil_stats_close(&h->st);
    json_t *o = h->rc.extra_metrics;
    json_object_set_new(o, "sched_fifo", json_boolean(j.fifo));
    json_object_set_new(o, "frames_skipped", json_integer((json_int_t)h->frames_skipped));
    json_object_set_new(o, "mlockall", json_boolean(j.locked));
    if (h->link_Bps != h->link_Bps_nominal) /* the link's byte rate as measured at the end */
        json_object_set_new(o, "link_measured_Bps", json_real(round(h->link_Bps)));
    if (atomic_load(&ring->dropped))
        json_object_set_new(o, "live_rows_dropped", json_integer((json_int_t)atomic_load(&ring->dropped)));
    hil_realtime_release(h);
    return j.status;
}
