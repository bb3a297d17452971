/* flight.h — the portable flight code: estimator, controller, mixer, arming, failsafe.
 *
 * C99, float only (avr-gcc's double is 32 bits), no I/O, no allocation, no globals:
 * every bit of state lives in the caller's flight_t. Compiled for the ATmega2560
 * (firmware_shim/avr), for the virtual board (the same ELF on simavr), and into the host
 * server as the board `none`. flight_step() is the whole pipeline, one stage after
 * another with typed structs between them (EXAMPLES.md, Crazyflie):
 *
 *     sensors ─▶ flight_estimate ─▶ estimate ─▶ flight_control ─▶ command
 *             ─▶ flight_mix ─▶ motors (µs) ─▶ flight_supervise ─▶ output (µs)
 *
 * Frames: body FRD, world NED, angles in radians, alt_m up-positive from the ground
 * reference (the barometer when the code started or was last armed).
 *
 * Time. The estimator's dt comes from time_us of successive sensor frames, so lockstep
 * follows naturally; the code never reads a clock of its own. Timeouts (the failsafe,
 * the arming check, a motor test's duration) use the time the caller passes to
 * flight_tick(), flight_arm() and flight_motor_test(): the firmware passes its own
 * micros() clock, the host passes the sensor time. Call flight_tick() after every
 * flight_step() and from the main loop; a frame counts as received at the first tick
 * after it was stepped.
 *
 * Motor numbering: ArduCopter quad X, motor N on output N (M1 front-right CCW, M2
 * rear-left CCW, M3 front-left CW, M4 rear-right CW). Disarmed, every output is
 * FLIGHT_PWM_OFF_US; armed, outputs stay within [MOT_PWM_MIN, min(MOT_PWM_MAX,
 * MOT_PWM_CEIL)].
 *
 * Parameters live in flight_t.params and in a constant table (name ≤ 16 characters, the
 * MAVLink param_id; default; min; max) reached by index or by name with range checks:
 * the board's PARAM_SET/PARAM_VALUE and the server's --set and provenance use it. On the
 * AVR the table sits in flash (PROGMEM); flight_param_info() copies one entry out. */
#ifndef FLIGHT_H
#define FLIGHT_H

#include <stdbool.h>
#include <stdint.h>

#define FLIGHT_MOTORS 4
#define FLIGHT_PARAM_NAME_LEN 16      /* MAVLink param_id, not counting a NUL */
#define FLIGHT_PWM_OFF_US 1000u       /* every output while disarmed or failed safe */
#define FLIGHT_ARM_WINDOW_US 100000u  /* arming needs ARM_MIN_FRAMES within this window */
#define FLIGHT_RX_HISTORY 16          /* most frames the arming check remembers */

/* ---- stage inputs and outputs ---------------------------------------------------- */

typedef struct flight_sensors {
    uint64_t time_us;    /* the sensor frame's time (HIL_SENSOR time_usec) */
    float acc_ms2[3];    /* specific force, body FRD (at rest, level: 0, 0, -g) */
    float gyro_rads[3];  /* body FRD */
    float mag_ga[3];     /* body FRD */
    float pressure_hpa;  /* absolute; not used by the estimator (baro_alt_m is) */
    float baro_alt_m;    /* pressure altitude, up-positive, any datum */
} flight_sensors_t;

/* Values no run of the plant sends and no sensor reads: a frame with one beyond them,
 * or a NaN or an infinity, is not flown (one such value, a gyro of 1e6 rad/s or an
 * acceleration of 3e38, would stay in the estimator's state for good). Powers of two,
 * which the exponent bits test cheaply. The real parts read less (MPU-6000 +-35 rad/s
 * and +-8 g as ArduPilot sets them, HMC5883L +-1.3 Ga), and the server's sensor model
 * saturates there too (server/sensors.h), so these bounds catch a corrupted or foreign
 * frame, never a clipped reading: a full-scale 1200 mbar is -1450 m of pressure
 * altitude, inside the -2048 m bound; the ISA pressure has no real value above 44 km
 * (a NaN there, refused anyway). */
#define FLIGHT_SENSOR_ACC_MAX_MS2 256.0f
#define FLIGHT_SENSOR_GYRO_MAX_RADS 2048.0f
#define FLIGHT_SENSOR_MAG_MAX_GA 16.0f
#define FLIGHT_SENSOR_PRESSURE_MAX_HPA 2048.0f
#define FLIGHT_SENSOR_ALT_MIN_M (-2048.0f)
#define FLIGHT_SENSOR_ALT_MAX_M 65536.0f

typedef struct flight_setpoint {
    float roll_rad, pitch_rad, yaw_rad;
    float alt_m;       /* above the ground reference; used when alt_hold */
    float thrust;      /* 0..1 collective, used when !alt_hold */
    bool alt_hold;
} flight_setpoint_t;

/* What flight_estimate() knows about the vehicle. */
typedef struct flight_estimate {
    float q[4];            /* body-to-world rotation, w x y z */
    float roll_rad, pitch_rad, yaw_rad; /* ZYX Euler of q */
    float rate_rads[3];    /* body rates, gyro less the estimated bias */
    float down_body[3];    /* world down in body axes (third row of the DCM) */
    float alt_m;           /* above the ground reference, up-positive */
    float climb_ms;        /* vertical speed, up-positive */
    float alt_dt_s;        /* how far the altitude estimate advanced with this frame; 0
                              on the frames it skips (it runs every fourth frame) */
} flight_estimate_t;

/* What flight_control() asks of the mixer: normalised, thrust 0..1, torques about
 * FRD axes in the same units (a roll command of 0.1 adds 0.1 to the left motors and
 * takes 0.1 from the right ones). */
typedef struct flight_command {
    float thrust;
    float roll, pitch, yaw;
} flight_command_t;

/* What flight_mix() makes of a command: armed-range pulse widths, airframe numbering. */
typedef struct flight_motors {
    uint16_t pwm_us[FLIGHT_MOTORS];
} flight_motors_t;

typedef struct flight_output {
    uint16_t pwm_us[FLIGHT_MOTORS]; /* what to drive on outputs 1..4 */
    float est_roll_rad, est_pitch_rad, est_yaw_rad, est_alt_m;
    float est_climb_ms;
    float est_rate_rads[3];
    bool armed;
    bool failsafe;     /* latched when the sensor stream stopped while armed; cleared
                          by the next successful flight_arm() */
    bool motor_test;   /* a motor test is driving the outputs */
} flight_output_t;

/* ---- parameters -------------------------------------------------------------------- */

/* Every tunable number; the table in flight_params.c names each one (see
 * flight_param_info) and gives its default, tuned on the x525 plant. */
typedef struct flight_params {
    float ang_p[3];         /* ATC_ANG_{RLL,PIT,YAW}_P: angle error -> rate, 1/s */
    float rate_p[3];        /* ATC_RAT_{RLL,PIT,YAW}_P: rate error -> command, per rad/s */
    float rate_i[3];        /* ATC_RAT_*_I: per rad */
    float rate_d[3];        /* ATC_RAT_*_D: per rad/s^2 */
    float rate_imax;        /* ATC_RAT_IMAX: |integral term| limit, command units */
    float rate_d_hz;        /* ATC_RAT_FLTD: derivative low-pass cut-off, Hz */
    float rate_rp_max;      /* ATC_RATE_RP_MAX: roll/pitch rate demand limit, rad/s */
    float rate_y_max;       /* ATC_RATE_Y_MAX: yaw rate demand limit, rad/s */
    float posz_p;           /* PSC_POSZ_P: altitude error -> climb demand, 1/s */
    float velz_p;           /* PSC_VELZ_P: climb error -> thrust, per m/s */
    float velz_i;           /* PSC_VELZ_I: per m */
    float velz_d;           /* PSC_VELZ_D: per m/s^2 (on the estimated climb rate) */
    float velz_imax;        /* PSC_VELZ_IMAX: |integral term| limit, thrust units */
    float velz_max;         /* PSC_VELZ_MAX: climb demand limit, m/s */
    float thst_hover;       /* MOT_THST_HOVER: thrust that hovers, 0..1 */
    float pwm_min;          /* MOT_PWM_MIN: ESC pulse at thrust 0 (armed idle), µs */
    float pwm_max;          /* MOT_PWM_MAX: ESC pulse at thrust 1, µs */
    float pwm_ceil;         /* MOT_PWM_CEIL: no armed output above this (bench), µs */
    float fs_timeout_ms;    /* FS_TIMEOUT_MS: no sensor frame this long -> failsafe */
    float arm_min_frames;   /* ARM_MIN_FRAMES: frames needed in the last 100 ms to arm */
    float ahrs_kp;          /* AHRS_KP: accelerometer correction in flight (near level,
                               or tilted once the tilt has settled), 1/s */
    float ahrs_ki;          /* AHRS_KI: gyro bias learning in flight (when AHRS_KP
                               applies), 1/s^2; the default about AHRS_KP^2/4: critically damped */
    float ahrs_kp_gnd;      /* AHRS_KP_GND: accelerometer correction disarmed, 1/s */
    float ahrs_gcal_s;      /* AHRS_GCAL_S: disarmed and still, the gyro bias is the
                               gyro's running mean over up to this long, s; 0 = off */
    float ahrs_mag_kp;      /* AHRS_MAG_KP: magnetometer (yaw) correction, 1/s */
    float compass_dec;      /* COMPASS_DEC: magnetic declination, rad (east +) */
    float trim_x, trim_y;   /* AHRS_TRIM_X, AHRS_TRIM_Y: the accelerometer's level, rad
                               (the roll and pitch it reads when level; set by
                               flight_calibrate_level) */
    float inav_tc_z;        /* INAV_TC_Z: baro/accel complementary time constant, s */
} flight_params_t;

typedef struct flight_param_info {
    char name[FLIGHT_PARAM_NAME_LEN + 1];
    float def, min, max;
} flight_param_info_t;

typedef enum flight_param_result {
    FLIGHT_PARAM_OK = 0,
    FLIGHT_PARAM_UNKNOWN,        /* no such index or name */
    FLIGHT_PARAM_NOT_FINITE,     /* NaN or infinity */
    FLIGHT_PARAM_OUT_OF_RANGE,   /* outside [min, max] of the table */
    FLIGHT_PARAM_INCONSISTENT,   /* would break MOT_PWM_MIN < MOT_PWM_MAX */
    FLIGHT_PARAM_NOT_WHOLE       /* a fraction of a count (ARM_MIN_FRAMES) */
} flight_param_result_t;

/* ---- state -------------------------------------------------------------------------- */

typedef struct flight_ahrs {
    float q[4];
    float dcm[9];        /* q as a rotation matrix, row-major, kept with q */
    float gyro_bias[3];  /* rad/s, learned by the integral term */
    float acc_corr_rads[3], mag_corr_rads[3]; /* the last corrections, held */
    float corr_rads[3];  /* their sum less the bias: what the gyro integrates with */
    float acc_dt_s, mag_dt_s; /* time since each correction was last worked out */
    float acc_sum[3], gyro_sum[3]; /* summed over the frames since the last slot 0 */
    uint8_t sum_n;
    uint16_t gcal_n;     /* averages in the gyro calibration's running mean */
    uint8_t slot;        /* frame counter: which slow work this frame does */
    float yaw_rad;       /* exact on slot 1, carried by the yaw rate in between */
    float dec_rad, dec_cos, dec_sin; /* COMPASS_DEC and its cos/sin, as last computed */
    float settle_cos;    /* the tilt's cosine when it last moved, and for how long it */
    float settle_s;      /* has stayed there, s */
    bool dec_ok;
    bool initialised;    /* set from the first frame's accelerometer and magnetometer */
} flight_ahrs_t;

typedef struct flight_altest {
    float alt_m, climb_ms, acc_bias_ms2;
    float ref_m;         /* baro_alt_m of the ground reference */
    float tc_s, k1, k2, k3; /* INAV_TC_Z and the filter gains, as last computed */
    float pending_dt_s;  /* time not yet integrated (the filter runs every 4th frame) */
    float baro_sum_m;    /* barometer summed over those frames */
    float acc_sum[3];    /* and the specific force: one sample in four
                            alone would alias the thrust's own two-frame rhythm */
    uint8_t baro_n;
    uint16_t cal_n;      /* samples in the on-ground accelerometer-bias mean */
    bool initialised;
    bool gps_pending;    /* a GPS climb rate has come since the filter last ran */
    float gps_pull_ms;   /* that climb rate (up-positive) times FLIGHT_GPS_CLIMB_GAIN */
} flight_altest_t;

typedef struct flight_pid {
    float integ;         /* integral term, command units */
    float d_filt;        /* low-passed derivative of the measurement */
    float prev_meas;
} flight_pid_t;

typedef struct flight_ctrl {
    flight_pid_t rate[3];
    float thrust;        /* the altitude hold's last output, held between its runs */
    float velz_integ;
    float prev_climb_ms, climb_d_filt;
} flight_ctrl_t;

typedef struct flight_supervisor {
    bool armed, failsafe;
    uint32_t rx_us[FLIGHT_RX_HISTORY]; /* caller-clock arrival times, a ring */
    uint8_t rx_head, rx_count;
    uint8_t rx_pending;   /* frames stepped since the last tick */
    bool have_rx;
    uint32_t last_rx_us;
    uint8_t test_motor;   /* 1..4 while a motor test runs, else 0 */
    uint16_t test_pwm_us;
    uint32_t test_start_us, test_duration_us;
} flight_supervisor_t;

/* The first frame's controller and mixer run, put off to the next frame or to
 * arming, whichever comes first (flight.c says why). */
typedef struct flight_deferred {
    bool pending;
    float dt_s;
    flight_setpoint_t sp;
} flight_deferred_t;

struct flight {
    flight_params_t params;
    flight_ahrs_t ahrs;
    flight_altest_t alt;
    flight_ctrl_t ctrl;
    flight_supervisor_t sup;
    uint64_t last_time_us;
    bool have_time;
    flight_estimate_t est;   /* the last step's, for flight_tick's output */
    flight_motors_t motors;  /* the last step's mixer output */
    flight_deferred_t deferred;
};
typedef struct flight flight_t;

/* ---- the whole step ---------------------------------------------------------------- */

typedef enum flight_result {
    FLIGHT_OK = 0,
    FLIGHT_ERR_NO_SENSORS,     /* fewer than ARM_MIN_FRAMES frames in the last 100 ms */
    FLIGHT_ERR_NOT_READY,      /* no sensor frame has been stepped yet */
    FLIGHT_ERR_MOTOR_TEST,     /* arming while a motor test runs */
    FLIGHT_ERR_ARMED,          /* a motor test or level calibration while armed */
    FLIGHT_ERR_BAD_MOTOR,      /* motor number outside 1..4 */
    FLIGHT_ERR_BAD_PWM,        /* test pulse outside [1000, MOT_PWM_CEIL] */
    FLIGHT_ERR_BAD_THROTTLE_TYPE, /* a motor test's throttle type neither percent nor PWM */
    FLIGHT_ERR_BAD_ARG         /* ARM_DISARM's param1 neither exactly 1 nor 0 */
} flight_result_t;

typedef enum flight_event {
    FLIGHT_EVENT_NONE = 0,
    FLIGHT_EVENT_FAILSAFE,       /* the stream stopped while armed: now disarmed */
    FLIGHT_EVENT_MOTOR_TEST_END, /* a motor test ran its duration */
    FLIGHT_EVENT_MOTOR_TEST_LOST /* a motor test stopped early: the sensor stream was lost */
} flight_event_t;

/* Defaults for every parameter, estimator and controller reset, disarmed. */
void flight_init(flight_t *f);

/* Every value of the frame finite and within the FLIGHT_SENSOR_* ranges. */
bool flight_sensors_ok(const flight_sensors_t *s);

/* One sensor frame through the pipeline. A frame whose time_us is not after the last
 * one integrates nothing (dt = 0); gaps are clamped to 100 ms, and a gap in time_us
 * longer than FS_TIMEOUT_MS while armed fails safe (frames lost on the link). A frame
 * that is not flight_sensors_ok() is not flown and does not count as received: out
 * is the outputs as they were. */
void flight_step(flight_t *f, const flight_sensors_t *s, const flight_setpoint_t *sp,
                 flight_output_t *out);

/* Supervision by the caller's clock (any µs clock; only differences are used, so the
 * low 32 bits of a 64-bit clock do): records frame arrivals, fires the failsafe, ends
 * motor tests. Fills out with what the outputs should be now. */
flight_event_t flight_tick(flight_t *f, uint32_t now_us, flight_output_t *out);

/* A sensor frame the caller answers again without stepping (a lockstep retry of the
 * last one, whose answer was lost): the stream is alive, and the next flight_tick()
 * counts it as a frame received, for the failsafe and the arming check. */
void flight_note_frame(flight_t *f);

/* A GPS fix (HIL_GPS, 10 Hz from the server): its vertical speed as HIL_GPS carries
 * it (vd: NED, down-positive, cm/s; a whole number, so never a NaN), and whether the
 * fix is 3D. The next run of the altitude filter in flight pulls its climb rate toward
 * -vd by FLIGHT_GPS_CLIMB_GAIN and forgets the sample; on the ground it is dropped (the
 * climb rate is zero there); a second fix before that run replaces the first. No 3D
 * fix: ignored, nothing changes. Without GPS the code flies on the IMU and barometer
 * alone, as before. */
/* 0.05 a fix: at 10 Hz a 2 s time constant, twice INAV_TC_Z's default, so the
 * barometer's filter stays the main reference and the GPS bounds what it is slow to see
 * (a 0.5 m/s climb error: 0.33 m/s RMS over the next second, 0.38 without). Measured
 * on the x525 hover (none, 5 seeds, the sensor model's 0.1 m/s white GPS noise), the
 * gain's price is the noise it lets in, sigma * sqrt(k / (2 - k)): climb RMS error
 * 1.27 cm/s without GPS, 1.60 at 0.05, 2.21 at 0.1; altitude RMS 1.37, 1.54, 1.79 cm;
 * at 0.1 the 1 m step's steady-state error reached 4.0 of its 5 cm bound, 2.8 at 0.05.
 * A constant, not a parameter: the 32 KB flash budget has no room for one. */
#define FLIGHT_GPS_CLIMB_GAIN 0.05f
void flight_gps(flight_t *f, int16_t vd_cms, bool fix3d);

/* Arming resets the integrators and zeroes the altitude reference; refused (with the
 * reason) while the sensor stream is not coming in. Arming again is OK and changes
 * nothing. */
flight_result_t flight_arm(flight_t *f, uint32_t now_us);
void flight_disarm(flight_t *f);

/* MAV_CMD_DO_MOTOR_TEST: drive one output (1..4) at pwm_us for duration_ms while every
 * other output stays at 1000 µs; only disarmed and with a sensor stream; ends early on
 * arming, disarming or the failsafe. */
flight_result_t flight_motor_test(flight_t *f, uint8_t motor, uint16_t pwm_us,
                                  uint32_t duration_ms, uint32_t now_us);

/* Level calibration (MAV_CMD_PREFLIGHT_CALIBRATION, accelerometer level): the vehicle
 * is standing level now, so whatever roll and pitch the estimate shows is the
 * accelerometer's error; it goes into AHRS_TRIM_X/Y and the attitude is set level
 * (yaw kept). Only disarmed, after at least one frame. */
flight_result_t flight_calibrate_level(flight_t *f);

const char *flight_result_str(flight_result_t r);   /* e.g. for STATUSTEXT */

/* ---- the stages, public so benches can time each and tests can drive each -------- */

void flight_estimate(flight_t *f, const flight_sensors_t *s, float dt_s,
                     flight_estimate_t *est);
void flight_control(flight_t *f, const flight_estimate_t *est,
                    const flight_setpoint_t *sp, float dt_s, flight_command_t *cmd);
void flight_mix(const flight_params_t *p, const flight_command_t *cmd,
                flight_motors_t *motors);
void flight_supervise(const flight_t *f, const flight_motors_t *motors,
                      const flight_estimate_t *est, flight_output_t *out);

/* ---- the parameter table ----------------------------------------------------------- */

void flight_params_default(flight_params_t *p);
int flight_param_count(void);
/* Index of a name, or -1; compares at most 16 characters, so a MAVLink param_id that
 * fills all 16 bytes without a NUL is fine. */
int flight_param_find(const char *name);
/* Copies entry index out (from flash on the AVR); false if index is out of range. */
bool flight_param_info(int index, flight_param_info_t *info);
flight_param_result_t flight_param_get(const flight_t *f, int index, float *value);
flight_param_result_t flight_param_set(flight_t *f, int index, float value);
flight_param_result_t flight_param_get_by_name(const flight_t *f, const char *name,
                                               float *value);
flight_param_result_t flight_param_set_by_name(flight_t *f, const char *name,
                                               float value);
const char *flight_param_result_str(flight_param_result_t r);

#endif
