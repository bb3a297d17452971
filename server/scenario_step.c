/* scenario_step.c — the closed-loop scenarios on `x525`: hover, and a step in roll,
 * pitch, yaw or altitude.
 *
 * Each starts hovering at alt_m: the plant is placed at that altitude, level, at rest,
 * with the rotors at the speed that carries the weight, so the run measures the
 * controller's step response rather than a take-off. The step is held from
 * step_time_s to the end; the control metrics (metrics.h) are computed on the stepped
 * variable. Hover has no step: its error is measured after settle_s. */
#include "experiment.h"
#include "decimal.h"

#include <math.h>
#include <stdio.h>

#define DEG_TO_RAD (M_PI / 180.0)

typedef enum { AXIS_NONE, AXIS_ROLL, AXIS_PITCH, AXIS_YAW, AXIS_ALT } step_axis_t;

static void hover_initial(const scenario_values_t *v, plant_t *p)
{
    const airframe_t *af = p->af;
    double w = sqrt(af->mass_kg * af->g_ms2 / (AIRFRAME_MOTORS * af->k_thrust));
    if (af->rotor_max_rads > 0 && w > af->rotor_max_rads)
        w = af->rotor_max_rads;
    double rads[AIRFRAME_MOTORS] = {w, w, w, w};
    p->s.pos_m[2] = -scenario_value(v, "alt_m");
    p->on_ground = false;
    plant_set_rotors(p, rads);
}

static step_axis_t axis_of(const scenario_t *sc)
{
    extern const scenario_t scenario_step_roll, scenario_step_pitch, scenario_step_yaw,
        scenario_step_alt;
    if (sc == &scenario_step_roll) return AXIS_ROLL;
    if (sc == &scenario_step_pitch) return AXIS_PITCH;
    if (sc == &scenario_step_yaw) return AXIS_YAW;
    if (sc == &scenario_step_alt) return AXIS_ALT;
    return AXIS_NONE;
}

/* The step's size in the variable's own unit (rad or m). */
static double step_size(const scenario_values_t *v, step_axis_t axis)
{
    if (axis == AXIS_NONE) return 0.0;
    if (axis == AXIS_ALT) return scenario_value(v, "step_m");
    return scenario_value(v, "step_deg") * DEG_TO_RAD;
}

static void step_setpoint(const scenario_values_t *v, double t_s, exp_setpoint_t *sp)
{
    step_axis_t axis = axis_of(v->sc);
    *sp = (exp_setpoint_t){.alt_m = scenario_value(v, "alt_m"), .alt_hold = true,
                           .thrust = NAN};
    if (axis == AXIS_NONE || t_s < scenario_value(v, "step_time_s"))
        return;
    double d = step_size(v, axis);
    switch (axis) {
    case AXIS_ROLL: sp->roll_rad = d; break;
    case AXIS_PITCH: sp->pitch_rad = d; break;
    case AXIS_YAW: sp->yaw_rad = d; break;
    case AXIS_ALT: sp->alt_m += d; break;
    case AXIS_NONE: break;
    }
}

static void step_metric(const scenario_values_t *v, const airframe_t *af,
                        exp_metric_def_t *out)
{
    (void)af;
    step_axis_t axis = axis_of(v->sc);
    static const char *const column[] = {
        [AXIS_NONE] = "alt_m", [AXIS_ROLL] = "roll_rad", [AXIS_PITCH] = "pitch_rad",
        [AXIS_YAW] = "yaw_rad", [AXIS_ALT] = "alt_m",
    };
    double from = axis == AXIS_ALT ? scenario_value(v, "alt_m") : 0.0;
    *out = (exp_metric_def_t){.active = true, .column = sample_column_index(column[axis]),
                              .from = from};
    if (axis == AXIS_NONE) {
        out->from = out->to = scenario_value(v, "alt_m");
        out->window_start_s = scenario_value(v, "settle_s");
        return;
    }
    out->has_step = true;
    out->step_time_s = out->window_start_s = scenario_value(v, "step_time_s");
    out->to = from + step_size(v, axis);
}

/* The lowest altitude a closed-loop run hovers at (alt_m's minimum): a step-alt
 * target below it would fly into the ground (or below where it stands). */
#define STEP_MIN_ALT_M 0.2
#define STEP_MIN_DEG 0.1 /* the smallest angle step whose metrics mean something */
#define STEP_MIN_M 0.01  /* the smallest altitude step */

/* A step of zero has no response to measure; a step-alt target must stay above the
 * lowest hover altitude. */
static int step_check(const scenario_values_t *v, const airframe_t *af, char *err,
                      size_t errlen)
{
    (void)af;
    step_axis_t axis = axis_of(v->sc);
    if (axis == AXIS_NONE)
        return 0;
    const char *key = axis == AXIS_ALT ? "step_m" : "step_deg";
    double step = scenario_value(v, key);
    if (step == 0.0) {
        snprintf(err, errlen, "%s=0: a step of zero leaves no response to measure (give "
                              "%s a nonzero value, or run hover)",
                 key, key);
        return -1;
    }
    /* below the sensors' noise and the controller's deadband a step's rise and overshoot
     * are noise divided by a tiny number */
    double min_step = axis == AXIS_ALT ? STEP_MIN_M : STEP_MIN_DEG;
    if (fabs(step) < min_step) {
        snprintf(err, errlen, "%s=%s is too small a step to measure (at least %g in size)",
                 key, decimal_shortest(step).s, min_step);
        return -1;
    }

    if (axis != AXIS_ALT)
        return 0;
    double target_m = scenario_value(v, "alt_m") + scenario_value(v, "step_m");
    if (target_m < STEP_MIN_ALT_M - 1e-9) { /* 1 - 0.8 is 0.19999999999999996 */
        snprintf(err, errlen, "the step-alt target alt_m + step_m = %s + %s = %g m is below "
                              "%g m, the lowest altitude a run hovers at (raise alt_m or "
                              "shorten the step down)",
                 decimal_shortest(scenario_value(v, "alt_m")).s,
                 decimal_shortest(scenario_value(v, "step_m")).s, target_m,
                 STEP_MIN_ALT_M);
        return -1;
    }
    return 0;
}

static const scenario_param_t hover_params[] = {
    {"alt_m", 1.0, "m", "hover altitude (the run starts hovering there)", STEP_MIN_ALT_M, 100, false},
    {"settle_s", 5.0, "s", "errors are measured from this time on", 0, 86400, false},
    {0},
};

#define ANGLE_STEP_PARAMS(deg, limit)                                                     \
    {                                                                              \
        {"alt_m", 1.0, "m", "hover altitude (the run starts hovering there)", STEP_MIN_ALT_M, 100, false},     \
        {"step_deg", deg, "deg", "step size", -limit, limit, false},                                     \
        {"step_time_s", 1.0, "s", "time of the step", 0, 86400, false},                             \
        {0},                                                              \
    }

static const scenario_param_t roll_params[] = ANGLE_STEP_PARAMS(10.0, 45.0);
static const scenario_param_t pitch_params[] = ANGLE_STEP_PARAMS(10.0, 45.0);
/* not a half turn: it has no direction (the vehicle may turn either way, and +180 and
 * -180 would fly the same with different metrics) */
static const scenario_param_t yaw_params[] = ANGLE_STEP_PARAMS(30.0, 179.9);
static const scenario_param_t alt_params[] = {
    {"alt_m", 1.0, "m", "hover altitude (the run starts hovering there)", STEP_MIN_ALT_M, 100, false},
    {"step_m", 0.5, "m", "altitude step (up is positive)", -10, 10, false},
    {"step_time_s", 1.0, "s", "time of the step", 0, 86400, false},
    {0},
};

#define CLOSED_LOOP(var, nm, desc, dur, prm)                                       \
    const scenario_t var = {                                                       \
        .name = nm, .description = desc, .default_airframe = "x525",               \
        .closed_loop = true, .default_duration_s = dur, .params = prm,             \
        .initial = hover_initial, .setpoint = step_setpoint, .metric = step_metric, \
        .check = step_check,                                                       \
    }

CLOSED_LOOP(scenario_hover, "hover", "Hold altitude alt_m, level, yaw 0", 20.0, hover_params);
CLOSED_LOOP(scenario_step_roll, "step-roll", "Hover, then a roll step of step_deg at step_time_s",
            4.0, roll_params);
CLOSED_LOOP(scenario_step_pitch, "step-pitch",
            "Hover, then a pitch step of step_deg at step_time_s", 4.0, pitch_params);
CLOSED_LOOP(scenario_step_yaw, "step-yaw", "Hover, then a yaw step of step_deg at step_time_s",
            5.0, yaw_params);
CLOSED_LOOP(scenario_step_alt, "step-alt", "Hover, then an altitude step of step_m at step_time_s",
            6.0, alt_params);
