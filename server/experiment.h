/* experiment.h — scenarios and running one experiment, the seam between the front
 * ends (CLI `sim`/`run`, HTTP API) and the step loops.
 *
 * A front end fills an experiment_request_t, validates it (bad input is rejected
 * before anything is stored), creates the experiment row (status `queued`), and later
 * executes it, synchronously, on the calling thread (which becomes the run's stepping
 * thread, or starts the real-time one). Hooks let the caller watch progress and
 * samples and ask the run to stop. Owner: the experiments area; the HIL runner adds
 * board support behind the same calls. */
#ifndef HILBENCH_EXPERIMENT_H
#define HILBENCH_EXPERIMENT_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sample.h"
#include "store.h"

#define EXP_MAX_PARAMS 32

typedef enum { EXP_MODE_LOCKSTEP, EXP_MODE_REALTIME } exp_mode_t;

typedef struct scenario_param {
    const char *key;
    double default_value;
    const char *unit;
    const char *description;
} scenario_param_t;

typedef struct scenario {
    const char *name;
    const char *description;
    const char *default_airframe;
    bool closed_loop;
    double default_duration_s;
    const scenario_param_t *params; /* terminated by key == NULL */
} scenario_t;

extern const scenario_t *const scenario_table[]; /* NULL-terminated */
const scenario_t *scenario_find(const char *name);

typedef struct experiment_request {
    char scenario[64];
    char airframe[256];   /* "" = the scenario's default */
    char board[256];      /* "none", "virtual", "serial:...", "tcp:..." */
    double duration_s;    /* <= 0 = the scenario's default */
    double rate_hz;       /* <= 0 = 250 for none, 100 for a board */
    uint64_t seed;
    exp_mode_t mode;
    bool props_off;
    int n_params;
    struct { char key[64]; double value; } params[EXP_MAX_PARAMS];
} experiment_request_t;

typedef struct experiment_hooks {
    /* Called from the stepping thread; must not block. Either may be NULL. */
    void (*on_progress)(void *ctx, double progress01);
    void (*on_sample)(void *ctx, const sample_t *s);
    void *ctx;
    atomic_bool *stop; /* set by anyone to stop the run (status `aborted`, "stopped") */
} experiment_hooks_t;

/* Fill defaults and check everything that can be checked without opening a board.
 * Returns 0, or -1 with a one-line reason a user can act on. */
int experiment_validate(experiment_request_t *req, char *err, size_t errlen);

#endif
