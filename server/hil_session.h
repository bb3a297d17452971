/* hil_session.h — the server's MAVLink conversation with one board over a link.
 *
 * Owns the parser and the sender, sends the frames the HIL link defines (HIL_SENSOR,
 * HIL_GPS, HEARTBEAT, COMMAND_LONG, PARAM_SET, setpoints) and keeps what the board
 * said last: its heartbeat (sysid, MAVLink version, armed flag), the newest
 * SERVO_OUTPUT_RAW (the motor answer, with the echo of the sensor frame's time), its
 * ATTITUDE and altitude (LOCAL_POSITION_NED) estimates, COMMAND_ACKs, PARAM_VALUEs and STATUSTEXTs. The step loops and
 * the set-up sequence are built on hil_pump (read what is there, decode, remember)
 * and the senders. Used from one thread at a time; parsing allocates nothing once
 * no_alloc is set (the real-time thread's rule). */
#ifndef HILBENCH_HIL_SESSION_H
#define HILBENCH_HIL_SESSION_H

#include <jansson.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "link.h"
#include "mavlink/mavlink.h"
#include "sensors.h"

#define HIL_GCS_SYSID 255
#define HIL_GCS_COMPID 190 /* MAV_COMP_ID_MISSIONPLANNER, as ground stations use */
#define HIL_MAX_MOTORS 4
#define HIL_MAV_CMD_ARM_DISARM 400
#define HIL_MAV_CMD_MOTOR_TEST 209
#define HIL_MAV_CMD_REQUEST_CAPABILITIES 520 /* firmware_shim: says its build id again */
#define HIL_MAV_MODE_FLAG_SAFETY_ARMED 128

/* One SERVO_OUTPUT_RAW. */
typedef struct hil_answer {
    uint32_t echo;                  /* low 32 bits of the answered frame's time_usec */
    double pwm_us[HIL_MAX_MOTORS];
    int64_t rx_ns;                  /* CLOCK_MONOTONIC when it was parsed */
    /* the board's newest ATTITUDE when this answer was parsed: taken in stream order,
     * so a lockstep run records the same estimate however the bytes were chunked */
    bool have_attitude;
    float att_roll_rad, att_pitch_rad, att_yaw_rad;
    bool have_alt;                  /* and its newest altitude estimate (LOCAL_POSITION_NED) */
    float est_alt_m;                /* above where it armed, up-positive */
} hil_answer_t;

/* A STATUSTEXT's text as kept: its 50 bytes with every control character and byte
 * that is no UTF-8 written as \xNN (utf8_clean_controls), up to four characters a
 * byte: a board's ESC or BEL never reaches a terminal that shows a reason or event. */
#define HIL_TEXT_CAP (4 * 50 + 1)

/* One STATUSTEXT as the board said it (cleaned, as above). */
#define HIL_MAX_MESSAGES 200
typedef struct hil_message {
    char text[HIL_TEXT_CAP];
    uint8_t severity;
    double t_s;                     /* the run's time when it came; NaN in set-up */
} hil_message_t;

typedef struct hil_session hil_session_t;
/* Called for every answer as it is parsed (the loops' latency bookkeeping). */
typedef void (*hil_answer_fn)(void *ctx, const hil_answer_t *a);

struct hil_session {
    link_t *link;
    mavlink_parser_t rx;
    mavlink_sender_t tx;
    int write_timeout_ms;

    /* the board */
    bool have_heartbeat;
    int version;                    /* 1 or 2, from the first heartbeat's magic */
    uint8_t board_sysid, board_compid;
    bool armed;                     /* from its heartbeat's base_mode */
    uint64_t disarms;               /* heartbeats that found it disarmed after armed */
    uint64_t heartbeats;
    int64_t last_rx_ns;             /* any good frame */

    bool have_answer;
    hil_answer_t last;
    uint64_t answers;               /* SERVO_OUTPUT_RAW received (frames_received) */
    /* A board that disarmed, seen in its answers rather than at its 1 Hz heartbeat:
     * consecutive answers with every motor below idle_below_us (0: not watched; the
     * run sets MOT_PWM_MIN, below which no armed output goes) */
    double idle_below_us;
    uint64_t idle_answers;
    hil_answer_fn on_answer;
    void *on_answer_ctx;

    bool have_attitude;
    float att_roll_rad, att_pitch_rad, att_yaw_rad;
    bool have_alt;                  /* LOCAL_POSITION_NED: the board's altitude estimate */
    float est_alt_m, est_climb_ms;  /* -z, -vz: above its arming point, up-positive */

    uint64_t acks;                  /* COMMAND_ACKs received */
    uint16_t ack_command;
    uint8_t ack_result;

    json_t *params;                 /* name -> value, as the board reported them */
    json_t *param_types;            /* name -> its MAV_PARAM_TYPE as the board said it */
    uint64_t param_values;          /* PARAM_VALUEs received */
    int param_count;                /* the board's count, -1 until known */
    /* the list's ends: a PARAM_VALUE of the last index after one of index 0 since the
     * last PARAM_REQUEST_LIST (a repeated request restarts the board's list, whose
     * earlier tail carries no index 0) */
    bool param_list_started;
    uint64_t param_list_ends;
    char last_param[17];
    /* The PARAM_SET being confirmed: its PARAM_VALUEs counted by whether they carry
     * the value sent, so an older answer (the list's, still on the link) that happens
     * to come first is told from the reply (hil_param_watch). */
    struct {
        char name[17];              /* "" when none */
        float want;
        uint64_t matched, mismatched;
        float got;                  /* the first confirming value, as the board said it */
        float other;                /* the newest mismatching value */
        uint8_t other_type;         /* ...and its MAV_PARAM_TYPE */
    } param_watch;

    char last_text[HIL_TEXT_CAP];   /* newest STATUSTEXT (cleaned) */
    uint64_t texts;
    char build_id[HIL_TEXT_CAP];    /* from a STATUSTEXT "... build ..." (see .c): the
                                       first, kept for the run */
    /* A build text (of the build id's firmware: its first word) during the steps
     * (clock_t_s set) that nobody asked for: the board
     * booting again (a watchdog, a brown-out, a replug), or firmware_shim starting a
     * session again after 3 s without a server heartbeat (lost on the link). Counted
     * and latched as it is parsed, so the step loop (the real-time thread too) can
     * tell a reboot by what follows (hil_loop.c, board_gave_up). */
    bool build_asked;               /* set before asking for it (MAV_CMD 520) after the steps */
    uint64_t build_repeats;
    char repeat_text[HIL_TEXT_CAP];           /* the newest such text (its build id) */
    double repeat_t_s;              /* ...and the run's time it came at */
    uint64_t off_after_repeat;      /* answers since then with every motor at or below
                                       1000 us, while none had one above (repeat_flew) */
    bool repeat_flew;
    long board_rx_overruns_repeat;  /* the overrun count the first text after it said (a
                                       rebooted board's counts from there), -1 */
    long board_baud;                /* its UART rate as it said it ("..., baud N, ..."), 0 */
    long board_rx_overruns;         /* bytes its receive ring dropped since its boot, as
                                       it said it ("..., rx overruns N"), -1 until said */
    long board_rx_overruns_first;   /* ...as the first such text said it, -1 */
    uint64_t overrun_texts;         /* texts that said it */
    /* STATUSTEXTs so far, for the run's events: a fixed array, since they may arrive
     * on the real-time thread, which must not allocate. The count is published after
     * the entry is written, so the calling thread can store them as they come. */
    hil_message_t messages[HIL_MAX_MESSAGES];
    _Atomic size_t n_messages;
    uint64_t messages_dropped;      /* beyond HIL_MAX_MESSAGES */
    double clock_t_s;               /* the run's time, set by the step loops (NaN in
                                       set-up): when each message came, for its event */
    bool no_alloc;                  /* set while the real-time thread pumps: a PARAM_VALUE
                                       then updates a known name only */
    bool failsafe;                  /* a STATUSTEXT said "failsafe" (latched; the
                                       step loop clears it as it starts) */
    char failsafe_text[HIL_TEXT_CAP];
    bool disarm_said;               /* a STATUSTEXT began "disarmed" (latched likewise) */
    char disarm_text[HIL_TEXT_CAP];

    uint64_t sensor_frames_sent;
    uint64_t frames_sent;           /* every frame written */

    /* While held, frames collect here and go out in one write at hil_flush: a step's
     * frames (or a command and the frame after it) reach the board as one burst, so
     * where the vboard takes them does not depend on how this process was scheduled. */
    bool hold;
    size_t out_len;
    uint8_t out[1024];
};

void hil_session_init(hil_session_t *s, link_t *link);
void hil_session_free(hil_session_t *s); /* not the link */

/* Read what the link has (waiting up to timeout_ms for the first byte; 0 = do not
 * wait), parse it, remember it. Returns the number of good frames, or -1 when the
 * link failed (link_last_error says why). */
int hil_pump(hil_session_t *s, int timeout_ms);

/* Hold frames from now on / write what is held and stop holding (0, or -1 when the
 * link failed). */
static inline void hil_hold(hil_session_t *s) { s->hold = true; }
int hil_flush(hil_session_t *s);
/* Drop what is held, unsent, and stop holding. */
static inline void hil_discard(hil_session_t *s)
{
    s->hold = false;
    s->out_len = 0;
}

/* Senders: 0, or -1 when the link failed or the write missed its deadline. */
int hil_send_heartbeat(hil_session_t *s);
int hil_send_sensor(hil_session_t *s, const sensor_frame_t *f, uint64_t time_usec);
int hil_send_gps(hil_session_t *s, const sensor_frame_t *f, uint64_t time_usec);
int hil_send_command(hil_session_t *s, uint16_t command, const float param[7],
                     uint8_t confirmation);
int hil_send_param_set(hil_session_t *s, const char *name, float value);
/* Whether a PARAM_VALUE of GOT (of MAV_PARAM_TYPE type) confirms a PARAM_SET of WANT:
 * the board holds what was asked, as near as its storage can. A float parameter
 * confirms within HIL_PARAM_ULPS units in the last place (a board that takes the value
 * through another float path, a decimal text or a double, lands a rounding away); an
 * integer-typed one (ArduPilot's AP_Int8/16/32, types 1..8) by its whole value, so a
 * WANT that is no whole number never confirms on it; NaN never confirms. */
#define HIL_PARAM_ULPS 4
#define HIL_MAV_PARAM_TYPE_REAL32 9
bool hil_param_confirms(float want, float got, uint8_t type);
static inline bool hil_param_type_is_integer(uint8_t type) { return type >= 1 && type <= 8; }
/* The type the board gave NAME in its PARAM_VALUEs (REAL32 until it said one). */
uint8_t hil_param_type(const hil_session_t *s, const char *name);
/* Counts NAME's PARAM_VALUEs from now on as confirming WANT or not (param_watch, by
 * hil_param_confirms); a NULL name stops it. */
void hil_param_watch(hil_session_t *s, const char *name, float want);
int hil_send_param_request_list(hil_session_t *s);
/* Attitude (and collective thrust, 0..1) target; with alt_hold also the altitude.
 * parts: HIL_SP_ATTITUDE and/or HIL_SP_POSITION (the latter only with alt_hold). */
#define HIL_SP_ATTITUDE 1
#define HIL_SP_POSITION 2
#define HIL_SP_BOTH 3
int hil_send_setpoint(hil_session_t *s, double roll_rad, double pitch_rad, double yaw_rad,
                      double thrust, bool alt_hold, double alt_m, uint32_t time_boot_ms,
                      int parts);

/* The parser's drop counters (CRC errors etc.). */
static inline const mavlink_stats_t *hil_rx_stats(const hil_session_t *s) { return &s->rx.stats; }

/* What a link that gave no heartbeat did give: nothing, bytes no MAVLink frame parses
 * from (a wrong baud rate, other firmware, a console), or MAVLink without a HEARTBEAT.
 * `board check` and a run's reason tell them apart alike. */
typedef enum { HIL_QUIET_SILENT, HIL_QUIET_GARBAGE, HIL_QUIET_NO_HEARTBEAT } hil_quiet_t;
static inline hil_quiet_t hil_quiet_kind(const hil_session_t *s, uint64_t bytes_in)
{
    return !bytes_in ? HIL_QUIET_SILENT
                     : s->rx.stats.frames == 0 ? HIL_QUIET_GARBAGE : HIL_QUIET_NO_HEARTBEAT;
}

#endif
