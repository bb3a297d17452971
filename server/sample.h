/* sample.h — one sample row: the bench's single vocabulary.
 *
 * The same names, units and order are used by the samples table, the CSV header, the
 * JSON API and the web page (DESIGN.md, "Conventions"). The X-macro below is the only
 * place the list is written: the struct, the column-name table, the SQL insert and the
 * CSV header are all generated from it. Every column is a double; a value that does
 * not apply to a run (no board estimate on an open-loop run) is NaN, stored as NULL.
 *
 * Frames: world NED, body FRD, SI units, angles in radians, alt_m = -z_m. */
#ifndef HILBENCH_SAMPLE_H
#define HILBENCH_SAMPLE_H

#include <stddef.h>

#define SAMPLE_COLUMNS(X)                                                     \
    /* truth from the plant */                                               \
    X(t_s) X(x_m) X(y_m) X(z_m) X(alt_m) X(vx_ms) X(vy_ms) X(vz_ms)          \
    X(roll_rad) X(pitch_rad) X(yaw_rad) X(p_rads) X(q_rads) X(r_rads)        \
    X(rpm1) X(rpm2) X(rpm3) X(rpm4)                                          \
    /* the board's motor outputs */                                          \
    X(pwm1_us) X(pwm2_us) X(pwm3_us) X(pwm4_us)                              \
    /* synthetic sensors as sent (specific force FRD, gyro, mag, baro) */    \
    X(acc_x_ms2) X(acc_y_ms2) X(acc_z_ms2)                                   \
    X(gyro_x_rads) X(gyro_y_rads) X(gyro_z_rads)                             \
    X(mag_x_ga) X(mag_y_ga) X(mag_z_ga)                                      \
    X(baro_hpa) X(baro_alt_m)                                                \
    /* scenario setpoints */                                                 \
    X(sp_roll_rad) X(sp_pitch_rad) X(sp_yaw_rad) X(sp_alt_m) X(sp_thrust)    \
    /* the flight code's own estimate (board `none`: host build; HIL: ATTITUDE) */ \
    X(est_roll_rad) X(est_pitch_rad) X(est_yaw_rad) X(est_alt_m)             \
    /* link: sensor-to-actuator latency from the echo, 1 if the step held the \
       previous motor values, wall-clock seconds since the run started */    \
    X(latency_ms) X(held) X(wall_s)

typedef struct sample {
#define SAMPLE_FIELD_(name) double name;
    SAMPLE_COLUMNS(SAMPLE_FIELD_)
#undef SAMPLE_FIELD_
} sample_t;

enum {
#define SAMPLE_COUNT_(name) +1
    SAMPLE_NCOLS = 0 SAMPLE_COLUMNS(SAMPLE_COUNT_)
#undef SAMPLE_COUNT_
};

/* Column names in struct order; the struct is SAMPLE_NCOLS doubles with no padding,
 * so column i of a sample is ((const double *)s)[i]. */
extern const char *const sample_column_names[SAMPLE_NCOLS];

/* Index of a column by name, or -1. */
int sample_column_index(const char *name);

/* Set every column to NaN ("does not apply"). */
void sample_clear(sample_t *s);

#endif
