/* test_scenario_run.c — the run context through experiment_execute on board `none`,
 * with no store: the hooks see every sample in order, progress rises to 1, the stop
 * flag ends a run as aborted ("stopped") at once, samples carry the vocabulary
 * (setpoints, PWM, estimates where they apply, NaN where they do not), and the
 * physics substep count follows the rate. */
#include "check.h"
#include "experiment.h"

#include <math.h>
#include <string.h>

typedef struct watch {
    long samples;
    double last_t, last_progress;
    long progress_calls;
    bool ordered, progress_monotonic;
    long stop_at;
    atomic_bool stop;
    sample_t first, last;
} watch_t;

static void on_sample(void *ctx, const sample_t *s)
{
    watch_t *w = ctx;
    if (w->samples == 0) w->first = *s;
    else if (!(s->t_s > w->last_t)) w->ordered = false;
    w->last_t = s->t_s;
    w->last = *s;
    w->samples++;
    if (w->stop_at && w->samples == w->stop_at)
        atomic_store(&w->stop, true);
}

static void on_progress(void *ctx, double p)
{
    watch_t *w = ctx;
    if (p < w->last_progress) w->progress_monotonic = false;
    w->last_progress = p;
    w->progress_calls++;
}

static int run(const char *scenario, double duration_s, double rate_hz, watch_t *w,
               experiment_result_t *res, char *err, size_t errlen)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "%s", scenario);
    req.duration_s = duration_s;
    req.rate_hz = rate_hz;
    if (experiment_validate(&req, err, errlen) != 0)
        return -2;
    w->ordered = w->progress_monotonic = true;
    experiment_sinks_t sinks = {.hooks = {.on_sample = on_sample, .on_progress = on_progress,
                                          .ctx = w, .stop = &w->stop}};
    return experiment_execute(&req, &sinks, res);
}

int main(void)
{
    char err[256] = "";
    experiment_result_t res;
    static watch_t w;
    int rc = run("step-roll", 2.0, 250, &w, &res, err, sizeof err);
    CHECK(rc == 0 && res.status == EXP_DONE, "step-roll done (%d %s %s)", rc, res.reason, err);
    CHECK(w.samples == 500 && res.steps == 500, "500 samples, got %ld", w.samples);
    CHECK(w.ordered, "samples in time order");
    CHECK(w.progress_monotonic && w.last_progress == 1.0, "progress up to 1 (%g)", w.last_progress);
    CHECK(w.first.t_s == 0 && fabs(w.last.t_s - 1.996) < 1e-12, "t from 0 to 1.996");
    CHECK(!isnan(w.last.est_roll_rad) && !isnan(w.last.pwm1_us) && !isnan(w.last.sp_alt_m),
          "closed loop: estimate, PWM and altitude setpoint recorded");
    CHECK(fabs(w.last.sp_roll_rad - 10 * M_PI / 180) < 1e-12, "roll setpoint after the step");
    CHECK(isnan(w.last.sp_thrust) && isnan(w.last.latency_ms), "not applicable: NaN");
    CHECK(fabs(w.first.alt_m - 1.0) < 1e-12, "starts hovering at 1 m");

    static watch_t o;
    rc = run("paper-fig4", 0.5, 100, &o, &res, err, sizeof err);
    CHECK(rc == 0 && o.samples == 50, "paper-fig4 at 100 Hz: 50 samples, got %ld", o.samples);
    CHECK(isnan(o.last.est_roll_rad) && isnan(o.last.pwm1_us) && isnan(o.last.sp_roll_rad),
          "open loop: no estimate, PWM or setpoint");
    CHECK(fabs(o.last.rpm1 - 2010) < 1e-9 && fabs(o.last.rpm3 - 2000) < 1e-9, "rotor speeds held");
    /* 10 substeps of 1 ms per step at 100 Hz give the same closed form */
    double g = 9.80665, m = 1.3983, k = m * g / (4 * pow(2000 * M_PI / 30, 2));
    double w0 = 2000 * M_PI / 30, w1 = 2010 * M_PI / 30, t = o.last.t_s;
    double alt = 0.5 * (k * (2 * w1 * w1 + 2 * w0 * w0) / m - g) * t * t;
    CHECK(fabs(o.last.alt_m - alt) <= 1e-9 * alt, "fig4 altitude %.17g vs %.17g", o.last.alt_m, alt);

    /* progress every 0.1 % of a run, and at least four times a second of run time */
    CHECK(w.progress_calls == 500, "2 s at 250 Hz: progress every step (500 calls, got %ld)",
          w.progress_calls);
    static watch_t md, lg;
    rc = run("hover", 100.0, 250, &md, &res, err, sizeof err);
    CHECK(rc == 0 && md.progress_calls == 1000 && md.last_progress == 1.0,
          "100 s at 250 Hz: 1000 progress reports, one per 0.1 %% (%ld), the last 1",
          md.progress_calls);
    rc = run("hover", 400.0, 250, &lg, &res, err, sizeof err);
    CHECK(rc == 0 && lg.progress_calls >= 1580 && lg.progress_calls <= 1601,
          "400 s at 250 Hz: about four progress reports a second of run (%ld)",
          lg.progress_calls);
    static watch_t s;
    s.stop_at = 100;
    rc = run("hover", 60.0, 250, &s, &res, err, sizeof err);
    CHECK(rc != 0 && res.status == EXP_ABORTED && strcmp(res.reason, "stopped") == 0,
          "stop flag: aborted, stopped (%s)", res.reason);
    CHECK(s.samples == 100, "stopped right after the sample that asked: %ld", s.samples);

    experiment_request_t bad;
    experiment_request_init(&bad);
    snprintf(bad.scenario, sizeof bad.scenario, "hover");
    experiment_request_set(&bad, "ATC_RAT_RLL_P", 0.05, err, sizeof err);
    CHECK(experiment_validate(&bad, err, sizeof err) == 0, "a flight gain is a valid --set: %s", err);
    experiment_request_set(&bad, "atc_rat_rll_p", 0.04, err, sizeof err);
    CHECK(experiment_validate(&bad, err, sizeof err) == 0 && bad.n_params == 1 &&
              strcmp(bad.params[0].key, "ATC_RAT_RLL_P") == 0 && bad.params[0].value == 0.04,
          "gain names are case-insensitive, the last spelling wins (%d)", bad.n_params);
    experiment_request_set(&bad, "atc_rat_rll_p", 5.0, err, sizeof err);
    CHECK(experiment_validate(&bad, err, sizeof err) != 0 && strstr(err, "out of range"),
          "a gain out of its range is refused: %s", err);
    return check_summary();
}
