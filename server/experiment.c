/* experiment.c — requests (defaults, --set, validation) and the board `none` run.
 *
 * Validation is the single gate for bad input from every front end: whatever it
 * accepts can be stored and run; whatever it refuses leaves nothing behind. The
 * board `none` loop is the run context's step (run.h) with the host flight code as
 * the controller, or the scenario's own commands when it is open loop; as fast as it
 * goes (lockstep), or paced to the wall clock (real time, a run to watch live). */
#include "experiment.h"

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "decimal.h"
#include "hil.h"
#include "hil_stats.h"
#include "run.h"
#include "sil.h"
#include "version.h"

#define SIM_DEFAULT_RATE_HZ 250.0
#define BOARD_DEFAULT_RATE_HZ 100.0

void experiment_request_init(experiment_request_t *req)
{
    memset(req, 0, sizeof *req);
    snprintf(req->board, sizeof req->board, "none");
    req->duration_s = NAN;
    req->duration_asked_s = NAN;
    req->rate_hz = NAN;
    req->seed = 1;
    req->mode = EXP_MODE_LOCKSTEP;
    req->noise = true;
}

int experiment_request_set(experiment_request_t *req, const char *key, double value,
                           char *err, size_t errlen)
{
    if (!key[0] || strlen(key) >= sizeof req->params[0].key) {
        snprintf(err, errlen, "bad parameter name '%s'", key);
        return -1;
    }
    for (int i = 0; i < req->n_params; i++) {
        if (strcasecmp(req->params[i].key, key) == 0) { /* the last --set wins */
            req->params[i].value = value;
            return 0;
        }
    }
    if (req->n_params >= EXP_MAX_PARAMS) {
        snprintf(err, errlen, "too many parameters (at most %d)", EXP_MAX_PARAMS);
        return -1;
    }
    snprintf(req->params[req->n_params].key, sizeof req->params[0].key, "%s", key);
    req->params[req->n_params].value = value;
    req->n_params++;
    return 0;
}

static void list_param_keys(const scenario_t *sc, char *buf, size_t len)
{
    size_t n = 0;
    buf[0] = '\0';
    for (int i = 0; sc->params[i].key && n < len; i++)
        n += (size_t)snprintf(buf + n, len - n, "%s%s", i ? ", " : "", sc->params[i].key);
}

static int check_param(const scenario_t *sc, const char *key, double value, char *err,
                       size_t errlen)
{
    int i = scenario_param_index(sc, key);
    if (i >= 0) {
        const scenario_param_t *p = &sc->params[i];
        if (!isfinite(value) || value < p->min || value > p->max ||
            (p->integer && value != floor(value))) {
            snprintf(err, errlen, "parameter %s=%s out of range (%s%s to %s%s%s)", key,
                     decimal_shortest(value).s, p->integer ? "a whole number, " : "",
                     decimal_shortest(p->min).s, decimal_shortest(p->max).s,
                     p->unit[0] ? " " : "", p->unit);
            return -1;
        }
        return 0;
    }
    int known = 0;
    char why[200];
    if (sc->closed_loop && sil_param_check(key, value, &known, why, sizeof why) == 0)
        return 0;
    if (known) {
        snprintf(err, errlen, "%s", why);
        return -1;
    }
    char keys[200];
    list_param_keys(sc, keys, sizeof keys);
    snprintf(err, errlen, "unknown parameter '%s' for scenario %s (parameters: %s%s)", key,
             sc->name, keys, sc->closed_loop ? "; or a flight gain" : "");
    return -1;
}

/* Parameter names are case-insensitive, scenario parameters and flight gains alike
 * (--set STEP_DEG=5, --set atc_rat_rll_p=...): store each under its table's spelling
 * (a scenario's lower case, a gain's upper case), and let the last of two spellings of
 * one name win. */
static void normalize_param_keys(experiment_request_t *req, const scenario_t *sc)
{
    for (int i = 0; i < req->n_params; i++) {
        char *key = req->params[i].key;
        int k = scenario_param_index(sc, key);
        if (k >= 0) {
            snprintf(key, sizeof req->params[i].key, "%s", sc->params[k].key);
            continue;
        }
        for (char *c = key; *c; c++)
            *c = (char)toupper((unsigned char)*c);
    }
    int kept = 0;
    for (int i = 0; i < req->n_params; i++) {
        bool later = false;
        for (int j = i + 1; j < req->n_params && !later; j++)
            later = strcmp(req->params[i].key, req->params[j].key) == 0;
        if (!later)
            req->params[kept++] = req->params[i];
    }
    req->n_params = kept;
}

bool experiment_board_is_real(const char *board)
{
    return !strncmp(board, "serial:", 7) || !strncmp(board, "tcp:", 4);
}

static int check_numbers(experiment_request_t *req, const scenario_t *sc, char *err,
                         size_t errlen)
{
    bool board_none = strcmp(req->board, "none") == 0;
    if (isnan(req->duration_s))
        req->duration_s = sc->default_duration_s;
    if (isnan(req->rate_hz))
        req->rate_hz = board_none ? SIM_DEFAULT_RATE_HZ : BOARD_DEFAULT_RATE_HZ;
    if (!(req->duration_s > 0) || req->duration_s > EXP_DURATION_MAX_S) {
        snprintf(err, errlen, "duration %s s out of range (more than 0, at most %s)",
                 decimal_shortest(req->duration_s).s, decimal_shortest(EXP_DURATION_MAX_S).s);
        return -1;
    }
    if (!(req->rate_hz >= EXP_RATE_MIN_HZ && req->rate_hz <= EXP_RATE_MAX_HZ)) {
        snprintf(err, errlen, "rate %s Hz out of range (%s to %s)",
                 decimal_shortest(req->rate_hz).s, decimal_shortest(EXP_RATE_MIN_HZ).s,
                 decimal_shortest(EXP_RATE_MAX_HZ).s);
        return -1;
    }
    if (req->duration_s * req->rate_hz > EXP_STEPS_MAX) {
        snprintf(err, errlen, "duration %s s at %s Hz is %.0f steps, more than the %.0f a run "
                              "may record (shorten it or lower the rate)",
                 decimal_shortest(req->duration_s).s, decimal_shortest(req->rate_hz).s,
                 req->duration_s * req->rate_hz, EXP_STEPS_MAX);
        return -1;
    }
    long steps = lround(req->duration_s * req->rate_hz);
    if (steps < 1) {
        snprintf(err, errlen, "duration %s s is shorter than one step at %s Hz",
                 decimal_shortest(req->duration_s).s, decimal_shortest(req->rate_hz).s);
        return -1;
    }
    /* A run is a whole number of steps: the duration stored is the one that runs
     * (0.01 s at 250 Hz runs 3 steps, 0.012 s), and the one asked for is kept apart
     * for the run to say so (run_start's "note" event). */
    if (isnan(req->duration_asked_s))
        req->duration_asked_s = req->duration_s;
    double ran_s = (double)steps / req->rate_hz;
    if (fabs(ran_s - req->duration_s) > 1e-9 * req->duration_s)
        req->duration_s = ran_s;
    return 0;
}

/* A step at or past the end leaves nothing to measure: refuse it, default or set. A
 * settling time the request sets likewise; a default one past the end of a short run
 * (a 2 s hover, settle_s 5) is a run without those metrics, which smoke tests and
 * quick looks rely on. */
static int check_times(const experiment_request_t *req, const scenario_values_t *sv,
                       char *err, size_t errlen)
{
    const scenario_t *sc = sv->sc;
    int k = scenario_param_index(sc, "step_time_s");
    if (k >= 0 && sv->value[k] >= req->duration_s) {
        bool set = false;
        for (int i = 0; i < req->n_params; i++)
            set |= strcmp(req->params[i].key, "step_time_s") == 0;
        snprintf(err, errlen, "step_time_s=%s s%s is not before the end of the %s s run "
                              "(use a smaller step_time_s or a longer duration)",
                 decimal_shortest(sv->value[k]).s, set ? "" : " (the default)",
                 decimal_shortest(req->duration_s).s);
        return -1;
    }
    for (int i = 0; i < req->n_params; i++) {
        const char *key = req->params[i].key;
        if (strcmp(key, "settle_s") == 0 && scenario_param_index(sc, key) >= 0 &&
            req->params[i].value >= req->duration_s) {
            snprintf(err, errlen, "parameter %s=%s s is not before the end of the %s s run "
                                  "(use a smaller %s or a longer duration)",
                     key, decimal_shortest(req->params[i].value).s,
                     decimal_shortest(req->duration_s).s, key);
            return -1;
        }
    }
    return 0;
}

static double param_in_force(const experiment_request_t *req, const char *name)
{
    for (int i = 0; i < req->n_params; i++)
        if (strcasecmp(req->params[i].key, name) == 0)
            return req->params[i].value;
    return sil_param_default(name);
}

/* Board `none` streams frames at the run's rate in the flight code's own clock, and
 * it arms only with ARM_MIN_FRAMES of them in its 100 ms window. A board's set-up
 * frames go at 50 Hz or more whatever the rate, and its arm command behind a burst of
 * HIL_ARM_MAX_FRAMES (hil.c), so it arms with at most that many; but in flight a
 * step must stay well inside the board's failsafe (FS_TIMEOUT_MS without a frame):
 * at most half of it, so that one late frame does not trip it. */
static int check_arm_rate(const experiment_request_t *req, const scenario_t *sc, char *err,
                          size_t errlen)
{
    if (!sc->closed_loop)
        return 0;
    if (strcmp(req->board, "none") != 0) {
        double frames = param_in_force(req, "ARM_MIN_FRAMES");
        if (frames > HIL_ARM_MAX_FRAMES) {
            snprintf(err, errlen, "ARM_MIN_FRAMES=%s is too many for a board: at most %d "
                                  "frames reach it in the 100 ms before the arm command "
                                  "(its 115200-baud link), so it would never arm (board "
                                  "none takes up to the table's 16)",
                     decimal_shortest(frames).s, HIL_ARM_MAX_FRAMES);
            return -1;
        }
        double fs_ms = param_in_force(req, "FS_TIMEOUT_MS");
        double min_hz = 2000.0 / fs_ms;
        if (req->rate_hz >= min_hz)
            return 0;
        snprintf(err, errlen, "rate %s Hz is too low for a closed-loop scenario on a board: "
                              "its failsafe trips after FS_TIMEOUT_MS=%s ms without a frame, "
                              "which needs at least %.10g Hz (a step of at most half of it)",
                 decimal_shortest(req->rate_hz).s, decimal_shortest(fs_ms).s, ceil(min_hz * 1000.0) / 1000.0);
        return -1;
    }
    double frames = param_in_force(req, "ARM_MIN_FRAMES");
    if (sil_rate_can_arm(req->rate_hz, frames))
        return 0;
    snprintf(err, errlen, "rate %s Hz is too low for a closed-loop scenario on board none: "
                          "the flight code arms only with ARM_MIN_FRAMES=%s frames in 100 ms, "
                          "which needs at least %.10g Hz",
             decimal_shortest(req->rate_hz).s, decimal_shortest(frames).s, ceil(sil_min_arm_rate_hz(frames) * 1000.0) / 1000.0);
    return -1;
}

/* The scenario's parameters as the run will use them: defaults, then the request's. */
static void resolve_values(const experiment_request_t *req, const scenario_t *sc,
                           scenario_values_t *sv)
{
    sv->sc = sc;
    sv->board = req->board;
    for (int i = 0; sc->params[i].key; i++)
        sv->value[i] = sc->params[i].default_value;
    for (int i = 0; i < req->n_params; i++) {
        int k = scenario_param_index(sc, req->params[i].key);
        if (k >= 0)
            sv->value[k] = req->params[i].value;
    }
}

/* A run that feeds quad X outputs to the motors needs an airframe they map onto. */
static int check_output_map(const experiment_request_t *req, const scenario_values_t *sv,
                            const airframe_t *af, char *err, size_t errlen)
{
    int map[AIRFRAME_MOTORS];
    if (!scenario_drives_outputs(sv, af, req->board) ||
        airframe_quadx_map(af, map, err, errlen) == 0)
        return 0;
    size_t n = strlen(err);
    snprintf(err + n, errlen - n, ": %s flies ArduCopter's quad X", sv->sc->name);
    return -1;
}

/* The airframe's errors name it by its "name"; a file's may say another (an edited
 * copy of x525 is still "x525"): say which file. */
static void name_airframe_file(const experiment_request_t *req, const airframe_t *af,
                               char *err, size_t errlen)
{
    size_t n = strlen(err);
    if (strcmp(req->airframe, af->name) != 0 && n < errlen)
        snprintf(err + n, errlen - n, " (airframe file %s)", req->airframe);
}

int experiment_validate(experiment_request_t *req, char *err, size_t errlen)
{
    const scenario_t *sc = scenario_find(req->scenario);
    if (!sc) {
        snprintf(err, errlen, "unknown scenario '%s' (`hilbench scenarios` and GET /api/scenarios list them)", req->scenario);
        return -1;
    }
    if (!req->airframe[0])
        snprintf(req->airframe, sizeof req->airframe, "%s", sc->default_airframe);
    airframe_t af;
    char why[200];
    if (airframe_load(req->airframe, &af, why, sizeof why) != 0) {
        snprintf(err, errlen, "%s", why);
        return -1;
    }
    if (!req->board[0])
        snprintf(req->board, sizeof req->board, "none");
    if (strcmp(req->board, "none") != 0 &&
        hil_board_spec_check(req->board, err, errlen) != 0)
        return -1;
    /* A real board drives real motors: the user must say the propellers are off. */
    if (experiment_board_is_real(req->board) && !req->props_off) {
        snprintf(err, errlen, "a run on %s needs --props-off (confirm that the "
                              "propellers are off)",
                 strncmp(req->board, "tcp:", 4) ? "a serial board"
                                                : "a tcp: board (a real board behind a bridge)");
        return -1;
    }
    if (check_numbers(req, sc, err, errlen) != 0)
        return -1;
    /* the physics step is known now: can RK4 integrate the airframe at it? */
    if (plant_check_step(&af, plant_physics_dt_s(req->rate_hz), err, errlen) != 0) {
        name_airframe_file(req, &af, err, errlen);
        return -1;
    }
    if (req->seed > EXP_SEED_MAX) {
        snprintf(err, errlen, "seed %" PRIu64 " out of range (0 to %" PRIu64 ")", req->seed,
                 EXP_SEED_MAX);
        return -1;
    }
    for (int i = 0; i < req->n_params; i++)
        if (check_param(sc, req->params[i].key, req->params[i].value, err, errlen) != 0)
            return -1;
    normalize_param_keys(req, sc);
    scenario_values_t sv;
    resolve_values(req, sc, &sv);
    if (check_times(req, &sv, err, errlen) != 0 ||
        (sc->check && sc->check(&sv, &af, err, errlen) != 0) ||
        check_arm_rate(req, sc, err, errlen) != 0)
        return -1;
    if (check_output_map(req, &sv, &af, err, errlen) != 0) {
        name_airframe_file(req, &af, err, errlen);
        return -1;
    }
    return 0;
}

/* Real time on board `none` (a run to watch live): sleep to step n's absolute release
 * time, counted from the first step, so lateness never accumulates. Returns the
 * release in ns of CLOCK_MONOTONIC. */
static int64_t pace(const run_ctx_t *rc, const struct timespec *t0)
{
    double at_s = (double)rc->step * rc->step_dt_s;
    struct timespec due = *t0;
    due.tv_sec += (time_t)at_s;
    due.tv_nsec += (long)((at_s - floor(at_s)) * 1e9);
    if (due.tv_nsec >= 1000000000L) {
        due.tv_sec++;
        due.tv_nsec -= 1000000000L;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL) == EINTR)
        if (rc->hooks.stop && atomic_load(rc->hooks.stop))
            break;
    return (int64_t)due.tv_sec * 1000000000 + due.tv_nsec;
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Real time on `none` is timed as a board run is (DESIGN.md): jitter is the wake-up
 * lateness against the release, a deadline miss a step whose work ended after the
 * next release. It runs on the calling thread at ordinary priority, and says so. */
typedef struct pace_stats {
    hil_hist_t jitter_us;
    uint64_t deadline_misses;
} pace_stats_t;

static void pace_stats_json(pace_stats_t *ps, json_t *obj)
{
    json_object_set_new(obj, "jitter_p99_us", json_real(hil_hist_quantile(&ps->jitter_us, 0.99)));
    json_object_set_new(obj, "deadline_misses", json_integer((json_int_t)ps->deadline_misses));
    json_object_set_new(obj, "sched_fifo", json_false());
    json_object_set_new(obj, "mlockall", json_false());
}

/* The board `none` step loop. */
static void sim_loop(run_ctx_t *rc, sil_t *sil, exp_status_t *status, char *reason,
                     size_t len)
{
    double pwm[AIRFRAME_MOTORS];
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    pace_stats_t ps = {0};
    bool timed = rc->realtime && hil_hist_init(&ps.jitter_us, 20000, 1.0) == 0;
    while (!run_done(rc)) {
        int64_t release = 0;
        if (rc->realtime) {
            release = pace(rc, &t0);
            if (timed)
                hil_hist_add(&ps.jitter_us, (double)(mono_ns() - release) / 1000.0);
        }
        if (run_stop_requested(rc, reason, len)) {
            *status = EXP_ABORTED;
            break;
        }
        run_sense(rc);
        run_targets(rc);
        if (sil) {
            sil_step(sil, &rc->frame, &rc->sp, pwm, &rc->sample);
            run_command_outputs(rc, pwm);
        } else if (rc->open.kind == EXP_OPEN_PWM_US) {
            run_command_pwm(rc, rc->open.value);
        } else {
            run_command_rotor(rc, rc->open.value);
        }
        run_record(rc);
        run_advance(rc);
        if (timed && mono_ns() > release + (int64_t)llround(rc->step_dt_s * 1e9))
            ps.deadline_misses++;
    }
    if (timed) {
        pace_stats_json(&ps, rc->extra_metrics);
        hil_hist_free(&ps.jitter_us);
    }
    /* A sink that failed on the last row. */
    if (*status != EXP_ABORTED && run_stop_requested(rc, reason, len) && rc->sink_error[0])
        *status = EXP_ABORTED;
}

int experiment_result_failed(experiment_result_t *result, int64_t id, const char *why)
{
    memset(result, 0, sizeof *result);
    result->id = id;
    result->status = EXP_FAILED;
    snprintf(result->reason, sizeof result->reason, "%s", why);
    return -1;
}

static int sim_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                       experiment_result_t *result)
{
    static run_ctx_t rc_zero;
    run_ctx_t rc = rc_zero;
    char err[256];
    if (run_open(&rc, req, sinks, err, sizeof err) != 0) {
        int64_t id = rc.id;
        run_close(&rc, err);
        return experiment_result_failed(result, id, err);
    }
    sil_t *sil = NULL;
    if (rc.sc->closed_loop) {
        sil = sil_new(rc.gain_overrides, &rc.af, &rc.sensors_cfg, err, sizeof err);
        if (sil && sil_arm(sil, rc.sensors, &rc.plant, rc.step_dt_s, err, sizeof err) != 0) {
            sil_free(sil);
            sil = NULL;
        }
        if (!sil) {
            int64_t id = rc.id;
            run_close(&rc, err);
            return experiment_result_failed(result, id, err);
        }
        run_set_provenance(&rc, "gains", sil_gains_json(sil));
    }
    /* What flew, under the key a board's build id goes (hil.c): on board none the
     * flight code compiled into this server, so its version; open loop, nothing. */
    run_set_provenance(&rc, "firmware_build",
                       sil ? json_sprintf("host flight code (hilbench %s)", hilbench_version())
                           : json_null());
    rc.realtime = req->mode == EXP_MODE_REALTIME;
    if (run_start(&rc, err, sizeof err) != 0) {
        int64_t id = rc.id;
        sil_free(sil);
        run_close(&rc, err);
        return experiment_result_failed(result, id, err);
    }
    exp_status_t status = EXP_DONE;
    char reason[256] = "";
    sim_loop(&rc, sil, &status, reason, sizeof reason);
    int rcode = run_finish(&rc, status, reason, result);
    sil_free(sil);
    run_close(&rc, NULL);
    return rcode;
}

int experiment_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                       experiment_result_t *result)
{
    if (strcmp(req->board, "none") == 0)
        return sim_execute(req, sinks, result);
    return hil_execute(req, sinks, result);
}
