/* test_flight.c — the flight code's pieces alone: parameter table, mixer signs and
 * order, estimator convergence and tracking, rate PID behaviour, arming, failsafe,
 * motor test. The closed loop on the x525 plant is test_flight_closed_loop.c. */
#include "check.h"
#include "flight/flight.h"

#include <string.h>

#define DEG (3.14159265358979 / 180.0)
#define G 9.80665
#define DT_US 4000u /* 250 Hz */

/* ---- a truth attitude in double, to synthesise consistent sensor frames ---------- */

typedef struct truth {
    double q[4];         /* body to NED */
    double mag_ned[3];   /* gauss */
    double alt_m, climb_ms, climb_acc_ms2;
    uint64_t t_us;
} truth_t;

static void q_mul(const double a[4], const double b[4], double o[4])
{
    o[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    o[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    o[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    o[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

static void q_euler(double roll, double pitch, double yaw, double q[4])
{
    double cr = cos(roll / 2), sr = sin(roll / 2), cp = cos(pitch / 2);
    double sp = sin(pitch / 2), cy = cos(yaw / 2), sy = sin(yaw / 2);
    q[0] = cr * cp * cy + sr * sp * sy;
    q[1] = sr * cp * cy - cr * sp * sy;
    q[2] = cr * sp * cy + sr * cp * sy;
    q[3] = cr * cp * sy - sr * sp * cy;
}

/* v_body = R^T v_world */
static void to_body(const double q[4], const double v[3], double o[3])
{
    double qc[4] = {q[0], -q[1], -q[2], -q[3]}, vq[4] = {0, v[0], v[1], v[2]}, t[4], r[4];
    q_mul(qc, vq, t);
    q_mul(t, q, r);
    o[0] = r[1];
    o[1] = r[2];
    o[2] = r[3];
}

static void truth_euler(const truth_t *t, double *roll, double *pitch, double *yaw)
{
    const double *q = t->q;
    *roll = atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] * q[1] + q[2] * q[2]));
    *pitch = asin(2 * (q[0] * q[2] - q[3] * q[1]));
    *yaw = atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
}

static void truth_init(truth_t *t, double roll, double pitch, double yaw)
{
    memset(t, 0, sizeof *t);
    q_euler(roll, pitch, yaw, t->q);
    /* the default home's field (San Juan, PR), whose declination COMPASS_DEC defaults
     * to */
    t->mag_ned[0] = 0.26445;
    t->mag_ned[1] = -0.06474;
    t->mag_ned[2] = 0.23821;
    t->alt_m = 12.0; /* baro datum need not be zero */
    t->t_us = 1000000;
}

/* Advance the truth by dt at body rate w (exact rotation), fill the frame. */
static void truth_step(truth_t *t, const double w[3], double dt, flight_sensors_t *s)
{
    double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (n > 0) {
        double h = n * dt / 2, k = sin(h) / n;
        double dq[4] = {cos(h), w[0] * k, w[1] * k, w[2] * k}, o[4];
        q_mul(t->q, dq, o);
        memcpy(t->q, o, sizeof o);
    }
    t->climb_ms += t->climb_acc_ms2 * dt;
    t->alt_m += t->climb_ms * dt;
    t->t_us += (uint64_t)(dt * 1e6 + 0.5);
    double sf_ned[3] = {0, 0, -G - t->climb_acc_ms2}, b[3];
    s->time_us = t->t_us;
    to_body(t->q, sf_ned, b);
    for (int i = 0; i < 3; i++)
        s->acc_ms2[i] = (float)b[i];
    to_body(t->q, t->mag_ned, b);
    for (int i = 0; i < 3; i++) {
        s->mag_ga[i] = (float)b[i];
        s->gyro_rads[i] = (float)w[i];
    }
    s->baro_alt_m = (float)t->alt_m;
    s->pressure_hpa = 1013.25f;
}

static const flight_setpoint_t hold_level = {0, 0, 0, 0, 0.0f, false};

/* Steps n frames at rest (or at rate w) with a tick after each. */
static void run(flight_t *f, truth_t *t, const double w[3], int n, flight_output_t *out)
{
    flight_sensors_t s;
    for (int i = 0; i < n; i++) {
        truth_step(t, w, DT_US * 1e-6, &s);
        flight_step(f, &s, &hold_level, out);
        flight_tick(f, (uint32_t)t->t_us, out);
    }
}

static const double still[3] = {0, 0, 0};

/* ---- parameters -------------------------------------------------------------------- */

static void test_params(void)
{
    flight_t f;
    flight_init(&f);
    int n = flight_param_count();
    CHECK(n >= 30, "%d parameters", n);
    flight_param_info_t a, b;
    for (int i = 0; i < n; i++) {
        CHECK(flight_param_info(i, &a), "info %d", i);
        CHECK(strlen(a.name) > 0 && strlen(a.name) <= 16, "name '%s' fits param_id", a.name);
        CHECK(a.min <= a.def && a.def <= a.max, "%s default %g in [%g, %g]", a.name,
              (double)a.def, (double)a.min, (double)a.max);
        float v = -1.0f;
        CHECK(flight_param_get(&f, i, &v) == FLIGHT_PARAM_OK && v == a.def,
              "%s starts at its default (%g)", a.name, (double)v);
        CHECK(flight_param_find(a.name) == i, "%s found at its index", a.name);
        for (int j = 0; j < i; j++) {
            flight_param_info(j, &b);
            CHECK(strcmp(a.name, b.name) != 0, "%s is unique", a.name);
        }
    }
    CHECK(!flight_param_info(n, &a) && !flight_param_info(-1, &a), "info out of range");
    CHECK(flight_param_find("NO_SUCH_PARAM") == -1, "unknown name");
    CHECK(flight_param_find("ATC_RAT_RLL") == -1, "a prefix is not a match");
    CHECK(flight_param_find(NULL) == -1, "NULL name");

    /* a MAVLink param_id of exactly 16 bytes, no NUL, followed by junk */
    char id[20];
    memset(id, 'X', sizeof id);
    memcpy(id, "ATC_RATE_RP_MAX", 15);
    id[15] = '\0';
    CHECK(flight_param_find(id) >= 0, "15-char name in a 16-byte field");

    float v;
    int i = flight_param_find("ATC_RAT_RLL_P");
    CHECK(flight_param_set(&f, i, 0.05f) == FLIGHT_PARAM_OK, "set in range");
    CHECK(f.params.rate_p[0] == 0.05f, "set reaches the struct");
    CHECK(flight_param_get_by_name(&f, "ATC_RAT_RLL_P", &v) == FLIGHT_PARAM_OK && v == 0.05f,
          "get by name after set");
    CHECK(flight_param_set(&f, i, 5.0f) == FLIGHT_PARAM_OUT_OF_RANGE, "above max");
    CHECK(flight_param_set(&f, i, -0.1f) == FLIGHT_PARAM_OUT_OF_RANGE, "below min");
    CHECK(flight_param_set(&f, i, NAN) == FLIGHT_PARAM_NOT_FINITE, "NaN");
    CHECK(flight_param_set(&f, i, INFINITY) == FLIGHT_PARAM_NOT_FINITE, "inf");
    CHECK(f.params.rate_p[0] == 0.05f, "rejected sets leave the value");
    CHECK(flight_param_set(&f, n, 1.0f) == FLIGHT_PARAM_UNKNOWN, "index out of range");
    CHECK(flight_param_set_by_name(&f, "NOPE", 1.0f) == FLIGHT_PARAM_UNKNOWN, "bad name");
    CHECK(flight_param_get_by_name(&f, "NOPE", &v) == FLIGHT_PARAM_UNKNOWN, "bad name get");

    CHECK(flight_param_set_by_name(&f, "MOT_PWM_MIN", 1950.0f) == FLIGHT_PARAM_OUT_OF_RANGE,
          "PWM_MIN range");
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_MAX", 1600.0f) == FLIGHT_PARAM_OK, "PWM_MAX");
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_CEIL", 1050.0f) == FLIGHT_PARAM_INCONSISTENT,
          "ceiling below idle refused");
    f.params.pwm_max = 1500.0f;
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_MIN", 1500.0f) == FLIGHT_PARAM_INCONSISTENT,
          "min must stay below max");
    CHECK(f.params.pwm_min == 1100.0f, "inconsistent set changes nothing");
    CHECK(strlen(flight_param_result_str(FLIGHT_PARAM_OUT_OF_RANGE)) > 0, "result text");
}

/* ---- mixer ---------------------------------------------------------------------------- */

static void mix(const flight_params_t *p, float t, float r, float pi, float y,
                flight_motors_t *m)
{
    flight_command_t c = {t, r, pi, y};
    flight_mix(p, &c, m);
}

static void test_mixer(void)
{
    flight_params_t p;
    flight_params_default(&p);
    flight_motors_t m;
    mix(&p, 0.5f, 0, 0, 0, &m);
    for (int i = 0; i < 4; i++)
        CHECK(m.pwm_us[i] == 1500, "half thrust is 1500 on M%d (%u)", i + 1, m.pwm_us[i]);
    /* roll right (positive): left motors M2 (rear-left), M3 (front-left) up */
    mix(&p, 0.5f, 0.1f, 0, 0, &m);
    CHECK(m.pwm_us[1] == 1580 && m.pwm_us[2] == 1580, "roll+: left up %u %u", m.pwm_us[1], m.pwm_us[2]);
    CHECK(m.pwm_us[0] == 1420 && m.pwm_us[3] == 1420, "roll+: right down %u %u", m.pwm_us[0], m.pwm_us[3]);
    /* pitch up: front motors M1, M3 up */
    mix(&p, 0.5f, 0, 0.1f, 0, &m);
    CHECK(m.pwm_us[0] == 1580 && m.pwm_us[2] == 1580, "pitch+: front up");
    CHECK(m.pwm_us[1] == 1420 && m.pwm_us[3] == 1420, "pitch+: rear down");
    /* yaw right: the CCW motors M1, M2 up */
    mix(&p, 0.5f, 0, 0, 0.1f, &m);
    CHECK(m.pwm_us[0] == 1580 && m.pwm_us[1] == 1580, "yaw+: CCW up");
    CHECK(m.pwm_us[2] == 1420 && m.pwm_us[3] == 1420, "yaw+: CW down");
    /* zero thrust idles whatever the torques */
    mix(&p, 0.0f, 0.3f, -0.2f, 0.1f, &m);
    for (int i = 0; i < 4; i++)
        CHECK(m.pwm_us[i] == 1100, "zero thrust idles M%d (%u)", i + 1, m.pwm_us[i]);
    /* near full thrust the roll differential survives: thrust gives way */
    mix(&p, 0.98f, 0.1f, 0, 0, &m);
    CHECK(m.pwm_us[1] == 1900 && m.pwm_us[0] == 1740, "roll kept at the top: %u %u",
          m.pwm_us[1], m.pwm_us[0]);
    /* roll and pitch win over yaw */
    mix(&p, 0.5f, 0.25f, 0.25f, 0.3f, &m);
    CHECK(m.pwm_us[2] == 1900 && m.pwm_us[3] == 1100, "rp span fills the range: %u %u",
          m.pwm_us[2], m.pwm_us[3]);
    CHECK(m.pwm_us[0] == 1500 && m.pwm_us[1] == 1500, "yaw dropped: %u %u", m.pwm_us[0],
          m.pwm_us[1]);
    /* the mixer stays within MOT_PWM_MIN..MAX; the ceiling is the supervisor's
     * (test_supervisor), so a lowered one caps without a new mix */
    mix(&p, 1.0f, 1.0f, 1.0f, 1.0f, &m);
    for (int i = 0; i < 4; i++)
        CHECK(m.pwm_us[i] >= 1100 && m.pwm_us[i] <= 1900, "full demand in range on M%d (%u)",
              i + 1, m.pwm_us[i]);
}

/* ---- estimator -------------------------------------------------------------------- */

static double est_err_deg(const flight_output_t *o, const truth_t *t, int axis)
{
    double r, p, y;
    truth_euler(t, &r, &p, &y);
    double e = axis == 0 ? o->est_roll_rad - r : axis == 1 ? o->est_pitch_rad - p
                                                           : o->est_yaw_rad - y;
    if (e > 3.14159265358979) e -= 2 * 3.14159265358979;
    if (e < -3.14159265358979) e += 2 * 3.14159265358979;
    return e / DEG;
}

static void test_estimator(void)
{
    flight_t f;
    flight_output_t o;
    truth_t t;

    /* first frame sets the attitude, tilted and turned */
    flight_init(&f);
    truth_init(&t, 8 * DEG, -5 * DEG, 30 * DEG);
    run(&f, &t, still, 1, &o);
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.05, "first-frame attitude (deg)");

    /* at rest from a wrong start: 20 deg roll, 15 deg pitch, 40 deg yaw off */
    double wrong[4];
    q_euler(20 * DEG, 15 * DEG, 70 * DEG, wrong);
    for (int i = 0; i < 4; i++)
        f.ahrs.q[i] = (float)wrong[i];
    run(&f, &t, still, 250 * 10, &o);
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.1, "converged at rest after 10 s (deg)");
    for (int k = 0; k < 3; k++)
        CHECK_NEAR(f.ahrs.gyro_bias[k], 0, 1e-3, "no bias left from the transient");

    /* tracking a constant yaw rate, and a roll rate through +-30 deg, from a fresh start
     * (on the ground gains: the accelerometer is right here, the vehicle is not
     * accelerating) */
    flight_init(&f);
    truth_init(&t, 0, 0, 0);
    double yaw_rate[3] = {0, 0, 0.8};
    run(&f, &t, yaw_rate, 250 * 5, &o);
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.5, "tracks 0.8 rad/s yaw (deg)");
    double roll_rate[3] = {0.5, 0, 0};
    run(&f, &t, roll_rate, 250, &o); /* to +28.6 deg */
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.5, "tracks 0.5 rad/s roll (deg)");
    roll_rate[0] = -0.5;
    run(&f, &t, roll_rate, 250, &o);
    CHECK_NEAR(o.est_rate_rads[0], -0.5, 0.01, "rate out");
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.5, "back to level (deg)");

    /* a gyro bias is learned: 0.02 rad/s on every axis, 60 s at rest */
    flight_init(&f);
    truth_init(&t, 0, 0, -100 * DEG);
    flight_sensors_t s;
    for (int i = 0; i < 250 * 60; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        for (int k = 0; k < 3; k++)
            s.gyro_rads[k] += 0.02f;
        flight_step(&f, &s, &hold_level, &o);
    }
    for (int k = 0; k < 3; k++)
        CHECK_NEAR(f.ahrs.gyro_bias[k], 0.02, 0.002, "gyro bias learned");
    for (int a = 0; a < 3; a++)
        CHECK_NEAR(est_err_deg(&o, &t, a), 0, 0.2, "attitude with gyro bias (deg)");
    CHECK_NEAR(o.est_rate_rads[2], 0, 0.002, "bias removed from the rate out");

    /* altitude: datum removed; armed (the flight filter), a climb at 1 m/s tracked with
     * its rate */
    flight_init(&f);
    truth_init(&t, 0, 0, 0);
    run(&f, &t, still, 250, &o);
    CHECK_NEAR(o.est_alt_m, 0, 1e-4, "starts at the ground reference");
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "armed for the climb");
    double alt0 = t.alt_m;
    t.climb_acc_ms2 = 1.0;
    run(&f, &t, still, 250, &o);
    t.climb_acc_ms2 = 0.0;
    run(&f, &t, still, 250 * 3, &o);
    CHECK_NEAR(o.est_climb_ms, 1.0, 0.02, "climb rate (m/s)");
    CHECK_NEAR(o.est_alt_m, t.alt_m - alt0, 0.02, "altitude while climbing (m)");
    /* a biased accelerometer: on the ground the bias is learned outright... */
    flight_init(&f);
    truth_init(&t, 0, 0, 0);
    for (int i = 0; i < 250 * 5; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        s.acc_ms2[2] += 0.3f;
        flight_step(&f, &s, &hold_level, &o);
        flight_tick(&f, (uint32_t)t.t_us, &o);
    }
    CHECK_NEAR(f.alt.acc_bias_ms2, 0.3, 0.005, "accelerometer bias learned on the ground");
    CHECK_NEAR(o.est_climb_ms, 0, 1e-6, "no climb on the ground");
    /* ...and in flight the barometer takes over: a bias that appears after arming */
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "armed");
    for (int i = 0; i < 250 * 30; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        s.acc_ms2[2] += 0.5f;
        flight_step(&f, &s, &hold_level, &o);
        flight_tick(&f, (uint32_t)t.t_us, &o);
    }
    CHECK_NEAR(o.est_alt_m, 0, 0.01, "accelerometer bias does not drift altitude");
    CHECK_NEAR(o.est_climb_ms, 0, 0.01, "nor the climb rate");
}

/* ---- rate PID and the controller --------------------------------------------------- */

static void test_control(void)
{
    flight_t f;
    flight_init(&f);
    flight_estimate_t e;
    memset(&e, 0, sizeof e);
    e.q[0] = 1.0f;
    e.down_body[2] = 1.0f;
    flight_setpoint_t sp = {0, 0, 0, 0, 0.5f, false};
    flight_command_t c;
    const float dt = 0.004f;

    /* disarmed: the integrator holds at zero, P acts (once the D term has decayed) */
    e.rate_rads[0] = -0.1f;
    for (int i = 0; i < 250; i++)
        flight_control(&f, &e, &sp, dt, &c);
    CHECK_NEAR(c.roll, f.params.rate_p[0] * 0.1f, 1e-6, "P term on the rate error");
    CHECK(f.ctrl.rate[0].integ == 0.0f, "no integration while disarmed");
    CHECK_NEAR(c.thrust, 0.5, 1e-6, "collective passes through");

    /* armed: a constant error integrates at I x err, up to IMAX */
    f.sup.armed = true;
    for (int i = 0; i < 250; i++)
        flight_control(&f, &e, &sp, dt, &c);
    CHECK_NEAR(f.ctrl.rate[0].integ, f.params.rate_i[0] * 0.1 * 1.0, 1e-4, "I after 1 s");
    e.rate_rads[0] = -3.0f;
    for (int i = 0; i < 250 * 20; i++)
        flight_control(&f, &e, &sp, dt, &c);
    CHECK_NEAR(f.ctrl.rate[0].integ, f.params.rate_imax, 1e-6, "I clamps at IMAX");
    /* thrust at zero (landed) resets it */
    sp.thrust = 0.0f;
    flight_control(&f, &e, &sp, dt, &c);
    CHECK(f.ctrl.rate[0].integ == 0.0f, "landed resets I");

    /* a setpoint step does not kick the derivative; a measured change does */
    flight_init(&f);
    f.sup.armed = true;
    f.params.rate_i[0] = 0.0f;
    sp.thrust = 0.5f;
    e.rate_rads[0] = 0.0f;
    flight_control(&f, &e, &sp, dt, &c);
    sp.roll_rad = 0.1f;
    flight_control(&f, &e, &sp, dt, &c);
    float want_p = f.params.rate_p[0] * f.params.ang_p[0] * 0.1f;
    CHECK_NEAR(c.roll, want_p, 1e-6, "angle step: P of the rate demand only");
    e.rate_rads[0] = 0.04f; /* +10 rad/s^2 over one step */
    flight_control(&f, &e, &sp, dt, &c);
    float p_term = f.params.rate_p[0] * (f.params.ang_p[0] * 0.1f - 0.04f);
    CHECK(c.roll < p_term, "measured acceleration damps (D on measurement): %g < %g",
          (double)c.roll, (double)p_term);
    /* rate demand limits */
    sp.roll_rad = 3.0f;
    e.rate_rads[0] = 0.0f;
    f.params.rate_d[0] = 0.0f;
    flight_control(&f, &e, &sp, dt, &c);
    CHECK_NEAR(c.roll, f.params.rate_p[0] * f.params.rate_rp_max, 1e-6, "rate demand limited");
    /* yaw error wraps the short way */
    sp.roll_rad = 0.0f;
    sp.yaw_rad = 3.0f;
    e.yaw_rad = -3.0f; /* 0.28 rad to the left */
    flight_control(&f, &e, &sp, dt, &c);
    CHECK(c.yaw < 0.0f, "yaw wraps the short way (%g)", (double)c.yaw);

    /* altitude hold: below the setpoint climbs, above sinks, level at hover */
    flight_init(&f);
    f.sup.armed = true;
    memset(&e, 0, sizeof e);
    e.q[0] = 1.0f;
    e.down_body[2] = 1.0f;
    e.alt_dt_s = dt; /* a frame on which the altitude estimate advanced */
    flight_setpoint_t ah = {0, 0, 0, 1.0f, 0, true};
    e.alt_m = 1.0f;
    flight_control(&f, &e, &ah, dt, &c);
    CHECK_NEAR(c.thrust, f.params.thst_hover, 1e-6, "at the setpoint: hover thrust");
    e.alt_m = 0.0f;
    flight_control(&f, &e, &ah, dt, &c);
    CHECK(c.thrust > f.params.thst_hover, "below: more thrust (%g)", (double)c.thrust);
    e.alt_m = 2.0f;
    flight_init(&f);
    f.sup.armed = true;
    flight_control(&f, &e, &ah, dt, &c);
    CHECK(c.thrust < f.params.thst_hover, "above: less thrust (%g)", (double)c.thrust);
    e.alt_m = 1.0f;
    e.climb_ms = 0.5f;
    flight_init(&f);
    f.sup.armed = true;
    flight_control(&f, &e, &ah, dt, &c);
    CHECK(c.thrust < f.params.thst_hover, "climbing: damped (%g)", (double)c.thrust);
    e.climb_ms = 0.0f;
    e.down_body[2] = 0.9f; /* tilted ~26 deg */
    e.alt_dt_s = dt;
    flight_init(&f);
    f.sup.armed = true;
    flight_control(&f, &e, &ah, dt, &c);
    CHECK_NEAR(c.thrust, f.params.thst_hover * 1.1f, 1e-5, "tilt compensation");
}

/* ---- arming, failsafe, motor test ------------------------------------------------- */

static void test_supervisor(void)
{
    flight_t f;
    flight_output_t o;
    truth_t t;
    flight_sensors_t s;

    flight_init(&f);
    CHECK(flight_arm(&f, 0) == FLIGHT_ERR_NOT_READY, "no frame yet");
    truth_init(&t, 0, 0, 0);
    run(&f, &t, still, 2, &o);
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_ERR_NO_SENSORS, "2 frames is not a stream");
    CHECK(!o.armed, "still disarmed");
    for (int i = 0; i < 4; i++)
        CHECK(o.pwm_us[i] == 1000, "disarmed output 1000 (%u)", o.pwm_us[i]);
    /* frames stepped but never ticked do not count: the stamp is the caller's clock */
    for (int i = 0; i < 10; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        flight_step(&f, &s, &hold_level, &o);
    }
    /* ...and a stale stream does not arm: 10 frames, ticked 150 ms later */
    flight_tick(&f, (uint32_t)t.t_us, &o);
    CHECK(flight_arm(&f, (uint32_t)t.t_us + 150000u) == FLIGHT_ERR_NO_SENSORS, "stale stream");
    run(&f, &t, still, 10, &o);
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "arms with a stream");
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "arming twice is fine");
    flight_setpoint_t sp = {0, 0, 0, 0, 0.5f, false};
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &sp, &o);
    CHECK(o.armed && !o.failsafe, "armed output");
    for (int i = 0; i < 4; i++)
        CHECK(o.pwm_us[i] >= 1100 && o.pwm_us[i] <= 1900, "armed in range (%u)", o.pwm_us[i]);
    CHECK(o.pwm_us[0] > 1400 && o.pwm_us[0] < 1600, "follows thrust (%u)", o.pwm_us[0]);
    flight_event_t ev = flight_tick(&f, (uint32_t)t.t_us, &o);
    CHECK(ev == FLIGHT_EVENT_NONE && o.armed, "tick with a fresh frame");
    /* MOT_PWM_CEIL caps every armed output, and a lowered one at once: on the next
     * tick, before any new frame is mixed */
    flight_setpoint_t full = {0, 0, 0, 0, 0.95f, false};
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &full, &o);
    CHECK(o.pwm_us[0] > 1700, "near full thrust (%u)", o.pwm_us[0]);
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_CEIL", 1600.0f) == FLIGHT_PARAM_OK, "ceiling 1600");
    flight_tick(&f, (uint32_t)t.t_us, &o);
    for (int i = 0; i < 4; i++)
        CHECK(o.armed && o.pwm_us[i] <= 1600, "the lowered ceiling caps M%d at once (%u)", i + 1,
              o.pwm_us[i]);
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &full, &o);
    for (int i = 0; i < 4; i++)
        CHECK(o.pwm_us[i] == 1600, "and every new frame's M%d (%u)", i + 1, o.pwm_us[i]);
    flight_param_set_by_name(&f, "MOT_PWM_CEIL", 1900.0f);
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &sp, &o);
    ev = flight_tick(&f, (uint32_t)t.t_us, &o);

    /* the stream stops: not at 100 ms, yes just after */
    uint32_t last = (uint32_t)t.t_us;
    ev = flight_tick(&f, last + 50000u, &o);
    CHECK(ev == FLIGHT_EVENT_NONE && o.armed, "50 ms: still armed");
    ev = flight_tick(&f, last + 100000u, &o);
    CHECK(ev == FLIGHT_EVENT_NONE && o.armed, "100 ms: still armed (the timeout itself)");
    ev = flight_tick(&f, last + 100001u, &o);
    CHECK(ev == FLIGHT_EVENT_FAILSAFE, "failsafe fires after the timeout");
    CHECK(!o.armed && o.failsafe, "disarmed with the flag");
    for (int i = 0; i < 4; i++)
        CHECK(o.pwm_us[i] == 1000, "failsafe output 1000 (%u)", o.pwm_us[i]);
    ev = flight_tick(&f, last + 200000u, &o);
    CHECK(ev == FLIGHT_EVENT_NONE && o.failsafe, "fires once, flag latched");
    /* the stream comes back: still disarmed, the flag until the next arm */
    t.t_us += 200000u;
    run(&f, &t, still, 10, &o);
    CHECK(!o.armed && o.failsafe, "no re-arm by itself");
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "re-arm");
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &sp, &o);
    CHECK(o.armed && !o.failsafe, "arming clears the flag");

    /* a longer timeout by parameter */
    flight_param_set_by_name(&f, "FS_TIMEOUT_MS", 500.0f);
    flight_tick(&f, (uint32_t)t.t_us, &o);
    last = (uint32_t)t.t_us;
    CHECK(flight_tick(&f, last + 400000u, &o) == FLIGHT_EVENT_NONE, "500 ms timeout: 400 ok");
    CHECK(flight_tick(&f, last + 500001u, &o) == FLIGHT_EVENT_FAILSAFE, "500 ms timeout fires");

    /* a gap in the frames' own time fails safe even if the caller ticks on */
    flight_param_set_by_name(&f, "FS_TIMEOUT_MS", 100.0f);
    run(&f, &t, still, 10, &o);
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "armed again");
    t.t_us += 150000u;
    truth_step(&t, still, DT_US * 1e-6, &s);
    flight_step(&f, &s, &sp, &o);
    CHECK(!o.armed && o.failsafe, "150 ms hole in sensor time fails safe");

    /* disarm */
    run(&f, &t, still, 10, &o);
    flight_arm(&f, (uint32_t)t.t_us);
    flight_disarm(&f);
    flight_tick(&f, (uint32_t)t.t_us, &o);
    CHECK(!o.armed && o.pwm_us[2] == 1000, "disarm drops outputs");

    /* motor test */
    CHECK(flight_motor_test(&f, 0, 1300, 500, (uint32_t)t.t_us) == FLIGHT_ERR_BAD_MOTOR, "motor 0");
    CHECK(flight_motor_test(&f, 5, 1300, 500, (uint32_t)t.t_us) == FLIGHT_ERR_BAD_MOTOR, "motor 5");
    CHECK(flight_motor_test(&f, 2, 999, 500, (uint32_t)t.t_us) == FLIGHT_ERR_BAD_PWM, "pwm low");
    CHECK(flight_motor_test(&f, 2, 1950, 500, (uint32_t)t.t_us) == FLIGHT_ERR_BAD_PWM, "pwm above ceiling");
    CHECK(flight_motor_test(&f, 3, 1300, 500, (uint32_t)t.t_us) == FLIGHT_OK, "motor 3 test");
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_ERR_MOTOR_TEST, "no arming during a test");
    uint32_t t0 = (uint32_t)t.t_us;
    run(&f, &t, still, 100, &o); /* 400 ms */
    CHECK(o.motor_test && o.pwm_us[2] == 1300 && o.pwm_us[0] == 1000 && o.pwm_us[1] == 1000 &&
          o.pwm_us[3] == 1000, "motor 3 alone at 1300 (%u %u %u %u)", o.pwm_us[0],
          o.pwm_us[1], o.pwm_us[2], o.pwm_us[3]);
    ev = FLIGHT_EVENT_NONE;
    int frames = 0;
    while (ev == FLIGHT_EVENT_NONE && frames < 100) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        flight_step(&f, &s, &hold_level, &o);
        ev = flight_tick(&f, (uint32_t)t.t_us, &o);
        frames++;
    }
    CHECK(ev == FLIGHT_EVENT_MOTOR_TEST_END, "test ends");
    CHECK((uint32_t)t.t_us - t0 >= 500000u && (uint32_t)t.t_us - t0 < 504001u,
          "after its 500 ms (%u us)", (uint32_t)t.t_us - t0);
    CHECK(!o.motor_test && o.pwm_us[2] == 1000, "output back to 1000");
    /* MOT_PWM_CEIL lowered during a test caps it from the next tick on, and raising it
     * again does not bring the old pulse back */
    CHECK(flight_motor_test(&f, 4, 1800, 5000, (uint32_t)t.t_us) == FLIGHT_OK, "test at 1800");
    run(&f, &t, still, 2, &o);
    CHECK(o.pwm_us[3] == 1800, "1800 on motor 4 (%u)", o.pwm_us[3]);
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_CEIL", 1400.5f) == FLIGHT_PARAM_OK, "ceiling 1400.5");
    flight_tick(&f, (uint32_t)t.t_us, &o);
    CHECK(o.motor_test && o.pwm_us[3] == 1400, "the lowered ceiling caps the test at once (%u)", o.pwm_us[3]);
    run(&f, &t, still, 5, &o);
    CHECK(o.motor_test && o.pwm_us[3] == 1400, "and on every frame (%u)", o.pwm_us[3]);
    CHECK(flight_param_set_by_name(&f, "MOT_PWM_CEIL", 1900.0f) == FLIGHT_PARAM_OK, "ceiling 1900");
    run(&f, &t, still, 2, &o);
    CHECK(o.pwm_us[3] == 1400, "raised again, the test stays capped (%u)", o.pwm_us[3]);
    flight_disarm(&f);
    flight_tick(&f, (uint32_t)t.t_us, &o);
    /* a test stops when the stream does, and says that is why */
    CHECK(flight_motor_test(&f, 1, 1200, 5000, (uint32_t)t.t_us) == FLIGHT_OK, "long test");
    ev = flight_tick(&f, (uint32_t)t.t_us + 100001u, &o);
    CHECK(ev == FLIGHT_EVENT_MOTOR_TEST_LOST && o.pwm_us[0] == 1000, "stream loss stops a test (event %d)", ev);
    CHECK(flight_motor_test(&f, 1, 1200, 500, (uint32_t)t.t_us + 100001u) == FLIGHT_ERR_NO_SENSORS,
          "no test without a stream");
    run(&f, &t, still, 10, &o);
    flight_arm(&f, (uint32_t)t.t_us);
    CHECK(flight_motor_test(&f, 1, 1200, 500, (uint32_t)t.t_us) == FLIGHT_ERR_ARMED, "not armed");
    CHECK(strlen(flight_result_str(FLIGHT_ERR_NO_SENSORS)) > 0, "reason text");
}

/* A stream that stopped is forgotten once lost: the stamps are 32-bit µs, and 2^32 µs
 * (71.6 min) later the last ones looked fresh again, for the arming check and the motor
 * test alike (armed at 1100 µs with no stream at all). */
static void test_stamp_wrap(void)
{
    flight_t f;
    flight_output_t o;
    truth_t t;
    flight_init(&f);
    truth_init(&t, 0, 0, 0);
    run(&f, &t, still, 20, &o);
    uint32_t last_us = (uint32_t)t.t_us;
    flight_tick(&f, last_us + 200000u, &o); /* the board ticks on: the stream is lost */
    uint32_t wrapped_us = last_us + 20000u; /* 2^32 us + 20 ms after the last frame */
    flight_tick(&f, wrapped_us, &o);
    CHECK(flight_arm(&f, wrapped_us) == FLIGHT_ERR_NO_SENSORS && !f.sup.armed,
          "no arming 2^32 us after the stream stopped");
    CHECK(flight_motor_test(&f, 1, 1600, 500, wrapped_us) == FLIGHT_ERR_NO_SENSORS,
          "no motor test then either");
    flight_tick(&f, wrapped_us + 1000u, &o);
    for (int i = 0; i < 4; i++)
        CHECK(o.pwm_us[i] == 1000, "outputs stay 1000 (%u)", o.pwm_us[i]);
}

/* Level calibration: a biased accelerometer reads a tilt while level; calibrating
 * moves that into AHRS_TRIM_X/Y and the estimate reads level from then on. */
static void test_level_calibration(void)
{
    flight_t f;
    flight_output_t o;
    truth_t t;
    flight_sensors_t s;
    flight_init(&f);
    CHECK(flight_calibrate_level(&f) == FLIGHT_ERR_NOT_READY, "no frame yet");
    truth_init(&t, 0, 0, 0.5);
    /* +0.1 m/s^2 on y reads as 0.58 deg of left roll, -0.05 on x as 0.29 deg nose down */
    for (int i = 0; i < 250 * 5; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        s.acc_ms2[1] += 0.1f;
        s.acc_ms2[0] -= 0.05f;
        flight_step(&f, &s, &hold_level, &o);
        flight_tick(&f, (uint32_t)t.t_us, &o);
    }
    double roll_read = atan2(-0.1, G), pitch_read = atan2(-0.05, G);
    CHECK_NEAR(o.est_roll_rad, roll_read, 0.002, "biased accelerometer tilts the estimate");
    CHECK_NEAR(o.est_pitch_rad, pitch_read, 0.002, "in pitch too");
    double yaw_before = o.est_yaw_rad;
    CHECK(flight_calibrate_level(&f) == FLIGHT_OK, "calibrate level");
    float tx, ty;
    flight_param_get_by_name(&f, "AHRS_TRIM_X", &tx);
    flight_param_get_by_name(&f, "AHRS_TRIM_Y", &ty);
    CHECK_NEAR(tx, roll_read, 0.002, "AHRS_TRIM_X holds the roll it read");
    CHECK_NEAR(ty, pitch_read, 0.002, "AHRS_TRIM_Y the pitch");
    CHECK_NEAR(atan2(f.ahrs.dcm[3], f.ahrs.dcm[0]), yaw_before, 1e-4, "yaw kept");
    for (int i = 0; i < 250 * 10; i++) {
        truth_step(&t, still, DT_US * 1e-6, &s);
        s.acc_ms2[1] += 0.1f;
        s.acc_ms2[0] -= 0.05f;
        flight_step(&f, &s, &hold_level, &o);
        flight_tick(&f, (uint32_t)t.t_us, &o);
    }
    CHECK_NEAR(o.est_roll_rad, 0, 2e-4, "level after calibration (roll)");
    CHECK_NEAR(o.est_pitch_rad, 0, 2e-4, "level after calibration (pitch)");
    CHECK_NEAR(o.est_yaw_rad, 0.5, 0.003, "and the heading right");
    /* a fresh start with the trims as parameters (as a board keeps them) reads level at
     * once */
    flight_t g;
    flight_init(&g);
    flight_param_set_by_name(&g, "AHRS_TRIM_X", tx);
    flight_param_set_by_name(&g, "AHRS_TRIM_Y", ty);
    truth_step(&t, still, DT_US * 1e-6, &s);
    s.acc_ms2[1] += 0.1f;
    s.acc_ms2[0] -= 0.05f;
    flight_step(&g, &s, &hold_level, &o);
    CHECK_NEAR(o.est_roll_rad, 0, 2e-4, "first frame with trims: level");
    CHECK_NEAR(o.est_pitch_rad, 0, 2e-4, "first frame with trims: level (pitch)");
    /* never while armed */
    run(&f, &t, still, 10, &o);
    CHECK(flight_arm(&f, (uint32_t)t.t_us) == FLIGHT_OK, "arm");
    CHECK(flight_calibrate_level(&f) == FLIGHT_ERR_ARMED, "no calibration armed");
}

/* A repeated frame (same time_us) integrates nothing. */
static void test_repeat_frame(void)
{
    flight_t f;
    flight_output_t o1, o2;
    truth_t t;
    flight_sensors_t s;
    flight_init(&f);
    truth_init(&t, 0, 0, 0);
    run(&f, &t, still, 50, &o1);
    double w[3] = {0.3, 0, 0};
    truth_step(&t, w, DT_US * 1e-6, &s);
    flight_step(&f, &s, &hold_level, &o1);
    flight_step(&f, &s, &hold_level, &o2);
    CHECK(o1.est_roll_rad == o2.est_roll_rad, "repeat frame: same attitude");
}

/* A frame beyond what a real sensor reads (or NaN) is not flown by flight_step itself
 * (board none has no board to refuse it): the estimate stays what it was, finite, and
 * the next good frames fly on. Each bound is tried just inside and just outside. */
static void test_sensor_ranges(void)
{
    static const struct {
        int field, axis; /* 0 acc, 1 gyro, 2 mag, 3 pressure, 4 alt */
        float value;
        bool ok;
    } cases[] = {
        {1, 0, 1e6f, false}, {1, 0, 3e38f, false}, {1, 1, -2048.0f, false}, {1, 2, 2000.0f, true}, {1, 0, -1500.0f, true},
        {0, 0, 3e38f, false}, {0, 2, -256.0f, false}, {0, 1, 250.0f, true},
        {2, 0, 3e38f, false}, {2, 1, 16.0f, false}, {2, 2, -15.9f, true},
        {3, 0, 2048.0f, false}, {3, 0, 1013.0f, true}, {3, 0, NAN, false},
        {4, 0, 3e38f, false}, {4, 0, 65536.0f, false}, {4, 0, 65000.0f, true},
        {4, 0, -2048.0f, false}, {4, 0, -1500.0f, true}, {4, 0, NAN, false}, {1, 0, INFINITY, false},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        flight_t f;
        flight_output_t o;
        truth_t t;
        flight_sensors_t s;
        flight_init(&f);
        truth_init(&t, 0, 0, 0);
        run(&f, &t, still, 50, &o);
        truth_step(&t, still, DT_US * 1e-6, &s);
        float *v[] = {s.acc_ms2, s.gyro_rads, s.mag_ga, &s.pressure_hpa, &s.baro_alt_m};
        v[cases[i].field][cases[i].axis] = cases[i].value;
        float roll_before = o.est_roll_rad;
        CHECK(flight_sensors_ok(&s) == cases[i].ok, "sensor range case %zu (%g): ok %d", i,
              (double)cases[i].value, cases[i].ok);
        flight_step(&f, &s, &hold_level, &o);
        if (!cases[i].ok)
            CHECK(o.est_roll_rad == roll_before, "sensor range case %zu: not flown", i);
        run(&f, &t, still, 50, &o);
        /* a spin taken (2000 rad/s for a frame) turns the estimate, which the
         * accelerometer brings back in time: finite is what counts */
        CHECK(isfinite(o.est_roll_rad) && isfinite(o.est_pitch_rad) &&
                  (cases[i].ok || fabs(o.est_roll_rad) < 0.05),
              "sensor range case %zu: the estimate stays finite (and level if refused: %g)", i,
              (double)o.est_roll_rad);
    }
}

int main(void)
{
    test_sensor_ranges();
    test_params();
    test_mixer();
    test_estimator();
    test_control();
    test_supervisor();
    test_stamp_wrap();
    test_level_calibration();
    test_repeat_frame();
    return check_summary();
}
