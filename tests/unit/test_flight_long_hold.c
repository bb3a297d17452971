/* test_flight_long_hold.c — the flight code holding one setpoint for an hour, on board
 * `none` (experiment_execute: the path of `hilbench sim`), default gains, noise on.
 *
 * A held tilt makes the vehicle fly sideways: its accelerometer reads "level" until
 * drag balances the thrust's sideways part (x525: a few seconds), after which it
 * measures gravity again. An estimator that never trusts it while tilted keeps the
 * attitude on the gyro alone, and the rest calibration's residual bias (1e-4 to
 * 2.5e-4 rad/s) turns a held 10 deg roll by tens of degrees in an hour while the
 * estimate stays on the setpoint (seed 1: the truth at -43 deg after 3600 s). So,
 * from 10 s after the start (the step at 1 s has settled) to the end:
 *   step-roll 10 deg, seeds 1-3, and step-pitch 10 deg, 3600 s:
 *       |estimate - truth| <= 1 deg in roll and pitch at every sample, and the truth
 *       within 0.5 deg of the setpoint on average over the last 60 s
 *   hover, 3600 s: the same bounds
 *   step-yaw 30 deg and step-alt +0.5 m, 600 s: the attitude bounds, the heading
 *       within 2 deg (the magnetometer's hard-iron residual bends it by ~1 deg), the
 *       altitude within 5 cm of its setpoint over the last 60 s
 *   step-roll 10 deg on `paper` (no drag), 120 s: |estimate - truth| <= 3 deg
 *   step-roll 3 deg on `paper`, 120 s: the same (adea1ec: 16 deg; with AHRS_KI on and
 *       the agreement check off within 5 deg of level, 25 deg) */
#include "check.h"
#include "experiment.h"

#include <math.h>
#include <string.h>

#define DEG (M_PI / 180.0)
#define FROM_S 10.0
#define LAST_S 60.0

typedef struct hold {
    double end_s;
    double max_est_err;       /* rad, roll or pitch, from FROM_S */
    double max_est_t;
    double sum_att, sum_yaw, sum_alt; /* |truth - setpoint| over the last LAST_S */
    long n_last;
} hold_t;

static double wrap(double a) { return remainder(a, 2 * M_PI); }

static void on_sample(void *ctx, const sample_t *s)
{
    hold_t *h = ctx;
    if (s->t_s < FROM_S)
        return;
    double e = fmax(fabs(s->est_roll_rad - s->roll_rad), fabs(s->est_pitch_rad - s->pitch_rad));
    if (e > h->max_est_err) {
        h->max_est_err = e;
        h->max_est_t = s->t_s;
    }
    if (s->t_s >= h->end_s - LAST_S) {
        h->sum_att += fmax(fabs(s->roll_rad - s->sp_roll_rad), fabs(s->pitch_rad - s->sp_pitch_rad));
        h->sum_yaw += fabs(wrap(s->yaw_rad - s->sp_yaw_rad));
        h->sum_alt += fabs(s->alt_m - s->sp_alt_m);
        h->n_last++;
    }
}

static bool hold(const char *scenario, const char *airframe, double duration_s, uint64_t seed,
                 hold_t *h, double step_deg)
{
    experiment_request_t req;
    experiment_request_init(&req);
    snprintf(req.scenario, sizeof req.scenario, "%s", scenario);
    snprintf(req.airframe, sizeof req.airframe, "%s", airframe);
    req.duration_s = duration_s;
    req.seed = seed;
    char err[256] = "";
    if (!isnan(step_deg) && experiment_request_set(&req, "step_deg", step_deg, err, sizeof err) != 0) {
        printf("step_deg: %s\n", err);
        return false;
    }
    if (experiment_validate(&req, err, sizeof err) != 0) {
        printf("%s: %s\n", scenario, err);
        return false;
    }
    memset(h, 0, sizeof *h);
    h->end_s = duration_s;
    experiment_sinks_t sinks = {.hooks = {.on_sample = on_sample, .ctx = h}};
    experiment_result_t res;
    int rc = experiment_execute(&req, &sinks, &res);
    CHECK(rc == 0 && res.status == EXP_DONE, "%s seed %llu ran (%s)", scenario,
          (unsigned long long)seed, res.reason);
    if (h->n_last == 0)
        return false;
    h->sum_att /= (double)h->n_last;
    h->sum_yaw /= (double)h->n_last;
    h->sum_alt /= (double)h->n_last;
    printf("  %-10s %5.0f s seed %llu: max |est - truth| %.3f deg at %.0f s; last %.0f s: "
           "|att - sp| %.3f deg, |yaw - sp| %.3f deg, |alt - sp| %.4f m\n",
           scenario, duration_s, (unsigned long long)seed, h->max_est_err / DEG, h->max_est_t,
           LAST_S, h->sum_att / DEG, h->sum_yaw / DEG, h->sum_alt);
    return true;
}

static void check_attitude(const char *scenario, double duration_s, uint64_t seed, hold_t *h)
{
    if (!hold(scenario, "", duration_s, seed, h, NAN)) {
        CHECK(false, "%s seed %llu: samples", scenario, (unsigned long long)seed);
        return;
    }
    CHECK(h->max_est_err <= 1.0 * DEG, "%s %.0f s seed %llu: |estimate - truth| %.3f <= 1 deg",
          scenario, duration_s, (unsigned long long)seed, h->max_est_err / DEG);
    CHECK(h->sum_att <= 0.5 * DEG, "%s %.0f s seed %llu: truth within %.3f <= 0.5 deg of the "
          "setpoint", scenario, duration_s, (unsigned long long)seed, h->sum_att / DEG);
}

int main(void)
{
    static hold_t h;
    for (uint64_t seed = 1; seed <= 3; seed++)
        check_attitude("step-roll", 3600, seed, &h);
    check_attitude("step-pitch", 3600, 2, &h);
    check_attitude("hover", 3600, 1, &h);
    check_attitude("step-yaw", 600, 1, &h);
    CHECK(h.sum_yaw <= 2.0 * DEG, "step-yaw 600 s: heading within %.3f <= 2 deg", h.sum_yaw / DEG);
    check_attitude("step-alt", 600, 1, &h);
    CHECK(h.sum_alt <= 0.05, "step-alt 600 s: altitude within %.4f <= 0.05 m", h.sum_alt);

    /* paper has no drag: tilted, it accelerates for ever and its accelerometer never
     * measures the tilt, so the accelerometer must not be trusted there (the gyro's
     * drift alone, ~1e-4 rad/s: under 3 deg in 120 s; trusted, the estimate runs to
     * the accelerometer's "level" and the vehicle's tilt away, ~48 deg by 120 s) */
    if (hold("step-roll", "paper", 120, 1, &h, NAN))
        CHECK(h.max_est_err <= 3.0 * DEG, "paper step-roll 120 s: |estimate - truth| %.3f <= 3 deg",
              h.max_est_err / DEG);
    else
        CHECK(false, "paper step-roll: samples");
    /* and near level too: a 3 deg hold read as "level" by the accelerometer disagrees
     * with the estimate by 3 deg, beyond ACC_AGREE, so it is flown on the gyro alone
     * (trusted there, the estimate ran to "level" and the tilt away: 25 deg by 120 s) */
    if (hold("step-roll", "paper", 120, 1, &h, 3.0))
        CHECK(h.max_est_err <= 3.0 * DEG, "paper step-roll 3 deg 120 s: |estimate - truth| %.3f "
              "<= 3 deg", h.max_est_err / DEG);
    else
        CHECK(false, "paper step-roll 3 deg: samples");
    return check_summary();
}
