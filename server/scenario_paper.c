/* scenario_paper.c — the paper's open-loop figures on the `paper` airframe.
 *
 * Figs. 4-6 hold each rotor at a fixed speed from t = 0, starting at rest with the
 * motors already at their commanded speed (the paper's model has no motor dynamics).
 * Fig. 4: motors 1, 2 at 2010 rpm, 3, 4 at 2000 (yaw and altitude grow); Fig. 5:
 * motors 2, 4 faster (pitch); Fig. 6: motors 1, 4 faster (roll). Motor numbers are the
 * paper's, which the `paper` airframe keeps. The speeds are parameters, so a student
 * can try other combinations. */
#include "experiment.h"

#include <math.h>

static void paper_commands(const scenario_values_t *v, double out_rads[AIRFRAME_MOTORS])
{
    static const char *const keys[AIRFRAME_MOTORS] = {"rpm1", "rpm2", "rpm3", "rpm4"};
    for (int m = 0; m < AIRFRAME_MOTORS; m++)
        out_rads[m] = scenario_value(v, keys[m]) * PLANT_RADS_PER_RPM;
}

static void paper_initial(const scenario_values_t *v, plant_t *p)
{
    double rads[AIRFRAME_MOTORS];
    paper_commands(v, rads);
    plant_set_rotors(p, rads);
}

static void paper_open_loop(const scenario_values_t *v, const airframe_t *af, double t_s,
                            exp_open_loop_t *out)
{
    (void)af;
    (void)t_s;
    out->kind = EXP_OPEN_ROTOR_RADS;
    paper_commands(v, out->value);
}

static void paper_metric(const scenario_values_t *v, const airframe_t *af,
                         exp_metric_def_t *out)
{
    (void)v;
    (void)af;
    out->active = false; /* open loop: nothing is controlled */
}

#define PAPER_PARAMS(r1, r2, r3, r4)                                              \
    {                                                                             \
        {"rpm1", r1, "rpm", "motor 1 speed (the airframe's numbering)", 0, 20000, false}, \
        {"rpm2", r2, "rpm", "motor 2 speed (the airframe's numbering)", 0, 20000, false}, \
        {"rpm3", r3, "rpm", "motor 3 speed (the airframe's numbering)", 0, 20000, false}, \
        {"rpm4", r4, "rpm", "motor 4 speed (the airframe's numbering)", 0, 20000, false}, \
        {0},                                                             \
    }

static const scenario_param_t fig4_params[] = PAPER_PARAMS(2010, 2010, 2000, 2000);
static const scenario_param_t fig5_params[] = PAPER_PARAMS(2000, 2010, 2000, 2010);
static const scenario_param_t fig6_params[] = PAPER_PARAMS(2010, 2000, 2000, 2010);

const scenario_t scenario_paper_fig4 = {
    .name = "paper-fig4",
    .description = "Paper Fig. 4: motors 1,2 at 2010 rpm, 3,4 at 2000; yaw and altitude grow",
    .default_airframe = "paper", .closed_loop = false, .default_duration_s = 2.0,
    .params = fig4_params, .initial = paper_initial, .open_loop = paper_open_loop,
    .metric = paper_metric,
};

const scenario_t scenario_paper_fig5 = {
    .name = "paper-fig5",
    .description = "Paper Fig. 5: motors 2,4 at 2010 rpm, 1,3 at 2000; pitch and altitude grow",
    .default_airframe = "paper", .closed_loop = false, .default_duration_s = 0.6,
    .params = fig5_params, .initial = paper_initial, .open_loop = paper_open_loop,
    .metric = paper_metric,
};

const scenario_t scenario_paper_fig6 = {
    .name = "paper-fig6",
    .description = "Paper Fig. 6: motors 1,4 at 2010 rpm, 2,3 at 2000; roll and altitude grow",
    .default_airframe = "paper", .closed_loop = false, .default_duration_s = 0.6,
    .params = fig6_params, .initial = paper_initial, .open_loop = paper_open_loop,
    .metric = paper_metric,
};
