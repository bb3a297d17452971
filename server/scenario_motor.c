/* scenario_motor.c — motor-step: one motor's PWM step, the bench's motor-response test.
 *
 * Open loop on `x525`: the chosen motor sits at from_us (its rotor already at the
 * speed the ESC curve gives for it), the others at others_us, and at step_time_s the
 * chosen motor jumps to to_us. The control metrics are those of that rotor's speed
 * (rpmN) against the ESC curve's steady speeds at from_us and to_us. On the real
 * board this is MAV_CMD_DO_MOTOR_TEST with the propellers off, which limits the values
 * a board run may ask for (board_can_test). */
#include "experiment.h"
#include "decimal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "flight/flight.h"

#define RADS_TO_RPM (60.0 / (2.0 * M_PI))

static int chosen_motor(const scenario_values_t *v)
{
    int m = (int)scenario_value(v, "motor") - 1;
    return m < 0 ? 0 : m >= AIRFRAME_MOTORS ? AIRFRAME_MOTORS - 1 : m;
}

static void motor_pwm(const scenario_values_t *v, double t_s, double pwm_us[AIRFRAME_MOTORS])
{
    int chosen = chosen_motor(v);
    for (int m = 0; m < AIRFRAME_MOTORS; m++)
        pwm_us[m] = scenario_value(v, "others_us");
    pwm_us[chosen] = t_s < scenario_value(v, "step_time_s") ? scenario_value(v, "from_us")
                                                             : scenario_value(v, "to_us");
}

static void motor_initial(const scenario_values_t *v, plant_t *p)
{
    double pwm[AIRFRAME_MOTORS], rads[AIRFRAME_MOTORS];
    motor_pwm(v, 0.0, pwm);
    for (int m = 0; m < AIRFRAME_MOTORS; m++)
        rads[m] = airframe_pwm_to_rads(p->af, pwm[m]);
    plant_set_rotors(p, rads);
}

static void motor_open_loop(const scenario_values_t *v, const airframe_t *af, double t_s,
                            exp_open_loop_t *out)
{
    (void)af;
    out->kind = EXP_OPEN_PWM_US;
    motor_pwm(v, t_s, out->value);
}

static void motor_metric(const scenario_values_t *v, const airframe_t *af,
                         exp_metric_def_t *out)
{
    static const char *const column[AIRFRAME_MOTORS] = {"rpm1", "rpm2", "rpm3", "rpm4"};
    double step_time_s = scenario_value(v, "step_time_s");
    *out = (exp_metric_def_t){
        .active = true, .has_step = true,
        .column = sample_column_index(column[chosen_motor(v)]),
        .step_time_s = step_time_s, .window_start_s = step_time_s,
        .from = airframe_pwm_to_rads(af, scenario_value(v, "from_us")) * RADS_TO_RPM,
        .to = airframe_pwm_to_rads(af, scenario_value(v, "to_us")) * RADS_TO_RPM,
    };
}

/* On a board the run is the firmware's motor test (MAV_CMD_DO_MOTOR_TEST), which drives
 * one output at a time, the others off, and only pulses in 1000..MOT_PWM_CEIL (the
 * flight code's table default: an open-loop run sets no gains): values outside that
 * would record a motor the board never drove. 0, or -1 with the reason. */
static int board_can_test(const scenario_values_t *v, char *err, size_t errlen)
{
    if (!v->board || !strcmp(v->board, "none"))
        return 0;
    flight_param_info_t info;
    int i = flight_param_find("MOT_PWM_CEIL");
    double ceil_us = i >= 0 && flight_param_info(i, &info) ? info.def : 1900.0;
    if (scenario_value(v, "others_us") != 1000.0) {
        snprintf(err, errlen, "others_us=%s cannot run on board %s: its motor test drives one "
                              "motor at a time, the others stopped (others_us=1000; other "
                              "values only on board none)",
                 decimal_shortest(scenario_value(v, "others_us")).s, v->board);
        return -1;
    }
    static const char *const keys[] = { "from_us", "to_us" };
    for (int k = 0; k < 2; k++) {
        double us = scenario_value(v, keys[k]);
        if (us < 1000.0 || us > ceil_us) {
            snprintf(err, errlen, "%s=%s cannot run on board %s: its motor test takes pulses "
                                  "from 1000 to %g us (MOT_PWM_CEIL); wider only on board none",
                     keys[k], decimal_shortest(us).s, v->board, ceil_us);
            return -1;
        }
    }
    return 0;
}

/* A step between two pulse widths the ESC turns into the same speed (both below
 * esc_min_us, both above esc_max_us, or equal) has no response to measure. */
static int motor_check(const scenario_values_t *v, const airframe_t *af, char *err,
                       size_t errlen)
{
    if (board_can_test(v, err, errlen) != 0)
        return -1;
    double from_us = scenario_value(v, "from_us"), to_us = scenario_value(v, "to_us");
    double from_rads = airframe_pwm_to_rads(af, from_us), to_rads = airframe_pwm_to_rads(af, to_us);
    if (from_rads != to_rads)
        return 0;
    snprintf(err, errlen, "from_us=%s to to_us=%s is no step: the ESC of airframe %s gives "
                          "both %g rpm (its range is %g to %g us)",
             decimal_shortest(from_us).s, decimal_shortest(to_us).s, af->name, from_rads * RADS_TO_RPM, af->esc_min_us, af->esc_max_us);
    return -1;
}

static const scenario_param_t motor_params[] = {
    {"motor", 1, "", "which motor steps (1-4, the airframe's numbering)", 1, 4, true},
    {"from_us", 1300, "us", "pulse width before the step", 800, 2000, false},
    {"to_us", 1600, "us", "pulse width after the step", 800, 2000, false},
    {"step_time_s", 0.5, "s", "time of the step", 0, 86400, false},
    {"others_us", 1000, "us", "pulse width of the other motors (1000: stopped)", 800, 2000, false},
    {0},
};

const scenario_t scenario_motor_step = {
    .name = "motor-step",
    .description = "One motor's PWM step from from_us to to_us at step_time_s (rotor speed response)",
    .default_airframe = "x525", .closed_loop = false, .default_duration_s = 2.0,
    .params = motor_params, .initial = motor_initial, .open_loop = motor_open_loop,
    .metric = motor_metric, .check = motor_check,
};
