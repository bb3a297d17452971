/* test_scenario_checks.c — requests whose values are each in range but make no run,
 * refused by experiment_validate (the one gate for the CLI and the HTTP API) with a
 * reason that names what to change; and their nearest valid neighbours accepted.
 *   a step time at or past the end, default or set (step-roll --duration 0.5 with the
 *     default step_time_s 1; motor-step --duration 0.2 with 0.5);
 *   a step of zero (step_deg=0, step_m=0, motor-step from_us and to_us that the ESC
 *     turns into the same speed);
 *   a step-alt target below 0.2 m, the lowest hover altitude;
 *   a step too small to measure (|step_deg| < 0.1, |step_m| < 0.01), a yaw step of
 *     a half turn (it has no direction).
 * And a duration that is not a whole number of steps becomes the one that runs (the
 * one asked for kept in duration_asked_s); a parameter's range message has no stray
 * blank when it has no unit. */
#include "check.h"

#include <stdarg.h>
#include <string.h>

#include "experiment.h"

/* validate SCENARIO DURATION (NaN: default) then KEY, VALUE pairs up to NULL. */
static int validate(char *err, size_t errlen, const char *scenario, double duration_s, ...)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "%s", scenario);
    req.duration_s = duration_s;
    va_list ap;
    va_start(ap, duration_s);
    for (const char *key; (key = va_arg(ap, const char *));)
        experiment_request_set(&req, key, va_arg(ap, double), err, errlen);
    va_end(ap);
    err[0] = '\0';
    return experiment_validate(&req, err, errlen);
}

#define REFUSED(needle, ...)                                                              \
    do {                                                                                  \
        char e_[300];                                                                     \
        int rc_ = validate(e_, sizeof e_, __VA_ARGS__, (const char *)NULL);              \
        CHECK(rc_ == -1 && strstr(e_, needle), "%s refused with '%s': %s", #__VA_ARGS__,  \
              needle, e_);                                                                \
    } while (0)
#define ACCEPTED(...)                                                                     \
    do {                                                                                  \
        char e_[300];                                                                     \
        int rc_ = validate(e_, sizeof e_, __VA_ARGS__, (const char *)NULL);              \
        CHECK(rc_ == 0, "%s accepted: %s", #__VA_ARGS__, e_);                             \
    } while (0)

int main(void)
{
    /* the step time, default or set, must fall inside the run */
    REFUSED("step_time_s=1 s (the default) is not before the end of the 0.5 s run", "step-roll", 0.5);
    REFUSED("step_time_s=1 s (the default)", "step-alt", 1.0);
    REFUSED("step_time_s=0.5 s (the default) is not before the end of the 0.2 s run", "motor-step", 0.2);
    REFUSED("step_time_s=1 s is not before the end of the 0.5 s run", "step-yaw", 0.5, "step_time_s", 1.0);
    ACCEPTED("step-roll", 1.5);
    ACCEPTED("step-roll", 0.5, "step_time_s", 0.25);
    ACCEPTED("motor-step", 0.6);
    ACCEPTED("hover", 2.0); /* settle_s's default past a short hover's end: no error metrics */
    REFUSED("settle_s=3 s is not before the end", "hover", 2.0, "settle_s", 3.0);

    /* a step of zero */
    REFUSED("step_deg=0: a step of zero", "step-roll", NAN, "step_deg", 0.0);
    REFUSED("step_deg=0", "step-pitch", NAN, "step_deg", 0.0);
    REFUSED("step_deg=0", "step-yaw", NAN, "step_deg", 0.0);
    REFUSED("step_m=0: a step of zero", "step-alt", NAN, "step_m", 0.0);
    REFUSED("is no step: the ESC of airframe x525 gives both", "motor-step", NAN, "to_us", 1300.0);
    REFUSED("both 0 rpm", "motor-step", NAN, "from_us", 900.0, "to_us", 1050.0);
    REFUSED("both 7500 rpm", "motor-step", NAN, "from_us", 1950.0, "to_us", 2000.0);
    ACCEPTED("step-roll", NAN, "step_deg", -0.5);
    /* too small a step to measure, and a half turn of yaw (no direction) */
    REFUSED("step_deg=1e-300 is too small a step to measure (at least 0.1", "step-roll", NAN, "step_deg", 1e-300);
    REFUSED("too small a step", "step-pitch", NAN, "step_deg", -0.09);
    REFUSED("step_m=0.005 is too small a step to measure (at least 0.01", "step-alt", NAN, "step_m", 0.005);
    REFUSED("step_deg=180 out of range (-179.9 to 179.9 deg)", "step-yaw", NAN, "step_deg", 180.0);
    REFUSED("step_deg=-180 out of range", "step-yaw", NAN, "step_deg", -180.0);
    ACCEPTED("step-yaw", NAN, "step_deg", -179.9);
    ACCEPTED("step-roll", NAN, "step_deg", 0.1);
    ACCEPTED("step-alt", NAN, "step_m", -0.01);
    ACCEPTED("motor-step", NAN, "from_us", 1000.0, "to_us", 1600.0);

    /* step-alt below the lowest hover altitude */
    REFUSED("target alt_m + step_m = 1 + -5 = -4 m is below 0.2 m", "step-alt", NAN, "step_m", -5.0);
    REFUSED("below 0.2 m", "step-alt", NAN, "step_m", -0.9);
    REFUSED("below 0.2 m", "step-alt", NAN, "alt_m", 0.5, "step_m", -0.31);
    ACCEPTED("step-alt", NAN, "step_m", -0.8); /* 1 - 0.8: 0.2 m, in floating point 0.19999999999999996 */
    ACCEPTED("step-alt", NAN, "alt_m", 5.0, "step_m", -4.5);
    /* durations: a whole number of steps */
    const struct { double asked, rate, runs; } durs[] = {
        {0.01, 250, 0.012}, {0.1, 250, 0.1}, {4, 250, 4}, {1, 150.016, 150 / 150.016},
        {0.5, 333, 167 / 333.0} /* 166.5 steps: rounded up */, {1e-3, 1000, 1e-3},
    };
    for (size_t i = 0; i < sizeof durs / sizeof durs[0]; i++) {
        experiment_request_t req;
        experiment_request_init(&req);
        snprintf(req.scenario, sizeof req.scenario, "paper-fig4");
        req.duration_s = durs[i].asked;
        req.rate_hz = durs[i].rate;
        char err[300] = "";
        CHECK(experiment_validate(&req, err, sizeof err) == 0, "%g s at %g Hz valid: %s",
              durs[i].asked, durs[i].rate, err);
        CHECK(req.duration_s == durs[i].runs && req.duration_asked_s == durs[i].asked,
              "%g s at %g Hz runs %.17g s (want %.17g), asked %g", durs[i].asked, durs[i].rate,
              req.duration_s, durs[i].runs, req.duration_asked_s);
    }
    char e[300];
    REFUSED("(a whole number, 1 to 4)", "motor-step", NAN, "motor", 7.0);
    validate(e, sizeof e, "motor-step", NAN, "motor", 7.0, (const char *)NULL);
    CHECK(e[strlen(e) - 1] == ')' && !strstr(e, " )"), "no blank before ')': %s", e);
    return check_summary();
}
