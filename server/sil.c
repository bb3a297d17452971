/* sil.c — board `none`: the host build of firmware_shim/flight driven directly.
 *
 * The flight code counts time from the sensor frames; the run starts at plant time 0
 * but the code has already seen SIL_PRIME_S of frames before it (the pre-arming
 * stream a real board gets), so its clock runs ahead of the plant's by the priming
 * time. MOT_THST_HOVER, which ArduCopter learns in flight, is set from the airframe
 * (the ESC pulse that carries the weight) unless the run sets it, and the level is
 * calibrated before arming (AHRS_TRIM_X/Y) unless the run sets the trims. The GPS's
 * vertical speed goes in at 10 Hz, as the HIL runner sends HIL_GPS (give_gps). Its
 * altitude is relative to where it was armed, as on a real board; this file
 * adds that reference back so setpoints and estimates are in the world's altitude. */
#include "sil.h"

#include <ctype.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "decimal.h"
#include "flight/flight.h"

/* A real board gets its sensor stream for seconds before it is armed, and the
 * estimator's slow states (gyro bias, the altitude filter's accelerometer bias, time
 * constant INAV_TC_Z) settle in that time; 10 s of frames at rest do the same here. */
#define SIL_PRIME_S 10.0

struct sil {
    flight_t f;
    bool trim_set;            /* AHRS_TRIM_X/Y given: no level calibration */
    uint64_t clock_offset_us; /* flight time = plant time + this */
    double alt_ref_m;         /* world altitude at arming */
    long gps_slot;            /* the 0.1 s slot the last GPS fix went in (give_gps) */
};

/* The GPS fix the HIL runner sends with a frame: the first frame in each 0.1 s slot
 * of the priming's frame time, then of the run's time (plant time, from step 0, as
 * hil_gps_due counts it from step 0's frame), the frame's own GPS in HIL_GPS's units,
 * always a 3D fix (hil_send_gps), so board `none` flies on the GPS the virtual board
 * gets, in the same steps. */
#define SIL_GPS_PERIOD_US 100000u

static void give_gps(sil_t *s, const sensor_frame_t *fr, uint64_t time_us)
{
    long slot = (long)(time_us / SIL_GPS_PERIOD_US);
    if (slot == s->gps_slot)
        return;
    s->gps_slot = slot;
    flight_gps(&s->f, (int16_t)lround(fr->vel_ned_ms[2] * 100.0), true);
}

static void upper_name(const char *name, char out[FLIGHT_PARAM_NAME_LEN + 1])
{
    size_t i = 0;
    for (; name[i] && i < FLIGHT_PARAM_NAME_LEN; i++)
        out[i] = (char)toupper((unsigned char)name[i]);
    out[i] = '\0';
}

int sil_param_check(const char *name, double value, int *known, char *err, size_t errlen)
{
    char up[FLIGHT_PARAM_NAME_LEN + 1];
    upper_name(name, up);
    int idx = strlen(name) <= FLIGHT_PARAM_NAME_LEN ? flight_param_find(up) : -1;
    *known = idx >= 0;
    flight_param_info_t info;
    if (idx < 0 || !flight_param_info(idx, &info)) {
        snprintf(err, errlen, "unknown flight gain '%s'", name);
        return -1;
    }
    /* the flight code keeps a float and checks the float (flight_param_set): 0.1 is
     * below 0.1f as doubles, yet the gain it sets is 0.1f, the table's own minimum */
    bool finite = isfinite(value) && fabs(value) <= FLT_MAX;
    float f = finite ? (float)value : 0.0f;
    if (!finite || f < info.min || f > info.max) {
        snprintf(err, errlen, "flight gain %s=%s out of range (%.9g to %.9g)", info.name,
                 decimal_shortest(value).s,
                 sil_float_shortest(info.min), sil_float_shortest(info.max));
        return -1;
    }
    if (sil_param_integer(info.name) && value != floor(value)) {
        snprintf(err, errlen, "flight gain %s=%s is not a whole number (%.9g to %.9g)",
                 info.name, decimal_shortest(value).s, sil_float_shortest(info.min), sil_float_shortest(info.max));
        return -1;
    }
    return 0;
}

bool sil_param_integer(const char *name)
{
    /* counted: 2.5 frames would act as 3 (the check compares a count with it) */
    return strcasecmp(name, "ARM_MIN_FRAMES") == 0;
}

double sil_float_shortest(float v)
{
    char text[32];
    for (int digits = 6; digits <= 9; digits++) {
        snprintf(text, sizeof text, "%.*g", digits, (double)v);
        if (strtof(text, NULL) == v)
            break;
    }
    return strtod(text, NULL);
}

double sil_param_default(const char *name)
{
    char up[FLIGHT_PARAM_NAME_LEN + 1];
    upper_name(name, up);
    flight_param_info_t info;
    int idx = flight_param_find(up);
    return idx >= 0 && flight_param_info(idx, &info) ? (double)info.def : NAN;
}

/* The flight clock's step: what sil_arm stamps the frames with. */
static uint64_t frame_step_us(double step_dt_s)
{
    uint64_t step_us = (uint64_t)llround(step_dt_s * 1e6);
    return step_us ? step_us : 1;
}

/* sil_arm arms at the last primed frame's time; the check counts the frames stamped
 * in the 100 ms before it, that one included, so k frames need a step of at most
 * 100 ms / (k - 1). (The prime gives 10 s of frames and the history keeps 16, more
 * than ARM_MIN_FRAMES can ask for.) */
double sil_min_arm_rate_hz(double arm_min_frames)
{
    long k = (long)ceil((double)(float)arm_min_frames);
    if (k <= 1)
        return 0.0; /* the frame at the arming time itself is enough */
    return 1e6 / (double)(FLIGHT_ARM_WINDOW_US / (unsigned long)(k - 1));
}

bool sil_rate_can_arm(double rate_hz, double arm_min_frames)
{
    return rate_hz >= sil_min_arm_rate_hz(arm_min_frames);
}

static double declination_rad(const sensors_config_t *cfg)
{
    return atan2(cfg->mag_ned_ga[1], cfg->mag_ned_ga[0]);
}

/* The collective thrust (0..1 between MOT_PWM_MIN and MOT_PWM_MAX) that hovers. */
static void set_hover_thrust(flight_t *f, const airframe_t *af)
{
    double w = sqrt(af->mass_kg * af->g_ms2 / (AIRFRAME_MOTORS * af->k_thrust));
    double pwm = airframe_rads_to_pwm(af, w);
    double lo = f->params.pwm_min, hi = f->params.pwm_max;
    if (isfinite(pwm) && hi > lo)
        flight_param_set_by_name(f, "MOT_THST_HOVER", (float)((pwm - lo) / (hi - lo)));
}

sil_t *sil_new(const json_t *overrides, const airframe_t *af,
               const sensors_config_t *sensors_cfg, char *err, size_t errlen)
{
    sil_t *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    flight_init(&s->f);
    s->gps_slot = -1;
    if (sensors_cfg)
        flight_param_set_by_name(&s->f, "COMPASS_DEC", (float)declination_rad(sensors_cfg));
    const char *key;
    json_t *v;
    bool hover_set = false;
    json_object_foreach((json_t *)overrides, key, v) {
        char up[FLIGHT_PARAM_NAME_LEN + 1];
        upper_name(key, up);
        hover_set |= strcmp(up, "MOT_THST_HOVER") == 0;
        s->trim_set |= strncmp(up, "AHRS_TRIM_", 10) == 0;
        flight_param_result_t r = flight_param_set_by_name(&s->f, up, (float)json_number_value(v));
        if (r != FLIGHT_PARAM_OK) {
            snprintf(err, errlen, "flight gain %s: %s", key, flight_param_result_str(r));
            free(s);
            return NULL;
        }
    }
    if (af && !hover_set)
        set_hover_thrust(&s->f, af);
    return s;
}

/* The double nearest the float's shortest decimal form: 0.03f is shown as 0.03, not
 * 0.029999999329447746 (the float itself is what the flight code uses). */
static double float_as_decimal(float v)
{
    char text[32];
    snprintf(text, sizeof text, "%.9g", (double)v);
    for (int digits = 6; digits < 9; digits++) {
        char shorter[32];
        snprintf(shorter, sizeof shorter, "%.*g", digits, (double)v);
        if (strtof(shorter, NULL) == v)
            return strtod(shorter, NULL);
    }
    return strtod(text, NULL);
}

json_t *sil_gains_json(const sil_t *s)
{
    json_t *o = json_object();
    for (int i = 0; i < flight_param_count(); i++) {
        flight_param_info_t info;
        float value;
        if (flight_param_info(i, &info) && flight_param_get(&s->f, i, &value) == FLIGHT_PARAM_OK)
            json_object_set_new(o, info.name, json_real(float_as_decimal(value)));
    }
    return o;
}

static void to_flight_sensors(const sensor_frame_t *fr, uint64_t time_us, flight_sensors_t *fs)
{
    fs->time_us = time_us;
    for (int i = 0; i < 3; i++) {
        fs->acc_ms2[i] = (float)fr->acc_ms2[i];
        fs->gyro_rads[i] = (float)fr->gyro_rads[i];
        fs->mag_ga[i] = (float)fr->mag_ga[i];
    }
    fs->pressure_hpa = (float)fr->abs_pressure_hpa;
    fs->baro_alt_m = (float)fr->pressure_alt_m;
}

int sil_arm(sil_t *s, sensors_t *sensors, const plant_t *plant, double step_dt_s, char *err,
            size_t errlen)
{
    uint64_t step_us = frame_step_us(step_dt_s);
    flight_setpoint_t idle = {.thrust = 0.0f};
    flight_output_t out;
    long frames = lround(SIL_PRIME_S / step_dt_s);
    for (long i = 0; i < frames; i++) {
        sensor_frame_t fr;
        flight_sensors_t fs;
        sensors_synth(sensors, plant, &fr);
        to_flight_sensors(&fr, (uint64_t)i * step_us, &fs);
        give_gps(s, &fr, fs.time_us); /* in the set-up, before the frame (hil_setup_frame) */
        flight_step(&s->f, &fs, &idle, &out);
        flight_tick(&s->f, (uint32_t)fs.time_us, &out);
    }
    s->clock_offset_us = (uint64_t)frames * step_us;
    s->gps_slot = -1; /* the run's slots count anew from step 0, which always has a fix
                         (as hil_gps_due: even after a priming shorter than one slot) */
    /* The vehicle starts level: calibrate the accelerometer's level there, as a user
     * does on the bench before flying (its bias is otherwise a level error no
     * estimator can see). */
    flight_result_t r = s->trim_set ? FLIGHT_OK : flight_calibrate_level(&s->f);
    if (r != FLIGHT_OK) {
        snprintf(err, errlen, "the flight code refused the level calibration: %s",
                 flight_result_str(r));
        return -1;
    }
    r = flight_arm(&s->f, (uint32_t)(s->clock_offset_us - step_us));
    if (r != FLIGHT_OK) {
        snprintf(err, errlen, "the flight code refused to arm: %s", flight_result_str(r));
        return -1;
    }
    s->alt_ref_m = -plant->s.pos_m[2];
    return 0;
}

void sil_step(sil_t *s, const sensor_frame_t *frame, const exp_setpoint_t *sp,
              double pwm_us[AIRFRAME_MOTORS], sample_t *row)
{
    flight_sensors_t fs;
    to_flight_sensors(frame, frame->time_us + s->clock_offset_us, &fs);
    flight_setpoint_t fsp = {
        .roll_rad = (float)sp->roll_rad, .pitch_rad = (float)sp->pitch_rad,
        .yaw_rad = (float)sp->yaw_rad, .alt_m = (float)(sp->alt_m - s->alt_ref_m),
        .thrust = isnan(sp->thrust) ? 0.0f : (float)sp->thrust, .alt_hold = sp->alt_hold,
    };
    flight_output_t out;
    flight_step(&s->f, &fs, &fsp, &out);
    flight_tick(&s->f, (uint32_t)fs.time_us, &out);
    give_gps(s, frame, frame->time_us); /* in a run's step, after the frame (send_step) */
    for (int m = 0; m < AIRFRAME_MOTORS; m++)
        pwm_us[m] = out.pwm_us[m];
    row->est_roll_rad = out.est_roll_rad;
    row->est_pitch_rad = out.est_pitch_rad;
    row->est_yaw_rad = out.est_yaw_rad;
    row->est_alt_m = (double)out.est_alt_m + s->alt_ref_m;
}

void sil_free(sil_t *s)
{
    free(s);
}
