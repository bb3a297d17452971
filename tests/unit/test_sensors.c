/* test_sensors.c — synthetic sensors at rest and in motion, with noise off (exact
 * truth; the accelerometer in tilted flight and tilted on the ground against the
 * specific force written out from the airframe's numbers) and on (mean and spread
 * within bounds, reproducible from the seed). */
#include "check.h"

#include <math.h>
#include <string.h>

#include "airframe.h"
#include "plant.h"
#include "sensors.h"

static airframe_t x525;

static void test_exact_at_rest(void)
{
    plant_t p;
    plant_init(&p, &x525);
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = false;
    sensors_t *s = sensors_new(&cfg);
    sensor_frame_t f;
    sensors_synth(s, &p, &f);
    CHECK(f.acc_ms2[0] == 0.0 && f.acc_ms2[1] == 0.0 && f.acc_ms2[2] == -9.80665,
          "accelerometer at rest (%g, %g, %g)", f.acc_ms2[0], f.acc_ms2[1], f.acc_ms2[2]);
    CHECK(f.gyro_rads[0] == 0.0 && f.gyro_rads[1] == 0.0 && f.gyro_rads[2] == 0.0, "gyro at rest");
    CHECK(f.mag_ga[0] == 0.26445 && f.mag_ga[1] == -0.06474 && f.mag_ga[2] == 0.23821,
          "mag, level facing north, is the NED field");
    CHECK(f.lat_deg == cfg.home_lat_deg && f.lon_deg == cfg.home_lon_deg && f.gps_alt_m == cfg.home_alt_m,
          "GPS at home");
    CHECK(f.pressure_alt_m == cfg.home_alt_m, "pressure altitude at home");
    CHECK(f.abs_pressure_hpa == isa_pressure_hpa(cfg.home_alt_m), "pressure is the ISA value");
    CHECK_NEAR(isa_pressure_hpa(0.0), 1013.25, 1e-12, "ISA sea level");
    CHECK_NEAR(isa_pressure_hpa(1000.0), 898.746, 0.01, "ISA at 1000 m");
    CHECK_NEAR(isa_altitude_m(isa_pressure_hpa(1234.5)), 1234.5, 1e-8, "ISA altitude inverts pressure");
    CHECK_NEAR(f.temperature_c, 15.0 - 0.0065 * cfg.home_alt_m, 1e-12, "ISA temperature");
    CHECK(f.time_us == 0, "time zero");
    sensors_free(s);
}

static void test_exact_in_motion(void)
{
    plant_t p;
    plant_init(&p, &x525);
    p.s.pos_m[0] = 111.0, p.s.pos_m[1] = -222.0, p.s.pos_m[2] = -50.0;
    p.s.vel_ms[0] = 1.0, p.s.vel_ms[1] = 2.0, p.s.vel_ms[2] = -0.5;
    p.s.omega_rads[0] = 0.1, p.s.omega_rads[1] = -0.2, p.s.omega_rads[2] = 0.3;
    plant_set_euler(&p, 0.0, 0.0, 3.14159265358979323846 / 2.0); /* facing east */
    const double w[4] = {500, 500, 500, 500};
    plant_set_rotors(&p, w);
    p.t_s = 12.3456789;
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = false;
    sensors_t *s = sensors_new(&cfg);
    sensor_frame_t f;
    sensors_synth(s, &p, &f);
    for (int i = 0; i < 3; i++) {
        CHECK(f.acc_ms2[i] == p.specific_force_frd[i], "acc[%d] is the specific force", i);
        CHECK(f.gyro_rads[i] == p.s.omega_rads[i], "gyro[%d] is the body rate", i);
        CHECK(f.vel_ned_ms[i] == p.s.vel_ms[i], "GPS velocity[%d]", i);
    }
    /* facing east: body x sees the east component, body y minus north */
    CHECK_NEAR(f.mag_ga[0], -0.06474, 1e-15, "mag x facing east");
    CHECK_NEAR(f.mag_ga[1], -0.26445, 1e-15, "mag y facing east");
    CHECK_NEAR(f.mag_ga[2], 0.23821, 1e-15, "mag z");
    CHECK(f.pressure_alt_m == cfg.home_alt_m + 50.0, "pressure altitude follows altitude");
    CHECK(f.gps_alt_m == cfg.home_alt_m + 50.0, "GPS altitude");
    /* 111 m north is about 0.001 deg of latitude; 222 m west about 0.0021 deg of longitude */
    CHECK_NEAR((f.lat_deg - cfg.home_lat_deg) * 110740.0, 111.0, 0.5, "latitude offset");
    CHECK_NEAR((f.lon_deg - cfg.home_lon_deg) * 105650.0, -222.0, 1.0, "longitude offset");
    CHECK(f.time_us == 12345679, "time rounds to the microsecond (%llu)", (unsigned long long)f.time_us);
    sensors_free(s);
}

/* Body-to-earth (NED) rotation from roll, pitch, yaw: Rz(yaw) Ry(pitch) Rx(roll),
 * written out here rather than taken from the plant's quaternion. */
static void euler_to_r(double roll, double pitch, double yaw, double r[3][3])
{
    const double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
    const double cy = cos(yaw), sy = sin(yaw);
    r[0][0] = cy * cp, r[0][1] = cy * sp * sr - sy * cr, r[0][2] = cy * sp * cr + sy * sr;
    r[1][0] = sy * cp, r[1][1] = sy * sp * sr + cy * cr, r[1][2] = sy * sp * cr - cy * sr;
    r[2][0] = -sp, r[2][1] = cp * sr, r[2][2] = cp * cr;
}

/* acc = R^T (thrust + drag) / m, from the airframe's numbers: thrust k sum(w^2) along
 * the body's up axis (R times (0, 0, -T) in the earth frame), linear drag -c v on the
 * earth-frame velocity. On the ground the reaction holds the vehicle against gravity:
 * -g along the earth's down axis, seen in the body. */
static void expected_acc(const double r[3][3], const double v[3], const double w[4],
                         bool on_ground, double out[3])
{
    double f_ned[3];
    if (on_ground) {
        f_ned[0] = f_ned[1] = 0.0;
        f_ned[2] = -x525.g_ms2;
    } else {
        const double thrust_n = x525.k_thrust * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]);
        for (int i = 0; i < 3; i++)
            f_ned[i] = (r[i][2] * -thrust_n - x525.drag_lin_nsm * v[i]) / x525.mass_kg;
    }
    for (int i = 0; i < 3; i++)
        out[i] = r[0][i] * f_ned[0] + r[1][i] * f_ned[1] + r[2][i] * f_ned[2];
}

/* The accelerometer in tilted, moving flight and tilted on the ground, noise off,
 * against the formula above (not against the plant's own specific force). */
static void test_acc_formula(void)
{
    static const struct { double roll, pitch, yaw, v[3], w[4]; } flights[] = {
        {0.3, -0.2, 1.1, {4.0, -2.5, 1.5}, {420, 480, 450, 510}},
        {-0.6, 0.45, -2.4, {-3.0, 6.0, -2.0}, {600, 380, 520, 440}},
        {0.1, 0.7, 2.9, {1.0, 1.0, 0.0}, {500, 500, 500, 500}},
    };
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = false;
    sensors_t *s = sensors_new(&cfg);
    CHECK(x525.drag_lin_nsm > 0.0, "x525 has linear drag (%g N s/m)", x525.drag_lin_nsm);
    for (size_t k = 0; k < sizeof flights / sizeof flights[0]; k++) {
        plant_t p;
        plant_init(&p, &x525);
        p.s.pos_m[2] = -20.0; /* in the air */
        memcpy(p.s.vel_ms, flights[k].v, sizeof p.s.vel_ms);
        plant_set_euler(&p, flights[k].roll, flights[k].pitch, flights[k].yaw);
        plant_set_rotors(&p, flights[k].w);
        double r[3][3], want[3];
        euler_to_r(flights[k].roll, flights[k].pitch, flights[k].yaw, r);
        expected_acc(r, flights[k].v, p.s.rotor_rads, false, want);
        sensor_frame_t f;
        sensors_synth(s, &p, &f);
        CHECK(!p.on_ground, "flight %zu is in the air", k);
        for (int i = 0; i < 3; i++) {
            char what[80];
            snprintf(what, sizeof what, "flight %zu: acc[%d] is R^T(thrust + drag)/m", k, i);
            CHECK_NEAR(f.acc_ms2[i], want[i], 1e-12, what);
        }
    }
    /* Tilted on the ground, rotors stopped. */
    plant_t p;
    plant_init(&p, &x525);
    const double roll = 0.25, pitch = -0.15, yaw = 2.2, v0[3] = {0, 0, 0}, w0[4] = {0, 0, 0, 0};
    plant_set_euler(&p, roll, pitch, yaw);
    double r[3][3], want[3];
    euler_to_r(roll, pitch, yaw, r);
    expected_acc(r, v0, w0, true, want);
    sensor_frame_t f;
    sensors_synth(s, &p, &f);
    CHECK(p.on_ground, "the tilted vehicle rests on the ground");
    for (int i = 0; i < 3; i++) {
        char what[80];
        snprintf(what, sizeof what, "on the ground: acc[%d] is R^T (0, 0, -g)", i);
        CHECK_NEAR(f.acc_ms2[i], want[i], 1e-12, what);
    }
    sensors_free(s);
}

static void test_noise(void)
{
    plant_t p;
    plant_init(&p, &x525);
    sensors_config_t cfg;
    sensors_default_config(&cfg);
    cfg.noise = true;
    cfg.seed = 42;
    const int n = 20000;
    double sum[3] = {0}, sq[3] = {0}, bsum = 0, bsq = 0;
    /* baro altitude, GPS north (m), magnetometer x: sums and squares */
    double o_sum[3] = {0}, o_sq[3] = {0};
    sensors_t *s = sensors_new(&cfg);
    sensor_frame_t f;
    for (int k = 0; k < n; k++) {
        sensors_synth(s, &p, &f);
        for (int i = 0; i < 3; i++) {
            sum[i] += f.gyro_rads[i];
            sq[i] += f.gyro_rads[i] * f.gyro_rads[i];
        }
        bsum += f.acc_ms2[2];
        bsq += f.acc_ms2[2] * f.acc_ms2[2];
        const double o[3] = {f.pressure_alt_m - cfg.home_alt_m,
                             (f.lat_deg - cfg.home_lat_deg) * 110685.0, f.mag_ga[0] - cfg.mag_ned_ga[0]};
        for (int i = 0; i < 3; i++) {
            o_sum[i] += o[i];
            o_sq[i] += o[i] * o[i];
        }
    }
    const char *o_name[3] = {"baro altitude", "GPS north", "mag x"};
    const double o_sigma[3] = {cfg.n.baro_sigma_m, cfg.n.gps_pos_sigma_m, cfg.n.mag_sigma_ga};
    const double o_bias[3] = {cfg.n.baro_bias_sigma_m, 0.0, cfg.n.mag_bias_sigma_ga};
    for (int i = 0; i < 3; i++) {
        const double mean = o_sum[i] / n, sd = sqrt(o_sq[i] / n - mean * mean);
        CHECK(fabs(sd - o_sigma[i]) < 0.05 * o_sigma[i], "%s sd %g vs %g", o_name[i], sd, o_sigma[i]);
        CHECK(fabs(mean) < 5.0 * o_bias[i] + 5.0 * o_sigma[i] / sqrt(n), "%s mean %g", o_name[i], mean);
    }
    for (int i = 0; i < 3; i++) {
        const double mean = sum[i] / n, sd = sqrt(sq[i] / n - mean * mean);
        CHECK(fabs(sd - cfg.n.gyro_sigma_rads) < 0.05 * cfg.n.gyro_sigma_rads, "gyro[%d] sd %g", i, sd);
        CHECK(fabs(mean) < 5.0 * cfg.n.gyro_bias_sigma_rads, "gyro[%d] mean %g within the bias spread", i, mean);
        CHECK(fabs(mean) > 1e-7, "gyro[%d] has a bias", i);
    }
    const double amean = bsum / n, asd = sqrt(bsq / n - amean * amean);
    CHECK(fabs(asd - cfg.n.acc_sigma_ms2) < 0.05 * cfg.n.acc_sigma_ms2, "acc z sd %g", asd);
    CHECK(fabs(amean + 9.80665) < 5.0 * cfg.n.acc_bias_sigma_ms2, "acc z mean %g near -g", amean);
    sensors_free(s);
    /* the same seed reproduces the stream; another seed does not */
    sensor_frame_t a, b, c;
    sensors_t *s1 = sensors_new(&cfg), *s2 = sensors_new(&cfg);
    cfg.seed = 43;
    sensors_t *s3 = sensors_new(&cfg);
    for (int k = 0; k < 10; k++) {
        sensors_synth(s1, &p, &a);
        sensors_synth(s2, &p, &b);
        sensors_synth(s3, &p, &c);
    }
    CHECK(memcmp(&a, &b, sizeof a) == 0, "same seed, same readings");
    CHECK(a.gyro_rads[0] != c.gyro_rads[0] && a.pressure_alt_m != c.pressure_alt_m, "another seed differs");
    CHECK_NEAR(a.abs_pressure_hpa, isa_pressure_hpa(a.pressure_alt_m), 1e-9,
               "noisy pressure and pressure altitude agree");
    sensors_free(s1);
    sensors_free(s2);
    sensors_free(s3);
}

int main(void)
{
    char err[256];
    if (airframe_load("x525", &x525, err, sizeof err) != 0) {
        printf("FAIL %s\n", err);
        return 1;
    }
    test_exact_at_rest();
    test_exact_in_motion();
    test_acc_formula();
    test_noise();
    return check_summary();
}
