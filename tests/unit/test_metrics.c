/* test_metrics.c — the step-response metrics on traces with known answers: a
 * first-order response (rise time tau*ln 9, no overshoot, settling tau*ln 50), a
 * damped second-order one (overshoot exp(-zeta*pi/sqrt(1-zeta^2))), a step down, a
 * response that never settles, and hover's error-only metrics; and on yaw, which
 * wraps at +-180 deg, steps of 180 and 170 deg (the response reported wrapped, as
 * plant_euler does) give the metrics of the same response unwrapped, and a 180 deg
 * step that ends the other way round (-180) settles with no error. A level offset
 * before the step leaves the step-response figures and step_error as without it but
 * is counted in full in steady_state_error and rms_error (measured against the
 * command); a step within the last second has no step_error, no steady_state_error
 * (the last second would average the hover before the step with the transient) and no
 * settling time, and a response in the band for less than the last second has not
 * settled; a run stopped before its planned end is measured to its last sample, its
 * errors over the second before it. */
#include "check.h"
#include "metrics.h"

#include <math.h>
#include <string.h>

#define DT 0.0001

static double yaw_scale; /* the yaw traces: a second-order step of this size */
static double yaw_unwrapped(double t);
static metrics_t run_column(const exp_metric_def_t *def, double end_s, double (*y)(double t),
                            bool wrapped);

/* y(t) into def's column (roll_rad in these traces), as recorded. */
static metrics_t run_trace(const exp_metric_def_t *def, double end_s, double (*y)(double t))
{
    return run_column(def, end_s, y, false);
}

static const double tau = 0.2, t_step = 1.0;
static double first_order(double t) { return t < t_step ? 0.0 : 2.0 * (1.0 - exp(-(t - t_step) / tau)); }
static double first_order_down(double t) { return t < t_step ? 2.0 : 2.0 * exp(-(t - t_step) / tau); }

static const double zeta = 0.5, wn = 10.0;
static double second_order(double t)
{
    if (t < t_step) return 0.0;
    double u = t - t_step, wd = wn * sqrt(1 - zeta * zeta);
    return 1.0 - exp(-zeta * wn * u) * (cos(wd * u) + zeta / sqrt(1 - zeta * zeta) * sin(wd * u));
}
static double offset_first_order(double t) { return 0.3 + first_order(t); }
static double never_settles(double t) { return t < t_step ? 0.0 : 1.0 + 0.5 * sin(20 * t); }
static double hover_wobble(double t) { return 1.0 + 0.03 * sin(2 * M_PI * t) + (t > 9 ? 0.01 : 0.0); }

static double yaw_unwrapped(double t) { return yaw_scale * second_order(t); }

/* A fast first-order step of 2 at 3.5 s: in the 2 % band 0.05 ln 50 = 0.196 s later. */
static const double late_step = 3.5, late_tau = 0.05;
static double late_first_order(double t)
{
    return t < late_step ? 0.0 : 2.0 * (1.0 - exp(-(t - late_step) / late_tau));
}

/* y(t) of a run planned to end_s that was stopped at stop_s (its last sample). */
static metrics_t run_stopped(const exp_metric_def_t *def, double end_s, double stop_s,
                             double (*y)(double t))
{
    metrics_acc_t acc;
    metrics_begin(&acc, def, end_s);
    sample_t s;
    sample_clear(&s);
    for (long i = 0; i * DT <= stop_s; i++) {
        s.t_s = i * DT;
        ((double *)&s)[def->column] = y(s.t_s);
        metrics_add(&acc, &s);
    }
    metrics_t m;
    metrics_result(&acc, &m);
    return m;
}

/* A run stopped (^C, a lost board) long before its planned end ends at its last
 * sample: in the band 0.08 s before it has not settled, nor has it a steady state
 * with the step 0.28 s before; one in the band for a second and more before its stop
 * has settled, as a run that went to its end. */
static void check_stopped_runs(void)
{
    exp_metric_def_t late = {.active = true, .has_step = true,
                             .column = sample_column_index("alt_m"),
                             .step_time_s = late_step, .window_start_s = late_step,
                             .from = 0, .to = 2};
    metrics_t m = run_stopped(&late, 10.0, 3.78, late_first_order);
    CHECK(isnan(m.settling_time_s), "stopped 0.08 s after entering the band: not settled (%g)",
          m.settling_time_s);
    CHECK(isnan(m.step_error), "stopped 0.28 s after the step: no step_error (%g)", m.step_error);
    CHECK(isnan(m.steady_state_error), "stopped 0.28 s after the step: no steady_state_error (%g)",
          m.steady_state_error);
    CHECK(!isnan(m.rise_time_s), "stopped after the rise: its rise time (%g)", m.rise_time_s);
    exp_metric_def_t early = {.active = true, .has_step = true,
                              .column = sample_column_index("alt_m"),
                              .step_time_s = t_step, .window_start_s = t_step, .from = 0, .to = 2};
    m = run_stopped(&early, 10.0, 3.0, first_order);
    CHECK_NEAR(m.settling_time_s, tau * log(50.0), 2e-4,
               "stopped 1.2 s after entering the band: settled");
}

/* The mean of to - y(t) over the samples t = i DT in [from_s, to_s]: the last
 * second's error as the samples give it. */
static double sample_mean(double (*y)(double t), double to, double from_s, double to_s)
{
    double sum = 0;
    long n = 0;
    for (long i = 0; i * DT <= to_s; i++)
        if (i * DT >= from_s) {
            sum += to - y(i * DT);
            n++;
        }
    return sum / (double)n;
}

/* A run stopped with no step near its end has the errors of the second before its
 * last sample (before: none, for want of samples in the second before the planned
 * end); a run that went to its end keeps those of the second before the planned end,
 * to the bit. */
static void check_stopped_errors(void)
{
    exp_metric_def_t early = {.active = true, .has_step = true,
                              .column = sample_column_index("alt_m"),
                              .step_time_s = t_step, .window_start_s = t_step, .from = 0, .to = 2};
    metrics_t m = run_stopped(&early, 10.0, 3.0, first_order);
    double want = sample_mean(first_order, 2.0, 3.0 - 1.0, 3.0);
    CHECK_NEAR(m.steady_state_error, want, 1e-12,
               "stopped at 3 s of 10: steady_state_error over [2, 3]");
    /* 2 e^{-(t-1)/tau} over t in [2, 3] */
    CHECK_NEAR(m.steady_state_error, 2.0 * tau * (exp(-1.0 / tau) - exp(-2.0 / tau)), 1e-4,
               "stopped at 3 s: the mean of the response's last second");
    CHECK_NEAR(m.step_error, want, 1e-12, "stopped at 3 s: step_error over [2, 3]");
    exp_metric_def_t hover = {.active = true, .column = sample_column_index("roll_rad"),
                              .from = 1, .to = 1, .window_start_s = 5.0};
    m = run_stopped(&hover, 10.0, 7.25, hover_wobble);
    CHECK_NEAR(m.steady_state_error, sample_mean(hover_wobble, 1.0, 6.25, 7.25), 1e-12,
               "hover stopped at 7.25 s of 10: steady_state_error over [6.25, 7.25]");
    /* Stopped 0.5 s before its end: the second before its last sample, not the half
     * second it had of the planned last second. */
    m = run_stopped(&early, 4.0, 3.5, first_order);
    CHECK_NEAR(m.steady_state_error, sample_mean(first_order, 2.0, 2.5, 3.5), 1e-12,
               "stopped at 3.5 s of 4: over [2.5, 3.5]");
    /* Went to its end (samples i DT < 4): the samples from 3 s on, summed in order, as
     * before; the same bits. */
    m = run_column(&early, 4.0, first_order, false);
    double sum = 0;
    long n = 0;
    for (long i = 0; i < lround(4.0 / DT); i++)
        if (i * DT >= 4.0 - 1.0) {
            sum += -(first_order(i * DT) - 2.0);
            n++;
        }
    CHECK(m.steady_state_error == sum / (double)n,
          "went to its end: steady_state_error the same bits (%.17g, %.17g)",
          m.steady_state_error, sum / (double)n);
}

/* y(t) into def's column, reported in (-pi, pi] if wrapped. */
static metrics_t run_column(const exp_metric_def_t *def, double end_s, double (*y)(double t),
                            bool wrapped)
{
    metrics_acc_t acc;
    metrics_begin(&acc, def, end_s);
    sample_t s;
    sample_clear(&s);
    long n = lround(end_s / DT);
    for (long i = 0; i < n; i++) {
        s.t_s = i * DT;
        double v = y(s.t_s);
        ((double *)&s)[def->column] = wrapped ? atan2(sin(v), cos(v)) : v;
        metrics_add(&acc, &s);
    }
    metrics_t m;
    metrics_result(&acc, &m);
    return m;
}

/* A yaw step of step_deg (second order, 16 % overshoot: a 180 deg step peaks at
 * 209 deg, reported as -151) against the same trace on a column that does not wrap. */
static void check_yaw_step(double step_deg)
{
    yaw_scale = step_deg * M_PI / 180.0;
    exp_metric_def_t yaw = {.active = true, .has_step = true,
                            .column = sample_column_index("yaw_rad"), .step_time_s = t_step,
                            .window_start_s = t_step, .from = 0, .to = yaw_scale};
    exp_metric_def_t plain = yaw;
    plain.column = sample_column_index("alt_m");
    metrics_t w = run_column(&yaw, 3.0, yaw_unwrapped, true);
    metrics_t u = run_column(&plain, 3.0, yaw_unwrapped, false);
    char what[64];
    snprintf(what, sizeof what, "yaw %g deg: overshoot", step_deg);
    CHECK_NEAR(w.overshoot_pct, u.overshoot_pct, 1e-6, what);
    CHECK_NEAR(w.overshoot_pct, 100.0 * exp(-zeta * M_PI / sqrt(1 - zeta * zeta)), 0.01, what);
    snprintf(what, sizeof what, "yaw %g deg: settling time", step_deg);
    CHECK_NEAR(w.settling_time_s, u.settling_time_s, 1e-9, what);
    snprintf(what, sizeof what, "yaw %g deg: rise time", step_deg);
    CHECK_NEAR(w.rise_time_s, u.rise_time_s, 1e-9, what);
    snprintf(what, sizeof what, "yaw %g deg: steady-state error", step_deg);
    CHECK_NEAR(w.steady_state_error, u.steady_state_error, 1e-9, what);
    CHECK(fabs(w.steady_state_error) < 0.01, "yaw %g deg: steady-state error %g near 0",
          step_deg, w.steady_state_error);
    snprintf(what, sizeof what, "yaw %g deg: rms error", step_deg);
    CHECK_NEAR(w.rms_error, u.rms_error, 1e-9, what);
}

static double yaw_other_way(double t) { return t < t_step ? 0.0 : -M_PI * (1.0 - exp(-(t - t_step) / tau)); }

int main(void)
{
    check_stopped_runs();
    check_stopped_errors();
    check_yaw_step(180);
    check_yaw_step(170);
    check_yaw_step(-170);
    exp_metric_def_t half_turn = {.active = true, .has_step = true,
                                  .column = sample_column_index("yaw_rad"),
                                  .step_time_s = t_step, .window_start_s = t_step, .from = 0,
                                  .to = M_PI};
    metrics_t h = run_column(&half_turn, 4.0, yaw_other_way, true);
    CHECK(fabs(h.step_error) < 0.01, "180 deg step ended at -180: step_error %g", h.step_error);
    CHECK(fabs(h.steady_state_error) < 0.01, "180 deg step ended at -180: sse %g", h.steady_state_error);
    CHECK(h.settling_time_s > 0.7 && h.settling_time_s < 0.9,
          "180 deg step ended at -180: settles in about tau ln 50 = 0.78 s (%g)", h.settling_time_s);

    exp_metric_def_t def = {.active = true, .has_step = true,
                            .column = sample_column_index("roll_rad"),
                            .step_time_s = t_step, .window_start_s = t_step, .from = 0, .to = 2};
    metrics_t m = run_trace(&def, 4.0, first_order);
    CHECK_NEAR(m.rise_time_s, tau * log(9.0), 2e-4, "first order rise time");
    CHECK_NEAR(m.overshoot_pct, 0.0, 1e-12, "first order overshoot");
    CHECK_NEAR(m.settling_time_s, tau * log(50.0), 2e-4, "first order settling time");
    /* mean error over the last second: 2 e^{-(t-1)/tau} over t in [3, 4) */
    double ss = 2.0 * tau * (exp(-2.0 / tau) - exp(-3.0 / tau));
    CHECK_NEAR(m.steady_state_error, ss, 1e-6, "first order steady state error");
    /* rms over [1, 4): sqrt(mean of 4 e^{-2u/tau}) */
    double rms = sqrt(4.0 * tau / 2.0 * (1 - exp(-2 * 3.0 / tau)) / 3.0);
    CHECK_NEAR(m.rms_error, rms, 1e-3, "first order rms error");

    CHECK_NEAR(m.step_error, m.steady_state_error, 1e-12,
               "no offset: the step's own error is the steady-state error");

    /* A level offset of 0.3 before the step: the step's response figures are those of
     * the same response (measured from its own baseline), but the errors are measured
     * against the command, so the offset is in them in full. */
    metrics_t shifted = run_trace(&def, 4.0, offset_first_order);
    CHECK_NEAR(shifted.rise_time_s, m.rise_time_s, 1e-9, "offset: rise time unchanged");
    CHECK_NEAR(shifted.settling_time_s, m.settling_time_s, 1e-9, "offset: settling unchanged");
    CHECK_NEAR(shifted.overshoot_pct, 0.0, 1e-9, "offset: no overshoot");
    CHECK_NEAR(shifted.steady_state_error, ss - 0.3, 1e-6,
               "offset: sse against the command (0.3 above it)");
    CHECK_NEAR(shifted.step_error, ss, 1e-6, "offset: the step's own error without it");
    /* rms over [1, 4) of -0.3 + 2 e^{-u/tau}: mean of 0.09 - 1.2 e^{-u/tau} + 4 e^{-2u/tau} */
    double rms_off = sqrt(0.09 - 1.2 * tau * (1 - exp(-3.0 / tau)) / 3.0 +
                          4.0 * tau / 2.0 * (1 - exp(-2 * 3.0 / tau)) / 3.0);
    CHECK_NEAR(shifted.rms_error, rms_off, 1e-3, "offset: rms against the command");
    CHECK(shifted.rms_error > m.rms_error + 0.01, "offset: rms %g counts it (no offset: %g)",
          shifted.rms_error, m.rms_error);

    exp_metric_def_t down = def;
    down.from = 2;
    down.to = 0;
    m = run_trace(&down, 4.0, first_order_down);
    CHECK_NEAR(m.rise_time_s, tau * log(9.0), 2e-4, "step down rise time");
    CHECK_NEAR(m.overshoot_pct, 0.0, 1e-12, "step down overshoot");
    CHECK(isnan(m.settling_time_s) == 0, "step down settles");

    exp_metric_def_t unit = def;
    unit.to = 1;
    m = run_trace(&unit, 3.0, second_order);
    double os = 100.0 * exp(-zeta * M_PI / sqrt(1 - zeta * zeta));
    CHECK_NEAR(m.overshoot_pct, os, 0.01, "second order overshoot");
    CHECK(m.settling_time_s > 0.6 && m.settling_time_s < 0.9, "second order settling %g",
          m.settling_time_s);

    m = run_trace(&unit, 3.0, never_settles);
    CHECK(isnan(m.settling_time_s), "never settles gives NaN, got %g", m.settling_time_s);
    CHECK_NEAR(m.overshoot_pct, 50.0, 0.01, "never settles overshoot");

    exp_metric_def_t hover = {.active = true, .column = sample_column_index("roll_rad"),
                              .from = 1, .to = 1, .window_start_s = 5.0};
    m = run_trace(&hover, 10.0, hover_wobble);
    CHECK(isnan(m.rise_time_s) && isnan(m.overshoot_pct) && isnan(m.settling_time_s) &&
          isnan(m.step_error), "hover has no step metrics");
    CHECK_NEAR(m.steady_state_error, -0.01, 1e-5, "hover steady state (mean over the last second)");
    CHECK(m.rms_error > 0.03 / sqrt(2) && m.rms_error < 0.03 / sqrt(2) + 0.004,
          "hover rms %g", m.rms_error);
    /* hover's errors are measured from settle_s on: a run that ends before a whole
     * second of that window has none, one that ends with exactly one has it */
    m = run_trace(&hover, 3.0, hover_wobble);
    CHECK(isnan(m.steady_state_error) && isnan(m.rms_error),
          "hover of 3 s (settle 5 s): no steady_state_error (%g) nor rms_error (%g)",
          m.steady_state_error, m.rms_error);
    m = run_trace(&hover, 5.5, hover_wobble);
    CHECK(isnan(m.steady_state_error), "hover of 5.5 s: half a second of window is no "
          "steady state (%g)", m.steady_state_error);
    m = run_trace(&hover, 6.0, hover_wobble);
    CHECK_NEAR(m.steady_state_error, sample_mean(hover_wobble, 1.0, 5.0, 6.0), 1e-9,
               "hover of 6 s: the window's one second [5, 6) is its steady state");

    exp_metric_def_t late = def;
    late.step_time_s = 3.5;
    m = run_trace(&late, 4.0, first_order);
    CHECK(isnan(m.step_error), "a step in the last second: no step_error (%g)", m.step_error);

    late.step_time_s = late_step;
    m = run_trace(&late, 4.0, late_first_order);
    CHECK(isnan(m.step_error), "late step (3.5 s of 4): no step_error (%g)", m.step_error);
    CHECK(isnan(m.steady_state_error), "late step: no steady_state_error (%g)",
          m.steady_state_error);
    CHECK(isnan(m.settling_time_s), "late step: in the band 0.3 s before the end is not "
                                    "settled (%g)", m.settling_time_s);
    CHECK_NEAR(m.rise_time_s, late_tau * log(9.0), 2e-4, "late step: rise time still measured");
    m = run_trace(&late, 5.0, late_first_order);
    CHECK_NEAR(m.settling_time_s, late_tau * log(50.0), 2e-4,
               "the same step 1.5 s before the end settles");
    CHECK(!isnan(m.steady_state_error) && !isnan(m.step_error),
          "the same step 1.5 s before the end: steady-state errors (%g, %g)",
          m.steady_state_error, m.step_error);

    /* first_order enters the band at 1 + tau ln 50 = 1.782 s: held 0.918 s to a 2.7 s
     * end (not settled), 1.118 s to a 2.9 s end (settled) */
    m = run_trace(&def, 2.7, first_order);
    CHECK(isnan(m.settling_time_s), "in the band 0.92 s at the end: not settled (%g)",
          m.settling_time_s);
    m = run_trace(&def, 2.9, first_order);
    CHECK_NEAR(m.settling_time_s, tau * log(50.0), 2e-4, "in the band 1.12 s at the end: settled");

    exp_metric_def_t off = {.active = false};
    m = run_trace(&off, 1.0, first_order);
    json_t *j = metrics_to_json(&m);
    CHECK(json_object_size(j) == 0, "inactive metrics: empty object, got %zu",
          json_object_size(j));
    json_decref(j);
    m.wall_s = 0.5;
    m.rms_error = 0.25;
    j = metrics_to_json(&m);
    CHECK(json_object_size(j) == 2 && json_real_value(json_object_get(j, "rms_error")) == 0.25,
          "NaN left out, values kept");
    json_decref(j);
    return check_summary();
}
