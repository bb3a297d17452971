/* test_flight_gps.c — flight_gps: the GPS fix's vertical speed in the altitude filter.
 *
 * Two flight_t fed the same frames, one also given GPS fixes: the difference is the
 * GPS's doing alone. Checked: in flight, the next run of the altitude filter pulls
 * the climb rate toward -vd by FLIGHT_GPS_CLIMB_GAIN, exactly once per fix, in the
 * right direction (vd is NED, down-positive); without a 3D fix, or on the ground,
 * nothing of the estimate changes; a run of fixes at 10 Hz takes a climb-rate error
 * out faster than the barometer alone. */
#include "check.h"
#include "flight/flight.h"

#include <string.h>

#define STEP_US 10000u /* 100 Hz frames, as a board's lockstep run */

static flight_setpoint_t g_sp; /* manual thrust 0: the estimator does not care */

static void frame(flight_t *f, uint64_t t_us, float baro_m)
{
    flight_sensors_t s = {
        .time_us = t_us,
        .acc_ms2 = {0.0f, 0.0f, -9.80665f},
        .mag_ga = {0.21f, 0.0f, 0.42f},
        .pressure_hpa = 1013.25f,
        .baro_alt_m = baro_m,
    };
    flight_output_t out;
    flight_step(f, &s, &g_sp, &out);
    flight_tick(f, (uint32_t)t_us, &out);
}

/* Both through the same frames until the altitude filter has just run on a. */
static uint64_t to_filter_run(flight_t *a, flight_t *b, uint64_t t)
{
    for (int i = 0; i < 8; i++) {
        t += STEP_US;
        frame(a, t, 0.0f);
        frame(b, t, 0.0f);
        if (a->est.alt_dt_s > 0.0f)
            break;
    }
    return t;
}

/* Two identical flights, 2 s of frames at rest, armed (or not) at the same time. */
static uint64_t twins(flight_t *a, flight_t *b, bool arm)
{
    flight_init(a);
    flight_init(b);
    uint64_t t = 0;
    for (int i = 0; i < 200; i++, t += STEP_US) {
        frame(a, t, 0.0f);
        frame(b, t, 0.0f);
    }
    if (arm) {
        CHECK(flight_arm(a, (uint32_t)(t - STEP_US)) == FLIGHT_OK, "arm a");
        CHECK(flight_arm(b, (uint32_t)(t - STEP_US)) == FLIGHT_OK, "arm b");
    }
    return to_filter_run(a, b, t - STEP_US);
}

static void test_pull_once(int16_t vd_cms)
{
    flight_t a, b;
    uint64_t t = twins(&a, &b, true);
    flight_gps(&a, vd_cms, true);
    CHECK(a.alt.climb_ms == b.alt.climb_ms, "nothing changes before the filter runs");
    t = to_filter_run(&a, &b, t);
    CHECK(a.est.alt_dt_s > 0.0f, "the filter ran");
    float gps_climb = -0.01f * (float)vd_cms;
    float want = (1.0f - FLIGHT_GPS_CLIMB_GAIN) * b.alt.climb_ms + FLIGHT_GPS_CLIMB_GAIN * gps_climb;
    CHECK_NEAR(a.alt.climb_ms, want, 1e-6, "climb pulled toward the GPS by the gain");
    float moved = 0.5f * FLIGHT_GPS_CLIMB_GAIN * fabsf(gps_climb); /* b is near 0 */
    CHECK(vd_cms < 0 ? a.alt.climb_ms > b.alt.climb_ms + moved : a.alt.climb_ms < b.alt.climb_ms - moved,
          "vd %d cm/s: climb %.4f m/s against %.4f without GPS (the right sign)", vd_cms,
          (double)a.alt.climb_ms, (double)b.alt.climb_ms);
    CHECK(a.alt.alt_m == b.alt.alt_m, "the altitude itself untouched on that run");
    CHECK(!a.alt.gps_pending, "the sample is forgotten once used");
    /* the next run, with no new fix, pulls nothing: from the same state it is the
     * filter's alone (b given a's altitude state, with no sample pending) */
    flight_t c = b;
    c.alt = a.alt;
    c.alt.gps_pending = false;
    to_filter_run(&a, &c, t);
    CHECK(a.alt.climb_ms == c.alt.climb_ms, "no second pull from one fix");
}

static void test_no_fix_no_change(void)
{
    flight_t a, b;
    uint64_t t = twins(&a, &b, true);
    flight_gps(&a, -100, false);
    for (int k = 0; k < 3; k++)
        t = to_filter_run(&a, &b, t);
    CHECK(memcmp(&a, &b, sizeof a) == 0, "without a 3D fix the whole state is as without GPS");
}

static void test_ground(void)
{
    flight_t a, b;
    uint64_t t = twins(&a, &b, false);
    flight_gps(&a, -100, true);
    t = to_filter_run(&a, &b, t);
    CHECK(a.alt.climb_ms == 0.0f && b.alt.climb_ms == 0.0f, "on the ground the climb rate stays 0");
    CHECK(a.alt.alt_m == b.alt.alt_m, "and the altitude as without GPS");
    CHECK(!a.alt.gps_pending, "the ground filter drops the sample");
    /* armed now: the dropped sample is not used in flight */
    CHECK(flight_arm(&a, (uint32_t)t) == FLIGHT_OK && flight_arm(&b, (uint32_t)t) == FLIGHT_OK, "arm");
    t = to_filter_run(&a, &b, t);
    t = to_filter_run(&a, &b, t);
    CHECK(a.alt.climb_ms == b.alt.climb_ms, "a ground fix is not used after arming (%g vs %g)",
          (double)a.alt.climb_ms, (double)b.alt.climb_ms);
}

/* A climb-rate error of 0.5 m/s (the vehicle at rest): with a 0 m/s fix at 10 Hz it is
 * taken out faster than by the barometer alone. */
static void test_converges(void)
{
    flight_t a, b;
    uint64_t t = twins(&a, &b, true);
    a.alt.climb_ms = b.alt.climb_ms = 0.5f;
    double err_a = 0, err_b = 0;
    for (int i = 1; i <= 100; i++) {
        t += STEP_US;
        frame(&a, t, 0.0f);
        frame(&b, t, 0.0f);
        if (i % 10 == 0)
            flight_gps(&a, 0, true);
        err_a += (double)a.alt.climb_ms * a.alt.climb_ms;
        err_b += (double)b.alt.climb_ms * b.alt.climb_ms;
    }
    err_a = sqrt(err_a / 100), err_b = sqrt(err_b / 100);
    printf("climb error 0.5 m/s at rest: RMS over 1 s %.4f m/s with GPS, %.4f without\n", err_a, err_b);
    CHECK(err_a < 0.9 * err_b, "GPS takes the error out faster (RMS %.4f vs %.4f m/s)", err_a, err_b);
}

int main(void)
{
    test_pull_once(-100); /* climbing 1 m/s */
    test_pull_once(250);  /* sinking 2.5 m/s */
    test_no_fix_no_change();
    test_ground();
    test_converges();
    return check_summary();
}
