/* test_scenario.c — the scenario table: every scenario the design names is there with
 * sane defaults; setpoints over time, open-loop commands, initial states and metric
 * definitions say what each scenario promises. */
#include "check.h"
#include "experiment.h"

#include <math.h>
#include <string.h>

static scenario_values_t defaults(const char *name)
{
    scenario_values_t v = {.sc = scenario_find(name)};
    for (int i = 0; v.sc && v.sc->params[i].key; i++)
        v.value[i] = v.sc->params[i].default_value;
    return v;
}

static void set(scenario_values_t *v, const char *key, double value)
{
    v->value[scenario_param_index(v->sc, key)] = value;
}

static void check_table(void)
{
    static const char *const names[] = {"paper-fig4", "paper-fig5", "paper-fig6", "hover",
                                        "step-roll", "step-pitch", "step-yaw", "step-alt",
                                        "motor-step", NULL};
    for (int i = 0; names[i]; i++) {
        const scenario_t *sc = scenario_find(names[i]);
        CHECK(sc != NULL, "scenario %s exists", names[i]);
        if (!sc) continue;
        CHECK(sc->default_duration_s > 0, "%s has a duration", names[i]);
        CHECK(sc->closed_loop == (strncmp(names[i], "step", 4) == 0 || !strcmp(names[i], "hover")),
              "%s open/closed loop", names[i]);
        CHECK(strcmp(sc->default_airframe, strncmp(names[i], "paper", 5) ? "x525" : "paper") == 0,
              "%s airframe %s", names[i], sc->default_airframe);
        for (int k = 0; sc->params[k].key; k++) {
            const scenario_param_t *p = &sc->params[k];
            CHECK(p->default_value >= p->min && p->default_value <= p->max,
                  "%s.%s default in range", names[i], p->key);
            CHECK(p->unit && p->description && p->description[0], "%s.%s documented", names[i], p->key);
        }
        json_t *j = scenario_to_json(sc);
        CHECK(j && json_is_array(json_object_get(j, "params")), "%s as JSON", names[i]);
        json_decref(j);
    }
    CHECK(scenario_find("nope") == NULL, "unknown scenario");
    CHECK(scenario_param_index(scenario_find("hover"), "nope") == -1, "unknown parameter");
}

static void check_paper(void)
{
    airframe_t af;
    char err[256];
    CHECK(airframe_load("paper", &af, err, sizeof err) == 0, "paper airframe: %s", err);
    const double w2000 = 2000 * 2 * M_PI / 60, w2010 = 2010 * 2 * M_PI / 60;
    struct { const char *name; double w[4]; } cases[] = {
        {"paper-fig4", {w2010, w2010, w2000, w2000}},
        {"paper-fig5", {w2000, w2010, w2000, w2010}},
        {"paper-fig6", {w2010, w2000, w2000, w2010}},
    };
    for (int c = 0; c < 3; c++) {
        scenario_values_t v = defaults(cases[c].name);
        exp_open_loop_t ol;
        v.sc->open_loop(&v, &af, 0.5, &ol);
        CHECK(ol.kind == EXP_OPEN_ROTOR_RADS, "%s commands rotor speeds", cases[c].name);
        for (int m = 0; m < 4; m++)
            CHECK_NEAR(ol.value[m], cases[c].w[m], 1e-12, cases[c].name);
        plant_t p;
        plant_init(&p, &af);
        v.sc->initial(&v, &p);
        for (int m = 0; m < 4; m++)
            CHECK_NEAR(p.s.rotor_rads[m], cases[c].w[m], 1e-12, "starts at commanded speed");
        exp_metric_def_t d;
        v.sc->metric(&v, &af, &d);
        CHECK(!d.active, "%s has no control metrics", cases[c].name);
    }
}

static void check_steps(void)
{
    airframe_t af;
    char err[256];
    CHECK(airframe_load("x525", &af, err, sizeof err) == 0, "x525 airframe: %s", err);
    scenario_values_t v = defaults("step-roll");
    set(&v, "step_deg", 10);
    set(&v, "step_time_s", 2);
    set(&v, "alt_m", 1.5);
    exp_setpoint_t sp;
    v.sc->setpoint(&v, 1.99, &sp);
    CHECK(sp.alt_hold && sp.alt_m == 1.5 && sp.roll_rad == 0, "before the step: hover");
    v.sc->setpoint(&v, 2.0, &sp);
    CHECK_NEAR(sp.roll_rad, 10 * M_PI / 180, 1e-15, "after the step: roll");
    CHECK(sp.pitch_rad == 0 && sp.yaw_rad == 0, "only roll steps");
    exp_metric_def_t d;
    v.sc->metric(&v, &af, &d);
    CHECK(d.active && d.has_step && d.column == sample_column_index("roll_rad") &&
          d.step_time_s == 2 && d.from == 0 && fabs(d.to - 10 * M_PI / 180) < 1e-15,
          "roll metric definition");
    plant_t p;
    plant_init(&p, &af);
    v.sc->initial(&v, &p);
    double weight = af.mass_kg * af.g_ms2, thrust = 0;
    for (int m = 0; m < 4; m++)
        thrust += af.k_thrust * p.s.rotor_rads[m] * p.s.rotor_rads[m];
    CHECK_NEAR(thrust, weight, 1e-9 * weight, "starts with thrust = weight");
    CHECK_NEAR(-p.s.pos_m[2], 1.5, 1e-15, "starts at alt_m");
    CHECK(!p.on_ground, "starts airborne");

    scenario_values_t a = defaults("step-alt");
    a.sc->setpoint(&a, 5.0, &sp);
    CHECK_NEAR(sp.alt_m, 1.5, 1e-15, "altitude step 1 m + 0.5 m");
    a.sc->metric(&a, &af, &d);
    CHECK(d.column == sample_column_index("alt_m") && d.from == 1.0 && d.to == 1.5, "alt metric");

    scenario_values_t y = defaults("step-yaw");
    y.sc->setpoint(&y, 3.0, &sp);
    CHECK_NEAR(sp.yaw_rad, 30 * M_PI / 180, 1e-15, "yaw step default 30 deg");

    scenario_values_t h = defaults("hover");
    h.sc->setpoint(&h, 10.0, &sp);
    CHECK(sp.alt_hold && sp.alt_m == 1.0 && sp.roll_rad == 0 && sp.pitch_rad == 0, "hover setpoint");
    h.sc->metric(&h, &af, &d);
    CHECK(d.active && !d.has_step && d.window_start_s == 5.0 && d.to == 1.0, "hover metric");
}

static void check_motor_step(void)
{
    airframe_t af;
    char err[256];
    airframe_load("x525", &af, err, sizeof err);
    scenario_values_t v = defaults("motor-step");
    set(&v, "motor", 3);
    exp_open_loop_t ol;
    v.sc->open_loop(&v, &af, 0.1, &ol);
    CHECK(ol.kind == EXP_OPEN_PWM_US && ol.value[2] == 1300 && ol.value[0] == 1000 &&
          ol.value[1] == 1000 && ol.value[3] == 1000, "before the step");
    v.sc->open_loop(&v, &af, 0.5, &ol);
    CHECK(ol.value[2] == 1600 && ol.value[0] == 1000, "after the step");
    exp_metric_def_t d;
    v.sc->metric(&v, &af, &d);
    CHECK(d.column == sample_column_index("rpm3"), "metric on rpm3");
    CHECK_NEAR(d.to, airframe_pwm_to_rads(&af, 1600) * 60 / (2 * M_PI), 1e-9, "target speed");
    plant_t p;
    plant_init(&p, &af);
    v.sc->initial(&v, &p);
    CHECK_NEAR(p.s.rotor_rads[2], airframe_pwm_to_rads(&af, 1300), 1e-12, "starts at from_us speed");
    CHECK(p.s.rotor_rads[0] == 0, "others stopped");
}

int main(void)
{
    check_table();
    check_paper();
    check_steps();
    check_motor_step();
    return check_summary();
}
