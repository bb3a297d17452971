/* test_plant_x525.c — the physical airframe: motor signs, ground, motor lag, drag.
 *
 * Ties each x525 motor (ArduCopter quad X numbering) to the roll, pitch and yaw it
 * causes; checks that the vehicle rests on the ground, never goes below it, lifts off
 * when thrust exceeds weight and lands without bouncing; that the rotor lag has the
 * airframe's time constant and respects the speed limits; and falls with linear drag
 * and spins down with rotational drag against their closed forms. */
#include "check.h"

#include <stdio.h>
#include <string.h>

#include "airframe.h"
#include "plant.h"

#define DT 0.001

static airframe_t af;
static double hover;

static void fill(double w[4], double v) { w[0] = w[1] = w[2] = w[3] = v; }

static void test_layout(void)
{
    const char *pos[4] = {"front-right", "rear-left", "front-left", "rear-right"};
    const int spin[4] = {1, 1, -1, -1};
    const int sx[4] = {1, -1, 1, -1}, sy[4] = {1, -1, -1, 1};
    for (int i = 0; i < 4; i++) {
        const airframe_motor_t *m = &af.motor[i];
        CHECK(strcmp(m->position, pos[i]) == 0 && m->spin == spin[i], "M%d is %s %s", i + 1,
              pos[i], spin[i] > 0 ? "CCW" : "CW");
        CHECK(m->x_m * sx[i] > 0.2 && m->y_m * sy[i] > 0.2, "M%d position sign", i + 1);
        CHECK_NEAR(hypot(m->x_m, m->y_m), 0.30, 1e-6, "600 mm motor to motor");
    }
}

/* One motor a little faster than the others, in the air: signs of p, q, r after 10 ms. */
static void test_motor_signs(void)
{
    const int roll[4] = {-1, 1, 1, -1}, pitch[4] = {1, -1, 1, -1}, yaw[4] = {1, 1, -1, -1};
    for (int i = 0; i < 4; i++) {
        plant_t p;
        plant_init(&p, &af);
        p.s.pos_m[2] = -10.0;
        double w[4];
        fill(w, hover);
        w[i] += 30.0;
        plant_set_rotors(&p, w);
        for (int n = 0; n < 10; n++) plant_step(&p, w, DT);
        const double *o = p.s.omega_rads;
        CHECK(o[0] * roll[i] > 1e-3, "M%d rolls %s (p = %g)", i + 1, roll[i] > 0 ? "right" : "left", o[0]);
        CHECK(o[1] * pitch[i] > 1e-3, "M%d pitches %s (q = %g)", i + 1, pitch[i] > 0 ? "up" : "down", o[1]);
        CHECK(o[2] * yaw[i] > 1e-5, "M%d yaws %s (r = %g)", i + 1, yaw[i] > 0 ? "right" : "left", o[2]);
        CHECK(p.s.vel_ms[2] < 0.0, "M%d faster: climbs", i + 1);
        /* magnitude: roll rate = tau_x t / Ix with tau_x = -y k dw^2 */
        const double dw2 = (hover + 30.0) * (hover + 30.0) - hover * hover;
        const double want_p = -af.motor[i].y_m * af.k_thrust * dw2 * 0.01 / af.ixx_kgm2;
        CHECK(fabs(o[0] - want_p) < 0.02 * fabs(want_p), "M%d roll rate %g vs %g", i + 1, o[0], want_p);
    }
}

static void test_ground(void)
{
    plant_t p;
    plant_init(&p, &af);
    double w[4];
    CHECK(p.on_ground && p.s.pos_m[2] == 0.0, "x525 starts on the ground");
    CHECK(p.specific_force_frd[2] == -af.g_ms2 && p.specific_force_frd[0] == 0.0,
          "at rest on the ground the accelerometer reads -g");
    /* below weight (spun up through the lag): stays exactly on the ground */
    fill(w, 0.99 * hover);
    int ok = 1;
    for (int n = 0; n < 3000; n++) {
        plant_step(&p, w, DT);
        if (p.s.pos_m[2] != 0.0 || p.s.vel_ms[2] != 0.0 || !p.on_ground) ok = 0;
    }
    CHECK(ok, "99 %% of hover thrust: rests on the ground for 3 s");
    CHECK_NEAR(p.specific_force_frd[2], -af.g_ms2, 0.0, "resting: accelerometer -g exactly");
    /* a tilting differential command while resting does not tip or spin it */
    double wd[4] = {0.9 * hover, 0.9 * hover, 0.8 * hover, 0.8 * hover};
    for (int n = 0; n < 500; n++) plant_step(&p, wd, DT);
    CHECK(p.s.q[0] == 1.0 && p.s.omega_rads[2] == 0.0, "resting: the ground holds the attitude");
    /* above weight: lifts off */
    fill(w, 1.1 * hover);
    for (int n = 0; n < 1000; n++) plant_step(&p, w, DT);
    CHECK(plant_alt_m(&p) > 0.1 && !p.on_ground, "110 %% of hover thrust: lifts off (alt %g m)",
          plant_alt_m(&p));
    /* tilt and spin it, then cut the motors: it falls, lands level, never goes below */
    p.s.omega_rads[0] = 1.0, p.s.omega_rads[2] = 0.5;
    fill(w, 0.0);
    int below = 0, landed_at = -1, bounced = 0;
    for (int n = 0; n < 5000; n++) {
        plant_step(&p, w, DT);
        if (p.s.pos_m[2] > 0.0) below = 1;
        if (landed_at < 0 && p.on_ground) landed_at = n;
        if (landed_at >= 0 && p.s.pos_m[2] != 0.0) bounced = 1;
    }
    CHECK(!below, "never below the ground");
    CHECK(landed_at > 0, "lands (step %d)", landed_at);
    CHECK(!bounced, "no bounce after touchdown");
    double roll, pitch, yaw;
    plant_euler(&p, &roll, &pitch, &yaw);
    CHECK(roll == 0.0 && pitch == 0.0 && fabs(yaw) > 0.01, "lands level, keeping its heading (yaw %g)", yaw);
    CHECK(p.s.vel_ms[0] == 0.0 && p.s.vel_ms[2] == 0.0 && p.s.omega_rads[0] == 0.0, "at rest after landing");
    /* and takes off again */
    fill(w, 1.2 * hover);
    for (int n = 0; n < 1000; n++) plant_step(&p, w, DT);
    CHECK(plant_alt_m(&p) > 0.1, "takes off again (alt %g m)", plant_alt_m(&p));
}

static void test_motor_lag(void)
{
    plant_t p;
    plant_init(&p, &af);
    double w[4];
    fill(w, 500.0);
    const int n_tau = (int)lround(af.motor_tau_s / DT);
    for (int n = 0; n < n_tau; n++) plant_step(&p, w, DT);
    const double want = 500.0 * (1.0 - exp(-(double)n_tau * DT / af.motor_tau_s));
    CHECK(fabs(p.s.rotor_rads[0] - want) < 1e-7 * want, "after one tau the rotor is at 63.2 %%: %.9g vs %.9g",
          p.s.rotor_rads[0], want);
    for (int n = 0; n < 10 * n_tau; n++) plant_step(&p, w, DT);
    CHECK_NEAR(p.s.rotor_rads[3], 500.0, 500.0 * 1e-4, "settles at the command");
    /* limits */
    const double cmds[4] = {1e5, 1.0, 0.0, NAN};
    plant_set_rotors(&p, cmds);
    CHECK(p.s.rotor_rads[0] == af.rotor_max_rads, "command clamped to rotor_max_rads");
    CHECK(p.s.rotor_rads[1] == af.rotor_min_rads, "small command raised to rotor_min_rads");
    CHECK(p.s.rotor_rads[2] == 0.0 && p.s.rotor_rads[3] == 0.0, "zero and NaN stop the rotor");
    for (int n = 0; n < 500; n++) plant_step(&p, cmds, DT);
    CHECK(p.s.rotor_rads[0] <= af.rotor_max_rads, "never above rotor_max_rads");
}

static void test_esc(void)
{
    CHECK(airframe_pwm_to_rads(&af, 1099.9) == 0.0, "below esc_min_us: stopped");
    CHECK(airframe_pwm_to_rads(&af, 900.0) == 0.0 && airframe_pwm_to_rads(&af, NAN) == 0.0, "low and NaN PWM: stopped");
    CHECK(airframe_pwm_to_rads(&af, 1100.0) == af.esc_idle_rads, "esc_min_us: idle");
    CHECK(airframe_pwm_to_rads(&af, 1900.0) == af.esc_max_rads, "esc_max_us: full speed");
    CHECK(airframe_pwm_to_rads(&af, 2100.0) == af.esc_max_rads, "above esc_max_us: full speed");
    CHECK_NEAR(airframe_pwm_to_rads(&af, 1500.0), 0.5 * (af.esc_idle_rads + af.esc_max_rads), 1e-9,
               "mid PWM: mid speed");
    CHECK(af.esc_min_us == 1100.0 && af.esc_max_us == 1900.0, "ESC range 1100-1900 us");
    const double pwm = airframe_rads_to_pwm(&af, hover);
    CHECK_NEAR(airframe_pwm_to_rads(&af, pwm), hover, 1e-9, "rads_to_pwm inverts the curve");
    CHECK(pwm > 1300 && pwm < 1700, "x525 hovers at %.0f us", pwm);
}

static void test_drag(void)
{
    plant_t p;
    plant_init(&p, &af);
    p.s.pos_m[2] = -1000.0;
    plant_refresh(&p);
    CHECK(!p.on_ground && p.specific_force_frd[2] == 0.0, "refresh: in the air, rotors off, free fall");
    const double w[4] = {0, 0, 0, 0};
    for (int n = 0; n < 5000; n++) plant_step(&p, w, DT);
    const double c = af.drag_lin_nsm / af.mass_kg, g = af.g_ms2, t = 5.0;
    const double v_want = g / c * (1.0 - exp(-c * t));
    const double z_want = -1000.0 + g / c * (t - (1.0 - exp(-c * t)) / c);
    CHECK(fabs(p.s.vel_ms[2] - v_want) < 1e-9 * v_want, "linear drag fall speed %.12g vs %.12g",
          p.s.vel_ms[2], v_want);
    CHECK(fabs(p.s.pos_m[2] - z_want) < 1e-9 * fabs(z_want), "linear drag fall distance");
    CHECK_NEAR(p.specific_force_frd[2], -c * p.s.vel_ms[2], 1e-12, "accelerometer feels the drag");

    plant_init(&p, &af);
    p.s.pos_m[2] = -1000.0;
    p.s.omega_rads[2] = 10.0;
    for (int n = 0; n < 2000; n++) plant_step(&p, w, DT);
    const double r_want = 10.0 * exp(-af.drag_rot_nms / af.izz_kgm2 * 2.0);
    CHECK(fabs(p.s.omega_rads[2] - r_want) < 1e-9 * r_want, "rotational drag spin-down %.12g vs %.12g",
          p.s.omega_rads[2], r_want);
}

int main(void)
{
    char err[256];
    if (airframe_load("x525", &af, err, sizeof err) != 0) {
        printf("FAIL cannot load x525: %s\n", err);
        return 1;
    }
    hover = airframe_hover_rads(&af);
    CHECK_NEAR(af.k_thrust * 4.0 * hover * hover, af.mass_kg * af.g_ms2, 1e-12, "hover speed carries the weight");
    printf("x525: hover %.1f rad/s = %.0f rpm, max %.0f rpm, thrust/weight %.2f\n", hover,
           hover * PLANT_RPM_PER_RADS, af.rotor_max_rads * PLANT_RPM_PER_RADS,
           af.rotor_max_rads * af.rotor_max_rads / (hover * hover));
    test_layout();
    test_motor_signs();
    test_ground();
    test_motor_lag();
    test_esc();
    test_drag();
    return check_summary();
}
