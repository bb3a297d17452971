/* test_airframe_quadx.c — the quad X map from the flight code's outputs (ArduCopter
 * order) to an airframe's own motor numbers, and closed-loop runs that use it.
 *
 * For `x525` (ArduCopter numbering) the map is the identity, for `paper` (1 rear-left,
 * 2 front-right, 3 rear-right, 4 front-left) it is outputs 1-4 -> motors 2, 1, 4, 3. A
 * sign test per output: the motor an output drives, run a little faster in the
 * plant, rolls, pitches and yaws the way ArduCopter's output does (front-right CCW:
 * roll left, pitch up, yaw right). Airframes that are not a quad X (a plus frame, two
 * motors in one quadrant, a spin that does not match) are refused, by the map and by
 * experiment_validate for a closed-loop scenario, while an open-loop one on board
 * `none` still runs. Then the closed loop on `paper`: a roll, pitch and yaw step go
 * the right way and meet the bounds x525 meets (test_cli_closed_loop.sh). */
#include "check.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "airframe.h"
#include "experiment.h"
#include "metrics.h"
#include "plant.h"

static char dir[] = "/tmp/hb-quadx-XXXXXX";

/* ArduCopter quad X, output by output: signs of x and y, the spin, and so the signs
 * of the roll, pitch and yaw a faster motor there gives (FRD: thrust up at y > 0
 * rolls left, at x > 0 pitches up; a CCW rotor's drag yaws the body right). */
static const int out_sx[4] = {1, -1, 1, -1}, out_sy[4] = {1, -1, -1, 1};
static const int out_spin[4] = {1, 1, -1, -1};

static void test_maps(void)
{
    static const int want_x525[4] = {0, 1, 2, 3}, want_paper[4] = {1, 0, 3, 2};
    const char *names[2] = {"x525", "paper"};
    const int *want[2] = {want_x525, want_paper};
    for (int a = 0; a < 2; a++) {
        airframe_t af;
        char err[256] = "";
        int map[4] = {-1, -1, -1, -1};
        CHECK(airframe_load(names[a], &af, err, sizeof err) == 0, "%s loads: %s", names[a], err);
        CHECK(airframe_quadx_map(&af, map, err, sizeof err) == 0, "%s is a quad X: %s", names[a], err);
        for (int o = 0; o < 4; o++)
            CHECK(map[o] == want[a][o], "%s: output %d drives motor %d (got %d)", names[a], o + 1,
                  want[a][o] + 1, map[o] + 1);
    }
}

/* The motor output o drives, 30 rad/s faster than hover for 10 ms in the air. */
static void test_signs(const char *name)
{
    airframe_t af;
    char err[256];
    int map[4];
    airframe_load(name, &af, err, sizeof err);
    airframe_quadx_map(&af, map, err, sizeof err);
    double hover = airframe_hover_rads(&af);
    for (int o = 0; o < 4; o++) {
        plant_t p;
        plant_init(&p, &af);
        p.s.pos_m[2] = -10.0;
        double w[4] = {hover, hover, hover, hover};
        w[map[o]] += 30.0;
        plant_set_rotors(&p, w);
        for (int n = 0; n < 10; n++)
            plant_step(&p, w, 0.001);
        const double *r = p.s.omega_rads;
        CHECK(r[0] * -out_sy[o] > 1e-3, "%s output %d: roll rate %g has the sign %d", name, o + 1,
              r[0], -out_sy[o]);
        CHECK(r[1] * out_sx[o] > 1e-3, "%s output %d: pitch rate %g has the sign %d", name, o + 1,
              r[1], out_sx[o]);
        CHECK(r[2] * out_spin[o] > 1e-6, "%s output %d: yaw rate %g has the sign %d", name, o + 1,
              r[2], out_spin[o]);
    }
}

/* x525 with its motors moved or respun, written to dir/NAME.json. */
static const char *edited_x525(const char *name, const double xy[4][2], const char *spins)
{
    static char path[128];
    airframe_t af;
    char err[256];
    airframe_load("x525", &af, err, sizeof err);
    char *text = airframe_to_json(&af);
    json_t *root = json_loads(text, 0, NULL);
    free(text);
    json_t *motors = json_object_get(root, "motors");
    for (int m = 0; m < 4; m++) {
        json_t *mo = json_array_get(motors, (size_t)m);
        if (xy) {
            json_object_set_new(json_object_get(mo, "x_m"), "value", json_real(xy[m][0]));
            json_object_set_new(json_object_get(mo, "y_m"), "value", json_real(xy[m][1]));
        }
        if (spins)
            json_object_set_new(mo, "spin", json_string(spins[m] == '+' ? "ccw" : "cw"));
    }
    snprintf(path, sizeof path, "%s/%s.json", dir, name);
    json_dump_file(root, path, JSON_INDENT(1));
    json_decref(root);
    return path;
}

static int validate(const char *scenario, const char *airframe, char *err, size_t errlen)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "%s", scenario);
    snprintf(req.airframe, sizeof req.airframe, "%s", airframe);
    return experiment_validate(&req, err, errlen);
}

static void expect_refused(const char *what, const char *path, const char *needle)
{
    airframe_t af;
    char err[256] = "";
    int map[4];
    CHECK(airframe_load(path, &af, err, sizeof err) == 0, "%s loads: %s", what, err);
    CHECK(airframe_quadx_map(&af, map, err, sizeof err) == -1 && strstr(err, needle),
          "%s: no quad X map (%s)", what, err);
    err[0] = '\0';
    CHECK(validate("step-roll", path, err, sizeof err) == -1 && strstr(err, needle) &&
              strstr(err, "step-roll"),
          "%s: step-roll refused (%s)", what, err);
    CHECK(validate("paper-fig4", path, err, sizeof err) == 0,
          "%s: open loop on board none needs no map (%s)", what, err);
}

static void test_refused(void)
{
    static const double plus[4][2] = {{0.3, 0}, {-0.3, 0}, {0, -0.3}, {0, 0.3}};
    expect_refused("plus frame", edited_x525("plus", plus, NULL), "not a quad X");
    static const double two_front[4][2] = {{0.2, 0.2}, {0.2, 0.1}, {0.2, -0.2}, {-0.2, 0.2}};
    expect_refused("two motors front-right", edited_x525("two", two_front, NULL), "not a quad X");
    expect_refused("spins swapped", edited_x525("spins", NULL, "--++"), "spins");
    char err[256] = "";
    CHECK(validate("step-roll", "paper", err, sizeof err) == 0, "step-roll on paper valid: %s", err);
}

typedef struct watch {
    metrics_acc_t m;
    double last_y;
    int column;
} watch_t;

static void on_sample(void *ctx, const sample_t *s)
{
    watch_t *w = ctx;
    metrics_add(&w->m, s);
    w->last_y = ((const double *)s)[w->column];
}

/* A closed-loop step on paper, noise off: metrics from the samples (the defaults:
 * the step at 1 s, from 0 to step_deg). */
static void closed_loop_paper(const char *scenario, const char *column, double step_deg,
                              double duration_s, double max_overshoot_pct, double max_settle_s)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "%s", scenario);
    snprintf(req.airframe, sizeof req.airframe, "paper");
    req.duration_s = duration_s;
    req.noise = false;
    char err[256] = "";
    CHECK(experiment_validate(&req, err, sizeof err) == 0, "%s on paper valid: %s", scenario, err);
    static watch_t w;
    w.column = sample_column_index(column);
    double to = step_deg * M_PI / 180.0;
    exp_metric_def_t def = {.active = true, .has_step = true, .column = w.column,
                            .step_time_s = 1.0, .from = 0, .to = to, .window_start_s = 1.0};
    metrics_begin(&w.m, &def, duration_s);
    experiment_sinks_t sinks = {.hooks = {.on_sample = on_sample, .ctx = &w}};
    experiment_result_t res;
    int rc = experiment_execute(&req, &sinks, &res);
    metrics_t m;
    metrics_result(&w.m, &m);
    printf("paper %-10s overshoot %.2f %%  settling %.3f s  end %.4f rad (target %.4f)\n",
           scenario, m.overshoot_pct, m.settling_time_s, w.last_y, to);
    CHECK(rc == 0 && res.status == EXP_DONE, "%s on paper done (%s)", scenario, res.reason);
    CHECK(fabs(w.last_y - to) < 0.02 * fabs(to), "%s on paper ends at %.4f rad, the target %.4f",
          scenario, w.last_y, to);
    CHECK(m.overshoot_pct <= max_overshoot_pct, "%s on paper: overshoot %.2f %% <= %g", scenario,
          m.overshoot_pct, max_overshoot_pct);
    CHECK(m.settling_time_s <= max_settle_s, "%s on paper: settling %.3f s <= %g", scenario,
          m.settling_time_s, max_settle_s);
}

int main(void)
{
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    test_maps();
    test_signs("x525");
    test_signs("paper");
    test_refused();
    closed_loop_paper("step-roll", "roll_rad", 10, 4, 15, 1.5);
    closed_loop_paper("step-pitch", "pitch_rad", 10, 4, 15, 1.5);
    closed_loop_paper("step-yaw", "yaw_rad", 30, 6, 15, 1.5);
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_summary();
}
