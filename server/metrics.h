/* metrics.h — a run's control metrics, accumulated one sample at a time.
 *
 * Defined (DESIGN.md) on the scenario's controlled variable y (exp_metric_def_t):
 * the target r(t) is `from` before the step and `to` after it, and with
 * d = to - from. A step's response is its change from where y was: `from` is taken as
 * y's mean over the 0.5 s before the step (the nominal `from` if there is none) and
 * `to` moves with it, so a constant level offset that no sensor can reveal (an
 * accelerometer bias tilts the whole flight) is not counted as step error:
 *   rise_time_s        time from y first reaching from + 0.1 d to first reaching
 *                      from + 0.9 d (linear interpolation between samples);
 *   overshoot_pct      largest excursion of y beyond `to`, in the step's direction,
 *                      after the step, as a percentage of |d| (0 if none);
 *   settling_time_s    time after the step from which y stays within 2 % of |d| of
 *                      `to` to the end of the run (NaN: never settled);
 *   steady_state_error mean of r - y over the last second of the run (signed);
 *   rms_error          RMS of r - y from window_start_s to the end.
 * Without a step (hover) only the last two apply. On an angle that wraps at +-pi
 * (yaw_rad, roll_rad) y is followed continuously across the wrap (a 180 deg yaw step
 * that ends at -179.9 deg is at 180.1 deg), r - y is the angle difference wrapped to
 * +-pi, and the settling band is measured the same way; so a step that ends the
 * other way round (-180 deg for +180) still settles with no error, though its rise
 * time, which follows the step's direction, is then NaN. Everything is online and O(1) per
 * sample, so a long run costs no memory. wall_s and the link metrics are set by the
 * run itself. A value that does not apply is NaN and is left out of the JSON. */
#ifndef HILBENCH_METRICS_H
#define HILBENCH_METRICS_H

#include <jansson.h>

#include "experiment.h"

typedef struct metrics {
    double rise_time_s, overshoot_pct, settling_time_s, steady_state_error, rms_error;
    double wall_s;
} metrics_t;

typedef struct metrics_acc {
    exp_metric_def_t def;
    double end_s;             /* simulated end of the run: the last second is before it */
    double prev_t, prev_y;    /* previous sample after the step (for interpolation) */
    bool have_prev;
    double t10, t90;          /* NaN until crossed */
    double peak;              /* largest (y - to) * sign(d) after the step */
    double enter_t;           /* time y last entered the 2 % band; NaN while outside */
    double first_t_after;     /* time of the first sample after the step */
    double pre_sum; long pre_n; /* y over the baseline window before the step */
    bool based;               /* from/to moved to the measured baseline */
    bool angle;               /* the column wraps at +-pi (yaw_rad, roll_rad) */
    bool have_angle;
    double angle_prev;        /* the last y, unwrapped */
    double sq_sum; long sq_n;
    double ss_sum; long ss_n;
} metrics_acc_t;

void metrics_begin(metrics_acc_t *m, const exp_metric_def_t *def, double end_s);
void metrics_add(metrics_acc_t *m, const sample_t *s);
void metrics_result(const metrics_acc_t *m, metrics_t *out);

/* The metrics as a JSON object, NaN values left out; caller owns the reference. */
json_t *metrics_to_json(const metrics_t *m);

#endif
