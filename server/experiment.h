/* experiment.h — scenarios and running one experiment, the seam between the front
 * ends (CLI `sim`/`run`, HTTP API) and the step loops.
 *
 * A front end fills an experiment_request_t, validates it (bad input is rejected
 * before anything is stored), and executes it, synchronously, on the calling thread
 * (which becomes the run's stepping thread, or starts the real-time one). Hooks let
 * the caller watch progress and samples and ask the run to stop. Board `none` runs
 * here (experiment.c); every other board goes to hil_execute() (hil.h), which drives
 * the same run context (run.h). Owner: the experiments area. */
#ifndef HILBENCH_EXPERIMENT_H
#define HILBENCH_EXPERIMENT_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <jansson.h>

#include "airframe.h"
#include "plant.h"
#include "sample.h"
#include "store.h"

#define EXP_MAX_PARAMS 32
#define EXP_RATE_MIN_HZ 1.0
#define EXP_RATE_MAX_HZ 10000.0
#define EXP_DURATION_MAX_S 86400.0
/* Rows a run may have (duration x rate): 24 h at 250 steps/s fits, about 10 GB of
 * samples; a day at 10 kHz (864 million rows) is refused before anything is stored. */
#define EXP_STEPS_MAX 25000000.0
/* Seeds are stored and shown as signed 64-bit integers (SQLite, JSON). */
#define EXP_SEED_MAX ((uint64_t)INT64_MAX)

typedef enum { EXP_MODE_LOCKSTEP, EXP_MODE_REALTIME } exp_mode_t;

typedef struct scenario_param {
    const char *key;
    double default_value;
    const char *unit;
    const char *description;
    double min, max;  /* accepted range, inclusive */
    bool integer;     /* only whole numbers (a motor number) */
} scenario_param_t;

/* What a closed-loop scenario asks of the controller at time t (the columns sp_*). */
typedef struct exp_setpoint {
    double roll_rad, pitch_rad, yaw_rad;
    double alt_m;  /* used when alt_hold */
    double thrust; /* 0..1 collective, used when !alt_hold */
    bool alt_hold;
} exp_setpoint_t;

/* What an open-loop scenario commands at time t: rotor speeds directly (the paper's
 * figures) or ESC pulse widths that go through the airframe's ESC curve. */
typedef enum { EXP_OPEN_ROTOR_RADS, EXP_OPEN_PWM_US } exp_open_kind_t;
typedef struct exp_open_loop {
    exp_open_kind_t kind;
    double value[AIRFRAME_MOTORS];
} exp_open_loop_t;

/* The variable a scenario's control metrics are computed on (metrics.h): a sample
 * column, stepping from `from` to `to` at step_time_s (has_step), the error measured
 * from window_start_s on. active = false: the scenario has no control metrics. */
typedef struct exp_metric_def {
    bool active;
    bool has_step;
    int column;           /* index into sample_t (sample_column_index) */
    double step_time_s;
    double from, to;
    double window_start_s;
} exp_metric_def_t;

typedef struct scenario scenario_t;

/* A scenario with its parameter values resolved (defaults, then --set). */
typedef struct scenario_values {
    const scenario_t *sc;
    double value[EXP_MAX_PARAMS]; /* in sc->params order */
    const char *board;            /* the run's board spec, for the check hook; NULL: none */
} scenario_values_t;

struct scenario {
    const char *name;
    const char *description;
    const char *default_airframe;
    bool closed_loop;
    double default_duration_s;
    const scenario_param_t *params; /* terminated by key == NULL */
    /* Initial plant state (after plant_init on the airframe). */
    void (*initial)(const scenario_values_t *v, plant_t *p);
    /* Closed loop: the setpoint at t. */
    void (*setpoint)(const scenario_values_t *v, double t_s, exp_setpoint_t *sp);
    /* Open loop: the commands at t. */
    void (*open_loop)(const scenario_values_t *v, const airframe_t *af, double t_s,
                      exp_open_loop_t *out);
    /* Which variable the control metrics are defined on. */
    void (*metric)(const scenario_values_t *v, const airframe_t *af, exp_metric_def_t *out);
    /* Optional: refuse values each within its range that together make no run (a
     * step of zero, a target below the lowest hover altitude). 0, or -1 with a
     * one-line reason. */
    int (*check)(const scenario_values_t *v, const airframe_t *af, char *err, size_t errlen);
};

extern const scenario_t *const scenario_table[]; /* NULL-terminated */
const scenario_t *scenario_find(const char *name);
/* Index of a parameter of sc, or -1. */
int scenario_param_index(const scenario_t *sc, const char *key);
/* Value of a parameter by key (the key must exist: a typo is a programming error and
 * aborts). */
double scenario_value(const scenario_values_t *v, const char *key);
/* Does the run feed quad X outputs (the flight code's, or a board's PWM channels in
 * ArduCopter order) to the airframe's motors? Closed loop always; open loop on PWM
 * (motor-step) on a board, whose motor tests and answers are by output. Such a run
 * needs the airframe's quad X map (airframe_quadx_map). */
bool scenario_drives_outputs(const scenario_values_t *v, const airframe_t *af,
                             const char *board);
/* {"name", "description", "default_airframe", "closed_loop", "default_duration_s",
 *  "params": [{"key", "default", "unit", "description", "min", "max", "integer"}]}
 * (for `hilbench scenarios --json` and GET /api/scenarios); caller owns it. */
json_t *scenario_to_json(const scenario_t *sc);

typedef struct experiment_request {
    char scenario[64];
    char airframe[256];   /* "" = the scenario's default */
    char board[256];      /* "none", "virtual", "serial:...", "tcp:..." */
    double duration_s;    /* NaN = the scenario's default; else > 0 (after validation:
                             a whole number of steps, what runs) */
    double duration_asked_s; /* set by validation: the duration as asked (before it was
                                made a whole number of steps) */
    double rate_hz;       /* NaN = 250 for none, 100 for a board */
    uint64_t seed;
    exp_mode_t mode;
    bool props_off;
    bool noise;           /* sensor noise (default on) */
    int n_params;
    struct { char key[64]; double value; } params[EXP_MAX_PARAMS];
} experiment_request_t;

/* A request with the defaults every front end starts from: board none, seed 1,
 * lockstep, noise on, duration and rate NaN, airframe "" (scenario defaults). */
void experiment_request_init(experiment_request_t *req);

/* Add KEY=VALUE (from --set or a JSON params object). Returns 0, or -1 with a reason
 * (bad syntax, too many). The key itself is checked by experiment_validate. */
int experiment_request_set(experiment_request_t *req, const char *key, double value,
                           char *err, size_t errlen);

typedef struct experiment_hooks {
    /* Called from the stepping thread; must not block. Either may be NULL. */
    void (*on_progress)(void *ctx, double progress01);
    void (*on_sample)(void *ctx, const sample_t *s);
    /* A board's set-up moving on, before the first step ("waiting for its heartbeat",
     * "priming its estimator..."): from the calling thread; may be NULL. */
    void (*on_stage)(void *ctx, const char *stage);
    /* A warning line for a person ("the board did not keep up…"): NULL prints it on
     * stderr as "hilbench: warning: TEXT"; the CLI's keeps it off the progress bar. */
    void (*on_warning)(void *ctx, const char *text);
    void *ctx;
    atomic_bool *stop; /* set by anyone to stop the run (status `aborted`, "stopped") */
    /* read once stop is set: why, when it was not a user's stop (NULL or "": "stopped") */
    const char *stop_reason;
} experiment_hooks_t;

/* A board with real motors behind it: serial:, and tcp: (a serial bridge such as
 * esp-link or ser2net, or a ground station's forward). A run on one needs the user's
 * "propellers are off". */
bool experiment_board_is_real(const char *board);

/* Fill defaults and check everything that can be checked without opening a board:
 * scenario, airframe (loadable), parameter keys (scenario parameters or flight
 * gains), duration, rate, seed (at most EXP_SEED_MAX), board spec syntax; that the
 * step time (default or set) and a settle time the request sets fall inside the run;
 * the scenario's own check of its values (scenario_t.check); that RK4 can integrate
 * the airframe at the physics step (plant_check_step); for a run that feeds quad X
 * outputs to the motors, that the airframe is a quad X (airframe_quadx_map); and, for
 * a closed-loop scenario on board `none`, that the rate gives the flight code enough
 * frames to arm (sil.h). Returns 0, or -1 with a one-line reason a user can act on. */
int experiment_validate(experiment_request_t *req, char *err, size_t errlen);

/* Where a run's rows go. Any may be NULL/absent. */
typedef struct experiment_sinks {
    store_t *store;       /* streams samples to the experiment row */
    int64_t id;           /* that row, created earlier (queued); 0: create it */
    FILE *csv;            /* CSV stream (csv.h): header then one row per sample */
    experiment_hooks_t hooks;
} experiment_sinks_t;

/* How a run ended. */
typedef enum {
    EXP_DONE, EXP_ABORTED, EXP_FAILED
} exp_status_t;

typedef struct experiment_result {
    int64_t id;           /* experiment id in the store, 0 when not stored */
    exp_status_t status;
    char reason[256];     /* "" when done */
    long steps;
    double wall_s;
} experiment_result_t;

const char *exp_status_name(exp_status_t st); /* "done", "aborted", "failed" */

/* Fill result as a run that could not start (failed, with why); returns -1, what the
 * executors return for it. */
int experiment_result_failed(experiment_result_t *result, int64_t id, const char *why);

/* Run a validated request to its end: board `none` here, every other board through
 * hil_execute(). Returns 0 when the run finished (`done`), -1 otherwise (result says
 * why; rows up to the end are kept). */
int experiment_execute(const experiment_request_t *req, const experiment_sinks_t *sinks,
                       experiment_result_t *result);

#endif
