/* hil_internal.h — one HIL run's state, shared by hil.c (set-up and the end) and
 * hil_loop.c (the lockstep and real-time step loops). Private to server/hil*.c.
 *
 * Frame times. Every HIL_SENSOR of a run, set-up and steps alike, has time_usec =
 * HIL_T0_US + round(g * dt_us) for a global frame index g: set-up frames first, then
 * step k is g = setup_frames + k, then the frames that follow the run while it
 * disarms. Below HIL_SETUP_MIN_HZ the set-up frames (g <= step_base) are spaced by
 * setup_dt_us instead, and the steps follow on from the last of them. The board's flight code takes its clock from these times, so they only ever
 * grow, and an answer's echo (the low 32 bits) names its step. */
#ifndef HILBENCH_HIL_INTERNAL_H
#define HILBENCH_HIL_INTERNAL_H

#include <sched.h>

#include "hil.h"
#include "hil_board.h"
#include "hil_session.h"
#include "hil_stats.h"
#include "run.h"

#define HIL_T0_US 1000000ull          /* the first frame's time: 1 s after "boot" */
#define HIL_SILENT_MS 2000            /* no answer this long: the board is silent */
#define HIL_RETRY_MS 250              /* lockstep: resend an unanswered frame after at
                                         most this long (hil_retry_ms: sooner on a fast link) */
#define HIL_RETRY_MIN_MS 5
#define HIL_DRAIN_FRAMES 40           /* ...and the most frames that drain the link */
#define HIL_DRAIN_MS 20               /* real time, armed before step 0: the longest a
                                         frame waits for its answer (the board fails
                                         safe after 100 ms without a frame) */
#define HIL_SETUP_RESENDS 3           /* lockstep: an unanswered set-up frame resent */
#define HIL_SIDE_SAFETY_MS 5000       /* ...or, with the vboard's side channel, only when
                                         it went idle unanswered (or after this long) */
#define HIL_SENSOR_FRAME_BYTES 72     /* a v1 HIL_SENSOR on the wire */
#define HIL_GPS_FRAME_BYTES 44        /* a v1 HIL_GPS */
#define HIL_HEARTBEAT_FRAME_BYTES 17  /* a v1 HEARTBEAT */
#define HIL_SP_ATTITUDE_FRAME_BYTES 47 /* a v1 SET_ATTITUDE_TARGET */
#define HIL_SP_POSITION_FRAME_BYTES 61 /* a v1 SET_POSITION_TARGET_LOCAL_NED */
#define HIL_SKIP_MAX_GAP_MS 40       /* real time: a sensor frame goes out at least this
                                         often, however busy the link (the board fails
                                         safe after 100 ms without one) */
#define HIL_PRIME_S 10.0              /* at-rest frames before arming (as sil.c) */
#define HIL_PRIME_RT_S 2.0            /* the same in real time, where it costs wall time */
#define HIL_SETUP_MIN_HZ 50.0         /* set-up frames at least this often (arming check) */
#define HIL_MOTOR_TEST_MAX_S 600.0    /* the longest motor test firmware_shim runs */
#define HIL_IDLE_ANSWERS 3            /* answers in a row below MOT_PWM_MIN: it disarmed */
#define HIL_SETUP_MAX_S 60.0          /* set-up's wall time beyond its priming's allowance
                                         (hil.c): a board this slow is not working */

typedef struct hil_run {
    run_ctx_t rc;
    hil_board_t board;
    hil_session_t s;
    hil_stats_t st;
    bool realtime;
    bool mem_locked;         /* real time: mlockall held for the run (hil_rt_lock) */
    size_t messages_stored;  /* board messages already written as events */
    bool build_text_stored;  /* the build id line is among them */
    bool after_repeat;       /* the message before was a repeated build id line */
    size_t asked_texts_from; /* messages from this index on answer the end's request
                                (0: not asked) */
    bool messages_deferred;  /* from the run's start to its first step: no disk writes
                                (a board arming then must not see its stream pause) */
    double dt_us;            /* a step */
    double setup_dt_us;      /* a set-up frame: dt_us, or shorter at low run rates */

    long frame_index;        /* next set-up / post-run frame (g) */
    long step_base;          /* g of step 0 */
    sensor_frame_t rest;     /* what set-up and post-run frames carry */

    /* the newest answer to a step, as the callback matched it */
    long best_step;
    hil_answer_t best;
    double best_latency_ms;

    double alt_ref_m;        /* plant altitude at arming: the board's altitude zero */
    double answer_ms;        /* a running mean of how long answers take (NaN: none yet) */
    bool sp_sent;
    exp_setpoint_t sp_last;
    long sp_sent_step;
    int sp_refresh;          /* the setpoint's parts (HIL_SP_*) due for their refresh */
    double test_pwm[HIL_MAX_MOTORS]; /* open-loop PWM: the motor tests sent */
    bool motor_test_sent;            /* any MAV_CMD_DO_MOTOR_TEST went out */
    int test_motor;                  /* the motor of the newest test, -1: none */
    double test_sent_s;              /* the run time it went out at */
    uint64_t acks_seen;              /* COMMAND_ACKs looked at by the step loop */
    uint64_t texts_at_test;          /* the board's STATUSTEXTs as the newest test went out */
    uint8_t confirmation;

    uint64_t disarms_at_start; /* the session's disarm count as the steps began */

    /* set-up: when the board last answered a sensor frame (0: not since its heartbeat),
     * and the wall-clock end of the set-up's allowance */
    uint64_t unmatched_at_step;    /* answers_unmatched when lockstep's frame went out */
    uint64_t setup_answers_late;   /* answers to set-up frames after the steps began */
    uint64_t setup_matched;        /* set-up answers naming a set-up frame sent */
    uint64_t setup_answers;        /* setup_matched at the last look */
    int64_t setup_heard_ns;        /* the newest answer naming a set-up frame sent */
    uint64_t setup_wrong_echoes;   /* set-up answers naming no frame sent */
    uint32_t setup_wrong_echo;     /* the last such echo, for the reason */
    long rx_overruns_run;          /* bytes the board's receive ring dropped from its
                                      first text to the one asked for after the run, -1 */
    int64_t setup_deadline_ns;
    double setup_limit_s;
    char stage[96];          /* what the set-up is doing, for its messages */
    long gps_slot;           /* the 0.1 s slot of frame time the last HIL_GPS went in */
    bool step_gps;           /* the step being sent carries HIL_GPS */

    /* real time: the link's unsent bytes as modelled (its byte rate drains them, each
     * answer bounds them by what was written after the frame it answers) */
    double link_Bps;         /* the link's bytes per second (1e9: not the limit): the
                                nominal figure, then in real time as measured */
    double link_Bps_nominal; /* from the baud (hil_link_bytes_per_s) */
    /* real time: the link's rate measured from the answers while it was busy (see
     * hil_loop.c, link_rate_answer) */
    struct {
        bool anchored;
        long k;              /* the answer the current interval starts at */
        int64_t t_ns;
        uint64_t written;    /* link bytes written when it came */
        double lat_ms;       /* that answer's latency */
        double floor_ms;     /* the lowest latency yet: an answer that did not queue */
        long probe_k;        /* tcp: a frame sent with none in flight (-1: none yet) */
        bool floor_known;    /* tcp: its answer came: floor_ms had no queue in it */
        double bytes, secs;  /* busy intervals gathered toward the next sample */
        uint64_t samples;
    } rate_m;
    int64_t last_frame_ns;   /* real time: when the newest step's frame went out */
    double queued_bytes;
    int64_t queued_at_ns;
    uint64_t bytes_after[256]; /* link bytes written once step k's frames were, k % 256 */
    uint64_t run_frames;     /* real time: the steps' sensor frames sent so far */
    uint64_t frames_upto[256]; /* ...once step k was sent or skipped, k % 256 */
    uint64_t frames_skipped; /* steps whose frame was not sent: the link still busy */
    double step_room;        /* real time: bytes this step may write and still leave the
                                next step's frame room (INFINITY in lockstep) */
    int gps_late, hb_late;   /* real time: steps a due HIL_GPS / HEARTBEAT waited for
                                room (0: none waiting) */
    bool step0_held;         /* real time: step 0 applied no fresh answer (it cannot:
                                its frame has just gone out) */

    long test_kill_step;     /* test hook: kill the vboard once this step is answered */
    bool link_dead;
    bool link_stalled; /* link_dead by a write deadline, the board still there */
    bool board_silent;       /* the run ended for want of answers: do not wait for more */
    bool winding_down;       /* disarming after the run: the stop flag no longer stops */
    void *rt_ring;           /* real time: the live view's ring (hil_loop.c) */
    bool boosted;            /* the calling thread raised (hil_setup_boost) */
    bool baud_warned;        /* said that the board's stated baud is not the spec's */
    bool rebooted;           /* the step loop ended the run: the board rebooted */
    long baud_recorded;      /* the board's stated baud as link_baud last took it in (0) */
    int saved_policy;        /* ...and how it was */
    struct sched_param saved_param;
    bool draining;           /* real time, after arming: set-up frames wait for their
                                answer, at most HIL_DRAIN_MS (see drain() in hil.c) */
    char reason[256];
} hil_run_t;

uint64_t hil_frame_time_us(const hil_run_t *h, long g);

/* Does the frame of time t_us carry HIL_GPS? When it is the first in a new 0.1 s slot
 * of frame time (10 Hz at any rate that divides into it, and 5-10 Hz at the others:
 * a divisor in steps gave 12.5 Hz at 25 Hz); from step 0 on the slots count from step
 * 0's frame time, as board `none` has them (one shorter gap there). Updates
 * h->gps_slot when it does. */
bool hil_gps_due(hil_run_t *h, uint64_t t_us);

/* The link's bytes per second towards the board: simavr's UART times a byte as 11
 * bits, a real port as 10 (8N1); tcp is not the limit. The board's own baud when it
 * said it (firmware_shim's boot text: a virtual board built with BAUD=500000). */
double hil_link_bytes_per_s(const hil_run_t *h);

/* Lockstep without the vboard's side channel: how long to wait for an answer before
 * resending the frame: four times the answers' running mean, within HIL_RETRY_MIN_MS
 * .. HIL_RETRY_MS (a lost frame on a lossy fast link costs tens of ms, not 250). */
int hil_retry_ms(const hil_run_t *h);

/* Set-up helpers (hil.c). One at-rest frame, answered (lockstep) or paced (real time):
 * 0, or -1 when the link failed (h->reason set). */
int hil_setup_frame(hil_run_t *h);

/* Wait up to timeout_ms for the link or the vboard's side channel, then take what
 * came: 0, or -1 when the link failed (not yet reported). */
int hil_wait_io(hil_run_t *h, int timeout_ms);

/* The step loops (hil_loop.c): run to the end or to an abort; return the status and
 * fill h->reason. */
exp_status_t hil_lockstep_loop(hil_run_t *h);
exp_status_t hil_realtime_loop(hil_run_t *h);
/* Real time: what the loop needs, allocated and touched before the set-up arms the
 * board (from arming to step 0 the board wants a frame every 100 ms; page faults
 * under mlockall on a loaded machine took tens of ms). 0, or -1 out of memory. */
int hil_realtime_prepare(hil_run_t *h);
void hil_realtime_release(hil_run_t *h);
/* Real time: the calling thread at SCHED_FIFO (on) from arming to the real-time
 * thread's start, and back as it was (off); see hil_loop.c. */
void hil_setup_boost(hil_run_t *h, bool on);

/* Real time: lock the process's memory (mlockall) before the board is opened, since
 * it takes 20–60 ms here, and a pause that long between the set-up stream and the
 * first step would come close to the board's 100 ms failsafe. Unlock after the run. */
void hil_rt_lock(hil_run_t *h);
void hil_rt_unlock(hil_run_t *h);

/* The board's messages that came since the last call become the run's events, stamped
 * as they arrive and kept if this process dies (calling thread only: it writes the
 * store). */
void hil_store_messages(hil_run_t *h);
/* One event of the run (through its writer while that runs). Not from the real-time
 * thread. */
void hil_event(hil_run_t *h, double t_s, const char *kind, const char *message);

/* Set h->reason from the link's last error (and the child's fate); marks it dead. */
void hil_link_lost(hil_run_t *h);

#endif
