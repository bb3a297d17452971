/* test_plant_limits.c — airframes RK4 cannot integrate, and runs whose plant diverges.
 *
 * plant_check_step refuses a motor lag, rotational drag over inertia or linear drag
 * over mass whose decay rate times the physics step exceeds 2.5 (and accepts one just
 * inside, and the built-ins at every rate); experiment_validate refuses such a file
 * before anything runs, naming the field and the bound. plant_check_state flags a
 * state that is not finite or absurd. A run whose plant leaves those bounds (paper-fig6
 * with two motors at 20000 rpm and two stopped: it spins up past one radian per physics
 * step in about 0.1 s) ends `aborted` with the reason, its samples up to then kept. */
#include "check.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "airframe.h"
#include "experiment.h"
#include "plant.h"

static char dir[] = "/tmp/hb-plant-limits-XXXXXX";

static airframe_t x525(void)
{
    airframe_t af;
    char err[256];
    airframe_load("x525", &af, err, sizeof err);
    return af;
}

static void test_check_step(void)
{
    char err[300] = "";
    const double rates[] = {1, 100, 250, 333, 1000, 4000, 10000};
    const char *names[] = {"x525", "paper"};
    for (int a = 0; a < 2; a++) {
        airframe_t af;
        airframe_load(names[a], &af, err, sizeof err);
        for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
            CHECK(plant_check_step(&af, plant_physics_dt_s(rates[i]), err, sizeof err) == 0,
                  "%s integrable at %g Hz: %s", names[a], rates[i], err);
    }
    CHECK_NEAR(plant_physics_dt_s(250), 0.001, 1e-15, "250 Hz: 4 substeps of 1 ms");
    CHECK_NEAR(plant_physics_dt_s(333), 1.0 / 333 / 4, 1e-15, "333 Hz: 4 substeps");
    CHECK_NEAR(plant_physics_dt_s(4000), 0.00025, 1e-15, "4 kHz: 1 substep");

    airframe_t af = x525();
    af.motor_tau_s = 1e-9;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == -1 && strstr(err, "motor_tau_s") &&
              strstr(err, "0.0004"),
          "tau 1e-9 s refused at 1 ms, naming the bound 0.0004 s: %s", err);
    af.motor_tau_s = 0.00041;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == 0, "tau 0.41 ms accepted at 1 ms: %s", err);
    CHECK(plant_check_step(&af, 0.00025, err, sizeof err) == 0, "and at 0.25 ms");
    af.motor_tau_s = 0.00039;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == -1, "tau 0.39 ms refused at 1 ms");
    af.motor_tau_s = 0;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == 0, "tau 0 (no lag) accepted");

    af = x525();
    af.drag_rot_nms = 1e3;
    af.ixx_kgm2 = af.iyy_kgm2 = af.izz_kgm2 = 1e-7;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == -1 && strstr(err, "drag_rot_nms"),
          "drag_rot 1e3 over I 1e-7 refused: %s", err);
    af = x525();
    af.izz_kgm2 = 1e-5; /* the smallest inertia binds: 0.01 / 1e-5 = 1000 1/s, fine */
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == 0, "drag_rot 0.01 over 1e-5: %s", err);
    af.izz_kgm2 = 3e-6; /* 3333 1/s */
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == -1 && strstr(err, "drag_rot_nms"),
          "drag_rot 0.01 over Izz 3e-6 refused: %s", err);

    af = x525();
    af.drag_lin_nsm = 1e3;
    af.mass_kg = 0.01;
    CHECK(plant_check_step(&af, 0.001, err, sizeof err) == -1 && strstr(err, "drag_lin_nsm"),
          "drag_lin 1e3 over 10 g refused: %s", err);
}

static const char *write_airframe(const char *name, const char *field, double value)
{
    static char path[128];
    airframe_t af = x525();
    char *text = airframe_to_json(&af);
    json_t *root = json_loads(text, 0, NULL);
    free(text);
    json_object_set_new(json_object_get(root, field), "value", json_real(value));
    snprintf(path, sizeof path, "%s/%s.json", dir, name);
    json_dump_file(root, path, 0);
    json_decref(root);
    return path;
}

static void test_validate(void)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "hover");
    snprintf(req.airframe, sizeof req.airframe, "%s", write_airframe("tau", "motor_tau_s", 1e-9));
    char err[300] = "";
    CHECK(experiment_validate(&req, err, sizeof err) == -1 && strstr(err, "motor_tau_s"),
          "hover on tau 1e-9 s refused: %s", err);
    /* a rate whose physics step is short enough makes the same lag integrable */
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "motor-step");
    snprintf(req.airframe, sizeof req.airframe, "%s", write_airframe("tau2", "motor_tau_s", 2e-4));
    CHECK(experiment_validate(&req, err, sizeof err) == -1, "tau 0.2 ms refused at 250 Hz");
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "motor-step");
    snprintf(req.airframe, sizeof req.airframe, "%s", write_airframe("tau2", "motor_tau_s", 2e-4));
    req.rate_hz = 4000;
    CHECK(experiment_validate(&req, err, sizeof err) == 0, "and accepted at 4 kHz: %s", err);
}

static void test_check_state(void)
{
    airframe_t af = x525();
    plant_t p;
    char why[256] = "";
    plant_init(&p, &af);
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == 0, "at rest: fine (%s)", why);
    p.s.pos_m[0] = NAN;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == -1 && strstr(why, "not finite"),
          "NaN position: %s", why);
    plant_init(&p, &af);
    p.s.rotor_rads[2] = INFINITY;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == -1, "infinite rotor: %s", why);
    plant_init(&p, &af);
    p.s.pos_m[2] = -4.6e34;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == -1 && strstr(why, "distance"),
          "alt 4.6e34 m: %s", why);
    plant_init(&p, &af);
    p.s.vel_ms[1] = 2e6;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == -1 && strstr(why, "speed"),
          "2e6 m/s: %s", why);
    plant_init(&p, &af);
    p.s.omega_rads[0] = 900;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == 0, "900 rad/s at 1 ms: resolved");
    p.s.omega_rads[0] = 1100;
    CHECK(plant_check_state(&p, 0.001, why, sizeof why) == -1 && strstr(why, "turn"),
          "1100 rad/s at 1 ms: %s", why);
}

typedef struct watch {
    long samples;
    double last_t, max_rate;
} watch_t;

static void on_sample(void *ctx, const sample_t *s)
{
    watch_t *w = ctx;
    w->samples++;
    w->last_t = s->t_s;
    double r = fabs(s->p_rads);
    if (!(r <= w->max_rate)) w->max_rate = r;
}

static void test_diverging_run(void)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "paper-fig6");
    req.duration_s = 1.0;
    char err[300] = "";
    const char *keys[4] = {"rpm1", "rpm2", "rpm3", "rpm4"};
    const double rpm[4] = {20000, 0, 0, 20000};
    for (int i = 0; i < 4; i++)
        experiment_request_set(&req, keys[i], rpm[i], err, sizeof err);
    CHECK(experiment_validate(&req, err, sizeof err) == 0, "valid request: %s", err);
    static watch_t w;
    experiment_sinks_t sinks = {.hooks = {.on_sample = on_sample, .ctx = &w}};
    experiment_result_t res;
    int rc = experiment_execute(&req, &sinks, &res);
    CHECK(rc == -1 && res.status == EXP_ABORTED, "the run ends aborted (status %s)",
          exp_status_name(res.status));
    CHECK(strstr(res.reason, "diverged") && strstr(res.reason, "turn"), "reason: %s", res.reason);
    CHECK(w.samples > 10 && w.samples < 250 && res.steps == w.samples,
          "samples up to the divergence kept: %ld of 250, steps %ld", w.samples, res.steps);
    CHECK(w.max_rate <= 1000.0, "no recorded sample beyond the bound (max |p| %g rad/s)",
          w.max_rate);
}

int main(void)
{
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    test_check_step();
    test_validate();
    test_check_state();
    test_diverging_run();
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
