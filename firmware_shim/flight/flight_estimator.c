/* flight_estimator.c — attitude and altitude from gyro, accelerometer, magnetometer and
 * barometer.
 *
 * Attitude: a Mahony complementary filter on a quaternion. The gyro integrates; the
 * accelerometer pulls the estimated "down" toward the measured one (roll and pitch,
 * after the level trim AHRS_TRIM_X/Y), the magnetometer pulls the heading toward the
 * field's horizontal direction (yaw only, tilt-compensated by rotating the measured
 * field into the world frame). The first frame sets the attitude outright from the
 * accelerometer and the magnetometer, so the filter starts converged.
 *
 * On the ground and in flight the accelerometer means different things. Disarmed, the
 * vehicle sits still: the accelerometer is a true gravity reference (a strong gain,
 * AHRS_KP_GND) and the gyro reads its own bias, which a running mean learns (the gyro
 * calibration every flight controller does at rest; not while the gyro says it is
 * moving). In flight a multirotor's accelerometer mostly measures its own thrust axis:
 * a tilted vehicle accelerates sideways and feels no sideways force but drag, so the
 * accelerometer says "level" whenever it is tilted, until drag has grown to balance the
 * thrust's sideways part (a few seconds; x525: m/drag 5.6 s) and the vehicle flies at
 * a steady speed, when it measures gravity again. So in flight the gyro carries the
 * attitude and the accelerometer bounds its drift, weakly (AHRS_KP), when the tilt has
 * settled (held for SETTLE_S) and it agrees with the estimate to 2 deg (tilt_settled:
 * a vehicle without drag never stops accelerating); an integrator (AHRS_KI) learns
 * what is left of the gyro's bias then. Without them a held tilt is the gyro's alone, and the rest calibration's
 * residual bias (its noise over 10 s, 1e-4 to 2.5e-4 rad/s) turns it by 0.3 to 0.9 deg
 * a minute. The magnetometer, which no acceleration disturbs, keeps its gain throughout.
 *
 * Cost matters on the AVR (a float operation ~150 cycles with the call, a divide or
 * sqrt ~500, libm's atan2 ~3,000; 40,000 cycles a step in all). So the filter is
 * multi-rate, its slow work spread over a four-frame cycle so that no frame carries all
 * of it: the gyro integrates every frame; the accelerometer correction is worked out on
 * slot 0 and the magnetometer's on slot 2, each over the time since it last ran, and
 * held in between; slot 1 renormalises the quaternion and takes the yaw angle exactly
 * (in between the yaw rate carries it); the altitude filter runs on slot 3 over the
 * four frames' mean barometer and specific force. The corrections' bandwidth is a few
 * rad/s, far below even the slow rate (62 Hz at a 250 Hz stream; the APM's HMC5883L
 * samples at 75 Hz anyway), the altitude loop's lower still. Besides: the
 * accelerometer is scaled by 1/g instead of normalised, the quaternion renormalised by
 * one Newton step instead of a sqrt, the rotation matrix formed once a frame and kept,
 * the Euler angles come from polynomial atan2/asin (flight_math.h), and what depends
 * only on a parameter (the declination's cos and sin, the altitude filter's gains) is
 * recomputed only when the parameter changes.
 *
 * Altitude: a third-order complementary filter (altitude, climb rate, accelerometer
 * bias) of the barometer and the vertical specific force, with one time constant
 * INAV_TC_Z (ArduPilot's inertial navigation does the same), so the climb rate is clean
 * enough to damp the altitude loop. On the ground it learns the accelerometer's bias
 * directly (the vehicle is not accelerating) and holds the barometer's mean. In flight
 * a GPS fix's vertical speed (flight_gps), when one has come since the filter last ran,
 * pulls the climb rate toward it by FLIGHT_GPS_CLIMB_GAIN (flight.h says why that). */
#include "flight.h"
#include "flight_internal.h"
#include "flight_math.h"

#include <math.h>

/* Accept the accelerometer as a gravity reference only near 1 g. */
#define ACC_MIN2 ((0.5f * FLIGHT_G_MS2) * (0.5f * FLIGHT_G_MS2))
#define ACC_MAX2 ((1.5f * FLIGHT_G_MS2) * (1.5f * FLIGHT_G_MS2))
#define GYRO_BIAS_MAX_RADS 0.2f
#define SLOT_ACC 0u
#define SLOT_NORM 1u
#define SETTLE_DCOS 0.003f     /* 1 deg at 10 deg of tilt, 4.4 deg from level */
#define SETTLE_S 20.0f         /* several drag time constants (x525: 5.6 s) */
#define ACC_AGREE 0.035f       /* 2 deg: above the 4-frame mean's noise (~1 deg L1) */
#define GCAL_STILL_RADS 0.1f    /* the gyro calibration's "still" */
#define SLOT_MAG 2u

enum { R00, R01, R02, R10, R11, R12, R20, R21, R22 };

static void dcm_from_q(const float q[4], float m[9])
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    float x2 = 2.0f * x, y2 = 2.0f * y, z2 = 2.0f * z;
    float xx = x * x2, yy = y * y2, zz = z * z2;
    float xy = x * y2, xz = x * z2, yz = y * z2, wx = w * x2, wy = w * y2, wz = w * z2;
    m[R00] = 1.0f - (yy + zz);
    m[R01] = xy - wz;
    m[R02] = xz + wy;
    m[R10] = xy + wz;
    m[R11] = 1.0f - (xx + zz);
    m[R12] = yz - wx;
    m[R20] = xz - wy;
    m[R21] = yz + wx;
    m[R22] = 1.0f - (xx + yy);
}

static void q_from_euler(float roll, float pitch, float yaw, float q[4])
{
    float cr = cosf(0.5f * roll), sr = sinf(0.5f * roll);
    float cp = cosf(0.5f * pitch), sp = sinf(0.5f * pitch);
    float cy = cosf(0.5f * yaw), sy = sinf(0.5f * yaw);
    q[0] = cr * cp * cy + sr * sp * sy;
    q[1] = sr * cp * cy - cr * sp * sy;
    q[2] = cr * sp * cy + sr * cp * sy;
    q[3] = cr * cp * sy - sr * sp * cy;
}

/* Roll and pitch from the measured down, yaw from the field levelled by them. Runs
 * once, so it may use libm. */
static void ahrs_init(flight_ahrs_t *a, const flight_params_t *p, const flight_sensors_t *s)
{
    const float *f = s->acc_ms2, *m = s->mag_ga;
    /* through float locals: avr-libc declares its float functions double */
    float roll = atan2f(-f[1], -f[2]);
    float pitch = atan2f(f[0], sqrtf(f[1] * f[1] + f[2] * f[2]));
    roll -= p->trim_x;
    pitch -= p->trim_y;
    float cr = cosf(roll), sr = sinf(roll), cp = cosf(pitch), sp = sinf(pitch);
    float hx = cp * m[0] + sp * (sr * m[1] + cr * m[2]);
    float hy = cr * m[1] - sr * m[2];
    float heading = atan2f(hy, hx);
    float yaw = flight_wrap_pi(p->compass_dec - heading);
    q_from_euler(roll, pitch, yaw, a->q);
    dcm_from_q(a->q, a->dcm);
    a->initialised = true; /* the rest is as flight_init left it: zero */
}

/* The specific force turned by the level trim (small angles: f + trim x f), so that
 * the accelerometer of a vehicle standing level reads level. */
static void apply_trim(const flight_params_t *p, const float in[3], float f[3])
{
    f[0] = in[0] + p->trim_y * in[2];
    f[1] = in[1] - p->trim_x * in[2];
    f[2] = in[2] + p->trim_x * in[1] - p->trim_y * in[0];
}

/* Measured down (-f/g) crossed with estimated down: the rotation that brings the
 * estimate toward the measurement. Zero when the vehicle is accelerating hard. */
static void acc_error(const float f[3], const float m[9], float e[3])
{
    float n2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
    if (n2 < ACC_MIN2 || n2 > ACC_MAX2) {
        e[0] = e[1] = e[2] = 0.0f;
        return;
    }
    float k = -1.0f / FLIGHT_G_MS2;
    float dx = k * f[0], dy = k * f[1], dz = k * f[2];
    e[0] = dy * m[R22] - dz * m[R21];
    e[1] = dz * m[R20] - dx * m[R22];
    e[2] = dx * m[R21] - dy * m[R20];
}

/* Heading error about world down: the sine of the angle from the measured field's
 * horizontal direction (in world axes) to the declination's. */
static float mag_heading_error(flight_ahrs_t *a, const float mg[3], float dec)
{
    const float *m = a->dcm;
    if (!a->dec_ok || dec != a->dec_rad) {
        a->dec_rad = dec;
        a->dec_cos = cosf(dec);
        a->dec_sin = sinf(dec);
        a->dec_ok = true;
    }
    float hx = m[R00] * mg[0] + m[R01] * mg[1] + m[R02] * mg[2];
    float hy = m[R10] * mg[0] + m[R11] * mg[1] + m[R12] * mg[2];
    float h2 = hx * hx + hy * hy;
    if (h2 < 1e-6f)
        return 0.0f;
    return (hx * a->dec_sin - hy * a->dec_cos) / sqrtf(h2);
}

static void sum_corrections(flight_ahrs_t *a)
{
    for (int i = 0; i < 3; i++)
        a->corr_rads[i] = a->acc_corr_rads[i] + a->mag_corr_rads[i] - a->gyro_bias[i];
}

static void learn_bias(flight_ahrs_t *a, const float e[3], float kidt)
{
    if (kidt <= 0.0f)
        return;
    for (int i = 0; i < 3; i++)
        a->gyro_bias[i] = flight_clampf(a->gyro_bias[i] - kidt * e[i], -GYRO_BIAS_MAX_RADS,
                                        GYRO_BIAS_MAX_RADS);
}

/* At rest the gyro reads its bias: a running mean of the slot averages, the plain mean
 * at first (the best estimate of a constant), then exponential over AHRS_GCAL_S. */
static void gyro_calibrate(flight_ahrs_t *a, const flight_params_t *p, const float avg[3])
{
    for (int i = 0; i < 3; i++)
        if (flight_absf(avg[i] - a->gyro_bias[i]) > GCAL_STILL_RADS) {
            a->gcal_n = 0; /* moving: start again once still */
            return;
        }
    if (a->gcal_n < 0xffffu)
        a->gcal_n++;
    float alpha = 1.0f / (float)a->gcal_n;
    float floor = a->acc_dt_s / p->ahrs_gcal_s;
    if (alpha < floor)
        alpha = floor;
    for (int i = 0; i < 3; i++)
        a->gyro_bias[i] += alpha * (avg[i] - a->gyro_bias[i]);
}

/* Whether the accelerometer measures gravity now: when the tilt (its cosine, DCM
 * R22) has stayed within SETTLE_DCOS for SETTLE_S, so that drag has ended the sideways
 * acceleration a change of tilt starts, and the accelerometer agrees with the estimate
 * to ACC_AGREE in roll and pitch together. The cosine is flat near level: within ~4 deg
 * of level a change of tilt moves it less than SETTLE_DCOS, so there the settling time
 * runs on from when the tilt last changed by that much (after a return from a tilt,
 * SETTLE_S from the return, not at once). The agreement holds everywhere, level
 * included: without drag (the `paper` airframe), or while turning about the vertical
 * when tilted, the vehicle keeps accelerating and its accelerometer keeps reading
 * "less tilted", so a tilt held beyond ACC_AGREE is flown on the gyro alone (paper, 3
 * deg: the estimate was pulled to "level", the vehicle's tilt away, 25 deg in 120 s).
 * The price: an estimate already off by more than ACC_AGREE in flight is not pulled
 * back (on the ground AHRS_KP_GND always is); the gyro keeps it from growing. */
static bool tilt_settled(flight_ahrs_t *a, const float ea[3])
{
    float c = a->dcm[R22];
    if (flight_absf(c - a->settle_cos) > SETTLE_DCOS) {
        a->settle_cos = c;
        a->settle_s = 0.0f;
    }
    a->settle_s += a->acc_dt_s;
    if (flight_absf(ea[0]) + flight_absf(ea[1]) > ACC_AGREE)
        return false;
    return a->settle_s >= SETTLE_S;
}

/* Slot 0: the accelerometer's pull on roll and pitch (from the mean over the frames
 * since the last slot 0), and on the ground the gyro calibration. */
static void ahrs_correct_acc(flight_ahrs_t *a, const flight_params_t *p, bool on_ground)
{
    float inv_n = a->sum_n ? 1.0f / (float)a->sum_n : 0.0f;
    float mean[3], trimmed[3], ea[3];
    for (int i = 0; i < 3; i++)
        mean[i] = a->acc_sum[i] * inv_n;
    apply_trim(p, mean, trimmed);
    acc_error(trimmed, a->dcm, ea);
    bool settled = tilt_settled(a, ea);
    float kp = p->ahrs_kp_gnd;
    if (on_ground) {
        if (p->ahrs_gcal_s > 0.0f && a->sum_n) {
            for (int i = 0; i < 3; i++)
                mean[i] = a->gyro_sum[i] * inv_n;
            gyro_calibrate(a, p, mean);
        }
    } else if (settled) {
        kp = p->ahrs_kp;
        learn_bias(a, ea, p->ahrs_ki * a->acc_dt_s);
    } else {
        kp = 0.0f;
    }
    for (int i = 0; i < 3; i++) {
        a->acc_corr_rads[i] = kp * ea[i];
        a->acc_sum[i] = a->gyro_sum[i] = 0.0f;
    }
    a->sum_n = 0;
    a->acc_dt_s = 0.0f;
    sum_corrections(a);
}

/* Slot 2: the magnetometer's pull on the heading, about world down (in body axes, along
 * the down vector). */
static void ahrs_correct_mag(flight_ahrs_t *a, const flight_params_t *p, bool on_ground,
                             const flight_sensors_t *s)
{
    float ki = on_ground ? 0.0f : p->ahrs_ki;
    const float *down = &a->dcm[R20];
    if (p->ahrs_mag_kp > 0.0f) {
        float ez = mag_heading_error(a, s->mag_ga, p->compass_dec), em[3];
        for (int i = 0; i < 3; i++) {
            em[i] = ez * down[i];
            a->mag_corr_rads[i] = p->ahrs_mag_kp * em[i];
        }
        learn_bias(a, em, ki * a->mag_dt_s);
    } else {
        a->mag_corr_rads[0] = a->mag_corr_rads[1] = a->mag_corr_rads[2] = 0.0f;
    }
    a->mag_dt_s = 0.0f;
    sum_corrections(a);
}

/* Slot 1: |q| back to 1 by one Newton step (the norm drifts by O(dt^2) a frame), or,
 * when |q|^2 has reached 2, exactly: the Newton step (1.5 - |q|^2 / 2) diverges once
 * |q|^2 passes 3, as four frames of a fast spin make it (1000 rad/s for one 4 ms frame,
 * a real rate in a run the plant has not yet called diverged), and q would be NaN for
 * good. The exact one (a sqrt and a divide, ~1,800 cycles) only then. */
static void ahrs_normalise(float q[4])
{
    float n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    float k = 1.5f - 0.5f * n2;
    if (!(k > 0.5f))
        k = 1.0f / sqrtf(n2);
    for (int i = 0; i < 4; i++)
        q[i] *= k;
}

static void ahrs_update(flight_ahrs_t *a, const flight_params_t *p, bool on_ground,
                        const flight_sensors_t *s, float dt)
{
    a->acc_dt_s += dt;
    a->mag_dt_s += dt;
    for (int i = 0; i < 3; i++)
        a->acc_sum[i] += s->acc_ms2[i];
    if (on_ground)
        for (int i = 0; i < 3; i++)
            a->gyro_sum[i] += s->gyro_rads[i];
    a->sum_n++;
    uint8_t slot = a->slot++ & 3u;
    if (slot == SLOT_ACC)
        ahrs_correct_acc(a, p, on_ground);
    else if (slot == SLOT_MAG)
        ahrs_correct_mag(a, p, on_ground, s);
    else if (slot == SLOT_NORM)
        ahrs_normalise(a->q);
    /* q += q (x) (0, w) dt / 2, w the gyro plus the held corrections (less the bias) */
    float *q = a->q, h = 0.5f * dt;
    float wx = h * (s->gyro_rads[0] + a->corr_rads[0]);
    float wy = h * (s->gyro_rads[1] + a->corr_rads[1]);
    float wz = h * (s->gyro_rads[2] + a->corr_rads[2]);
    float q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
    q[0] = q0 - q1 * wx - q2 * wy - q3 * wz;
    q[1] = q1 + q0 * wx + q2 * wz - q3 * wy;
    q[2] = q2 + q0 * wy - q1 * wz + q3 * wx;
    q[3] = q3 + q0 * wz + q1 * wy - q2 * wx;
    dcm_from_q(q, a->dcm);
}

/* Vertical acceleration, up-positive: specific force rotated to world down, plus g. */
static float climb_accel(const float f[3], const float m[9])
{
    return -(m[R20] * f[0] + m[R21] * f[1] + m[R22] * f[2]) - FLIGHT_G_MS2;
}

/* Disarmed the vehicle sits on the ground: it is not accelerating, so the vertical
 * specific force is the accelerometer's bias, learned as a running mean (the plain mean
 * first, then exponential over AHRS_GCAL_S); the altitude is the barometer smoothed
 * over GROUND_ALT_TC_S and the climb rate zero. So the flight filter starts with the
 * bias it would otherwise take many time constants to find. */
#define GROUND_ALT_TC_S 0.5f

static void altest_ground(flight_altest_t *e, const flight_params_t *p, float baro_m,
                          float acc_up, float dt)
{
    if (e->cal_n < 0xffffu)
        e->cal_n++;
    float alpha = 1.0f / (float)e->cal_n;
    if (p->ahrs_gcal_s > 0.0f && alpha < dt / p->ahrs_gcal_s)
        alpha = dt / p->ahrs_gcal_s;
    e->acc_bias_ms2 += alpha * (-acc_up - e->acc_bias_ms2);
    e->alt_m += flight_minf(dt * (1.0f / GROUND_ALT_TC_S), 1.0f) * (baro_m - e->alt_m);
    e->climb_ms = 0.0f;
}

static void altest_update(flight_altest_t *e, const flight_params_t *p, bool on_ground,
                          float baro_m, float acc_up, float dt)
{
    bool gps = e->gps_pending;
    e->gps_pending = false;
    if (on_ground) {
        altest_ground(e, p, baro_m, acc_up, dt);
        return;
    }
    if (p->inav_tc_z != e->tc_s) {
        /* the third-order filter with all three poles at -1/tc */
        e->tc_s = p->inav_tc_z;
        e->k1 = 3.0f / e->tc_s;
        e->k2 = e->k1 * e->k1 * (1.0f / 3.0f);
        e->k3 = e->k2 * e->k1 * (1.0f / 9.0f);
    }
    float err = baro_m - e->alt_m;
    e->acc_bias_ms2 += e->k3 * err * dt;
    float a = acc_up + e->acc_bias_ms2;
    e->alt_m += (e->climb_ms + 0.5f * a * dt + e->k1 * err) * dt;
    e->climb_ms += (a + e->k2 * err) * dt;
    if (gps) /* climb += gain (gps - climb), the gain's share of gps already taken */
        e->climb_ms = (1.0f - FLIGHT_GPS_CLIMB_GAIN) * e->climb_ms + e->gps_pull_ms;
}

/* Through the sub-struct: flight_internal.h's note on deep offsets. */
static void altest_gps(flight_altest_t *e, int16_t vd_cms)
{
    e->gps_pull_ms = (-0.01f * FLIGHT_GPS_CLIMB_GAIN) * (float)vd_cms;
    e->gps_pending = true;
}

void flight_gps(flight_t *f, int16_t vd_cms, bool fix3d)
{
    if (fix3d)
        altest_gps(&f->alt, vd_cms);
}

flight_result_t flight_calibrate_level(flight_t *f)
{
    if (f->sup.armed)
        return FLIGHT_ERR_ARMED;
    flight_ahrs_t *a = &f->ahrs;
    if (!a->initialised)
        return FLIGHT_ERR_NOT_READY;
    flight_params_t *p = &f->params;
    const float *m = a->dcm;
    float roll = atan2f(m[R21], m[R22]), pitch = asinf(flight_clampf(-m[R20], -1.0f, 1.0f));
    p->trim_x = flight_clampf(p->trim_x + roll, -0.1745f, 0.1745f);
    p->trim_y = flight_clampf(p->trim_y + pitch, -0.1745f, 0.1745f);
    float yaw = atan2f(m[R10], m[R00]);
    q_from_euler(0.0f, 0.0f, yaw, a->q);
    dcm_from_q(a->q, a->dcm);
    for (int i = 0; i < 3; i++)
        a->acc_corr_rads[i] = 0.0f;
    sum_corrections(a);
    return FLIGHT_OK;
}

/* Re-zero the reference here, and the barometer readings summed but not yet used. */
void flight_altest_zero(flight_altest_t *e)
{
    e->ref_m += e->alt_m;
    e->baro_sum_m -= e->alt_m * (float)e->baro_n;
    e->alt_m = 0.0f;
    e->climb_ms = 0.0f;
}

void flight_estimate(flight_t *f, const flight_sensors_t *s, float dt_s,
                     flight_estimate_t *est)
{
    const flight_params_t *p = &f->params;
    flight_ahrs_t *a = &f->ahrs;
    if (!a->initialised)
        ahrs_init(a, p, s);
    else if (dt_s > 0.0f)
        ahrs_update(a, p, !f->sup.armed, s, dt_s);
    const float *m = a->dcm;
    for (int i = 0; i < 4; i++)
        est->q[i] = a->q[i];
    est->roll_rad = flight_atan2f(m[R21], m[R22]);
    est->pitch_rad = -flight_asinf(m[R20]);
    if ((a->slot & 3u) == SLOT_NORM + 1u || dt_s <= 0.0f) {
        a->yaw_rad = flight_atan2f(m[R10], m[R00]);
    } else {
        /* yaw rate = (q sin roll + r cos roll) / cos pitch = (q R21 + r R22) / cos^2
         * pitch; cos^2 pitch ~ 1 over the three frames to the next exact value */
        float q_rads = s->gyro_rads[1] + a->corr_rads[1];
        float r_rads = s->gyro_rads[2] + a->corr_rads[2];
        float yaw_rate = q_rads * m[R21] + r_rads * m[R22];
        a->yaw_rad = flight_wrap_pi(a->yaw_rad + yaw_rate * dt_s);
    }
    est->yaw_rad = a->yaw_rad;
    for (int i = 0; i < 3; i++) {
        est->rate_rads[i] = s->gyro_rads[i] - a->gyro_bias[i];
        est->down_body[i] = m[R20 + i];
    }
    /* the altitude filter on the odd slots (the AHRS has just counted this frame), on
     * the mean of the barometer readings since it last ran */
    flight_altest_t *e = &f->alt;
    est->alt_dt_s = 0.0f;
    if (!e->initialised) {
        e->ref_m = s->baro_alt_m;
        e->initialised = true; /* the rest is as flight_init left it: zero */
    } else {
        e->pending_dt_s += dt_s;
        e->baro_sum_m += s->baro_alt_m - e->ref_m;
        for (int i = 0; i < 3; i++)
            e->acc_sum[i] += s->acc_ms2[i];
        e->baro_n++;
        if ((a->slot & 3u) == 0u && e->pending_dt_s > 0.0f) {
            float k = e->baro_n == 4 ? 0.25f : 1.0f / (float)e->baro_n, acc[3];
            for (int i = 0; i < 3; i++) {
                acc[i] = k * e->acc_sum[i];
                e->acc_sum[i] = 0.0f;
            }
            est->alt_dt_s = e->pending_dt_s;
            altest_update(e, p, !f->sup.armed, k * e->baro_sum_m, climb_accel(acc, m),
                          e->pending_dt_s);
            e->pending_dt_s = e->baro_sum_m = 0.0f;
            e->baro_n = 0;
        }
    }
    est->alt_m = f->alt.alt_m;
    est->climb_ms = f->alt.climb_ms;
}
