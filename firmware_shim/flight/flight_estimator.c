/* flight_estimator.c — attitude and altitude from gyro, accelerometer, magnetometer and
 * barometer.
 *
 * Attitude: a Mahony complementary filter on a quaternion. The gyro integrates; the
 * accelerometer pulls the estimated "down" toward the measured one (roll and pitch),
 * the magnetometer pulls the heading toward the field's horizontal direction (yaw only,
 * tilt-compensated by rotating the measured field into the world frame), and an
 * integral term learns the gyro bias. The first frame sets the attitude outright from
 * the accelerometer and the magnetometer, so the filter starts converged.
 *
 * Cost matters on the AVR (a float multiply ~100 cycles, a divide or sqrt several
 * hundred, atan2 a few thousand): the accelerometer is scaled by 1/g instead of
 * normalised, the quaternion is renormalised by one Newton step instead of a sqrt, only
 * the DCM entries that are used are formed, and the only trig per step is the Euler
 * angles the controller and the ATTITUDE report need.
 *
 * Altitude: a third-order complementary filter (altitude, climb rate, accelerometer
 * bias) of the barometer and the vertical specific force, with one time constant
 * INAV_TC_Z (ArduPilot's inertial navigation does the same), so the climb rate is
 * clean enough to damp the altitude loop. */
#include "flight.h"
#include "flight_math.h"

#include <math.h>

/* Accept the accelerometer as a gravity reference only near 1 g. */
#define ACC_MIN2 ((0.5f * FLIGHT_G_MS2) * (0.5f * FLIGHT_G_MS2))
#define ACC_MAX2 ((1.5f * FLIGHT_G_MS2) * (1.5f * FLIGHT_G_MS2))
#define GYRO_BIAS_MAX_RADS 0.2f

typedef struct dcm {
    float r00, r01, r02, r10, r11, r12, r20, r21, r22;
} dcm_t;

static void dcm_from_q(const float q[4], dcm_t *m)
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    float xx = x * x, yy = y * y, zz = z * z;
    float xy = x * y, xz = x * z, yz = y * z, wx = w * x, wy = w * y, wz = w * z;
    m->r00 = 1.0f - 2.0f * (yy + zz);
    m->r01 = 2.0f * (xy - wz);
    m->r02 = 2.0f * (xz + wy);
    m->r10 = 2.0f * (xy + wz);
    m->r11 = 1.0f - 2.0f * (xx + zz);
    m->r12 = 2.0f * (yz - wx);
    m->r20 = 2.0f * (xz - wy);
    m->r21 = 2.0f * (yz + wx);
    m->r22 = 1.0f - 2.0f * (xx + yy);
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

/* Roll and pitch from the measured down, yaw from the field levelled by them. */
static void ahrs_init(flight_ahrs_t *a, const flight_params_t *p, const flight_sensors_t *s)
{
    const float *f = s->acc_ms2, *m = s->mag_ga;
    float roll = atan2f(-f[1], -f[2]);
    float pitch = atan2f(f[0], sqrtf(f[1] * f[1] + f[2] * f[2]));
    float cr = cosf(roll), sr = sinf(roll), cp = cosf(pitch), sp = sinf(pitch);
    float hx = cp * m[0] + sp * (sr * m[1] + cr * m[2]);
    float hy = cr * m[1] - sr * m[2];
    float heading = atan2f(hy, hx); /* a float: avr-libc declares it double */
    float yaw = flight_wrap_pi(p->compass_dec - heading);
    q_from_euler(roll, pitch, yaw, a->q);
    a->gyro_bias[0] = a->gyro_bias[1] = a->gyro_bias[2] = 0.0f;
    a->initialised = true;
}

/* Measured down (-f/g) crossed with estimated down: the rotation that brings the
 * estimate toward the measurement. Zero when the vehicle is accelerating hard. */
static void acc_error(const float f[3], const dcm_t *m, float e[3])
{
    float n2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
    if (n2 < ACC_MIN2 || n2 > ACC_MAX2) {
        e[0] = e[1] = e[2] = 0.0f;
        return;
    }
    float k = -1.0f / FLIGHT_G_MS2;
    float dx = k * f[0], dy = k * f[1], dz = k * f[2];
    e[0] = dy * m->r22 - dz * m->r21;
    e[1] = dz * m->r20 - dx * m->r22;
    e[2] = dx * m->r21 - dy * m->r20;
}

/* Heading error about world down, sin of the angle from the measured field's horizontal
 * direction (in world axes) to the declination's. */
static float mag_heading_error(const float mg[3], const dcm_t *m, float dec)
{
    float hx = m->r00 * mg[0] + m->r01 * mg[1] + m->r02 * mg[2];
    float hy = m->r10 * mg[0] + m->r11 * mg[1] + m->r12 * mg[2];
    float h2 = hx * hx + hy * hy;
    if (h2 < 1e-6f)
        return 0.0f;
    /* cos/sin of the declination: small-angle series, exact enough for |dec| < 0.5 rad
     * (0.3 % at 0.5) and free of trig; a larger declination uses the libm call */
    float c, s;
    if (dec > -0.5f && dec < 0.5f) {
        float d2 = dec * dec;
        c = 1.0f - 0.5f * d2 + d2 * d2 * (1.0f / 24.0f);
        s = dec * (1.0f - d2 * (1.0f / 6.0f));
    } else {
        c = cosf(dec);
        s = sinf(dec);
    }
    return (hx * s - hy * c) / sqrtf(h2);
}

static void ahrs_update(flight_ahrs_t *a, const flight_params_t *p,
                        const flight_sensors_t *s, float dt, const dcm_t *m)
{
    float ea[3], corr[3], w[3];
    acc_error(s->acc_ms2, m, ea);
    float ez = p->ahrs_mag_kp > 0.0f ? mag_heading_error(s->mag_ga, m, p->compass_dec) : 0.0f;
    for (int i = 0; i < 3; i++) {
        /* a yaw correction about world down is, in body axes, along the down vector */
        float down_i = i == 0 ? m->r20 : (i == 1 ? m->r21 : m->r22);
        float e_i = ea[i] + ez * down_i;
        a->gyro_bias[i] = flight_clampf(a->gyro_bias[i] - p->ahrs_ki * e_i * dt,
                                        -GYRO_BIAS_MAX_RADS, GYRO_BIAS_MAX_RADS);
        corr[i] = p->ahrs_kp * ea[i] + p->ahrs_mag_kp * ez * down_i;
        w[i] = s->gyro_rads[i] - a->gyro_bias[i] + corr[i];
    }
    float *q = a->q, h = 0.5f * dt;
    float q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
    q[0] = q0 + h * (-q1 * w[0] - q2 * w[1] - q3 * w[2]);
    q[1] = q1 + h * (q0 * w[0] + q2 * w[2] - q3 * w[1]);
    q[2] = q2 + h * (q0 * w[1] - q1 * w[2] + q3 * w[0]);
    q[3] = q3 + h * (q0 * w[2] + q1 * w[1] - q2 * w[0]);
    /* one Newton step toward |q| = 1: the norm is off by O(dt^2) a step */
    float n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    float k = 1.5f - 0.5f * n2;
    for (int i = 0; i < 4; i++)
        q[i] *= k;
}

/* Vertical acceleration, up-positive: specific force rotated to world down, plus g. */
static float climb_accel(const float f[3], const dcm_t *m)
{
    return -(m->r20 * f[0] + m->r21 * f[1] + m->r22 * f[2]) - FLIGHT_G_MS2;
}

static void altest_update(flight_altest_t *e, const flight_params_t *p,
                          const flight_sensors_t *s, float acc_up, float dt)
{
    if (!e->initialised) {
        e->ref_m = s->baro_alt_m;
        e->alt_m = e->climb_ms = e->acc_bias_ms2 = 0.0f;
        e->initialised = true;
        return;
    }
    /* gains of the third-order filter with all three poles at -1/tc */
    float k1 = 3.0f / p->inav_tc_z;
    float k2 = k1 * k1 * (1.0f / 3.0f);
    float k3 = k2 * k1 * (1.0f / 9.0f);
    float err = (s->baro_alt_m - e->ref_m) - e->alt_m;
    e->acc_bias_ms2 += k3 * err * dt;
    float a = acc_up + e->acc_bias_ms2;
    e->alt_m += (e->climb_ms + 0.5f * a * dt + k1 * err) * dt;
    e->climb_ms += (a + k2 * err) * dt;
}

void flight_estimate(flight_t *f, const flight_sensors_t *s, float dt_s,
                     flight_estimate_t *est)
{
    const flight_params_t *p = &f->params;
    dcm_t m;
    if (!f->ahrs.initialised) {
        ahrs_init(&f->ahrs, p, s);
    } else if (dt_s > 0.0f) {
        dcm_from_q(f->ahrs.q, &m);
        ahrs_update(&f->ahrs, p, s, dt_s, &m);
    }
    dcm_from_q(f->ahrs.q, &m);
    for (int i = 0; i < 4; i++)
        est->q[i] = f->ahrs.q[i];
    est->roll_rad = atan2f(m.r21, m.r22);
    est->pitch_rad = -asinf(flight_clampf(m.r20, -1.0f, 1.0f));
    est->yaw_rad = atan2f(m.r10, m.r00);
    for (int i = 0; i < 3; i++)
        est->rate_rads[i] = s->gyro_rads[i] - f->ahrs.gyro_bias[i];
    est->down_body[0] = m.r20;
    est->down_body[1] = m.r21;
    est->down_body[2] = m.r22;
    altest_update(&f->alt, p, s, climb_accel(s->acc_ms2, &m), dt_s);
    est->alt_m = f->alt.alt_m;
    est->climb_ms = f->alt.climb_ms;
}
