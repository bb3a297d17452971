/* board_setpoint.c — SET_ATTITUDE_TARGET and SET_POSITION_TARGET_LOCAL_NED.
 *
 * An attitude target sets roll, pitch and yaw from its quaternion and, unless masked,
 * the collective thrust (leaving altitude hold). A local-NED position target sets
 * the altitude (alt_m = -z) and turns altitude hold on. Non-finite values are ignored:
 * a setpoint must never become a NaN inside the controller. Like PARAM_SET and
 * COMMAND_LONG, one for another vehicle (target_system neither 0 nor ours) is ignored. */
#include "board_internal.h"

#include <math.h>

#include "mav_consts.h"

static bool finite4(const float q[4])
{
    return isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]) && isfinite(q[3]);
}

void board_on_attitude_target(board_t *b, const mavlink_frame_t *frame)
{
    mavlink_set_attitude_target_t m;
    if (!mavlink_decode_set_attitude_target(frame, &m) || !board_for_us(m.target_system))
        return;
    flight_setpoint_t *sp = &b->setpoint;
    const float *q = m.q; /* w x y z, body to NED */
    float norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if (!(m.type_mask & ATT_TARGET_IGNORE_ATTITUDE) && finite4(q) && norm2 > 0.5f && norm2 < 1.5f) {
        float sinp = 2.0f * (q[0] * q[2] - q[3] * q[1]);
        sinp = sinp > 1.0f ? 1.0f : sinp < -1.0f ? -1.0f : sinp;
        sp->roll_rad = atan2f(2.0f * (q[0] * q[1] + q[2] * q[3]), 1.0f - 2.0f * (q[1] * q[1] + q[2] * q[2]));
        sp->pitch_rad = asinf(sinp);
        sp->yaw_rad = atan2f(2.0f * (q[0] * q[3] + q[1] * q[2]), 1.0f - 2.0f * (q[2] * q[2] + q[3] * q[3]));
    }
    if (!(m.type_mask & ATT_TARGET_IGNORE_THRUST) && isfinite(m.thrust)) {
        sp->thrust = m.thrust < 0.0f ? 0.0f : m.thrust > 1.0f ? 1.0f : m.thrust;
        sp->alt_hold = false;
    }
}

void board_on_position_target(board_t *b, const mavlink_frame_t *frame)
{
    mavlink_set_position_target_local_ned_t m;
    if (!mavlink_decode_set_position_target_local_ned(frame, &m) || !board_for_us(m.target_system))
        return;
    if ((m.type_mask & POS_TARGET_IGNORE_Z) || !isfinite(m.z))
        return;
    b->setpoint.alt_m = -m.z;
    b->setpoint.alt_hold = true;
}
