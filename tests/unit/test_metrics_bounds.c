/* test_metrics_bounds.c — the step metrics at their boundaries, sampled as a run samples
 * (t = i dt for i < n, the planned end n dt): a step exactly one second before the end
 * (a yaw step, as reported, at 100 and 300 Hz, where n dt is not exactly 10) has
 * rise and overshoot but no steady_state_error, step_error nor settling time, each with
 * its reason in not_measured, while the same step two samples earlier has its
 * steady-state errors; a stopped run whose last sample is a second after its step
 * likewise; a step at the very end, or one sample before it, has no response to
 * measure (no overshoot of 0 from one sample); a step at 0 is measured from the nominal
 * `from` with every figure; hover's window of exactly nothing (the run ends at
 * settle_s) has no errors, half a second no steady state, exactly one second has one. */
#include "check.h"
#include "metrics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double step_at_s, tau_s = 0.05, size = 1.0; /* the trace below */

static bool second_order; /* the trace: damped second order instead of first order */
#define ZETA 0.5
#define WN_RAD_S 10.0 /* peaks pi / wd = 0.363 s after the step, 16.3 % over */

/* A first-order response of `size` from 0 at step_at_s (or a damped second-order one). */
static double first_order(double t)
{
    if (t < step_at_s)
        return 0.0;
    double u = t - step_at_s;
    if (!second_order)
        return size * (1.0 - exp(-u / tau_s));
    double k = sqrt(1.0 - ZETA * ZETA), wd = WN_RAD_S * k;
    return size * (1.0 - exp(-ZETA * WN_RAD_S * u) * (cos(wd * u) + ZETA / k * sin(wd * u)));
}

/* y(t) sampled at rate_hz for n = duration * rate steps (as run.c), or until stop_s. */
static metrics_t run(const exp_metric_def_t *def, double duration_s, double rate_hz,
                     double stop_s, bool wrap)
{
    long n = lround(duration_s * rate_hz);
    double dt = 1.0 / rate_hz;
    metrics_acc_t *acc = malloc(sizeof *acc);
    metrics_begin(acc, def, (double)n * dt);
    sample_t s;
    sample_clear(&s);
    for (long i = 0; i < n && i * dt <= stop_s + 1e-12; i++) {
        s.t_s = (double)i * dt;
        double y = first_order(s.t_s);
        ((double *)&s)[def->column] = wrap ? atan2(sin(y), cos(y)) : y;
        metrics_add(acc, &s);
    }
    metrics_t m;
    metrics_result(acc, &m);
    free(acc);
    return m;
}

static exp_metric_def_t step_def(const char *column, double step_time_s, double to)
{
    return (exp_metric_def_t){.active = true, .has_step = true,
                              .column = sample_column_index(column),
                              .step_time_s = step_time_s, .window_start_s = step_time_s,
                              .from = 0, .to = to};
}

static bool says(const metrics_t *m, const char *text)
{
    return strstr(m->not_measured, text) != NULL;
}

/* The JSON leaves the NaN out and holds numbers only (the reasons go to a note
 * event, written by run.c). */
static void check_json(const metrics_t *m, const char *absent, const char *what)
{
    json_t *j = metrics_to_json(m);
    bool numbers_only = true;
    const char *key;
    json_t *v;
    json_object_foreach(j, key, v)
        numbers_only = numbers_only && json_is_number(v);
    CHECK(!json_object_get(j, absent) && numbers_only && m->not_measured[0],
          "%s: JSON without %s, numbers only, a reason kept (\"%s\")", what, absent,
          m->not_measured);
    json_decref(j);
}

static void check_step_one_second_before_end(double rate_hz)
{
    size = 30.0 * M_PI / 180.0; /* a 30 deg yaw step */
    step_at_s = 9.0;
    exp_metric_def_t yaw = step_def("yaw_rad", 9.0, size);
    metrics_t m = run(&yaw, 10.0, rate_hz, INFINITY, true);
    CHECK(isnan(m.steady_state_error) && isnan(m.step_error),
          "%g Hz: yaw step at 9 s of 10: no steady_state_error (%g) nor step_error (%g)",
          rate_hz, m.steady_state_error, m.step_error);
    CHECK(says(&m, "steady_state_error, step_error: the step at 9 s leaves no whole second "
                   "after it before the run's end (10 s)"),
          "%g Hz: the reason is given: \"%s\"", rate_hz, m.not_measured);
    CHECK(isnan(m.settling_time_s) && says(&m, "settling_time_s: y is within 2 % of the "
                                               "step's target for only the last 0.8"),
          "%g Hz: in the band 0.8 s: not settled, and why (%g, \"%s\")", rate_hz,
          m.settling_time_s, m.not_measured);
    /* the rise was seen: its figures are real */
    CHECK_NEAR(m.rise_time_s, tau_s * log(9.0), 1.5 / rate_hz, "step at 9 s: rise time");
    /* still creeping up to its target, not settled: its peak is not known yet */
    CHECK(isnan(m.overshoot_pct) && says(&m, "overshoot_pct: the run ended before its peak"),
          "%g Hz: step at 9 s: an unsettled first-order rise has no known overshoot (%g, "
          "\"%s\")", rate_hz, m.overshoot_pct, m.not_measured);
    CHECK(!says(&m, "rise_time_s"), "step at 9 s: no reason for what was measured");
    check_json(&m, "steady_state_error", "step at 9 s");

    /* two samples earlier: a last second wholly after the step */
    step_at_s = 9.0 - 2.0 / rate_hz;
    yaw.step_time_s = yaw.window_start_s = step_at_s;
    m = run(&yaw, 10.0, rate_hz, INFINITY, true);
    CHECK(!isnan(m.steady_state_error) && !isnan(m.step_error) && fabs(m.step_error) < 0.1 * size,
          "%g Hz: a step two samples earlier has its steady-state errors (%g, %g)", rate_hz,
          m.steady_state_error, m.step_error);
}

/* A run stopped (^C) a second after its step: its last second is the transient too. */
static void check_stopped_one_second_after_step(void)
{
    size = 2.0;
    step_at_s = 3.0;
    exp_metric_def_t alt = step_def("alt_m", 3.0, 2.0);
    metrics_t m = run(&alt, 10.0, 100.0, 4.0, false);
    CHECK(isnan(m.steady_state_error) && says(&m, "the step at 3 s leaves no whole second "
                                                  "after it before the run's end (4 s)"),
          "stopped at 4 s, a second after its step: no steady state (%g, \"%s\")",
          m.steady_state_error, m.not_measured);
    m = run(&alt, 10.0, 100.0, 4.5, false);
    CHECK(!isnan(m.steady_state_error) && !isnan(m.settling_time_s),
          "stopped at 4.5 s: steady state and settled (%g, %g)", m.steady_state_error,
          m.settling_time_s);
}

static void check_step_at_end(void)
{
    size = 2.0;
    step_at_s = 10.0;
    exp_metric_def_t alt = step_def("alt_m", 10.0, 2.0);
    metrics_t m = run(&alt, 10.0, 100.0, INFINITY, false);
    CHECK(isnan(m.rise_time_s) && isnan(m.overshoot_pct) && isnan(m.settling_time_s) &&
          isnan(m.steady_state_error) && isnan(m.step_error) && isnan(m.rms_error),
          "step at the end: no metric at all");
    CHECK(says(&m, "the step at 10 s is at or after the run's end (10 s): no response to measure"),
          "step at the end: why (\"%s\")", m.not_measured);
    check_json(&m, "overshoot_pct", "step at the end");

    /* a step between the last sample (9.99 s) and the planned end: after the last sample */
    step_at_s = 9.995;
    alt.step_time_s = alt.window_start_s = step_at_s;
    m = run(&alt, 10.0, 100.0, INFINITY, false);
    CHECK(isnan(m.rise_time_s) && isnan(m.overshoot_pct) && isnan(m.rms_error) &&
          says(&m, "the step at 9.995 s is after the last sample (9.99 s): no response to "
                   "measure"),
          "a step after the last sample: no metric, and said so (\"%s\")", m.not_measured);
    CHECK(!says(&m, "at or after the run's end"), "not said to be at the run's end");

    /* one sample after the step: y has not moved; no "0 % overshoot" from it */
    step_at_s = 9.99;
    alt.step_time_s = alt.window_start_s = step_at_s;
    m = run(&alt, 10.0, 100.0, INFINITY, false);
    CHECK(isnan(m.overshoot_pct) && says(&m, "overshoot_pct: the run ended before its peak"),
          "one sample after the step: overshoot unknown, and why (%g, \"%s\")",
          m.overshoot_pct, m.not_measured);
    CHECK(isnan(m.rise_time_s) && says(&m, "rise_time_s: y did not reach 10 % of the step"),
          "one sample after the step: no rise time, and why (\"%s\")", m.not_measured);
    CHECK(isnan(m.settling_time_s) && isnan(m.steady_state_error) && isnan(m.step_error),
          "one sample after the step: neither settled nor steady");
    CHECK(!isnan(m.rms_error), "one sample after the step: its rms error is that sample's");
}

/* A response cut off past its target but still rising (as `sim --scenario step-roll
 * --duration 4 --set step_time_s=3.7`) has not shown its peak: no overshoot of 0 from
 * it. Cut after the peak it has its overshoot. */
static void check_cut_before_peak(void)
{
    size = 1.0;
    step_at_s = 3.0;
    second_order = true;
    exp_metric_def_t alt = step_def("alt_m", 3.0, 1.0);
    metrics_t m = run(&alt, 10.0, 100.0, 3.3, false); /* y = 1.12, rising */
    CHECK(!isnan(m.rise_time_s), "cut 0.3 s after the step: it rose (%g)", m.rise_time_s);
    CHECK(isnan(m.overshoot_pct) && says(&m, "overshoot_pct: the run ended before its peak"),
          "cut past the target before the peak: overshoot unknown, and why (%g, \"%s\")",
          m.overshoot_pct, m.not_measured);
    m = run(&alt, 10.0, 100.0, 3.2, false); /* past 90 %, short of the target */
    CHECK(isnan(m.overshoot_pct), "cut short of the target: overshoot unknown (%g)",
          m.overshoot_pct);
    m = run(&alt, 10.0, 100.0, 3.6, false);
    CHECK_NEAR(m.overshoot_pct, 100.0 * exp(-ZETA * M_PI / sqrt(1 - ZETA * ZETA)), 0.5,
               "cut after the peak: its overshoot");
    CHECK(!says(&m, "overshoot_pct"), "cut after the peak: no reason for overshoot");
    second_order = false;
}

/* A step at 0 has no half second before it: measured from the nominal `from`, where
 * every scenario starts the plant; every figure there, no reason. */
static void check_step_at_zero(void)
{
    size = 2.0;
    step_at_s = 0.0;
    tau_s = 0.2;
    exp_metric_def_t alt = step_def("alt_m", 0.0, 2.0);
    metrics_t m = run(&alt, 4.0, 1000.0, INFINITY, false);
    CHECK_NEAR(m.rise_time_s, tau_s * log(9.0), 2e-3, "step at 0: rise time");
    CHECK_NEAR(m.settling_time_s, tau_s * log(50.0), 2e-3, "step at 0: settling time");
    CHECK(m.overshoot_pct == 0.0, "step at 0: no overshoot (%g)", m.overshoot_pct);
    /* mean of 2 e^{-t/tau} over [3, 4) */
    CHECK_NEAR(m.steady_state_error, 2.0 * tau_s * (exp(-3.0 / tau_s) - exp(-4.0 / tau_s)),
               1e-4, "step at 0: steady-state error");
    CHECK(m.step_error == m.steady_state_error, "step at 0: step_error from the nominal from");
    CHECK(m.not_measured[0] == '\0', "step at 0: nothing left out (\"%s\")", m.not_measured);
    json_t *j = metrics_to_json(&m);
    CHECK(!json_object_get(j, "not_measured"), "step at 0: no not_measured in the JSON");
    json_decref(j);
    tau_s = 0.05;
}

static void check_hover_windows(void)
{
    size = 0.0; /* y = 0 throughout: hover holds its altitude (from = to = 0) */
    step_at_s = 0.0;
    exp_metric_def_t hover = {.active = true, .column = sample_column_index("alt_m"),
                              .window_start_s = 5.0};
    metrics_t m = run(&hover, 5.0, 100.0, INFINITY, false);
    CHECK(isnan(m.rms_error) && isnan(m.steady_state_error) &&
          says(&m, "rms_error, steady_state_error: the run ends at 5 s, before its window starts (5 s)"),
          "hover of exactly settle_s: no errors, and why (\"%s\")", m.not_measured);
    m = run(&hover, 5.5, 100.0, INFINITY, false);
    CHECK(isnan(m.steady_state_error) && !isnan(m.rms_error) &&
          says(&m, "steady_state_error: less than a second of the window (from 5 s) before "
                   "the run's end (5.5 s)"),
          "hover of settle_s + 0.5 s: rms but no steady state, and why (\"%s\")", m.not_measured);
    m = run(&hover, 6.0, 300.0, INFINITY, false);
    CHECK(m.steady_state_error == 0.0 && m.not_measured[0] == '\0',
          "hover of settle_s + 1 s (at 300 Hz): its steady state (%g, \"%s\")",
          m.steady_state_error, m.not_measured);
}

int main(void)
{
    check_cut_before_peak();
    check_step_one_second_before_end(100.0);
    check_step_one_second_before_end(300.0);
    check_stopped_one_second_after_step();
    check_step_at_end();
    check_step_at_zero();
    check_hover_windows();
    return check_summary();
}
