/* run.c — the run context (see run.h): set-up, one step's pieces, and the end.
 *
 * Sinks are best effort in one direction only: a sink that fails (disk full, a CSV
 * pipe closed) stops the run as `aborted` with its reason at the next step, and rows
 * already written stay. */
#include "run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "version.h"
#include "utf8.h"

#define RADS_TO_RPM (60.0 / (2.0 * M_PI))
/* Progress goes out every 0.1 % of the run, and at least four times a second of run
 * time (a real-time run's second is the wall's): an hour-long run's bar moves every
 * 0.25 s, not every 36 s, and a fast run's hooks are called at most ~1000 times. */
#define PROGRESS_PARTS 1000
#define PROGRESS_PER_RUN_S 4.0
/* A run that is not real time waits for room in the writer's ring, so a small one
 * (1.6 MB: 16 s at 250 Hz) is enough and costs fewer page faults than the default. */
#define RUN_SIM_RING_ROWS 4096

static double wall_since(const struct timespec *t0)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - t0->tv_sec) + 1e-9 * (double)(now.tv_nsec - t0->tv_nsec);
}

static store_status_t store_status_of(exp_status_t st)
{
    return st == EXP_DONE ? STORE_DONE : st == EXP_ABORTED ? STORE_ABORTED : STORE_FAILED;
}

const char *exp_status_name(exp_status_t st)
{
    return st == EXP_DONE ? "done" : st == EXP_ABORTED ? "aborted" : "failed";
}

static void resolve_params(run_ctx_t *rc)
{
    const scenario_t *sc = rc->sc;
    rc->sv.sc = sc;
    for (int i = 0; sc->params[i].key; i++)
        rc->sv.value[i] = sc->params[i].default_value;
    rc->gain_overrides = json_object();
    for (int i = 0; i < rc->req.n_params; i++) {
        int k = scenario_param_index(sc, rc->req.params[i].key);
        if (k >= 0)
            rc->sv.value[k] = rc->req.params[i].value;
        else
            json_object_set_new(rc->gain_overrides, rc->req.params[i].key,
                                json_real(rc->req.params[i].value));
    }
}

/* Which airframe motor each quad X output drives: identity unless the run drives
 * outputs, then by position and spin (a run that cannot be mapped does not start). */
static int resolve_output_map(run_ctx_t *rc, char *err, size_t errlen)
{
    for (int o = 0; o < AIRFRAME_MOTORS; o++)
        rc->motor_of_output[o] = o;
    rc->drives_outputs = scenario_drives_outputs(&rc->sv, &rc->af, rc->req.board);
    if (rc->drives_outputs && airframe_quadx_map(&rc->af, rc->motor_of_output, err, errlen) != 0)
        return -1;
    for (int o = 0; o < AIRFRAME_MOTORS; o++)
        rc->output_of_motor[rc->motor_of_output[o]] = o;
    return 0;
}

static json_t *requested_params_json(const experiment_request_t *req)
{
    json_t *o = json_object();
    for (int i = 0; i < req->n_params; i++)
        json_object_set_new(o, req->params[i].key, json_real(req->params[i].value));
    return o;
}

static json_t *scenario_params_json(const scenario_values_t *sv)
{
    json_t *o = json_object();
    for (int i = 0; sv->sc->params[i].key; i++)
        json_object_set_new(o, sv->sc->params[i].key, json_real(sv->value[i]));
    return o;
}

static void build_provenance(run_ctx_t *rc)
{
    json_t *p = json_object();
    json_object_set_new(p, "server_version", json_string(hilbench_version()));
    char *af_text = airframe_to_json(&rc->af);
    json_t *af = af_text ? json_loads(af_text, 0, NULL) : NULL;
    free(af_text);
    json_object_set_new(p, "airframe", af ? af : json_null());
    json_object_set_new(p, "board", json_string(rc->req.board));
    json_object_set_new(p, "seed", json_integer((json_int_t)rc->req.seed));
    json_object_set_new(p, "sensor_noise", json_boolean(rc->req.noise));
    json_object_set_new(p, "scenario_params", scenario_params_json(&rc->sv));
    json_object_set_new(p, "physics_substeps", json_integer(rc->substeps));
    json_object_set_new(p, "physics_dt_s", json_real(rc->phys_dt_s));
    /* quad X output o+1 drives airframe motor map[o]; null when no outputs are used */
    json_t *map = rc->drives_outputs ? json_array() : json_null();
    for (int o = 0; rc->drives_outputs && o < AIRFRAME_MOTORS; o++)
        json_array_append_new(map, json_integer(rc->motor_of_output[o] + 1));
    json_object_set_new(p, "motor_of_output", map);
    json_object_set_new(p, "gains", json_null());
    rc->provenance = p;
}

static int create_row(run_ctx_t *rc, char *err, size_t errlen)
{
    json_t *params = requested_params_json(&rc->req);
    store_experiment_spec_t spec = {
        .scenario = rc->req.scenario, .airframe = rc->req.airframe, .board = rc->req.board,
        .mode = rc->req.mode == EXP_MODE_REALTIME ? "realtime" : "lockstep",
        .rate_hz = rc->rate_hz, .duration_s = rc->req.duration_s, .seed = rc->req.seed,
        .props_off = rc->req.props_off, .params = params,
    };
    int st = store_experiment_create(rc->store, &spec, &rc->id, err, errlen);
    json_decref(params);
    return st < 0 ? -1 : 0;
}

int run_open(run_ctx_t *rc, const experiment_request_t *req, const experiment_sinks_t *sinks,
             char *err, size_t errlen)
{
    memset(rc, 0, sizeof *rc);
    rc->req = *req;
    rc->sc = scenario_find(req->scenario);
    if (!rc->sc) {
        snprintf(err, errlen, "unknown scenario '%s'", req->scenario);
        return -1;
    }
    if (airframe_load(req->airframe, &rc->af, err, errlen) != 0)
        return -1;
    resolve_params(rc);
    rc->rate_hz = req->rate_hz;
    rc->step_dt_s = 1.0 / rc->rate_hz;
    rc->substeps = plant_substeps(rc->rate_hz);
    rc->phys_dt_s = rc->step_dt_s / rc->substeps;
    if (plant_check_step(&rc->af, rc->phys_dt_s, err, errlen) != 0)
        return -1;
    rc->n_steps = lround(req->duration_s * rc->rate_hz);

    if (resolve_output_map(rc, err, errlen) != 0)
        return -1;

    plant_init(&rc->plant, &rc->af);
    rc->sc->initial(&rc->sv, &rc->plant);
    for (int m = 0; m < AIRFRAME_MOTORS; m++) {
        rc->cmd_rads[m] = rc->plant.s.rotor_rads[m];
        rc->pwm_us[m] = NAN;
        rc->rpm_memo_rads[m] = NAN;
    }
    sensors_default_config(&rc->sensors_cfg);
    rc->sensors_cfg.noise = req->noise;
    rc->sensors_cfg.seed = req->seed;
    rc->sensors = sensors_new(&rc->sensors_cfg);
    if (!rc->sensors) {
        snprintf(err, errlen, "cannot create the sensor models (out of memory)");
        return -1;
    }
    exp_metric_def_t def;
    rc->sc->metric(&rc->sv, &rc->af, &def);
    metrics_begin(&rc->metrics, &def, (double)rc->n_steps * rc->step_dt_s);
    rc->window_start_s = def.active ? def.window_start_s : NAN;
    build_provenance(rc);
    rc->extra_metrics = json_object();

    rc->store = sinks ? sinks->store : NULL;
    rc->csv = sinks ? sinks->csv : NULL;
    if (sinks)
        rc->hooks = sinks->hooks;
    rc->id = sinks ? sinks->id : 0;
    if (rc->store && rc->id == 0 && create_row(rc, err, errlen) != 0)
        return -1;
    long every = rc->n_steps / PROGRESS_PARTS;
    long quarter = lround(rc->rate_hz / PROGRESS_PER_RUN_S);
    if (quarter < every)
        every = quarter;
    rc->progress_every = every < 1 ? 1 : every;
    return 0;
}

void run_set_provenance(run_ctx_t *rc, const char *key, json_t *value)
{
    json_object_set_new(rc->provenance, key, value ? value : json_null());
}

/* The duration asked for was not a whole number of steps: say what ran instead. */
static void note_duration(run_ctx_t *rc)
{
    double asked = rc->req.duration_asked_s;
    if (!rc->store || isnan(asked) || asked == rc->req.duration_s)
        return;
    char note[200], err[256];
    snprintf(note, sizeof note, "duration %g s is not a whole number of steps at %g Hz: "
                                "ran %ld steps, %g s",
             asked, rc->rate_hz, rc->n_steps, rc->req.duration_s);
    store_event_add(rc->store, rc->id, NAN, "note", note, err, sizeof err);
}

/* The writer's ring: the store's default for real time (it never waits: a full ring
 * drops rows), RUN_SIM_RING_ROWS otherwise. Test hook: HILBENCH_TEST_RT_RING_ROWS=N
 * makes a real-time ring small (the store rounds it up to at least 1024), so a test
 * fills it in seconds on a slowed store (test_hil_realtime.sh). */
static size_t ring_rows(const run_ctx_t *rc)
{
    if (!rc->realtime)
        return RUN_SIM_RING_ROWS;
    const char *t = getenv("HILBENCH_TEST_RT_RING_ROWS");
    long n = t && *t ? atol(t) : 0;
    return n > 0 ? (size_t)n : 0;
}

/* A run that ends before its metrics' window begins (a 2 s hover, settle_s 5 by
 * default: quick looks and smoke tests) is no error, but its missing error metrics
 * should not puzzle whoever reads it later. */
static void note_window(run_ctx_t *rc)
{
    double end_s = (double)rc->n_steps * rc->step_dt_s;
    if (!rc->store || !(rc->window_start_s >= end_s))
        return;
    char note[240], err[256];
    snprintf(note, sizeof note, "the error metrics are measured from t = %g s (settle_s) on, "
             "at or after the end of this %g s run: it has no rms_error or steady_state_error "
             "(a longer duration, or a smaller settle_s, gives them)", rc->window_start_s, end_s);
    store_event_add(rc->store, rc->id, NAN, "note", note, err, sizeof err);
}

int run_begin(run_ctx_t *rc, char *err, size_t errlen)
{
    note_duration(rc);
    note_window(rc);
    if (rc->store) {
        if (store_experiment_set_provenance(rc->store, rc->id, rc->provenance, err, errlen) < 0 ||
            store_experiment_set_status(rc->store, rc->id, STORE_RUNNING, NULL, err, errlen) < 0 ||
            store_writer_start(rc->store, rc->id, ring_rows(rc), &rc->writer,
                               err, errlen) < 0) {
            /* not one step ran: it failed (could not start), and says why */
            char why[256];
            snprintf(why, sizeof why, "%s", err);
            snprintf(err, errlen, "could not start: %s", why);
            return -1;
        }
    }
    if (rc->writer && rc->hooks.stop)
        store_writer_abandon_on(rc->writer, rc->hooks.stop);
    if (rc->csv) {
        char header[SAMPLE_NCOLS * 24];
        store_csv_header(header, sizeof header);
        if (fputs(header, rc->csv) == EOF) {
            snprintf(err, errlen, "cannot write the CSV output");
            return -1;
        }
    }
    return 0;
}

void run_clock_start(run_ctx_t *rc)
{
    clock_gettime(CLOCK_MONOTONIC, &rc->wall0);
    const char *limit = getenv("HILBENCH_RUN_TIMEOUT_S");
    double limit_s = limit ? strtod(limit, NULL) : 0;
    /* lockstep takes as long per step as the board's exchange (9 ms at 115200, more
     * with retries), whatever the step's simulated length: allowed RUN_WALL_LIMIT_STEP_S
     * a step on top */
    rc->wall_limit_s = limit_s > 0 ? limit_s
                                   : RUN_WALL_LIMIT_BASE_S +
                                         RUN_WALL_LIMIT_FACTOR * (double)rc->n_steps * rc->step_dt_s +
                                         (rc->realtime ? 0.0 : RUN_WALL_LIMIT_STEP_S * (double)rc->n_steps);
}

int run_start(run_ctx_t *rc, char *err, size_t errlen)
{
    if (run_begin(rc, err, errlen) != 0)
        return -1;
    run_clock_start(rc);
    return 0;
}

static double wall_elapsed_s(const run_ctx_t *rc)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - rc->wall0.tv_sec) + (double)(now.tv_nsec - rc->wall0.tv_nsec) * 1e-9;
}

double run_time_s(const run_ctx_t *rc)
{
    return (double)rc->step * rc->step_dt_s;
}

void run_say_warning(const run_ctx_t *rc, const char *text)
{
    if (rc->hooks.on_warning)
        rc->hooks.on_warning(rc->hooks.ctx, text);
    else {
        fputs("hilbench: warning: ", stderr);
        utf8_print_clean(stderr, text);
        fputc('\n', stderr);
    }
}

bool run_done(const run_ctx_t *rc)
{
    return rc->step >= rc->n_steps;
}

bool run_stop_requested(const run_ctx_t *rc, char *reason, size_t len)
{
    if (rc->sink_error[0] || rc->fault[0]) {
        snprintf(reason, len, "%s", rc->sink_error[0] ? rc->sink_error : rc->fault);
        return true;
    }
    if (rc->hooks.stop && atomic_load(rc->hooks.stop)) {
        const char *why = rc->hooks.stop_reason;
        snprintf(reason, len, "%s", why && why[0] ? why : "stopped");
        return true;
    }
    /* looked at every 64 steps: a clock read per step would cost a fast sim 10 % */
    if (rc->wall_limit_s > 0 && !run_done(rc) && (rc->step & 63) == 0 &&
        wall_elapsed_s(rc) > rc->wall_limit_s) {
        snprintf(reason, len, "timeout: the run took more than %.0f s of wall time (at t = %.3f s "
                              "of %.3f s simulated)",
                 rc->wall_limit_s, run_time_s(rc), (double)rc->n_steps * rc->step_dt_s);
        return true;
    }
    return false;
}

/* rad/s back to rpm is not exact (3000 rpm came back as 3000.0000000000005). A rotor at
 * its command shows the shortest rpm that converts to its speed the way commands are
 * converted (PLANT_RADS_PER_RPM), which is the value as given; found once per command
 * (memo), since a rotor with lag is at its command only when it has settled, and then
 * it stays there. Any other speed is converted plainly. */
static double shortest_rpm(double rads)
{
    double rpm = rads * RADS_TO_RPM;
    for (int digits = 1; digits <= 16; digits++) {
        char text[40];
        snprintf(text, sizeof text, "%.*g", digits, rpm);
        double v = strtod(text, NULL);
        if (v * PLANT_RADS_PER_RPM == rads)
            return v;
    }
    return rpm;
}

static double row_rpm(run_ctx_t *rc, int m)
{
    double w = rc->plant.s.rotor_rads[m];
    /* only a speed given in rpm (open loop on rotor speeds) has a value "as given": one
     * from the ESC curve changes every step and would cost the search each time */
    if (w != rc->plant.cmd_rads[m] || !isnan(rc->pwm_us[m]))
        return w * RADS_TO_RPM;
    if (w != rc->rpm_memo_rads[m]) {
        rc->rpm_memo_rads[m] = w;
        rc->rpm_memo[m] = shortest_rpm(w);
    }
    return rc->rpm_memo[m];
}

static void fill_truth(run_ctx_t *rc)
{
    sample_t *s = &rc->sample;
    const plant_state_t *st = &rc->plant.s;
    s->t_s = run_time_s(rc);
    s->x_m = st->pos_m[0];
    s->y_m = st->pos_m[1];
    s->z_m = st->pos_m[2];
    s->alt_m = 0.0 - st->pos_m[2]; /* +0 for z = +0 and -0 alike (-z gives -0) */
    s->vx_ms = st->vel_ms[0];
    s->vy_ms = st->vel_ms[1];
    s->vz_ms = st->vel_ms[2];
    plant_euler(&rc->plant, &s->roll_rad, &s->pitch_rad, &s->yaw_rad);
    s->p_rads = st->omega_rads[0];
    s->q_rads = st->omega_rads[1];
    s->r_rads = st->omega_rads[2];
    s->rpm1 = row_rpm(rc, 0);
    s->rpm2 = row_rpm(rc, 1);
    s->rpm3 = row_rpm(rc, 2);
    s->rpm4 = row_rpm(rc, 3);
}

static void fill_sensors(run_ctx_t *rc)
{
    sample_t *s = &rc->sample;
    const sensor_frame_t *f = &rc->frame;
    s->acc_x_ms2 = f->acc_ms2[0];
    s->acc_y_ms2 = f->acc_ms2[1];
    s->acc_z_ms2 = f->acc_ms2[2];
    s->gyro_x_rads = f->gyro_rads[0];
    s->gyro_y_rads = f->gyro_rads[1];
    s->gyro_z_rads = f->gyro_rads[2];
    s->mag_x_ga = f->mag_ga[0];
    s->mag_y_ga = f->mag_ga[1];
    s->mag_z_ga = f->mag_ga[2];
    s->baro_hpa = f->abs_pressure_hpa;
    s->baro_alt_m = f->pressure_alt_m;
}

void run_sense(run_ctx_t *rc)
{
    sample_clear(&rc->sample);
    fill_truth(rc);
    sensors_synth(rc->sensors, &rc->plant, &rc->frame);
    fill_sensors(rc);
}

void run_targets(run_ctx_t *rc)
{
    double t = run_time_s(rc);
    sample_t *s = &rc->sample;
    if (rc->sc->closed_loop) {
        rc->sc->setpoint(&rc->sv, t, &rc->sp);
        s->sp_roll_rad = rc->sp.roll_rad;
        s->sp_pitch_rad = rc->sp.pitch_rad;
        s->sp_yaw_rad = rc->sp.yaw_rad;
        s->sp_alt_m = rc->sp.alt_hold ? rc->sp.alt_m : NAN;
        s->sp_thrust = rc->sp.alt_hold ? NAN : rc->sp.thrust;
    } else {
        rc->sc->open_loop(&rc->sv, &rc->af, t, &rc->open);
    }
}

void run_command_pwm(run_ctx_t *rc, const double pwm_us[AIRFRAME_MOTORS])
{
    for (int m = 0; m < AIRFRAME_MOTORS; m++) {
        rc->pwm_us[m] = pwm_us[m];
        rc->cmd_rads[m] = airframe_pwm_to_rads(&rc->af, pwm_us[m]);
    }
}

void run_command_outputs(run_ctx_t *rc, const double out_pwm_us[AIRFRAME_MOTORS])
{
    double pwm_us[AIRFRAME_MOTORS];
    for (int o = 0; o < AIRFRAME_MOTORS; o++)
        pwm_us[rc->motor_of_output[o]] = out_pwm_us[o];
    run_command_pwm(rc, pwm_us);
}

void run_command_rotor(run_ctx_t *rc, const double rads[AIRFRAME_MOTORS])
{
    for (int m = 0; m < AIRFRAME_MOTORS; m++) {
        rc->pwm_us[m] = NAN;
        rc->cmd_rads[m] = rads[m];
    }
}

static void push_row(run_ctx_t *rc)
{
    if (rc->writer && !rc->sink_error[0]) {
        int st = rc->realtime ? store_writer_push(rc->writer, &rc->sample)
                              : store_writer_push_wait(rc->writer, &rc->sample);
        if (st == STORE_ABANDONED) {
            rc->row_abandoned = true; /* the run ends before this step (run_record) */
            return;
        } else if (st == STORE_QUEUE_FULL) {
            rc->rows_dropped++;
        } else if (st == STORE_OK) {
            rc->rows_pushed++;
        } else if (st < 0) {
            char why[200];
            store_writer_status(rc->writer, why, sizeof why);
            snprintf(rc->sink_error, sizeof rc->sink_error, "store: %s", why);
        }
    }
    if (rc->csv && !rc->sink_error[0]) {
        char line[SAMPLE_NCOLS * 26 + 2];
        store_csv_row(&rc->sample, line, sizeof line);
        if (fputs(line, rc->csv) == EOF)
            snprintf(rc->sink_error, sizeof rc->sink_error, "cannot write the CSV output");
    }
}

static void report_progress(run_ctx_t *rc)
{
    long done = rc->step + 1;
    if (done % rc->progress_every != 0 && done < rc->n_steps)
        return;
    double progress = rc->n_steps ? (double)done / (double)rc->n_steps : 1.0;
    if (rc->writer)
        store_writer_progress(rc->writer, progress);
    if (rc->hooks.on_progress)
        rc->hooks.on_progress(rc->hooks.ctx, progress);
}

void run_record(run_ctx_t *rc)
{
    sample_t *s = &rc->sample;
    s->pwm1_us = rc->pwm_us[0];
    s->pwm2_us = rc->pwm_us[1];
    s->pwm3_us = rc->pwm_us[2];
    s->pwm4_us = rc->pwm_us[3];
    s->wall_s = wall_since(&rc->wall0);
    push_row(rc);
    /* a stop that came while a sim waited for the writer's room: the run ends at the
     * step before, in its rows, metrics and step count alike */
    if (rc->row_abandoned)
        return;
    metrics_add(&rc->metrics, s);
    if (rc->hooks.on_sample)
        rc->hooks.on_sample(rc->hooks.ctx, s);
    report_progress(rc);
}

/* A diverged plant ends the run (aborted, at the next stop check): the rows up to it
 * stay, and the diverged state is never recorded. run_finish stores a "plant" event
 * at the time it happened (after the writer is done: the step never waits on it). */
void run_advance(run_ctx_t *rc)
{
    if (rc->row_abandoned)
        return;
    for (int i = 0; i < rc->substeps; i++)
        plant_step(&rc->plant, rc->cmd_rads, rc->phys_dt_s);
    rc->step++;
    rc->steps_wall_s = wall_since(&rc->wall0);
    if (!rc->fault[0] &&
        plant_check_state(&rc->plant, rc->phys_dt_s, rc->fault, sizeof rc->fault) != 0)
        rc->fault_t_s = run_time_s(rc);
}

/* The run's last word in the store. The store retries it on a full disk (see
 * store_experiment_set_status); if even that fails the row stays queued or running
 * until this process is gone and the next open marks it interrupted, and the
 * process's log says so. */
static void store_final_status(run_ctx_t *rc, store_status_t status, const char *reason)
{
    char err[256];
    if (store_experiment_set_status(rc->store, rc->id, status, reason, err, sizeof err) < 0)
        fprintf(stderr, "hilbench: experiment %lld: cannot store its end (%s): %s\n",
                (long long)rc->id, store_status_name(status), err);
}

/* Why a metric that applies is missing, as a note event: the metrics object holds
 * numbers only (researchers' SQL averages over it). A hover whose window begins after
 * its end was noted at its start (note_window), which says all there is. */
static void note_not_measured(run_ctx_t *rc, const metrics_t *m)
{
    double end_s = (double)rc->n_steps * rc->step_dt_s;
    if (!m->not_measured[0] || (!rc->metrics.def.has_step && rc->window_start_s >= end_s))
        return;
    char note[sizeof m->not_measured + 32], err[256];
    snprintf(note, sizeof note, "not measured: %s", m->not_measured);
    store_event_add(rc->store, rc->id, NAN, "note", note, err, sizeof err);
}

static json_t *final_metrics(run_ctx_t *rc, double wall_s)
{
    metrics_t m;
    metrics_result(&rc->metrics, &m);
    m.wall_s = wall_s;
    note_not_measured(rc, &m);
    json_t *obj = metrics_to_json(&m);
    json_object_update(obj, rc->extra_metrics);
    if (rc->rows_dropped)
        json_object_set_new(obj, "rows_dropped", json_integer(rc->rows_dropped));
    if (rc->rows_lost)
        json_object_set_new(obj, "rows_lost", json_integer(rc->rows_lost));
    return obj;
}

/* Wait for the writer to commit what the run pushed, saying how far it is every few
 * seconds when that takes long (a slow disk behind a real-time run's backlog of tens
 * of thousands of rows: minutes). A stop then does not cut it short: the rows are the
 * run's; the messages say so. The writer commits a batch at least every
 * STORE_BATCH_MS, so the count moves while it works; an error ends the wait. */
#define COMMIT_SAY_FIRST_S 2.0
#define COMMIT_SAY_EVERY_S 5.0

static void await_commit(run_ctx_t *rc)
{
    uint64_t want = (uint64_t)rc->rows_pushed;
    double t0 = wall_since(&rc->wall0), say_at = t0 + COMMIT_SAY_FIRST_S;
    uint64_t done;
    char why[200];
    bool stop_seen = run_stop_flagged(rc);
    store_writer_flush(rc->writer);
    while ((done = store_writer_committed(rc->writer)) < want &&
           store_writer_status(rc->writer, why, sizeof why) == STORE_OK) {
        double now = wall_since(&rc->wall0);
        if (!stop_seen && run_stop_flagged(rc)) { /* a stop now is answered at once */
            stop_seen = true;
            say_at = now;
        }
        if (now >= say_at) {
            fprintf(stderr, "hilbench: experiment %lld: committing its rows: %llu of %llu stored "
                    "after %.0f s%s\n", (long long)rc->id, (unsigned long long)done,
                    (unsigned long long)want, now - t0,
                    run_stop_flagged(rc) ? " (stopped: the rows already taken are written "
                                           "before it exits)" : "");
            say_at = now + COMMIT_SAY_EVERY_S;
        }
        struct timespec nap = { 0, 2000000 };
        nanosleep(&nap, NULL);
    }
}

/* Flush the writer; a failure there turns a finished run into an aborted one. */
static void finish_writer(run_ctx_t *rc, exp_status_t *status, char *reason, size_t len)
{
    if (!rc->writer)
        return;
    await_commit(rc);
    char why[200];
    uint64_t committed = store_writer_committed(rc->writer);
    int st = store_writer_finish(rc->writer, NULL, why, sizeof why);
    rc->writer = NULL;
    /* every step's row not in the store, bar those a full queue dropped (counted
     * apart): the taken ones the failed writer never committed, and those of the
     * steps after the failure, which were not pushed */
    long lost = rc->step - rc->rows_dropped - (long)committed;
    if (st < 0 && lost > 0)
        rc->rows_lost = lost;
    if (st < 0 && *status == EXP_DONE) {
        *status = EXP_ABORTED;
        snprintf(reason, len, "store: %s", why);
    }
}

/* A store that failed (disk full, an I/O error) kept the rows it committed; the
 * steps went on to the stop check, so the metrics cover steps whose rows are gone. */
static void warn_rows_lost(run_ctx_t *rc, store_t *events_to)
{
    if (!rc->rows_lost || !rc->store || !rc->id)
        return;
    char note[256], err[128];
    long stored = rc->step - rc->rows_dropped - rc->rows_lost;
    snprintf(note, sizeof note,
             "the store failed after %ld of the %ld steps' rows (%ld rows lost): the metrics "
             "describe all %ld steps, the stored trace only the first %ld",
             stored, rc->step, rc->rows_lost, rc->step, stored);
    run_say_warning(rc, note);
    if (events_to)
        store_event_add(events_to, rc->id, NAN, "warning", note, err, sizeof err);
}

/* A real-time run whose rows the writer could not keep up with (its ring full: a slow
 * disk) lost those rows: the run is still done (its metrics are whole, they never
 * depended on the rows), but its stored trace has gaps, which a warning says, with
 * how many, on stderr and among its events. */
static void warn_rows_dropped(run_ctx_t *rc, store_t *events_to)
{
    if (!rc->rows_dropped)
        return;
    char note[256];
    long rows = rc->rows_dropped + rc->rows_pushed;
    snprintf(note, sizeof note,
             "%ld of %ld rows not stored: the store could not keep up with the real-time "
             "steps (its queue was full); the stored trace has gaps, the metrics are whole",
             rc->rows_dropped, rows);
    run_say_warning(rc, note);
    if (events_to && rc->id) {
        char err[128];
        store_event_add(events_to, rc->id, NAN, "warning", note, err, sizeof err);
    }
}

int run_finish(run_ctx_t *rc, exp_status_t status, const char *reason,
               experiment_result_t *result)
{
    char why[256];
    snprintf(why, sizeof why, "%s", reason ? reason : "");
    if (status == EXP_DONE && rc->fault[0]) { /* diverged on the last step */
        status = EXP_ABORTED;
        snprintf(why, sizeof why, "%s", rc->fault);
    }
    finish_writer(rc, &status, why, sizeof why);
    /* the steps' wall time: the set-up before wall0 and the teardown, the drain and
     * the commit after the last step are not the run's pace */
    double wall_s = rc->step > 0 ? rc->steps_wall_s : wall_since(&rc->wall0);
    if (rc->csv && fflush(rc->csv) == EOF && status == EXP_DONE) {
        status = EXP_ABORTED;
        snprintf(why, sizeof why, "cannot write the CSV output");
    }
    /* A store another connection keeps locked (each write waits out the busy timeout)
     * gets one try, not one per write: the provenance goes first, and when it finds
     * the lock held the events and the end are not tried (the warnings still go to
     * stderr); the next open marks the run `interrupted`, and a stopped run (a
     * server shutting down) exits in one wait. */
    bool locked = false;
    if (rc->store) {
        char err[256];
        if (store_experiment_set_provenance(rc->store, rc->id, rc->provenance, err, sizeof err) < 0 &&
            strstr(err, "locked")) {
            locked = true;
            fprintf(stderr, "hilbench: experiment %lld: cannot store its end (%s): %s\n",
                    (long long)rc->id, exp_status_name(status), err);
        }
    }
    store_t *events_to = locked ? NULL : rc->store;
    warn_rows_dropped(rc, events_to);
    warn_rows_lost(rc, events_to);
    if (events_to) {
        char err[256];
        if (rc->fault[0])
            store_event_add(rc->store, rc->id, rc->fault_t_s, "plant", rc->fault, err, sizeof err);
        json_t *metrics = final_metrics(rc, wall_s);
        /* the metrics with the end, in one transaction: a crash between the two left a
         * finished run's metrics on a row the next open marked interrupted */
        if (store_experiment_end(rc->store, rc->id, store_status_of(status), why[0] ? why : NULL,
                                 metrics, err, sizeof err) < 0)
            store_final_status(rc, store_status_of(status), why[0] ? why : NULL);
        json_decref(metrics);
    }
    if (result) {
        memset(result, 0, sizeof *result);
        result->id = rc->id;
        result->status = status;
        snprintf(result->reason, sizeof result->reason, "%s", why);
        result->steps = rc->step;
        result->wall_s = wall_s;
    }
    rc->id = 0; /* finished: run_close leaves the row alone */
    return status == EXP_DONE ? 0 : -1;
}

bool run_stop_flagged(const run_ctx_t *rc)
{
    return rc->hooks.stop && atomic_load(rc->hooks.stop);
}

static void close_as(run_ctx_t *rc, store_status_t status, const char *reason)
{
    if (rc->writer) {
        store_writer_finish(rc->writer, NULL, NULL, 0);
        rc->writer = NULL;
    }
    if (rc->store && rc->id) {
        store_final_status(rc, status, reason ? reason : store_status_name(status));
        rc->id = 0;
    }
    sensors_free(rc->sensors);
    rc->sensors = NULL;
    json_decref(rc->provenance);
    json_decref(rc->gain_overrides);
    json_decref(rc->extra_metrics);
    rc->provenance = rc->gain_overrides = rc->extra_metrics = NULL;
}

void run_close(run_ctx_t *rc, const char *reason) { close_as(rc, STORE_FAILED, reason); }

void run_close_stopped(run_ctx_t *rc, const char *reason)
{
    close_as(rc, STORE_ABORTED, reason);
}
