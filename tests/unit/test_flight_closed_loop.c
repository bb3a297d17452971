/* test_flight_closed_loop.c — the flight code flying the x525 plant, default gains.
 *
 * The loop the `none` board runs: the plant (server/plant.c, physics at 1 kHz, motor
 * lag, drag, ground) and its synthetic sensors (server/sensors.c) at 250 Hz, each
 * frame through flight_step() and flight_tick() (and the GPS's vertical speed through
 * flight_gps() at 10 Hz, as board `none` gives it), the PWM back through the ESC curve
 * (airframe_pwm_to_rads) as the rotor command for four 1 ms substeps. Every run
 * streams 2 s disarmed on the ground first (the gyro calibration, as on a real
 * board), arms, takes off in altitude hold to 1 m and settles before any step.
 *
 * The bounds (issue 2 for hover and roll; the others are this file's, also in
 * tests/bench/RESULTS.flight.md), measured on the plant's truth, not on the estimate.
 * A step's response is its change from the truth's mean over the half second before
 * the step; the steady-state error is the mean over the last second of the window.
 *   hover, noise on:    RMS altitude error <= 5 cm over 5..20 s after arming
 *   roll 10 deg step:   noise off: overshoot <= 15 %, into +-2 % within 1.5 s;
 *                       noise on: |steady-state error| <= 0.5 deg
 *   pitch 10 deg step:  the same bounds as roll
 *   yaw 30 deg step:    noise off: overshoot <= 15 %, into +-2 % within 1.5 s;
 *                       noise on: |steady-state error| <= 1 deg, and <= 0.5 deg with
 *                       the biases zero (a body-fixed magnetometer offset, the residual
 *                       hard iron, bends the heading by an amount that itself depends
 *                       on the heading, up to ~1 deg over 30 deg at its 0.005 G sigma)
 *   altitude 1 m step:  noise off: overshoot <= 15 %, into +-2 % (2 cm) within 3 s;
 *                       noise on: |steady-state error| <= 5 cm
 * "Noise on" is server/sensors.c's default model (white noise and a constant bias per
 * run) over N_SEEDS seeds, all of which must pass. The biases tilt the whole flight:
 * the accelerometer's (0.05 m/s^2 sigma) is a 0.3 deg level error no estimator can see
 * without an outside reference, so roll and pitch are also checked as absolute angles
 * (truth against the setpoint itself) with the biases set to zero, and with them after
 * a level calibration (flight_calibrate_level before arming, the vehicle standing
 * level on the ground), where 0.5 deg must hold as well. Last, the same gains at a
 * board's rate and link delay (100 Hz, PWM applied two frames late): stable and within
 * the noise-off bounds. */
#include "check.h"

#include "airframe.h"
#include "flight/flight.h"
#include "plant.h"
#include "sensors.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)
#define PHYSICS_HZ 1000
#define MAX_DELAY 8
#define T_ARM_S 2.0
#define T_STEP_S (T_ARM_S + 6.0)  /* after take-off and settling */
#define N_SEEDS 5

/* The loop's rate and the link's delay: 250 Hz with none is the `none` board; a real
 * or virtual board runs 100 Hz or so and answers a frame or two late. */
typedef struct loop_cfg {
    int rate_hz;
    int delay_frames; /* PWM applied this many frames after the frame it answers */
} loop_cfg_t;

static loop_cfg_t g_loop = {250, 0};

typedef struct sim {
    airframe_t af;
    plant_t p;
    sensors_t *sens;
    flight_t f;
    flight_output_t out;
    flight_setpoint_t sp;
    uint16_t pwm_hist[MAX_DELAY + 1][AIRFRAME_MOTORS];
    long frame;
    bool calibrate_level; /* flight_calibrate_level() just before arming */
    long gps_slot;        /* the 0.1 s of frame time the last GPS fix went in */
} sim_t;

static bool g_calibrate_level;
static bool g_gps = true; /* HIL_GPS's climb rate into flight_gps, as board `none` */

typedef enum noise { NOISE_OFF, NOISE_ON, NOISE_NO_BIAS } noise_t;

static int sim_init(sim_t *s, noise_t noise, uint64_t seed)
{
    char err[256];
    memset(s, 0, sizeof *s);
    if (airframe_load("x525", &s->af, err, sizeof err) != 0) {
        printf("airframe: %s\n", err);
        return -1;
    }
    plant_init(&s->p, &s->af);
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = noise != NOISE_OFF;
    cfg.seed = seed;
    if (noise == NOISE_NO_BIAS) {
        cfg.n.acc_bias_sigma_ms2 = cfg.n.gyro_bias_sigma_rads = 0;
        cfg.n.mag_bias_sigma_ga = cfg.n.baro_bias_sigma_m = 0;
    }
    s->sens = sensors_new(&cfg);
    flight_init(&s->f);
    s->sp.alt_hold = true;
    s->sp.alt_m = 1.0f;
    s->calibrate_level = g_calibrate_level;
    s->gps_slot = -1;
    return s->sens ? 0 : -1;
}

static double sim_t_s(const sim_t *s) { return (double)s->frame / g_loop.rate_hz; }

static void sim_frame(sim_t *s)
{
    sensor_frame_t fr;
    sensors_synth(s->sens, &s->p, &fr);
    flight_sensors_t fs;
    fs.time_us = fr.time_us;
    for (int i = 0; i < 3; i++) {
        fs.acc_ms2[i] = (float)fr.acc_ms2[i];
        fs.gyro_rads[i] = (float)fr.gyro_rads[i];
        fs.mag_ga[i] = (float)fr.mag_ga[i];
    }
    fs.pressure_hpa = (float)fr.abs_pressure_hpa;
    fs.baro_alt_m = (float)fr.pressure_alt_m;
    flight_step(&s->f, &fs, &s->sp, &s->out);
    flight_tick(&s->f, (uint32_t)fr.time_us, &s->out);
    /* GPS as board `none` and the HIL runner give it: the first frame in each 0.1 s of
     * frame time, after that frame, vd in whole cm/s, a 3D fix */
    long gps_slot = (long)(fr.time_us / 100000);
    if (g_gps && gps_slot != s->gps_slot)
        flight_gps(&s->f, (int16_t)lround(fr.vel_ned_ms[2] * 100.0), true);
    s->gps_slot = gps_slot;
    if (!s->f.sup.armed && sim_t_s(s) >= T_ARM_S) {
        if (s->calibrate_level)
            flight_calibrate_level(&s->f);
        flight_arm(&s->f, (uint32_t)fr.time_us);
    }
    /* the answer to this frame reaches the motors delay_frames later */
    memcpy(s->pwm_hist[s->frame % (MAX_DELAY + 1)], s->out.pwm_us, sizeof s->out.pwm_us);
    long src = s->frame - g_loop.delay_frames;
    const uint16_t *pwm = s->pwm_hist[(src < 0 ? 0 : src) % (MAX_DELAY + 1)];
    double cmd[AIRFRAME_MOTORS];
    for (int i = 0; i < AIRFRAME_MOTORS; i++)
        cmd[i] = airframe_pwm_to_rads(&s->af, pwm[i]);
    int substeps = (PHYSICS_HZ + g_loop.rate_hz - 1) / g_loop.rate_hz;
    for (int k = 0; k < substeps; k++)
        plant_step(&s->p, cmd, 1.0 / ((double)g_loop.rate_hz * substeps));
    s->frame++;
}

static void sim_run_until(sim_t *s, double t_s)
{
    while (sim_t_s(s) < t_s)
        sim_frame(s);
}

static void sim_free(sim_t *s) { sensors_free(s->sens); }

/* ---- step metrics on a recorded response ---------------------------------------- */

typedef struct response {
    double *v;       /* the truth after the step, one per frame */
    int n;
    double start;    /* the truth just before the step */
    double target;   /* where it should end */
} response_t;

typedef struct metrics {
    double overshoot_pct, settle_s, ss_error, rise_s;
} metrics_t;

static metrics_t step_metrics(const response_t *r, double band)
{
    metrics_t m = {0, 0, 0, -1};
    double amp = r->target - r->start, peak = 0;
    int last_out = -1;
    for (int i = 0; i < r->n; i++) {
        double frac = (r->v[i] - r->start) / amp;
        if (frac > peak)
            peak = frac;
        if (m.rise_s < 0 && frac >= 0.9)
            m.rise_s = (double)i / g_loop.rate_hz;
        if (fabs(r->v[i] - r->target) > band)
            last_out = i;
    }
    m.overshoot_pct = peak > 1 ? (peak - 1) * 100 : 0;
    m.settle_s = (double)(last_out + 1) / g_loop.rate_hz;
    double sum = 0;
    int k = g_loop.rate_hz; /* the last second */
    for (int i = r->n - k; i < r->n; i++)
        sum += r->v[i];
    m.ss_error = sum / k - r->target;
    return m;
}

typedef enum axis { AX_ROLL, AX_PITCH, AX_YAW, AX_ALT } axis_t;

static double truth(const sim_t *s, axis_t ax)
{
    double r, p, y;
    plant_euler(&s->p, &r, &p, &y);
    switch (ax) {
    case AX_ROLL: return r;
    case AX_PITCH: return p;
    case AX_YAW: return y;
    case AX_ALT: return plant_alt_m(&s->p);
    }
    return 0;
}

/* Hover, arm, step one setpoint by amount at T_STEP_S, record for dur_s. Measured as
 * a change from the truth before the step, or (absolute) against the setpoint itself,
 * which is zero roll and pitch before the step. */
static metrics_t run_step(axis_t ax, double amount, double dur_s, double band, noise_t noise,
                          uint64_t seed, bool absolute)
{
    sim_t s;
    metrics_t bad = {1e9, 1e9, 1e9, 1e9};
    if (sim_init(&s, noise, seed) != 0)
        return bad;
    sim_run_until(&s, T_STEP_S - 0.5);
    double before = 0;
    int nb = 0;
    while (sim_t_s(&s) < T_STEP_S) {
        sim_frame(&s);
        before += truth(&s, ax);
        nb++;
    }
    response_t r;
    r.n = (int)(dur_s * g_loop.rate_hz);
    r.v = calloc((size_t)r.n, sizeof *r.v);
    double unwrap = 0, prev = truth(&s, ax);
    r.start = absolute ? 0 : before / nb;
    r.target = r.start + amount;
    switch (ax) {
    case AX_ROLL: s.sp.roll_rad = (float)amount; break;
    case AX_PITCH: s.sp.pitch_rad = (float)amount; break;
    case AX_YAW: s.sp.yaw_rad = (float)(s.out.est_yaw_rad + amount); break;
    case AX_ALT: s.sp.alt_m += (float)amount; break;
    }
    for (int i = 0; i < r.n; i++) {
        sim_frame(&s);
        double v = truth(&s, ax);
        if (ax == AX_YAW) { /* unwrap across +-pi */
            if (v - prev > 3.14159) unwrap -= 2 * 3.14159265358979;
            if (v - prev < -3.14159) unwrap += 2 * 3.14159265358979;
            prev = v;
        }
        r.v[i] = v + unwrap;
    }
    metrics_t m = step_metrics(&r, band);
    CHECK(s.out.armed && !s.out.failsafe, "still armed after the step");
    free(r.v);
    sim_free(&s);
    return m;
}

static void test_hover(void)
{
    for (uint64_t seed = 1; seed <= N_SEEDS; seed++) {
        sim_t s;
        if (sim_init(&s, NOISE_ON, seed) != 0) {
            CHECK(0, "sim init");
            return;
        }
        sim_run_until(&s, T_ARM_S + 5.0);
        double sum2 = 0, climb2 = 0, max_tilt = 0;
        long n = 0;
        while (sim_t_s(&s) < T_ARM_S + 20.0) {
            sim_frame(&s);
            double e = plant_alt_m(&s.p) - 1.0, ec = s.out.est_climb_ms + s.p.s.vel_ms[2];
            sum2 += e * e;
            climb2 += ec * ec;
            n++;
            double r, p, y;
            plant_euler(&s.p, &r, &p, &y);
            if (fabs(r) > max_tilt) max_tilt = fabs(r);
            if (fabs(p) > max_tilt) max_tilt = fabs(p);
        }
        double rms = sqrt(sum2 / (double)n);
        printf("hover seed %llu: alt RMS error %.4f m, max tilt %.3f deg, est alt %.3f m, "
               "est climb RMS error %.4f m/s\n", (unsigned long long)seed, rms, max_tilt / DEG,
               (double)s.out.est_alt_m, sqrt(climb2 / (double)n));
        CHECK(rms <= 0.05, "hover seed %llu: RMS altitude error %.4f m <= 0.05",
              (unsigned long long)seed, rms);
        CHECK(max_tilt < 3 * DEG, "hover seed %llu: tilt %.2f deg stays small",
              (unsigned long long)seed, max_tilt / DEG);
        sim_free(&s);
    }
}

static void report(const char *what, metrics_t m, double unit)
{
    printf("%-26s overshoot %5.1f %%  rise %.3f s  settle %.3f s  ss error %+.4f\n", what,
           m.overshoot_pct, m.rise_s, m.settle_s, m.ss_error / unit);
}

static void test_attitude_step(axis_t ax, const char *name)
{
    double amount = 10 * DEG;
    char what[64];
    metrics_t m = run_step(ax, amount, 3.0, 0.02 * amount, NOISE_OFF, 1, true);
    snprintf(what, sizeof what, "%s 10 deg, noise off", name);
    report(what, m, DEG);
    CHECK(m.overshoot_pct <= 15, "%s: overshoot %.1f %% <= 15", name, m.overshoot_pct);
    CHECK(m.settle_s <= 1.5, "%s: settles (2 %%) in %.3f s <= 1.5", name, m.settle_s);
    for (uint64_t seed = 1; seed <= N_SEEDS; seed++) {
        m = run_step(ax, amount, 3.0, 0.02 * amount, NOISE_ON, seed, false);
        snprintf(what, sizeof what, "%s 10 deg, noise %llu", name, (unsigned long long)seed);
        report(what, m, DEG);
        CHECK(fabs(m.ss_error) <= 0.5 * DEG, "%s seed %llu: steady-state error %.3f deg <= 0.5",
              name, (unsigned long long)seed, m.ss_error / DEG);
        m = run_step(ax, amount, 3.0, 0.02 * amount, NOISE_ON, seed, true);
        snprintf(what, sizeof what, "%s absolute, noise %llu", name, (unsigned long long)seed);
        report(what, m, DEG);
        g_calibrate_level = true;
        m = run_step(ax, amount, 3.0, 0.02 * amount, NOISE_ON, seed, true);
        g_calibrate_level = false;
        snprintf(what, sizeof what, "%s absolute, levelled %llu", name, (unsigned long long)seed);
        report(what, m, DEG);
        CHECK(fabs(m.ss_error) <= 0.5 * DEG,
              "%s seed %llu, level calibrated: absolute steady-state error %.3f deg <= 0.5",
              name, (unsigned long long)seed, m.ss_error / DEG);
        m = run_step(ax, amount, 3.0, 0.02 * amount, NOISE_NO_BIAS, seed, true);
        snprintf(what, sizeof what, "%s absolute, no bias %llu", name, (unsigned long long)seed);
        report(what, m, DEG);
        CHECK(fabs(m.ss_error) <= 0.5 * DEG,
              "%s seed %llu, no biases: absolute steady-state error %.3f deg <= 0.5", name,
              (unsigned long long)seed, m.ss_error / DEG);
    }
}

static void test_yaw_step(void)
{
    double amount = 30 * DEG;
    metrics_t m = run_step(AX_YAW, amount, 3.0, 0.02 * amount, NOISE_OFF, 1, false);
    report("yaw 30 deg, noise off", m, DEG);
    CHECK(m.overshoot_pct <= 15, "yaw: overshoot %.1f %% <= 15", m.overshoot_pct);
    CHECK(m.settle_s <= 1.5, "yaw: settles (2 %%) in %.3f s <= 1.5", m.settle_s);
    for (uint64_t seed = 1; seed <= N_SEEDS; seed++) {
        m = run_step(AX_YAW, amount, 3.0, 0.02 * amount, NOISE_ON, seed, false);
        char what[64];
        snprintf(what, sizeof what, "yaw 30 deg, noise %llu", (unsigned long long)seed);
        report(what, m, DEG);
        CHECK(fabs(m.ss_error) <= 1.0 * DEG, "yaw seed %llu: steady-state error %.3f deg <= 1",
              (unsigned long long)seed, m.ss_error / DEG);
        m = run_step(AX_YAW, amount, 3.0, 0.02 * amount, NOISE_NO_BIAS, seed, false);
        snprintf(what, sizeof what, "yaw 30 deg, no bias %llu", (unsigned long long)seed);
        report(what, m, DEG);
        CHECK(fabs(m.ss_error) <= 0.5 * DEG,
              "yaw seed %llu, no biases: steady-state error %.3f deg <= 0.5",
              (unsigned long long)seed, m.ss_error / DEG);
    }
}

static void test_alt_step(void)
{
    metrics_t m = run_step(AX_ALT, 1.0, 6.0, 0.02, NOISE_OFF, 1, false);
    report("altitude +1 m, noise off", m, 1.0);
    CHECK(m.overshoot_pct <= 15, "alt: overshoot %.1f %% <= 15", m.overshoot_pct);
    CHECK(m.settle_s <= 3.0, "alt: settles (2 cm) in %.3f s <= 3", m.settle_s);
    for (uint64_t seed = 1; seed <= N_SEEDS; seed++) {
        m = run_step(AX_ALT, 1.0, 6.0, 0.02, NOISE_ON, seed, false);
        char what[64];
        snprintf(what, sizeof what, "altitude +1 m, noise %llu", (unsigned long long)seed);
        report(what, m, 1.0);
        CHECK(fabs(m.ss_error) <= 0.05, "alt seed %llu: steady-state error %.3f m <= 0.05",
              (unsigned long long)seed, m.ss_error);
    }
}

/* The same gains at a board's rate and latency: 100 Hz, answers two frames (20 ms)
 * late, as a pipelined link gives them. Looser than the `none` bounds, but stable and
 * well damped. */
static void test_board_rate(void)
{
    g_loop.rate_hz = 100;
    g_loop.delay_frames = 2;
    metrics_t m = run_step(AX_ROLL, 10 * DEG, 3.0, 0.2 * DEG, NOISE_OFF, 1, true);
    report("roll 10 deg @100 Hz +20 ms", m, DEG);
    CHECK(m.overshoot_pct <= 15, "100 Hz +20 ms roll: overshoot %.1f %% <= 15", m.overshoot_pct);
    CHECK(m.settle_s <= 1.5, "100 Hz +20 ms roll: settles in %.3f s <= 1.5", m.settle_s);
    m = run_step(AX_YAW, 30 * DEG, 3.0, 0.6 * DEG, NOISE_OFF, 1, false);
    report("yaw 30 deg @100 Hz +20 ms", m, DEG);
    CHECK(m.overshoot_pct <= 15 && m.settle_s <= 1.5, "100 Hz +20 ms yaw: %.1f %%, %.3f s",
          m.overshoot_pct, m.settle_s);
    m = run_step(AX_ALT, 1.0, 6.0, 0.02, NOISE_ON, 1, false);
    report("altitude +1 m @100 Hz +20 ms", m, 1.0);
    CHECK(m.overshoot_pct <= 15 && fabs(m.ss_error) <= 0.05, "100 Hz +20 ms alt: %.1f %%, %.3f m",
          m.overshoot_pct, m.ss_error);
    g_loop.rate_hz = 250;
    g_loop.delay_frames = 0;
}

int main(void)
{
    test_hover();
    test_attitude_step(AX_ROLL, "roll");
    test_attitude_step(AX_PITCH, "pitch");
    test_yaw_step();
    test_alt_step();
    test_board_rate();
    return check_summary();
}
