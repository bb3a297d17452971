/* metrics.h — a run's control metrics, accumulated one sample at a time.
 *
 * Defined (DESIGN.md) on the scenario's controlled variable y (exp_metric_def_t):
 * the commanded target r(t) is `from` before the step and `to` after it, and
 * d = to - from. The two error figures are measured against that command, so a
 * constant offset (a controller that holds 0.4 m under its altitude setpoint) is
 * counted in full:
 *   steady_state_error mean of r - y over the last second of the run (signed): the
 *                      second before the planned end for a run that went to its end,
 *                      the second before its last sample for one stopped earlier;
 *                      NaN unless that second lies wholly after the step, strictly
 *                      (a step exactly a second before the end leaves only its
 *                      transient there), or, for hover, within its window;
 *   rms_error          RMS of r - y from window_start_s to the end.
 * The step-response figures describe the response to the step itself, its change
 * from where y was: they use the step's own baseline b, y's mean over the 0.5 s
 * before the step (the nominal `from` if there is none), with the target moved with
 * it to b + d; so a level offset that no sensor can reveal (an accelerometer bias
 * tilts the whole flight) does not make the step look slow or overshooting:
 *   rise_time_s        time from y first reaching b + 0.1 d to first reaching
 *                      b + 0.9 d (linear interpolation between samples);
 *   overshoot_pct      largest excursion of y beyond b + d, in the step's direction,
 *                      after the step, as a percentage of |d| (0 if none); known
 *                      only once y has passed b + d and turned back (a sample below
 *                      its running peak) or has settled (held in the band); else NaN,
 *                      "the run ended before its peak" (a response still rising, or
 *                      still at its highest, at the end has not shown its peak);
 *   settling_time_s    time after the step from which y stays within 2 % of |d| of
 *                      b + d to the end of the run, held there for at least the
 *                      second before its last sample (NaN: never settled, or not for
 *                      a second; a stopped run ends at its last sample, not at the
 *                      planned end);
 *   step_error         mean of (b + d) - y over the last second: the step's own
 *                      steady-state error, without the offset it started from
 *                      (steady_state_error minus (from - b)); NaN when the step
 *                      falls within the last second, as steady_state_error.
 * Without a step (hover) only steady_state_error and rms_error apply. On an angle that
 * wraps at +-pi (yaw_rad, roll_rad) y is followed continuously across the wrap (a 180
 * deg yaw step that ends at -179.9 deg is at 180.1 deg), r - y is the angle difference
 * wrapped to +-pi, and the settling band is measured the same way; so a step that ends
 * the other way round (-180 deg for +180) still settles with no error, though its rise
 * time, which follows the step's direction, is then NaN. A step at or after the run's
 * end has none of these (no sample after it); one at t = 0 is measured from the
 * nominal `from` for want of samples before it (where every scenario starts the
 * plant), one before half a second from the mean of the samples it has. Each metric that applies but is NaN has its reason in
 * metrics_t.not_measured ("NAMES: WHY; ..."), which the run stores as a note
 * event (the JSON holds numbers only). Everything is online and O(1) per sample; what
 * a run keeps is its last second of errors (a fixed ring). wall_s and the link metrics
 * are set by the run itself. A value that does not apply is NaN and is left out of the JSON. */
#ifndef HILBENCH_METRICS_H
#define HILBENCH_METRICS_H

#include <jansson.h>

#include "experiment.h"

/* The samples of one second at EXP_RATE_MAX_HZ, with room for both ends. */
#define METRICS_RING ((long)EXP_RATE_MAX_HZ + 16)

/* Room for every reason at once (each ~100 characters). */
#define METRICS_NOT_MEASURED_LEN 640

typedef struct metrics {
    double rise_time_s, overshoot_pct, settling_time_s, steady_state_error, rms_error;
    double step_error;
    double wall_s;
    /* Why each control metric that applies is NaN: "NAMES: WHY; ...", "" when all are
     * there (stored by the run as the note "not measured: ..."). */
    char not_measured[METRICS_NOT_MEASURED_LEN];
} metrics_t;

typedef struct metrics_acc {
    exp_metric_def_t def;     /* as commanded: the errors' target */
    double base_from, base_to; /* the step's own baseline and target (set at the step) */
    double end_s;             /* planned end of the run: the last second is before it */
    double last_t;            /* time of the last sample added (NaN: none yet) */
    double prev_t, prev_y;    /* previous sample after the step (for interpolation) */
    bool have_prev;
    double t10, t90;          /* NaN until crossed */
    double peak;              /* largest (y - to) * sign(d) after the step */
    bool peak_seen;           /* y passed the target and a later sample fell below peak */
    double enter_t;           /* time y last entered the 2 % band; NaN while outside */
    double first_t_after;     /* time of the first sample after the step */
    double pre_sum; long pre_n; /* y over the baseline window before the step */
    bool based;               /* base_from/base_to set */
    bool angle;               /* the column wraps at +-pi (yaw_rad, roll_rad) */
    bool have_angle;
    double angle_prev;        /* the last y, unwrapped */
    double sq_sum; long sq_n;
    double ss_sum; long ss_n;
    double step_ss_sum;       /* the step's own error over the same last second */
    /* The last second before the last sample, for a run stopped before its planned
     * last second: (t, r - y, (b + d) - y) of each sample, oldest first from ring_head.
     * Bounded by the highest rate (EXP_RATE_MAX_HZ samples a second, and the one at
     * each end). */
    struct { double t, err, step_err; } ring[METRICS_RING];
    long ring_head, ring_n;
    double spacing_s;         /* the time between the last two samples (0: one yet) */
} metrics_acc_t;

void metrics_begin(metrics_acc_t *m, const exp_metric_def_t *def, double end_s);
void metrics_add(metrics_acc_t *m, const sample_t *s);
void metrics_result(const metrics_acc_t *m, metrics_t *out);

/* The metrics as a JSON object, NaN values left out; caller owns the reference. */
json_t *metrics_to_json(const metrics_t *m);

#endif
