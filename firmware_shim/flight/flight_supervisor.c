/* flight_supervisor.c — arming, the sensor-timeout failsafe, the motor test.
 *
 * The supervisor is the last word on the outputs: disarmed, every output is 1000 µs;
 * armed, the mixer's; during a motor test, one output at the test pulse. It judges the
 * sensor stream by the caller's clock, never by the frames' own time_us (a stream that
 * stopped has no new time_us to judge by): flight_step() counts a frame as pending, and
 * the next flight_tick() stamps it with the time it is given. The arming check wants
 * ARM_MIN_FRAMES stamps within the last 100 ms; the failsafe fires when the newest stamp
 * is older than FS_TIMEOUT_MS. */
#include "flight.h"
#include "flight_internal.h"

#include <string.h>

static uint32_t timeout_us(const flight_params_t *p)
{
    return (uint32_t)(p->fs_timeout_ms * 1000.0f);
}

static void note_arrivals(flight_supervisor_t *s, uint32_t now_us)
{
    uint8_t n = s->rx_pending < FLIGHT_RX_HISTORY ? s->rx_pending : FLIGHT_RX_HISTORY;
    for (uint8_t i = 0; i < n; i++) {
        s->rx_us[s->rx_head] = now_us;
        s->rx_head = (uint8_t)((s->rx_head + 1) % FLIGHT_RX_HISTORY);
        if (s->rx_count < FLIGHT_RX_HISTORY)
            s->rx_count++;
    }
    if (s->rx_pending) {
        s->last_rx_us = now_us;
        s->have_rx = true;
    }
    s->rx_pending = 0;
}

/* The ceiling in whole µs: a pulse above it is above MOT_PWM_CEIL too. */
static uint16_t pwm_ceil_us(const flight_params_t *p)
{
    return (uint16_t)p->pwm_ceil;
}

static bool stream_lost(const flight_supervisor_t *s, const flight_params_t *p,
                        uint32_t now_us)
{
    return !s->have_rx || (uint32_t)(now_us - s->last_rx_us) > timeout_us(p);
}

static uint8_t frames_in_window(const flight_supervisor_t *s, uint32_t now_us)
{
    uint8_t n = 0;
    for (uint8_t i = 0; i < s->rx_count; i++)
        if ((uint32_t)(now_us - s->rx_us[i]) <= FLIGHT_ARM_WINDOW_US)
            n++;
    return n;
}

static bool stream_healthy(flight_supervisor_t *s, const flight_params_t *p,
                           uint32_t now_us)
{
    note_arrivals(s, now_us);
    return !stream_lost(s, p, now_us) &&
           (float)frames_in_window(s, now_us) >= p->arm_min_frames;
}

void flight_supervise(const flight_t *f, const flight_motors_t *motors,
                      const flight_estimate_t *est, flight_output_t *out)
{
    const flight_supervisor_t *s = &f->sup;
    /* the ceiling here, not (only) in the mixer: a MOT_PWM_CEIL lowered while armed
     * caps the outputs at once, also in the answer to a repeated frame and in the
     * ticks before the next new one */
    uint16_t ceil_us = pwm_ceil_us(&f->params);
    for (int i = 0; i < FLIGHT_MOTORS; i++) {
        if (s->armed)
            out->pwm_us[i] = motors->pwm_us[i] > ceil_us ? ceil_us : motors->pwm_us[i];
        else if (s->test_motor == i + 1)
            out->pwm_us[i] = s->test_pwm_us;
        else
            out->pwm_us[i] = FLIGHT_PWM_OFF_US;
    }
    out->est_roll_rad = est->roll_rad;
    out->est_pitch_rad = est->pitch_rad;
    out->est_yaw_rad = est->yaw_rad;
    out->est_alt_m = est->alt_m;
    out->est_climb_ms = est->climb_ms;
    for (int i = 0; i < 3; i++)
        out->est_rate_rads[i] = est->rate_rads[i];
    out->armed = s->armed;
    out->failsafe = s->failsafe;
    out->motor_test = s->test_motor != 0;
}

flight_event_t flight_tick(flight_t *f, uint32_t now_us, flight_output_t *out)
{
    flight_supervisor_t *s = &f->sup;
    flight_event_t ev = FLIGHT_EVENT_NONE;
    note_arrivals(s, now_us);
    bool lost = stream_lost(s, &f->params, now_us);
    /* forgotten: 2^32 us (71.6 min) on, the last stamp would look fresh again (the
     * stream back, stamps as old in the window are as harmless as its new ones) */
    if (lost)
        s->have_rx = false;
    if (s->armed && lost) {
        s->armed = false;
        s->failsafe = true;
        ev = FLIGHT_EVENT_FAILSAFE;
    }
    if (s->test_motor &&
        (lost || (uint32_t)(now_us - s->test_start_us) >= s->test_duration_us)) {
        s->test_motor = 0;
        ev = (flight_event_t)(FLIGHT_EVENT_MOTOR_TEST_END + lost); /* _LOST follows */
    }
    /* MOT_PWM_CEIL lowered during a test caps it for the rest of the test
     * (flight_motor_test checked the ceiling of then) */
    uint16_t ceil_us = pwm_ceil_us(&f->params);
    if (s->test_pwm_us > ceil_us)
        s->test_pwm_us = ceil_us;
    flight_supervise(f, &f->motors, &f->est, out);
    return ev;
}

void flight_note_frame(flight_t *f)
{
    if (f->sup.rx_pending < 255)
        f->sup.rx_pending++;
}

void flight_supervise_gap(flight_t *f, uint32_t gap_us)
{
    if (f->sup.armed && gap_us > timeout_us(&f->params)) {
        f->sup.armed = false;
        f->sup.failsafe = true;
    }
}

static void reset_control(flight_t *f)
{
    memset(&f->ctrl, 0, sizeof f->ctrl);
}

flight_result_t flight_arm(flight_t *f, uint32_t now_us)
{
    flight_supervisor_t *s = &f->sup;
    flight_run_deferred(f); /* the mix the outputs show until the next frame */
    if (s->armed)
        return FLIGHT_OK;
    if (s->test_motor)
        return FLIGHT_ERR_MOTOR_TEST;
    if (!f->have_time)
        return FLIGHT_ERR_NOT_READY;
    if (!stream_healthy(s, &f->params, now_us))
        return FLIGHT_ERR_NO_SENSORS;
    reset_control(f);
    /* the ground is where we arm */
    flight_altest_zero(&f->alt);
    f->est.alt_m = 0.0f;
    s->armed = true;
    s->failsafe = false;
    return FLIGHT_OK;
}

void flight_disarm(flight_t *f)
{
    f->sup.armed = false;
    f->sup.test_motor = 0;
}

flight_result_t flight_motor_test(flight_t *f, uint8_t motor, uint16_t pwm_us,
                                  uint32_t duration_ms, uint32_t now_us)
{
    flight_supervisor_t *s = &f->sup;
    if (s->armed)
        return FLIGHT_ERR_ARMED;
    if (motor < 1 || motor > FLIGHT_MOTORS)
        return FLIGHT_ERR_BAD_MOTOR;
    if (pwm_us < FLIGHT_PWM_OFF_US || pwm_us > pwm_ceil_us(&f->params))
        return FLIGHT_ERR_BAD_PWM;
    if (!f->have_time)
        return FLIGHT_ERR_NOT_READY;
    if (!stream_healthy(s, &f->params, now_us))
        return FLIGHT_ERR_NO_SENSORS;
    s->test_motor = motor;
    s->test_pwm_us = pwm_us;
    s->test_start_us = now_us;
    s->test_duration_us = duration_ms > 4000000u ? 4000000000u : duration_ms * 1000u;
    return FLIGHT_OK;
}

const char *flight_result_str(flight_result_t r)
{
    switch (r) {
    case FLIGHT_OK: return "ok";
    case FLIGHT_ERR_NO_SENSORS: return "no sensor stream";
    case FLIGHT_ERR_NOT_READY: return "no sensor frame yet";
    case FLIGHT_ERR_MOTOR_TEST: return "motor test running";
    case FLIGHT_ERR_ARMED: return "armed";
    case FLIGHT_ERR_BAD_MOTOR: return "motor must be 1..4";
    case FLIGHT_ERR_BAD_PWM: return "pulse outside 1000..MOT_PWM_CEIL";
    case FLIGHT_ERR_BAD_THROTTLE_TYPE: return "throttle type not 0 or 1";
    case FLIGHT_ERR_BAD_ARG: return "param1 not 0 or 1";
    }
    return "?";
}
