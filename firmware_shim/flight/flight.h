/* flight.h — the portable flight code: estimator, controller, mixer, arming, failsafe.
 *
 * C99, float only (avr-gcc's double is 32 bits), no I/O, no allocation. Compiled for
 * the ATmega2560 (firmware_shim/avr), for the virtual board (the same ELF on simavr),
 * and into the host server as the board `none`. flight_step() is the whole pipeline,
 * one stage after another with typed structs between them (EXAMPLES.md, Crazyflie).
 *
 * Time comes from the sensor frame (time_us), so lockstep follows naturally: the code
 * never reads a clock of its own. Motor numbering: ArduCopter quad X, motor N on
 * output N (M1 front-right CCW, M2 rear-left CCW, M3 front-left CW, M4 rear-right CW).
 *
 * This header is a sketch of the contract; the owner of firmware_shim/flight refines
 * it, keeping the names below. */
#ifndef FLIGHT_H
#define FLIGHT_H

#include <stdbool.h>
#include <stdint.h>

#define FLIGHT_MOTORS 4

typedef struct flight_sensors {
    uint64_t time_us;
    float acc_ms2[3];    /* specific force, body FRD */
    float gyro_rads[3];  /* body FRD */
    float mag_ga[3];     /* body FRD */
    float pressure_hpa;
    float baro_alt_m;
} flight_sensors_t;

typedef struct flight_setpoint {
    float roll_rad, pitch_rad, yaw_rad;
    float alt_m;       /* used when alt_hold */
    float thrust;      /* 0..1 collective, used when !alt_hold */
    bool alt_hold;
} flight_setpoint_t;

typedef struct flight_params {
    /* named gains; the owner defines the list (it is also the PARAM_* table on the
     * board), with defaults tuned on the x525 plant */
    float dummy_;
} flight_params_t;

typedef struct flight_output {
    uint16_t pwm_us[FLIGHT_MOTORS];
    float est_roll_rad, est_pitch_rad, est_yaw_rad, est_alt_m;
    bool armed;
    bool failsafe;
} flight_output_t;

typedef struct flight flight_t; /* full state: estimator, PID integrators, arming */

#endif
