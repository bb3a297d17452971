/* mav_out.c — encoding and queueing the firmware's MAVLink v1 frames (see mav_out.h). */
#include "mav_out.h"

#include <avr/pgmspace.h>
#include <string.h>

#include "mav_consts.h"
#include "profile.h"
#include "uart0.h"

#define ANSWER_LEN (MAVLINK_V1_HEADER_LEN + MAVLINK_MSG_SERVO_OUTPUT_RAW_BASE_LEN + MAVLINK_CRC_LEN)

static mavlink_sender_t tx;

void mav_out_init(void)
{
    tx = (mavlink_sender_t){.version = 1, .sysid = MAV_SYSID, .compid = MAV_COMPID};
}

bool mav_can_send(uint8_t frame_len)
{
    return uart0_tx_free() >= (uint16_t)frame_len + 2u * ANSWER_LEN;
}

/* Encodes into a stack buffer, then queues the whole frame or nothing. The sequence
 * number advances only for frames that are sent, so the peer's loss count is true. */
static bool send(uint32_t msgid, const void *msg, bool answer)
{
    uint8_t buf[MAVLINK_MAX_FRAME_LEN];
    uint8_t seq = tx.seq;
    size_t len = mavlink_encode(&tx, msgid, msg, buf);
    bool ok = len > 0 && (answer ? uart0_tx_free() >= len : mav_can_send((uint8_t)len)) &&
              uart0_write(buf, (uint16_t)len);
    if (!ok)
        tx.seq = seq;
    return ok;
}

bool mav_send_servo_output_raw(uint32_t time_usec, const uint16_t pwm_us[4])
{
    mavlink_servo_output_raw_t m;
    memset(&m, 0, sizeof m);
    m.time_usec = time_usec;
    m.servo1_raw = pwm_us[0];
    m.servo2_raw = pwm_us[1];
    m.servo3_raw = pwm_us[2];
    m.servo4_raw = pwm_us[3];
    return send(MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &m, true);
}

bool mav_send_heartbeat(bool armed, bool failsafe)
{
    mavlink_heartbeat_t m;
    memset(&m, 0, sizeof m);
    m.type = MAV_TYPE_QUADROTOR;
    m.autopilot = MAV_AUTOPILOT_GENERIC;
    m.base_mode = MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED |
                  (armed ? MAV_MODE_FLAG_SAFETY_ARMED : 0);
    m.system_status = failsafe ? MAV_STATE_CRITICAL : armed ? MAV_STATE_ACTIVE : MAV_STATE_STANDBY;
    m.mavlink_version = 3;
    return send(MAVLINK_MSG_ID_HEARTBEAT, &m, false);
}

bool mav_send_attitude(uint32_t time_boot_ms, const float rpy_rad[3], const float rate_rads[3])
{
    mavlink_attitude_t m;
    m.time_boot_ms = time_boot_ms;
    m.roll = rpy_rad[0];
    m.pitch = rpy_rad[1];
    m.yaw = rpy_rad[2];
    m.rollspeed = rate_rads[0];
    m.pitchspeed = rate_rads[1];
    m.yawspeed = rate_rads[2];
    return send(MAVLINK_MSG_ID_ATTITUDE, &m, false);
}

/* LOCAL_POSITION_NED with the altitude estimate alone: z = -alt, vz = -climb (NED); the
 * flight code estimates no horizontal position, so x, y, vx and vy stay 0. */
bool mav_send_local_position_ned(uint32_t time_boot_ms, float alt_m, float climb_ms)
{
    mavlink_local_position_ned_t m;
    memset(&m, 0, sizeof m);
    m.time_boot_ms = time_boot_ms;
    m.z = -alt_m;
    m.vz = -climb_ms;
    return send(MAVLINK_MSG_ID_LOCAL_POSITION_NED, &m, false);
}

bool mav_send_command_ack(uint16_t command, uint8_t result)
{
    mavlink_command_ack_t m;
    memset(&m, 0, sizeof m);
    m.command = command;
    m.result = result;
    return send(MAVLINK_MSG_ID_COMMAND_ACK, &m, false);
}

bool mav_send_param_value(const flight_t *f, int index)
{
    flight_param_info_t info;
    mavlink_param_value_t m;
    if (!flight_param_info(index, &info) || flight_param_get(f, index, &m.param_value) != FLIGHT_PARAM_OK)
        return true; /* nothing to send for an index that does not exist */
    m.param_count = (uint16_t)flight_param_count();
    m.param_index = (uint16_t)index;
    strncpy(m.param_id, info.name, sizeof m.param_id); /* NUL-padded, unterminated at 16 */
    m.param_type = MAV_PARAM_TYPE_REAL32;
    return send(MAVLINK_MSG_ID_PARAM_VALUE, &m, false);
}

bool mav_send_statustext(uint8_t severity, const char *text)
{
    mavlink_statustext_t m;
    memset(&m, 0, sizeof m);
    m.severity = severity;
    strncpy(m.text, text, sizeof m.text);
    return send(MAVLINK_MSG_ID_STATUSTEXT, &m, false);
}

bool mav_send_statustext_P(uint8_t severity, const char *text_in_flash)
{
    char text[51];
    strncpy_P(text, text_in_flash, sizeof text - 1);
    text[sizeof text - 1] = '\0';
    return mav_send_statustext(severity, text);
}
