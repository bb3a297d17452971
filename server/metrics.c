/* metrics.c — online step-response and error metrics (definitions in metrics.h). */
#include "metrics.h"

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define SETTLE_BAND 0.02
#define STEADY_WINDOW_S 1.0
#define BASELINE_WINDOW_S 0.5
/* Settled means in the band for good: at least this long before the run ends (its last
 * sample, which on a stopped run is before the planned end), so a response that enters the band just before the end is not
 * taken as settled. */
#define SETTLE_HOLD_S STEADY_WINDOW_S

void metrics_begin(metrics_acc_t *m, const exp_metric_def_t *def, double end_s)
{
    /* field by field: a compound literal would put the ring on the stack as well */
    memset(m, 0, offsetof(metrics_acc_t, ring));
    m->def = *def;
    m->end_s = end_s;
    m->t10 = m->t90 = m->enter_t = m->first_t_after = m->last_t = NAN;
    m->peak = -INFINITY;
    m->ring_head = m->ring_n = 0;
    m->spacing_s = 0;
    m->angle = def->column == sample_column_index("yaw_rad") ||
               def->column == sample_column_index("roll_rad");
}

/* An angle difference in [-pi, pi]. */
static double wrap_pi(double a)
{
    return remainder(a, 2.0 * M_PI);
}

/* An angle followed across its wrap: each sample is taken the short way from the last. */
static double unwrap(metrics_acc_t *m, double y)
{
    if (m->have_angle)
        y = m->angle_prev + wrap_pi(y - m->angle_prev);
    m->angle_prev = y;
    m->have_angle = true;
    return y;
}

/* y's offset from a target: wrapped to +-pi on an angle. */
static double offset(const metrics_acc_t *m, double y, double target)
{
    return m->angle ? wrap_pi(y - target) : y - target;
}

static double target_at(const exp_metric_def_t *d, double t_s)
{
    return d->has_step && t_s < d->step_time_s ? d->from : d->to;
}

/* Time at which y crosses `level` (in the step's direction) between the previous
 * sample and this one, by linear interpolation. */
static double crossing(const metrics_acc_t *m, double t, double y, double level)
{
    if (!m->have_prev || y == m->prev_y)
        return t;
    double f = (level - m->prev_y) / (y - m->prev_y);
    if (f < 0) f = 0;
    if (f > 1) f = 1;
    return m->prev_t + f * (t - m->prev_t);
}

/* At the step: the response is measured from where y really was (its mean over the
 * half second before), so a level offset that no sensor can reveal (an accelerometer
 * bias tilts the whole flight) is not counted as a slow or overshooting step. */
static void set_baseline(metrics_acc_t *m)
{
    const exp_metric_def_t *d = &m->def;
    m->base_from = m->pre_n ? m->pre_sum / (double)m->pre_n : d->from;
    m->base_to = m->base_from + (d->to - d->from);
    m->based = true;
}

static void add_step_response(metrics_acc_t *m, double t, double y)
{
    if (!m->based)
        set_baseline(m);
    double from = m->base_from, to = m->base_to, step = to - from;
    double sign = step >= 0 ? 1.0 : -1.0;
    double progress = step != 0 ? (y - from) / step : 1.0; /* 0 at from, 1 at to */
    if (isnan(m->first_t_after))
        m->first_t_after = t;
    if (isnan(m->t10) && progress >= 0.1)
        m->t10 = crossing(m, t, y, from + 0.1 * step);
    if (isnan(m->t90) && progress >= 0.9)
        m->t90 = crossing(m, t, y, from + 0.9 * step);
    double excursion = (y - to) * sign;
    if (m->peak > 0 && excursion < m->peak)
        m->peak_seen = true; /* past the target and back: the peak is behind */
    if (excursion > m->peak)
        m->peak = excursion;
    bool inside = fabs(offset(m, y, to)) <= SETTLE_BAND * fabs(step);
    if (!inside)
        m->enter_t = NAN;
    else if (isnan(m->enter_t))
        m->enter_t = t;
    m->prev_t = t;
    m->prev_y = y;
    m->have_prev = true;
}

/* The sample into the ring of the last second; those more than a second before it
 * (or the oldest, when full) out. */
static void remember(metrics_acc_t *m, double t, double err, double step_err)
{
    while (m->ring_n > 0 && (m->ring_n == METRICS_RING ||
                             m->ring[m->ring_head].t < t - STEADY_WINDOW_S)) {
        m->ring_head = (m->ring_head + 1) % METRICS_RING;
        m->ring_n--;
    }
    long at = (m->ring_head + m->ring_n) % METRICS_RING;
    m->ring[at].t = t;
    m->ring[at].err = err;
    m->ring[at].step_err = step_err;
    m->ring_n++;
}

void metrics_add(metrics_acc_t *m, const sample_t *s)
{
    const exp_metric_def_t *d = &m->def;
    if (!d->active)
        return;
    double t = s->t_s;
    if (!isnan(m->last_t))
        m->spacing_s = t - m->last_t;
    m->last_t = t;
    double y = ((const double *)s)[d->column];
    if (isnan(y))
        return;
    if (m->angle)
        y = unwrap(m, y);
    if (d->has_step && t < d->step_time_s && t >= d->step_time_s - BASELINE_WINDOW_S) {
        m->pre_sum += y;
        m->pre_n++;
    }
    if (d->has_step && t >= d->step_time_s)
        add_step_response(m, t, y);
    double err = -offset(m, y, target_at(d, t));
    if (t >= d->window_start_s) {
        m->sq_sum += err * err;
        m->sq_n++;
    }
    double step_err = m->based ? -offset(m, y, m->base_to) : 0.0;
    if (t >= m->end_s - STEADY_WINDOW_S) {
        m->ss_sum += err;
        m->ss_n++;
        m->step_ss_sum += step_err;
    }
    remember(m, t, err, step_err);
}

/* Whether the run went to its planned end: its last sample is the last step's (within
 * half a step of one step before end_s). Such a run's last second is the one before
 * end_s, as it always was (stored metrics stay the same run after run). */
static bool went_to_end(const metrics_acc_t *m)
{
    return m->spacing_s > 0 && m->end_s - m->last_t < 1.5 * m->spacing_s;
}

/* The sums over the last second: before end_s for a run that went to its end, before
 * its last sample (from the ring) for one stopped earlier. */
static void last_second(const metrics_acc_t *m, double *ss_sum, double *step_sum, long *n)
{
    if (went_to_end(m) || m->last_t >= m->end_s) {
        *ss_sum = m->ss_sum;
        *step_sum = m->step_ss_sum;
        *n = m->ss_n;
        return;
    }
    *ss_sum = *step_sum = 0;
    *n = 0;
    for (long i = 0; i < m->ring_n; i++) {
        long at = (m->ring_head + i) % METRICS_RING;
        if (m->ring[at].t < m->last_t - STEADY_WINDOW_S)
            continue;
        *ss_sum += m->ring[at].err;
        *step_sum += m->ring[at].step_err;
        (*n)++;
    }
}

/* A reason a metric is left out, appended to out->not_measured as "NAMES: WHY". */
static void say(metrics_t *out, const char *names, const char *fmt, ...)
{
    size_t n = strlen(out->not_measured);
    if (n + 1 >= sizeof out->not_measured)
        return;
    int k = snprintf(out->not_measured + n, sizeof out->not_measured - n, "%s%s: ",
                     n ? "; " : "", names);
    if (k < 0 || (size_t)k >= sizeof out->not_measured - n)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(out->not_measured + n + k, sizeof out->not_measured - n - k, fmt, ap);
    va_end(ap);
}

/* Whether the last second before ended_s lies wholly after from_s: strictly after a
 * step (a last second that starts at the step is its transient, not a steady state;
 * by more than half a sample, so that a step placed exactly a second before the end
 * is not let through by the rounding of n * dt), from settle_s on for hover (its
 * window starts where it has settled). */
static bool steady_window(const metrics_acc_t *m, double ended_s, double from_s)
{
    double room_s = ended_s - STEADY_WINDOW_S - from_s;
    if (!m->def.has_step)
        return room_s >= -0.5 * m->spacing_s;
    return room_s > 0.5 * m->spacing_s;
}

/* The step-response figures of a run with samples after its step. */
static void step_result(const metrics_acc_t *m, double ended_s, metrics_t *out)
{
    const exp_metric_def_t *d = &m->def;
    double step = fabs(d->to - d->from);
    if (!isnan(m->t10) && !isnan(m->t90))
        out->rise_time_s = m->t90 - m->t10;
    else
        say(out, "rise_time_s", "y did not reach %s of the step by the run's end (%g s)",
            isnan(m->t10) ? "10 %" : "90 %", ended_s);
    /* NaN: outside the band at the end, or inside it for less than SETTLE_HOLD_S */
    bool held = !isnan(m->enter_t) && ended_s - m->enter_t >= SETTLE_HOLD_S;
    if (held)
        out->settling_time_s = m->enter_t - d->step_time_s;
    else if (isnan(m->enter_t))
        say(out, "settling_time_s", "y is not within 2 %% of the step's target at the run's "
            "end (%g s)", ended_s);
    else
        say(out, "settling_time_s", "y is within 2 %% of the step's target for only the "
            "last %.3g s of the run (%g s are needed)", ended_s - m->enter_t, SETTLE_HOLD_S);
    /* The peak is known only behind y: once y passed the target and turned back, or
     * settled. A response cut short while still rising (even past 90 %) has not shown
     * it, and "0 % overshoot" of it would be a guess. */
    if (m->peak_seen || held)
        out->overshoot_pct = step > 0 && m->peak > 0 ? 100.0 * m->peak / step : 0.0;
    else
        say(out, "overshoot_pct", "the run ended before its peak (y had neither passed the "
            "step's target and turned back nor settled by %g s)", ended_s);
}

void metrics_result(const metrics_acc_t *m, metrics_t *out)
{
    const exp_metric_def_t *d = &m->def;
    *out = (metrics_t){NAN, NAN, NAN, NAN, NAN, NAN, NAN, ""};
    if (!d->active)
        return;
    /* Where the run really ended: end_s when it went to its end (its last second is the
     * one before end_s), else its last sample (stopped or aborted). */
    double ended_s = went_to_end(m) ? m->end_s : m->last_t;
    if (isnan(ended_s))
        ended_s = 0; /* no sample at all */
    if (d->has_step && isnan(m->first_t_after)) {
        /* (rms_error too: a step's window starts at the step, so it has no sample) */
        const char *names = "rise_time_s, overshoot_pct, settling_time_s, "
                            "steady_state_error, step_error, rms_error";
        if (d->step_time_s < ended_s && !isnan(m->last_t)) /* between the last sample and the end */
            say(out, names, "the step at %g s is after the last sample (%g s): no response "
                "to measure", d->step_time_s, m->last_t);
        else
            say(out, names, "the step at %g s is at or after the run's end (%g s): no "
                "response to measure", d->step_time_s, ended_s);
        return;
    }
    if (m->sq_n)
        out->rms_error = sqrt(m->sq_sum / (double)m->sq_n);
    else
        say(out, "rms_error, steady_state_error", "the run ends at %g s, before its window "
            "starts (%g s)", ended_s, d->window_start_s);
    /* The last second is a steady state only if it lies after the step (or in hover's
     * window, from settle_s): else it would average the hover before the step with the
     * transient after it, or be the transient alone. */
    double ss_sum, step_sum;
    long ss_n;
    last_second(m, &ss_sum, &step_sum, &ss_n);
    double from_s = d->has_step ? d->step_time_s : d->window_start_s;
    bool steady = ss_n && steady_window(m, ended_s, from_s);
    if (steady) {
        out->steady_state_error = ss_sum / (double)ss_n;
        if (d->has_step)
            out->step_error = step_sum / (double)ss_n;
    } else if (d->has_step) {
        say(out, "steady_state_error, step_error", "the step at %g s leaves no whole second "
            "after it before the run's end (%g s)", d->step_time_s, ended_s);
    } else if (m->sq_n) {
        say(out, "steady_state_error", "less than a second of the window (from %g s) before "
            "the run's end (%g s)", d->window_start_s, ended_s);
    }
    if (d->has_step)
        step_result(m, ended_s, out);
}

static void put(json_t *obj, const char *key, double v)
{
    if (!isnan(v) && !isinf(v))
        json_object_set_new(obj, key, json_real(v));
}

json_t *metrics_to_json(const metrics_t *m)
{
    json_t *obj = json_object();
    put(obj, "rise_time_s", m->rise_time_s);
    put(obj, "overshoot_pct", m->overshoot_pct);
    put(obj, "settling_time_s", m->settling_time_s);
    put(obj, "steady_state_error", m->steady_state_error);
    put(obj, "rms_error", m->rms_error);
    put(obj, "step_error", m->step_error);
    put(obj, "wall_s", m->wall_s);
    return obj;
}
