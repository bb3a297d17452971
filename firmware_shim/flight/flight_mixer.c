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
 * With the thrust at zero every motor idles at MOT_PWM_MIN. The arithmetic after the
 * command is integer microseconds: the AVR pays ~150 cycles a float operation. */
#include "flight.h"
#include "flight_math.h"

static int16_t clamp_i16(int16_t v, int16_t lo, int16_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static int16_t abs_i16(int16_t v)
{
    return v < 0 ? (int16_t)-v : v;
}

/* Command (fractions of the ESC range) to microseconds of that range, rounded. */
static int16_t to_us(float v, float range_us)
{
    float us = v * range_us;
    return (int16_t)(us < 0.0f ? us - 0.5f : us + 0.5f);
}

void flight_mix(const flight_params_t *p, const flight_command_t *cmd,
                flight_motors_t *motors)
{
    /* In whole microseconds of the armed range, as integers from here on: four float
     * conversions instead of some fifty float operations (the AVR's cost). */
    int16_t pwm_min = (int16_t)p->pwm_min;
    int16_t range = (int16_t)((int16_t)p->pwm_max - pwm_min);
    float thrust = flight_clampf(cmd->thrust, 0.0f, 1.0f);
    int16_t u[FLIGHT_MOTORS] = {0, 0, 0, 0};
    if (thrust > 0.0f) {
        float range_f = (float)range;
        /* the torque commands are limited to +-1 so that int16 cannot overflow */
        int16_t t = to_us(thrust, range_f);
        int16_t r = to_us(flight_clampf(cmd->roll, -1.0f, 1.0f), range_f);
        int16_t pi = to_us(flight_clampf(cmd->pitch, -1.0f, 1.0f), range_f);
        int16_t y = to_us(flight_clampf(cmd->yaw, -1.0f, 1.0f), range_f);
        /* roll and pitch first, scaled down together if they alone exceed the range */
        int16_t span = (int16_t)(2 * (abs_i16(r) + abs_i16(pi)));
        if (span > range) {
            r = (int16_t)((int32_t)r * range / span);
            pi = (int16_t)((int32_t)pi * range / span);
            span = (int16_t)(2 * (abs_i16(r) + abs_i16(pi)));
        }
        /* yaw gets what is left of the range */
        int16_t yaw_room = (int16_t)((range - span) / 2);
        y = clamp_i16(y, (int16_t)-yaw_room, yaw_room);
        u[0] = (int16_t)(pi - r + y);  /* M1 front-right CCW */
        u[1] = (int16_t)(r - pi + y);  /* M2 rear-left CCW */
        u[2] = (int16_t)(r + pi - y);  /* M3 front-left CW */
        u[3] = (int16_t)(-r - pi - y); /* M4 rear-right CW */
        int16_t lo = 0, hi = 0;
        for (int i = 0; i < FLIGHT_MOTORS; i++) {
            if (u[i] < lo) lo = u[i];
            if (u[i] > hi) hi = u[i];
        }
        /* attitude before collective: the thrust shifts to make room */
        t = clamp_i16(t, (int16_t)-lo, (int16_t)(range - hi));
        for (int i = 0; i < FLIGHT_MOTORS; i++)
            u[i] = (int16_t)(u[i] + t);
    }
    /* within [pwm_min, pwm_max] by construction; MOT_PWM_CEIL is the supervisor's */
    for (int i = 0; i < FLIGHT_MOTORS; i++)
        motors->pwm_us[i] = (uint16_t)(pwm_min + u[i]);
}
