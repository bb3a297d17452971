/* flight_mixer.c — quad X mixer in ArduCopter's motor order, to ESC pulse widths.
 *
 * Motor N on output N: M1 front-right CCW, M2 rear-left CCW, M3 front-left CW, M4
 * rear-right CW. In FRD a positive roll command (right side down) speeds the left
 * motors, a positive pitch (nose up) the front ones, and a positive yaw (nose right)
 * the CCW ones, whose drag turns the body clockwise seen from above.
 *
 * When the demands do not fit in 0..1, roll and pitch win over yaw, and attitude wins
 * over collective thrust (the thrust shifts to make room), as in ArduCopter: a vehicle
 * that holds its attitude can still recover its altitude, not the other way round.
 * With the thrust at zero every motor idles at MOT_PWM_MIN. */
#include "flight.h"
#include "flight_math.h"

static const int8_t roll_factor[FLIGHT_MOTORS] = {-1, 1, 1, -1};
static const int8_t pitch_factor[FLIGHT_MOTORS] = {1, -1, 1, -1};
static const int8_t yaw_factor[FLIGHT_MOTORS] = {1, 1, -1, -1};

static uint16_t to_pwm(const flight_params_t *p, float u)
{
    float hi = flight_minf(p->pwm_max, p->pwm_ceil);
    float us = flight_clampf(p->pwm_min + u * (p->pwm_max - p->pwm_min), p->pwm_min, hi);
    return (uint16_t)(us + 0.5f);
}

void flight_mix(const flight_params_t *p, const flight_command_t *cmd, flight_motors_t *motors)
{
    float rp[FLIGHT_MOTORS], u[FLIGHT_MOTORS];
    float roll = cmd->roll, pitch = cmd->pitch, yaw = cmd->yaw;
    if (cmd->thrust <= 0.0f) {
        for (int i = 0; i < FLIGHT_MOTORS; i++)
            motors->pwm_us[i] = to_pwm(p, 0.0f);
        return;
    }
    /* roll and pitch spans first; scaled down together if they alone exceed 0..1 */
    float span = 2.0f * (flight_maxf(roll, -roll) + flight_maxf(pitch, -pitch));
    if (span > 1.0f) {
        float k = 1.0f / span;
        roll *= k;
        pitch *= k;
        span = 1.0f;
    }
    /* yaw gets what is left of the range */
    float yaw_room = 0.5f * (1.0f - span);
    yaw = flight_clampf(yaw, -yaw_room, yaw_room);
    float lo = 0.0f, hi = 0.0f;
    for (int i = 0; i < FLIGHT_MOTORS; i++) {
        rp[i] = roll * roll_factor[i] + pitch * pitch_factor[i] + yaw * yaw_factor[i];
        lo = flight_minf(lo, rp[i]);
        hi = flight_maxf(hi, rp[i]);
    }
    float thrust = flight_clampf(cmd->thrust, -lo, 1.0f - hi);
    for (int i = 0; i < FLIGHT_MOTORS; i++) {
        u[i] = thrust + rp[i];
        motors->pwm_us[i] = to_pwm(p, u[i]);
    }
}
