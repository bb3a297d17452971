/* flight_cycles_avr.c — the AVR side of the flight-code cycle bench.
 *
 * Runs the real flight code on an ATmega2560 (under simavr) over synthetic sensor
 * frames: 50 frames disarmed, then armed in altitude hold with a small attitude
 * setpoint and a little sensor noise, so every stage takes its flying path. The flight
 * code is built with FLIGHT_STAGE_HOOK(n) writing n to GPIOR0; the host side
 * (flight_cycles.c) stamps each write with the simulated cycle count. 0xF0 marks a
 * tick, 0xFF the end. Then the other paths, each a bit in GPIOR2 when it behaved:
 * parameters, disarm, the motor test, the failsafe, arming refused without a stream,
 * level calibration
 * (on the AVR build is where a miscompilation would show). */
#include <avr/io.h>

#include "flight/flight.h"

#define FRAMES 300

static uint16_t lcg_state = 12345u;

static float noise(float amp)
{
    lcg_state = (uint16_t)(lcg_state * 25173u + 13849u);
    return amp * ((float)(int16_t)lcg_state * (1.0f / 32768.0f));
}

int main(void)
{
    static flight_t f;
    flight_sensors_t s;
    flight_setpoint_t sp = {0.05f, -0.03f, 0.2f, 1.0f, 0.5f, true};
    flight_output_t out;
    flight_init(&f);
    for (uint16_t i = 0; i < FRAMES; i++) {
        s.time_us = 1000000u + (uint64_t)i * 4000u;
        s.acc_ms2[0] = noise(0.2f);
        s.acc_ms2[1] = noise(0.2f);
        s.acc_ms2[2] = -9.80665f + noise(0.2f);
        s.gyro_rads[0] = 0.01f + noise(0.005f);
        s.gyro_rads[1] = -0.02f + noise(0.005f);
        s.gyro_rads[2] = 0.03f + noise(0.005f);
        s.mag_ga[0] = 0.27f + noise(0.002f);
        s.mag_ga[1] = 0.01f + noise(0.002f);
        s.mag_ga[2] = 0.2f + noise(0.002f);
        s.pressure_hpa = 1013.0f;
        s.baro_alt_m = 10.0f + noise(0.1f);
        flight_step(&f, &s, &sp, &out);
        GPIOR0 = 0xF0;
        flight_tick(&f, (uint32_t)s.time_us, &out);
        GPIOR0 = 0xF1;
        if (i == 50)
            flight_arm(&f, (uint32_t)s.time_us);
        GPIOR1 = out.armed ? 1 : 0;
    }
    uint8_t ok = 0;
    uint32_t now = (uint32_t)s.time_us;
    float v = 0.0f;
    if (flight_param_set_by_name(&f, "ATC_RAT_RLL_P", 0.06f) == FLIGHT_PARAM_OK &&
        flight_param_get_by_name(&f, "ATC_RAT_RLL_P", &v) == FLIGHT_PARAM_OK && v == 0.06f)
        ok |= 1u << 0;
    if (flight_param_set_by_name(&f, "MOT_PWM_MIN", 5000.0f) == FLIGHT_PARAM_OUT_OF_RANGE &&
        f.params.pwm_min == 1100.0f)
        ok |= 1u << 1;
    flight_disarm(&f);
    flight_tick(&f, now, &out);
    if (!out.armed && out.pwm_us[0] == 1000u && out.pwm_us[3] == 1000u)
        ok |= 1u << 2;
    if (flight_motor_test(&f, 3, 1300, 100, now) == FLIGHT_OK) {
        flight_tick(&f, now + 50000u, &out);
        bool on = out.motor_test && out.pwm_us[2] == 1300u && out.pwm_us[0] == 1000u;
        flight_event_t ev = flight_tick(&f, now + 100000u, &out);
        if (on && ev == FLIGHT_EVENT_MOTOR_TEST_END && out.pwm_us[2] == 1000u)
            ok |= 1u << 3;
    }
    if (flight_arm(&f, now) == FLIGHT_OK) {
        flight_event_t ev = flight_tick(&f, now + 200000u, &out);
        if (ev == FLIGHT_EVENT_FAILSAFE && out.failsafe && !out.armed &&
            out.pwm_us[1] == 1000u)
            ok |= 1u << 4;
    }
    if (flight_arm(&f, now + 200000u) == FLIGHT_ERR_NO_SENSORS)
        ok |= 1u << 5;
    if (flight_calibrate_level(&f) == FLIGHT_OK && out.est_roll_rad == out.est_roll_rad &&
        f.params.trim_x != 0.0f)
        ok |= 1u << 6;
    GPIOR2 = ok;
    GPIOR0 = 0xFF;
    for (;;)
        ;
}
