/* hil_peer.c — a MAVLink board written for the tests, behind tcp:127.0.0.1:PORT.
 *
 * It speaks the HIL link as firmware_shim does, with the host build of the flight
 * code (firmware_shim/flight) and the project's codec: HEARTBEAT at 1 Hz of frame
 * time, a build-id STATUSTEXT, SERVO_OUTPUT_RAW answering each HIL_SENSOR with its
 * echo (a repeated frame is answered again without a second flight step), ATTITUDE
 * every 4th frame and LOCAL_POSITION_NED (the altitude estimate) two frames after it, PARAM_REQUEST_LIST / PARAM_SET / PARAM_VALUE, arm and disarm with
 * COMMAND_ACK, setpoints. Its faults are what the protocol tests need:
 *   --no-heartbeat     never sends a heartbeat (it still answers sensor frames)
 *   --refuse-arm       COMMAND_ACK "temporarily rejected" and a STATUSTEXT
 *   --late-every N     every Nth answer is held back and sent after the next one
 *   --dup-every N      every Nth answer is sent twice
 *   --wrong-every N    every Nth answer carries a wrong echo (the retry gets the right one)
 *   --die-after N      closes the connection after N sensor frames
 *   --disarm-after N   disarms by itself at the Nth sensor frame (its heartbeat says so)
 *   --failsafe-after N the same with a failsafe STATUSTEXT
 *   --v2               speaks MAVLink v2
 *   --no-calibrate     answers the level calibration (241) UNSUPPORTED, as older firmware
 *   --from N           the answer faults above start at the Nth sensor frame
 *   --freeze-after N   from the Nth sensor frame on, sends nothing at all (as a frozen
 *                      board or a bridge that lost its board), but keeps reading
 *   --heartbeat-only   sends heartbeats and nothing else, answering no frame (a board
 *                      with another firmware on it: ArduCopter put back)
 *   --says-armed       its heartbeat says armed from the start (a board a ground
 *                      station armed), whatever its flight code is
 *   --build-when-asked says its build id only when asked (command 520), not after its
 *                      first heartbeat (a board that did not reset when the port opened)
 *   --clamp-param NAME keeps half the value a PARAM_SET of NAME asks for (and says so
 *                      in its PARAM_VALUE), as a board clamping to its range
 *   --ignore-param NAME ignores every PARAM_SET of NAME (no PARAM_VALUE)
 *   --says-baud N      its build text says ", baud N" (as firmware_shim says its UART's)
 *   --boot-ms N        ignores what it reads for N ms after the connect, as a board that
 *                      the bridge's connect reset into its bootloader
 *   --stale-param NAME answers the first PARAM_SET of NAME with the old value first (as
 *                      the tail of a repeated list still on the link would), then
 *                      sets it and answers with the new one 3 sensor frames later
 *   --refuse-motor-test answers every motor test DENIED, with a STATUSTEXT
 *   --ignore-disarm    ignores every disarm command (no COMMAND_ACK; it stays armed)
 *   --answer-delay-ms N waits N ms before each answer (a board that is slow, not silent)
 *   --rounding         stores parameters as a board with its own types does: the whole
 *                      ones (MOT_PWM_*, FS_TIMEOUT_MS, ARM_MIN_FRAMES) as integers (type
 *                      INT16 in its PARAM_VALUEs, set as ArduPilot's AP_Int does: the
 *                      value plus 0.01, truncated), every other one set a float ULP
 *                      away from zero from the value asked (another float path)
 *   --list-drop-tail N its parameter list leaves out its last N entries (a board whose
 *                      list stops short: the last index never comes)
 *   --list-every N     its parameter list goes out one PARAM_VALUE every N sensor frames
 *                      (a board that lists slowly; a request restarts the list)
 *   --reboot-at N      reboots at the Nth sensor frame: its flight code back to its
 *                      defaults (disarmed, its parameters as at power-on), a new
 *                      MAVLink sequence, its heartbeat and build text again at once
 *   --reboot-build T   ...and comes back saying build text T (another firmware build)
 *   --say-at N TEXT    says TEXT (a STATUSTEXT) at the Nth sensor frame
 *   --build-again-at N says its build text again at the Nth sensor frame, unasked and
 *                      flying on (as firmware_shim after 3 s without a server heartbeat)
 *   --baud-text-at N   says --says-baud's rate not in its build text but in a text of
 *                      its own at the Nth sensor frame ("sram free 1000 B, baud B", as
 *                      firmware_shim's second line), i.e. late
 * A motor test lasts at most 600 s (as firmware_shim clamps it).
 * With HIL_PEER_DEBUG set it says on stderr when it was disarmed and what a motor test
 * command gave. With HIL_PEER_LOG=FILE it writes one line per message received, in
 * the order it handled them, and one per answer and COMMAND_ACK it sent, for the tests to check
 * what the server sent when:
 *   rx 107 TIME_USEC          HIL_SENSOR (a retry repeats the time)
 *   rx 113 TIME_USEC          HIL_GPS
 *   rx 76 COMMAND PARAM1      COMMAND_LONG (400 0 is the disarm, 209 N a motor test)
 *   rx 23 NAME VALUE          PARAM_SET (21 is PARAM_REQUEST_LIST)
 *   rx MSGID                  anything else (0 is a HEARTBEAT)
 *   tx 36 ECHO PWM1 .. PWM4   SERVO_OUTPUT_RAW (the answers, duplicates and all)
 *   tx 77 COMMAND RESULT      COMMAND_ACK
 *   tx 22 NAME VALUE TYPE     PARAM_VALUE (VALUE with 9 digits: the float exactly)
 * Prints the port on stdout, serves one connection, exits when it closes. */
#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "flight/flight.h"
#include "mavlink/mavlink.h"

typedef struct peer {
    int fd;
    mavlink_sender_t tx;
    flight_t f;
    flight_setpoint_t sp;
    long says_baud;
    bool no_heartbeat, refuse_arm, no_calibrate, build_when_asked, refuse_motor_test;
    bool ignore_disarm;
    long freeze_after, answer_delay_ms;
    bool rounding;
    long list_drop_tail, list_every, list_next; /* list_next: the slow list's next index, -1 */
    long reboot_at, baud_text_at, build_again_at, say_at;
    const char *say_text;
    const char *reboot_build;
    bool rebooted;
    const char *clamp_param, *ignore_param, *stale_param;
    bool stale_sent;
    int deferred_set_frames;
    mavlink_param_set_t deferred_set;
    long late_every, dup_every, wrong_every, die_after, faults_from;
    long disarm_after, failsafe_after;
    long frames;                 /* distinct sensor frames */
    uint64_t last_time_us;
    mavlink_servo_output_raw_t last_answer;
    bool have_held;
    mavlink_servo_output_raw_t held;
    uint32_t next_heartbeat_us;
    bool said_build;
    bool says_armed;
    bool heartbeat_only;
} peer_t;

static FILE *msg_log; /* HIL_PEER_LOG, or NULL */

static void send_msg(peer_t *p, uint32_t id, const void *msg)
{
    if (p->freeze_after && p->frames >= p->freeze_after)
        return; /* frozen: not a byte more */
    uint8_t buf[MAVLINK_MAX_FRAME_LEN];
    size_t n = mavlink_encode(&p->tx, id, msg, buf);
    if (n && write(p->fd, buf, n) != (ssize_t)n)
        exit(0); /* the server went away */
    if (msg_log && id == MAVLINK_MSG_ID_SERVO_OUTPUT_RAW) {
        const mavlink_servo_output_raw_t *a = msg;
        fprintf(msg_log, "tx 36 %lu %u %u %u %u\n", (unsigned long)a->time_usec, a->servo1_raw,
                a->servo2_raw, a->servo3_raw, a->servo4_raw);
    }
}

static void send_text(peer_t *p, uint8_t severity, const char *text)
{
    mavlink_statustext_t t = { .severity = severity };
    memcpy(t.text, text, strlen(text) < sizeof t.text ? strlen(text) : sizeof t.text);
    send_msg(p, MAVLINK_MSG_ID_STATUSTEXT, &t);
}

static void send_build_text(peer_t *p)
{
    char text[80] = "hilbench-peer 1.0 build test";
    if (p->rebooted && p->reboot_build)
        snprintf(text, sizeof text, "%s", p->reboot_build);
    if (p->says_baud > 0 && !p->baud_text_at)
        snprintf(text + strlen(text), sizeof text - strlen(text), ", baud %ld", p->says_baud);
    send_text(p, 6, text);
}

static void heartbeat(peer_t *p)
{
    if (p->no_heartbeat)
        return;
    mavlink_heartbeat_t hb = { .type = 2 /* quadrotor */, .autopilot = 0,
                               .base_mode = (uint8_t)(32 /* HIL */ | (p->f.sup.armed || p->says_armed ? 128 : 0)),
                               .system_status = 3, .mavlink_version = 3 };
    send_msg(p, MAVLINK_MSG_ID_HEARTBEAT, &hb);
    if (!p->said_build && !p->build_when_asked && !p->heartbeat_only) {
        send_build_text(p);
        p->said_build = true;
    }
}

/* --rounding: the parameters an ArduPilot board would keep as integers */
static bool whole_param(const char *name)
{
    return strncmp(name, "MOT_PWM_", 8) == 0 || strcmp(name, "FS_TIMEOUT_MS") == 0 ||
           strcmp(name, "ARM_MIN_FRAMES") == 0;
}

/* --rounding: what the board stores for a PARAM_SET of v */
static float rounded(const char *name, float v)
{
    if (whole_param(name)) /* AP_Param::set_float: + 0.01 (away from zero), truncated */
        return (float)(long)(v + (v < 0 ? -0.01f : 0.01f));
    return v == 0.0f ? v : nextafterf(v, v < 0 ? -INFINITY : INFINITY);
}

static void param_value(peer_t *p, int index)
{
    flight_param_info_t info;
    float v;
    if (!flight_param_info(index, &info) || flight_param_get(&p->f, index, &v) != FLIGHT_PARAM_OK)
        return;
    mavlink_param_value_t m = { .param_value = v, .param_count = (uint16_t)flight_param_count(),
                                .param_index = (uint16_t)index,
                                .param_type = p->rounding && whole_param(info.name) ? 4 : 9 };
    memcpy(m.param_id, info.name, strlen(info.name) < 16 ? strlen(info.name) : 16);
    send_msg(p, MAVLINK_MSG_ID_PARAM_VALUE, &m);
    if (msg_log)
        fprintf(msg_log, "tx 22 %s %.9g %u\n", info.name, (double)v, m.param_type);
}

static bool fault(const peer_t *p, long every)
{
    return every && p->frames >= p->faults_from && p->frames % every == 0;
}

static void answer(peer_t *p, mavlink_servo_output_raw_t a)
{
    if (p->answer_delay_ms)
        usleep((useconds_t)p->answer_delay_ms * 1000);
    if (fault(p, p->late_every) && !p->have_held) {
        p->held = a; /* goes out after the next answer */
        p->have_held = true;
        return;
    }
    if (fault(p, p->wrong_every))
        a.time_usec += 7; /* names no frame the server sent */
    send_msg(p, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &a);
    if (fault(p, p->dup_every))
        send_msg(p, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &a);
    if (p->have_held && !fault(p, p->late_every)) {
        send_msg(p, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &p->held);
        p->have_held = false;
    }
}

static void on_sensor(peer_t *p, const mavlink_hil_sensor_t *m)
{
    uint32_t now = (uint32_t)m->time_usec;
    if (m->time_usec == p->last_time_us) {
        /* a retry: answered again without a flight step, with the outputs as they are
         * now (all off once disarmed), and, as firmware_shim, not a sign of a live
         * stream: only a frame with a new time is */
        mavlink_servo_output_raw_t again = p->last_answer;
        if (!p->f.sup.armed && !p->f.sup.test_motor)
            again.servo1_raw = again.servo2_raw = again.servo3_raw = again.servo4_raw = 1000;
        send_msg(p, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &again);
        return;
    }
    p->last_time_us = m->time_usec;
    p->frames++;
    if (p->die_after && p->frames > p->die_after)
        exit(0);
    if (p->frames == p->reboot_at) {
        /* as a watchdog reset: all state gone, the boot's heartbeat and text at once */
        flight_init(&p->f);
        memset(&p->sp, 0, sizeof p->sp);
        p->tx.seq = 0;
        p->rebooted = true;
        p->said_build = false;
        p->next_heartbeat_us = now;
    }
    if (p->build_again_at && p->frames == p->build_again_at)
        send_build_text(p);
    if (p->say_at && p->frames == p->say_at && p->say_text)
        send_text(p, 6, p->say_text);
    if (p->baud_text_at && p->frames == p->baud_text_at) {
        char text[51];
        snprintf(text, sizeof text, "sram free 1000 B, baud %ld", p->says_baud);
        send_text(p, 6, text);
    }
    if (p->frames == p->disarm_after || p->frames == p->failsafe_after)
        flight_disarm(&p->f);
    if (p->frames == p->failsafe_after)
        send_text(p, 2, "failsafe: peer told to, disarmed");
    if (now - p->next_heartbeat_us < 0x80000000u) {
        heartbeat(p);
        p->next_heartbeat_us = now + 1000000;
    }
    flight_sensors_t s = { .time_us = m->time_usec,
                           .acc_ms2 = { m->xacc, m->yacc, m->zacc },
                           .gyro_rads = { m->xgyro, m->ygyro, m->zgyro },
                           .mag_ga = { m->xmag, m->ymag, m->zmag },
                           .pressure_hpa = m->abs_pressure, .baro_alt_m = m->pressure_alt };
    flight_output_t out;
    flight_step(&p->f, &s, &p->sp, &out);
    if (flight_tick(&p->f, now, &out) == FLIGHT_EVENT_FAILSAFE)
        send_text(p, 2, "failsafe: sensor stream lost");
    mavlink_servo_output_raw_t a = { .time_usec = now, .servo1_raw = out.pwm_us[0],
                                     .servo2_raw = out.pwm_us[1], .servo3_raw = out.pwm_us[2],
                                     .servo4_raw = out.pwm_us[3] };
    if (p->frames % 4 == 0) { /* before the answer, so the answer follows its estimate */
        mavlink_attitude_t att = { .time_boot_ms = now / 1000, .roll = out.est_roll_rad,
                                   .pitch = out.est_pitch_rad, .yaw = out.est_yaw_rad };
        send_msg(p, MAVLINK_MSG_ID_ATTITUDE, &att);
    } else if (p->frames % 4 == 2) { /* the altitude estimate, half a period later */
        mavlink_local_position_ned_t pos = { .time_boot_ms = now / 1000, .z = -out.est_alt_m,
                                             .vz = -out.est_climb_ms };
        send_msg(p, MAVLINK_MSG_ID_LOCAL_POSITION_NED, &pos);
    }
    p->last_answer = a;
    answer(p, a);
}

static void ack(peer_t *p, uint16_t command, uint8_t result)
{
    mavlink_command_ack_t a = { .command = command, .result = result };
    send_msg(p, MAVLINK_MSG_ID_COMMAND_ACK, &a);
    if (msg_log)
        fprintf(msg_log, "tx 77 %u %u\n", command, result);
}

static void on_command(peer_t *p, const mavlink_command_long_t *c)
{
    uint32_t now = (uint32_t)p->last_time_us;
    if (c->command == 400 && c->param1 == 1.0f) {
        if (p->refuse_arm) {
            send_text(p, 4, "arming refused: peer told to");
            ack(p, 400, 1);
            return;
        }
        flight_result_t r = flight_arm(&p->f, now);
        if (r != FLIGHT_OK)
            send_text(p, 4, flight_result_str(r));
        ack(p, 400, r == FLIGHT_OK ? 0 : 1);
    } else if (c->command == 400 && p->ignore_disarm) {
        if (getenv("HIL_PEER_DEBUG"))
            fprintf(stderr, "disarm ignored\n");
    } else if (c->command == 400) {
        flight_disarm(&p->f);
        if (getenv("HIL_PEER_DEBUG"))
            fprintf(stderr, "disarmed\n");
        ack(p, 400, 0);
    } else if (c->command == 209 && p->refuse_motor_test) {
        send_text(p, 4, "motor test refused: peer told to");
        ack(p, 209, 2 /* MAV_RESULT_DENIED */);
    } else if (c->command == 209) {
        float secs = c->param4 > 600.0f ? 600.0f : c->param4;
        flight_result_t r = flight_motor_test(&p->f, (uint8_t)c->param1, (uint16_t)c->param3,
                                              (uint32_t)(secs * 1000), now);
        if (getenv("HIL_PEER_DEBUG")) fprintf(stderr, "motor test %d %d %d -> %s\n", (int)c->param1, (int)c->param3, (int)(c->param4 * 1000), flight_result_str(r));
        ack(p, 209, r == FLIGHT_OK ? 0 : 4);
    } else if (c->command == 241 && !p->no_calibrate && c->param5 == 2.0f) {
        /* the level calibration, as firmware_shim's board_calibrate.c answers it */
        flight_result_t r = flight_calibrate_level(&p->f);
        ack(p, 241, r == FLIGHT_OK ? 0 : 1);
        char text[51];
        if (r == FLIGHT_OK)
            snprintf(text, sizeof text, "level calibrated: trim x %.2f y %.2f deg",
                     (double)p->f.params.trim_x * 57.29578, (double)p->f.params.trim_y * 57.29578);
        else
            snprintf(text, sizeof text, "level calibration refused: %s", flight_result_str(r));
        send_text(p, r == FLIGHT_OK ? 6 : 4, text);
    } else if (c->command == 520) { /* as firmware_shim: the build id again */
        ack(p, 520, 0);
        send_build_text(p);
    } else {
        ack(p, c->command, 3);
    }
}

/* Written before the message is handled, so that what it makes the peer send (an
 * ACK) follows it in the log. */
static void log_frame(const mavlink_frame_t *fr)
{
    if (!msg_log)
        return;
    if (fr->msgid == MAVLINK_MSG_ID_HIL_SENSOR) {
        mavlink_hil_sensor_t m;
        if (mavlink_decode_hil_sensor(fr, &m))
            fprintf(msg_log, "rx 107 %llu\n", (unsigned long long)m.time_usec);
    } else if (fr->msgid == MAVLINK_MSG_ID_HIL_GPS) {
        mavlink_hil_gps_t m;
        if (mavlink_decode_hil_gps(fr, &m))
            fprintf(msg_log, "rx 113 %llu\n", (unsigned long long)m.time_usec);
    } else if (fr->msgid == MAVLINK_MSG_ID_COMMAND_LONG) {
        mavlink_command_long_t c;
        if (mavlink_decode_command_long(fr, &c))
            fprintf(msg_log, "rx 76 %u %g\n", c.command, (double)c.param1);
    } else if (fr->msgid == MAVLINK_MSG_ID_PARAM_SET) {
        mavlink_param_set_t m;
        char name[17] = { 0 };
        if (mavlink_decode_param_set(fr, &m)) {
            memcpy(name, m.param_id, 16);
            fprintf(msg_log, "rx 23 %s %.9g\n", name, (double)m.param_value);
        }
    } else {
        fprintf(msg_log, "rx %u\n", (unsigned)fr->msgid);
    }
}

/* The stale answer goes at once; the set itself, and its reply, wait for the third
 * sensor frame after it, so the server reads the stale one well before the reply. */
static void on_param_set(peer_t *p, const mavlink_param_set_t *set)
{
    mavlink_param_set_t m = *set;
    char name[17] = { 0 };
    memcpy(name, m.param_id, 16);
    if (p->ignore_param && strcmp(name, p->ignore_param) == 0)
        return;
    if (p->stale_param && !p->stale_sent && strcmp(name, p->stale_param) == 0 &&
        flight_param_find(name) >= 0) {
        param_value(p, flight_param_find(name));
        p->stale_sent = true;
        p->deferred_set = m;
        p->deferred_set_frames = 3;
        return;
    }
    if (p->clamp_param && strcmp(name, p->clamp_param) == 0)
        m.param_value *= 0.5f;
    if (p->rounding)
        m.param_value = rounded(name, m.param_value);
    if (flight_param_set_by_name(&p->f, name, m.param_value) != FLIGHT_PARAM_OK)
        send_text(p, 4, "bad parameter");
    int idx = flight_param_find(name);
    if (idx >= 0)
        param_value(p, idx);
}

static void on_frame(peer_t *p, const mavlink_frame_t *fr)
{
    log_frame(fr);
    if (p->heartbeat_only) { /* a heartbeat a second of frame time, and nothing else */
        mavlink_hil_sensor_t m;
        if (fr->msgid == MAVLINK_MSG_ID_HIL_SENSOR && mavlink_decode_hil_sensor(fr, &m) &&
            (uint32_t)m.time_usec - p->next_heartbeat_us < 0x80000000u) {
            heartbeat(p);
            p->next_heartbeat_us = (uint32_t)m.time_usec + 1000000;
        }
        return;
    }
    switch (fr->msgid) {
    case MAVLINK_MSG_ID_HIL_SENSOR: {
        mavlink_hil_sensor_t m;
        if (mavlink_decode_hil_sensor(fr, &m))
            on_sensor(p, &m);
        if (p->deferred_set_frames > 0 && --p->deferred_set_frames == 0)
            on_param_set(p, &p->deferred_set);
        if (p->list_next >= 0 && p->frames % p->list_every == 0) {
            param_value(p, (int)p->list_next++);
            if (p->list_next >= flight_param_count() - p->list_drop_tail)
                p->list_next = -1;
        }
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_LONG: {
        mavlink_command_long_t c;
        if (mavlink_decode_command_long(fr, &c))
            on_command(p, &c);
        break;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
        if (p->list_every) {
            p->list_next = 0; /* from the start again, a value every list_every frames */
            break;
        }
        for (int i = 0; i < flight_param_count() - p->list_drop_tail; i++)
            param_value(p, i);
        break;
    case MAVLINK_MSG_ID_PARAM_SET: {
        mavlink_param_set_t m;
        if (mavlink_decode_param_set(fr, &m))
            on_param_set(p, &m);
        break;
    }
    case MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: {
        mavlink_set_attitude_target_t a;
        if (!mavlink_decode_set_attitude_target(fr, &a))
            break;
        float w = a.q[0], x = a.q[1], y = a.q[2], z = a.q[3];
        p->sp.roll_rad = atan2f(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
        p->sp.pitch_rad = asinf(fmaxf(-1, fminf(1, 2 * (w * y - z * x))));
        p->sp.yaw_rad = atan2f(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
        p->sp.thrust = a.thrust;
        p->sp.alt_hold = (a.type_mask & 0x40) != 0;
        break;
    }
    case MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: {
        mavlink_set_position_target_local_ned_t m;
        if (mavlink_decode_set_position_target_local_ned(fr, &m)) {
            p->sp.alt_m = -m.z;
            p->sp.alt_hold = true;
        }
        break;
    }
    default:
        break;
    }
}

static long opt_long(int argc, char **argv, const char *name)
{
    for (int i = 1; i + 1 < argc; i++)
        if (strcmp(argv[i], name) == 0)
            return atol(argv[i + 1]);
    return 0;
}

static const char *opt_str(int argc, char **argv, const char *name)
{
    for (int i = 1; i + 1 < argc; i++)
        if (strcmp(argv[i], name) == 0)
            return argv[i + 1];
    return NULL;
}

static bool opt_flag(int argc, char **argv, const char *name)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], name) == 0)
            return true;
    return false;
}

int main(int argc, char **argv)
{
    static peer_t p;
    p.no_heartbeat = opt_flag(argc, argv, "--no-heartbeat");
    p.refuse_arm = opt_flag(argc, argv, "--refuse-arm");
    p.ignore_disarm = opt_flag(argc, argv, "--ignore-disarm");
    p.no_calibrate = opt_flag(argc, argv, "--no-calibrate");
    p.late_every = opt_long(argc, argv, "--late-every");
    p.dup_every = opt_long(argc, argv, "--dup-every");
    p.wrong_every = opt_long(argc, argv, "--wrong-every");
    p.die_after = opt_long(argc, argv, "--die-after");
    p.faults_from = opt_long(argc, argv, "--from");
    p.disarm_after = opt_long(argc, argv, "--disarm-after");
    p.failsafe_after = opt_long(argc, argv, "--failsafe-after");
    p.freeze_after = opt_long(argc, argv, "--freeze-after");
    p.answer_delay_ms = opt_long(argc, argv, "--answer-delay-ms");
    p.build_when_asked = opt_flag(argc, argv, "--build-when-asked");
    p.says_armed = opt_flag(argc, argv, "--says-armed");
    p.heartbeat_only = opt_flag(argc, argv, "--heartbeat-only");
    p.refuse_motor_test = opt_flag(argc, argv, "--refuse-motor-test");
    p.clamp_param = opt_str(argc, argv, "--clamp-param");
    p.ignore_param = opt_str(argc, argv, "--ignore-param");
    p.stale_param = opt_str(argc, argv, "--stale-param");
    p.says_baud = opt_long(argc, argv, "--says-baud");
    p.rounding = opt_flag(argc, argv, "--rounding");
    p.list_drop_tail = opt_long(argc, argv, "--list-drop-tail");
    p.list_every = opt_long(argc, argv, "--list-every");
    p.list_next = -1;
    p.reboot_at = opt_long(argc, argv, "--reboot-at");
    p.reboot_build = opt_str(argc, argv, "--reboot-build");
    p.baud_text_at = opt_long(argc, argv, "--baud-text-at");
    p.build_again_at = opt_long(argc, argv, "--build-again-at");
    p.say_at = opt_long(argc, argv, "--say-at");
    for (int i = 1; i + 2 < argc; i++)
        if (strcmp(argv[i], "--say-at") == 0)
            p.say_text = argv[i + 2];
    long boot_ms = opt_long(argc, argv, "--boot-ms");
    p.tx = (mavlink_sender_t){ .version = opt_flag(argc, argv, "--v2") ? 2 : 1, .sysid = 1,
                               .compid = 1 };
    flight_init(&p.f);
    const char *log_path = getenv("HIL_PEER_LOG");
    if (log_path && !(msg_log = fopen(log_path, "w"))) {
        perror("hil_peer: HIL_PEER_LOG");
        return 1;
    }
    if (msg_log)
        setvbuf(msg_log, NULL, _IOLBF, 0); /* whole lines even if the peer is killed */

    int ls = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = { .sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK) };
    socklen_t len = sizeof a;
    if (ls < 0 || bind(ls, (struct sockaddr *)&a, sizeof a) != 0 || listen(ls, 1) != 0 ||
        getsockname(ls, (struct sockaddr *)&a, &len) != 0) {
        perror("hil_peer: listen");
        return 1;
    }
    printf("%d\n", ntohs(a.sin_port));
    fflush(stdout);
    p.fd = accept(ls, NULL, NULL);
    close(ls);
    if (p.fd < 0)
        return 1;
    int one = 1;
    setsockopt(p.fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    mavlink_parser_t rx;
    mavlink_parser_init(&rx);
    uint8_t buf[4096];
    ssize_t n;
    struct timespec t0, t;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    while ((n = read(p.fd, buf, sizeof buf)) > 0) {
        clock_gettime(CLOCK_MONOTONIC, &t);
        if ((t.tv_sec - t0.tv_sec) * 1000 + (t.tv_nsec - t0.tv_nsec) / 1000000 < boot_ms)
            continue; /* still in its bootloader */
        for (ssize_t i = 0; i < n; i++) {
            for (const mavlink_frame_t *fr = mavlink_parse_byte(&rx, buf[i]); fr;
                 fr = mavlink_parse_pending(&rx))
                on_frame(&p, fr);
        }
    }
    return 0;
}
