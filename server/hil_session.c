/* hil_session.c — MAVLink frames to and from one board (see hil_session.h).
 *
 * Frames are sent in the version the board speaks (v1 until its first heartbeat says
 * otherwise; ArduCopter on the APM 2.x never spoke v2). The build id is taken from a
 * STATUSTEXT that names the firmware build ("hilbench-fw 0.3 build 1a2b3c"): MAVLink
 * has no build-id message an AVR can afford, and a text costs one frame at boot. */
#include "hil_session.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "utf8.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void hil_session_init(hil_session_t *s, link_t *link)
{
    memset(s, 0, sizeof *s);
    s->link = link;
    mavlink_parser_init(&s->rx);
    s->tx = (mavlink_sender_t){ .version = 1, .sysid = HIL_GCS_SYSID, .compid = HIL_GCS_COMPID };
    s->write_timeout_ms = 200;
    s->version = 0;
    s->board_sysid = 1;
    s->board_compid = 1;
    s->params = json_object();
    s->param_types = json_object();
    s->param_count = -1;
    s->board_rx_overruns = s->board_rx_overruns_first = s->board_rx_overruns_repeat = -1;
    s->clock_t_s = NAN;
}

void hil_session_free(hil_session_t *s)
{
    json_decref(s->params);
    json_decref(s->param_types);
    s->params = s->param_types = NULL;
}

/* ---- receiving ---------------------------------------------------------------- */

static void on_heartbeat(hil_session_t *s, const mavlink_frame_t *f)
{
    mavlink_heartbeat_t hb;
    if (!mavlink_decode_heartbeat(f, &hb))
        return;
    if (hb.type == 6 /* MAV_TYPE_GCS */)
        return; /* another ground station on a shared link, not the board */
    if (!s->have_heartbeat) {
        s->version = f->version;
        s->tx.version = f->version;
        s->board_sysid = f->sysid;
        s->board_compid = f->compid;
    }
    s->have_heartbeat = true;
    s->heartbeats++;
    bool armed = (hb.base_mode & HIL_MAV_MODE_FLAG_SAFETY_ARMED) != 0;
    if (s->armed && !armed)
        s->disarms++;
    s->armed = armed;
}

static void on_servo(hil_session_t *s, const mavlink_frame_t *f)
{
    mavlink_servo_output_raw_t m;
    if (!mavlink_decode_servo_output_raw(f, &m))
        return;
    hil_answer_t a = { .echo = m.time_usec, .rx_ns = now_ns() };
    a.pwm_us[0] = m.servo1_raw;
    a.pwm_us[1] = m.servo2_raw;
    a.pwm_us[2] = m.servo3_raw;
    a.pwm_us[3] = m.servo4_raw;
    a.have_attitude = s->have_attitude;
    a.att_roll_rad = s->att_roll_rad;
    a.att_pitch_rad = s->att_pitch_rad;
    a.att_yaw_rad = s->att_yaw_rad;
    a.have_alt = s->have_alt;
    a.est_alt_m = s->est_alt_m;
    bool idle = s->idle_below_us > 0;
    for (int i = 0; i < HIL_MAX_MOTORS; i++)
        idle = idle && a.pwm_us[i] < s->idle_below_us;
    s->idle_answers = idle ? s->idle_answers + 1 : 0;
    bool off = true;
    for (int i = 0; i < HIL_MAX_MOTORS; i++)
        off = off && a.pwm_us[i] <= 1000;
    if (s->build_repeats && !s->repeat_flew) {
        s->off_after_repeat += off;
        s->repeat_flew = !off;
    }
    s->last = a;
    s->have_answer = true;
    s->answers++;
    if (s->on_answer)
        s->on_answer(s->on_answer_ctx, &a);
}

/* A float's place on the number line in units in the last place: adjacent floats are
 * one apart, +0 and -0 the same. */
static int64_t ulp_index(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return (u & 0x80000000u) ? -(int64_t)(u & 0x7fffffffu) : (int64_t)u;
}

static bool within_ulps(float a, float b)
{
    if (isnan(a) || isnan(b))
        return false;
    if (a == b)
        return true; /* infinities, and +0 / -0 */
    if (isinf(a) || isinf(b))
        return false;
    int64_t d = ulp_index(a) - ulp_index(b);
    return (d < 0 ? -d : d) <= HIL_PARAM_ULPS;
}

bool hil_param_confirms(float want, float got, uint8_t type)
{
    if (!hil_param_type_is_integer(type))
        return within_ulps(want, got);
    if (!isfinite(want))
        return false;
    /* whole values: ints past 2^24 reach a float a rounding away, hence ULPs again */
    float whole = nearbyintf(want);
    return within_ulps(want, whole) && within_ulps(got, whole);
}

uint8_t hil_param_type(const hil_session_t *s, const char *name)
{
    json_t *t = json_object_get(s->param_types, name);
    return json_is_integer(t) ? (uint8_t)json_integer_value(t) : HIL_MAV_PARAM_TYPE_REAL32;
}

static void on_param_value(hil_session_t *s, const mavlink_frame_t *f)
{
    mavlink_param_value_t m;
    if (!mavlink_decode_param_value(f, &m))
        return;
    char name[17];
    memcpy(name, m.param_id, 16);
    name[16] = '\0';
    json_t *have = json_object_get(s->params, name);
    if (json_is_real(have))
        json_real_set(have, m.param_value); /* in place: no allocation */
    else if (!s->no_alloc)
        json_object_set_new(s->params, name, json_real(m.param_value));
    json_t *type = json_object_get(s->param_types, name);
    if (json_is_integer(type))
        json_integer_set(type, m.param_type);
    else if (!s->no_alloc)
        json_object_set_new(s->param_types, name, json_integer(m.param_type));
    snprintf(s->last_param, sizeof s->last_param, "%s", name);
    if (s->param_watch.name[0] && strcmp(name, s->param_watch.name) == 0) {
        if (hil_param_confirms(s->param_watch.want, m.param_value, m.param_type)) {
            if (!s->param_watch.matched++)
                s->param_watch.got = m.param_value;
        } else {
            s->param_watch.mismatched++;
            s->param_watch.other = m.param_value;
            s->param_watch.other_type = m.param_type;
        }
    }
    if (m.param_index == 0)
        s->param_list_started = true;
    if (s->param_list_started && m.param_index + 1 == m.param_count) {
        s->param_list_ends++;
        s->param_list_started = false;
    }
    s->param_count = m.param_count;
    s->param_values++;
}

/* "hilbench-fw 0.3.1 build 1a2b3c4" -> the whole text is the build id. */
static bool names_build(const char *text)
{
    return strncasecmp(text, "hilbench", 8) == 0 || strcasestr(text, "build") != NULL;
}

static void on_statustext(hil_session_t *s, const mavlink_frame_t *f)
{
    mavlink_statustext_t m;
    if (!mavlink_decode_statustext(f, &m))
        return;
    /* cleaned as it enters: every reason, event and log line quoting it is then safe
     * to print (a "failsafe \x1b]0;...\x07" would retitle or clear a terminal) */
    utf8_clean_controls(m.text, sizeof m.text, s->last_text, sizeof s->last_text);
    s->texts++;
    if (strcasestr(s->last_text, "failsafe")) {
        s->failsafe = true;
        snprintf(s->failsafe_text, sizeof s->failsafe_text, "%s", s->last_text);
    }
    else if (strncasecmp(s->last_text, "disarmed", 8) == 0) {
        s->disarm_said = true;
        snprintf(s->disarm_text, sizeof s->disarm_text, "%s", s->last_text);
    }
    const char *baud = strstr(s->last_text, "baud ");
    long said_baud;
    if (baud && sscanf(baud + 5, "%ld", &said_baud) == 1 && said_baud >= 300)
        s->board_baud = said_baud;
    const char *overruns = strstr(s->last_text, "rx overruns ");
    long said_overruns;
    if (overruns && sscanf(overruns + 12, "%ld", &said_overruns) == 1 && said_overruns >= 0) {
        if (!s->overrun_texts++)
            s->board_rx_overruns_first = said_overruns;
        if (s->build_repeats && s->board_rx_overruns_repeat < 0 && !s->build_asked)
            s->board_rx_overruns_repeat = said_overruns;
        s->board_rx_overruns = said_overruns;
    }
    bool build_text = names_build(s->last_text);
    /* a build text again: the same firmware's first word ("hilbench-fw 0.2+..." after
     * "hilbench-fw 0.1+..."), not any text with "build" in it */
    size_t family = strcspn(s->build_id, " ");
    bool same_family = family > 0 && strncmp(s->last_text, s->build_id, family) == 0 &&
                       (s->last_text[family] == ' ' || s->last_text[family] == '\0');
    if (build_text && same_family && !isnan(s->clock_t_s) && !s->build_asked) {
        s->build_repeats++;
        memcpy(s->repeat_text, s->last_text, sizeof s->repeat_text);
        s->repeat_t_s = s->clock_t_s;
        s->off_after_repeat = 0;
        s->repeat_flew = false;
        s->board_rx_overruns_repeat = -1;
    }
    if (!s->build_id[0] && build_text)
        snprintf(s->build_id, sizeof s->build_id, "%s", s->last_text);
    size_t n = atomic_load_explicit(&s->n_messages, memory_order_relaxed);
    if (n < HIL_MAX_MESSAGES) {
        hil_message_t *msg = &s->messages[n];
        memcpy(msg->text, s->last_text, sizeof msg->text);
        msg->severity = m.severity;
        msg->t_s = s->clock_t_s;
        atomic_store_explicit(&s->n_messages, n + 1, memory_order_release);
    } else {
        s->messages_dropped++;
    }
}

static void dispatch(hil_session_t *s, const mavlink_frame_t *f)
{
    s->last_rx_ns = now_ns();
    switch (f->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT: on_heartbeat(s, f); break;
    case MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: on_servo(s, f); break;
    case MAVLINK_MSG_ID_ATTITUDE: {
        mavlink_attitude_t m;
        if (mavlink_decode_attitude(f, &m)) {
            s->have_attitude = true;
            s->att_roll_rad = m.roll;
            s->att_pitch_rad = m.pitch;
            s->att_yaw_rad = m.yaw;
        }
        break;
    }
    case MAVLINK_MSG_ID_LOCAL_POSITION_NED: {
        mavlink_local_position_ned_t m;
        if (mavlink_decode_local_position_ned(f, &m)) {
            s->have_alt = true;
            s->est_alt_m = -m.z;
            s->est_climb_ms = -m.vz;
        }
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_ACK: {
        mavlink_command_ack_t m;
        if (mavlink_decode_command_ack(f, &m)) {
            s->ack_command = m.command;
            s->ack_result = m.result;
            s->acks++;
            /* Arming moves the board's altitude zero: an estimate before this ACK in
             * the stream is on the old zero, one after it on the new. Dropping it here,
             * in stream order, and not when the command returns, keeps a lockstep run's
             * rows the same however the reads cut the bytes. */
            if (m.command == HIL_MAV_CMD_ARM_DISARM && m.result == 0)
                s->have_alt = false;
        }
        break;
    }
    case MAVLINK_MSG_ID_PARAM_VALUE: on_param_value(s, f); break;
    case MAVLINK_MSG_ID_STATUSTEXT: on_statustext(s, f); break;
    default: break;
    }
}

int hil_pump(hil_session_t *s, int timeout_ms)
{
    uint8_t buf[512];
    int frames = 0;
    ssize_t n = link_read(s->link, buf, sizeof buf, timeout_ms);
    while (n > 0) {
        for (ssize_t i = 0; i < n; i++) {
            /* with the frames the parser still holds (bytes of a refused candidate
             * scanned again): they must not wait for a byte that may not come */
            for (const mavlink_frame_t *f = mavlink_parse_byte(&s->rx, buf[i]); f;
                 f = mavlink_parse_pending(&s->rx)) {
                dispatch(s, f);
                frames++;
            }
        }
        if ((size_t)n < sizeof buf)
            break;
        n = link_read(s->link, buf, sizeof buf, 0); /* more was waiting */
    }
    return n < 0 ? -1 : frames;
}

/* ---- sending ------------------------------------------------------------------- */

static int write_all(hil_session_t *s, const uint8_t *buf, size_t len)
{
    return link_write(s->link, buf, len, s->write_timeout_ms) == (ssize_t)len ? 0 : -1;
}

int hil_flush(hil_session_t *s)
{
    s->hold = false;
    size_t n = s->out_len;
    s->out_len = 0;
    return n ? write_all(s, s->out, n) : 0;
}

static int send_msg(hil_session_t *s, uint32_t msgid, const void *msg)
{
    uint8_t frame[MAVLINK_MAX_FRAME_LEN];
    size_t len = mavlink_encode(&s->tx, msgid, msg, frame);
    if (len == 0)
        return -1;
    s->frames_sent++;
    if (!s->hold)
        return write_all(s, frame, len);
    if (s->out_len + len > sizeof s->out) {
        size_t n = s->out_len;
        s->out_len = 0;
        if (write_all(s, s->out, n) != 0)
            return -1;
    }
    memcpy(s->out + s->out_len, frame, len);
    s->out_len += len;
    return 0;
}

int hil_send_heartbeat(hil_session_t *s)
{
    mavlink_heartbeat_t hb = { .type = 6 /* GCS */, .autopilot = 8 /* INVALID */,
                               .mavlink_version = 3 };
    return send_msg(s, MAVLINK_MSG_ID_HEARTBEAT, &hb);
}

static float f32(double v) { return (float)v; }

int hil_send_sensor(hil_session_t *s, const sensor_frame_t *f, uint64_t time_usec)
{
    mavlink_hil_sensor_t m = {
        .time_usec = time_usec,
        .xacc = f32(f->acc_ms2[0]), .yacc = f32(f->acc_ms2[1]), .zacc = f32(f->acc_ms2[2]),
        .xgyro = f32(f->gyro_rads[0]), .ygyro = f32(f->gyro_rads[1]),
        .zgyro = f32(f->gyro_rads[2]),
        .xmag = f32(f->mag_ga[0]), .ymag = f32(f->mag_ga[1]), .zmag = f32(f->mag_ga[2]),
        .abs_pressure = f32(f->abs_pressure_hpa), .diff_pressure = 0,
        .pressure_alt = f32(f->pressure_alt_m), .temperature = f32(f->temperature_c),
        .fields_updated = 0x1FFF, /* acc, gyro, mag, abs, diff, alt, temperature */
    };
    if (send_msg(s, MAVLINK_MSG_ID_HIL_SENSOR, &m) != 0)
        return -1;
    s->sensor_frames_sent++;
    return 0;
}

int hil_send_gps(hil_session_t *s, const sensor_frame_t *f, uint64_t time_usec)
{
    double vn = f->vel_ned_ms[0], ve = f->vel_ned_ms[1], vd = f->vel_ned_ms[2];
    double speed = sqrt(vn * vn + ve * ve);
    double cog = atan2(ve, vn) * 180.0 / M_PI;
    if (cog < 0)
        cog += 360.0;
    mavlink_hil_gps_t m = {
        .time_usec = time_usec,
        .lat = (int32_t)lround(f->lat_deg * 1e7), .lon = (int32_t)lround(f->lon_deg * 1e7),
        .alt = (int32_t)lround(f->gps_alt_m * 1000.0),
        .eph = 100, .epv = 150, /* cm: HDOP 1.0, VDOP 1.5 */
        .vel = (uint16_t)lround(speed * 100.0),
        .vn = (int16_t)lround(vn * 100.0), .ve = (int16_t)lround(ve * 100.0),
        .vd = (int16_t)lround(vd * 100.0),
        .cog = speed > 0.1 ? (uint16_t)lround(cog * 100.0) : UINT16_MAX,
        .fix_type = 3, .satellites_visible = 10,
    };
    return send_msg(s, MAVLINK_MSG_ID_HIL_GPS, &m);
}

int hil_send_command(hil_session_t *s, uint16_t command, const float param[7],
                     uint8_t confirmation)
{
    mavlink_command_long_t m = {
        .param1 = param[0], .param2 = param[1], .param3 = param[2], .param4 = param[3],
        .param5 = param[4], .param6 = param[5], .param7 = param[6], .command = command,
        .target_system = s->board_sysid, .target_component = s->board_compid,
        .confirmation = confirmation,
    };
    return send_msg(s, MAVLINK_MSG_ID_COMMAND_LONG, &m);
}

int hil_send_param_set(hil_session_t *s, const char *name, float value)
{
    mavlink_param_set_t m = { .param_value = value, .target_system = s->board_sysid,
                              .target_component = s->board_compid,
                              .param_type = 9 /* MAV_PARAM_TYPE_REAL32 */ };
    size_t n = strlen(name); /* NUL-terminated only when shorter than 16 */
    memcpy(m.param_id, name, n < sizeof m.param_id ? n : sizeof m.param_id);
    return send_msg(s, MAVLINK_MSG_ID_PARAM_SET, &m);
}

void hil_param_watch(hil_session_t *s, const char *name, float want)
{
    memset(&s->param_watch, 0, sizeof s->param_watch);
    if (name)
        snprintf(s->param_watch.name, sizeof s->param_watch.name, "%s", name);
    s->param_watch.want = want;
}

int hil_send_param_request_list(hil_session_t *s)
{
    s->param_list_started = false;
    mavlink_param_request_list_t m = { .target_system = s->board_sysid,
                                       .target_component = s->board_compid };
    return send_msg(s, MAVLINK_MSG_ID_PARAM_REQUEST_LIST, &m);
}

/* ZYX Euler -> quaternion w x y z. */
static void euler_to_q(double r, double p, double y, float q[4])
{
    double cr = cos(r / 2), sr = sin(r / 2), cp = cos(p / 2), sp = sin(p / 2);
    double cy = cos(y / 2), sy = sin(y / 2);
    q[0] = (float)(cr * cp * cy + sr * sp * sy);
    q[1] = (float)(sr * cp * cy - cr * sp * sy);
    q[2] = (float)(cr * sp * cy + sr * cp * sy);
    q[3] = (float)(cr * cp * sy - sr * sp * cy);
}

int hil_send_setpoint(hil_session_t *s, double roll_rad, double pitch_rad, double yaw_rad,
                      double thrust, bool alt_hold, double alt_m, uint32_t time_boot_ms,
                      int parts)
{
    mavlink_set_attitude_target_t a = {
        .time_boot_ms = time_boot_ms, .thrust = isfinite(thrust) ? (float)thrust : 0.0f,
        .target_system = s->board_sysid, .target_component = s->board_compid,
        .type_mask = 0x07, /* ignore the body rates: attitude and thrust only */
    };
    euler_to_q(roll_rad, pitch_rad, yaw_rad, a.q);
    if (alt_hold)
        a.type_mask |= 0x40; /* ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE: altitude rules */
    if ((parts & HIL_SP_ATTITUDE) && send_msg(s, MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, &a) != 0)
        return -1;
    if (!alt_hold || !(parts & HIL_SP_POSITION))
        return 0;
    mavlink_set_position_target_local_ned_t p = {
        .time_boot_ms = time_boot_ms, .z = (float)-alt_m,
        .target_system = s->board_sysid, .target_component = s->board_compid,
        .coordinate_frame = 1, /* MAV_FRAME_LOCAL_NED */
        .type_mask = 0x0FFB,   /* everything ignored but z */
    };
    return send_msg(s, MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED, &p);
}
