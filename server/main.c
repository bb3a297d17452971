/* main.c — the `hilbench` command line: one experiment from the shell (sim, run),
 * the store's queries (list, show, export), the built-in tables (scenarios,
 * airframe show), and the hand-offs to the daemon (serve) and the board probe
 * (board check).
 *
 * sim/run read like their contract: parse, validate (bad input: one line, exit 2,
 * nothing written), open the sinks (store, CSV), execute, report. */
#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "board_check.h"
#include "cli.h"
#include "experiment.h"
#include "serve.h"
#include "store.h"
#include "utf8.h"
#include "version.h"

static atomic_bool stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    atomic_store(&stop_requested, true);
}

typedef struct run_options {
    experiment_request_t req;
    const char *db;
    bool no_db;
    const char *csv;   /* NULL, "-" or a path */
    bool is_run;       /* `run` rather than `sim` */
    bool have_board;
    const char *mode_flag; /* the --lockstep or --realtime given, to refuse both */
    cli_seen_t seen;       /* the valued options and --set keys given so far */
} run_options_t;

static int parse_set(run_options_t *o, const char *kv)
{
    experiment_request_t *req = &o->req;
    const char *eq = strchr(kv, '=');
    if (!eq || eq == kv)
        return cli_bad("--set needs KEY=VALUE, got '%s'", kv);
    char key[64];
    size_t n = (size_t)(eq - kv);
    if (n >= sizeof key)
        return cli_bad("parameter name too long in '%s'", kv);
    memcpy(key, kv, n);
    key[n] = '\0';
    char name[96];
    snprintf(name, sizeof name, "--set %s", key);
    if (cli_once(&o->seen, name, eq + 1) != CLI_OK)
        return CLI_BAD_INPUT;
    double value;
    const char *why;
    if (!cli_parse_double(eq + 1, &value, &why))
        return cli_bad("--set %s: '%s' %s", key, eq + 1, why);
    char err[256];
    if (experiment_request_set(req, key, value, err, sizeof err) != 0)
        return cli_bad("%s", err);
    return CLI_OK;
}

static int copy_text(char *dst, size_t len, const char *src, const char *what)
{
    if (strlen(src) >= len)
        return cli_bad("%s too long: '%.40s...'", what, src);
    memcpy(dst, src, strlen(src) + 1);
    return CLI_OK;
}

/* One option of sim/run with a value; returns CLI_OK, CLI_BAD_INPUT or -1 (not one). */
static int parse_valued(run_options_t *o, const char *name, const char *v)
{
    experiment_request_t *req = &o->req;
    if (strcmp(name, "--board") == 0 && !o->is_run)
        return cli_bad("'--board' is not an option of sim (sim always uses board none; "
                       "see run --board)");
    if (strcmp(name, "--set") == 0)
        return parse_set(o, v);
    if (cli_once(&o->seen, name, v) != CLI_OK)
        return CLI_BAD_INPUT;
    if (strcmp(name, "--scenario") == 0)
        return copy_text(req->scenario, sizeof req->scenario, v, "scenario name");
    if (strcmp(name, "--airframe") == 0)
        return copy_text(req->airframe, sizeof req->airframe, v, "airframe");
    if (strcmp(name, "--board") == 0) {
        o->have_board = true;
        return copy_text(req->board, sizeof req->board, v, "board spec");
    }
    const char *why;
    if (strcmp(name, "--duration") == 0) {
        if (!cli_parse_double(v, &req->duration_s, &why))
            return cli_bad("bad duration '%s': it %s (seconds, more than 0)", v, why);
        if (req->duration_s <= 0)
            return cli_bad("bad duration '%s' (seconds, more than 0)", v);
        return CLI_OK;
    }
    if (strcmp(name, "--rate") == 0) {
        if (!cli_parse_double(v, &req->rate_hz, &why))
            return cli_bad("bad rate '%s': it %s (steps per second)", v, why);
        return CLI_OK;
    }
    if (strcmp(name, "--seed") == 0) {
        if (!cli_parse_u64(v, &req->seed) || req->seed > EXP_SEED_MAX)
            return cli_bad("bad seed '%s' (a whole number from 0 to %" PRIu64 ")", v,
                           (uint64_t)EXP_SEED_MAX);
        return CLI_OK;
    }
    if (strcmp(name, "--db") == 0) { o->db = v; return CLI_OK; }
    if (strcmp(name, "--csv") == 0) { o->csv = v; return CLI_OK; }
    return -1;
}

static int parse_flag(run_options_t *o, const char *arg)
{
    if (strcmp(arg, "--no-db") == 0) { o->no_db = true; return CLI_OK; }
    if (strcmp(arg, "--no-noise") == 0) { o->req.noise = false; return CLI_OK; }
    bool run_only = strcmp(arg, "--lockstep") == 0 || strcmp(arg, "--realtime") == 0 ||
                    strcmp(arg, "--props-off") == 0;
    if (!o->is_run)
        return run_only ? cli_bad("'%s' is not an option of sim (sim runs on board none, "
                                  "as fast as it can; see run)", arg)
                        : -1;
    if (strcmp(arg, "--lockstep") == 0 || strcmp(arg, "--realtime") == 0) {
        if (o->mode_flag && strcmp(o->mode_flag, arg) != 0)
            return cli_bad("%s and %s contradict each other: give one", o->mode_flag, arg);
        o->mode_flag = arg;
        o->req.mode = arg[2] == 'l' ? EXP_MODE_LOCKSTEP : EXP_MODE_REALTIME;
        return CLI_OK;
    }
    if (strcmp(arg, "--props-off") == 0) { o->req.props_off = true; return CLI_OK; }
    return -1;
}

static int parse_run_options(int argc, char **argv, run_options_t *o)
{
    static const char *const valued[] = {"--scenario", "--airframe", "--board", "--duration",
                                         "--rate", "--seed", "--set", "--db", "--csv", NULL};
    const char *cmd = o->is_run ? "run" : "sim";
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i]))
            return cli_help(cmd);
        int r = parse_flag(o, argv[i]);
        if (r == CLI_OK && cli_once(&o->seen, argv[i], "") != CLI_OK)
            return CLI_BAD_INPUT; /* a flag twice, as any option (--lockstep --lockstep) */
        for (int k = 0; r < 0 && valued[k]; k++) {
            const char *v;
            int m = cli_opt_value(argc, argv, &i, valued[k], &v);
            if (m < 0) return CLI_BAD_INPUT;
            if (m > 0) r = parse_valued(o, valued[k], v);
        }
        if (r == CLI_BAD_INPUT) return r;
        if (r < 0) return cli_bad("unknown option '%s' for %s (see hilbench --help)", argv[i], cmd);
    }
    if (!o->req.scenario[0])
        return cli_bad("%s needs --scenario NAME (see hilbench scenarios)", cmd);
    if (o->is_run && !o->have_board)
        return cli_bad("run needs --board SPEC (virtual, serial:/dev/PATH, tcp:HOST:PORT, none)");
    if (o->no_db && o->db)
        return cli_bad("--db and --no-db exclude each other");
    return CLI_OK;
}

static bool bar_drawn; /* the progress bar is on stderr's current line */

static void progress_bar(void *ctx, double progress01)
{
    (void)ctx;
    static int shown = -1; /* redraw only when the figure changes */
    int percent = (int)(progress01 * 100 + 0.5);
    if (percent == shown && progress01 < 1.0)
        return;
    shown = percent;
    int width = 40, filled = (int)(progress01 * width + 0.5);
    fprintf(stderr, "\r[%.*s%*s] %3d%%", filled, "########################################",
            width - filled, "", percent);
    bar_drawn = progress01 < 1.0;
    if (!bar_drawn)
        fputc('\n', stderr);
}

/* A warning during the run: on a line of its own, not after the bar's figure. */
static void say_warning(void *ctx, const char *text)
{
    (void)ctx;
    if (bar_drawn)
        fputc('\n', stderr);
    bar_drawn = false;
    fputs("hilbench: warning: ", stderr);
    utf8_print_clean(stderr, text);
    fputc('\n', stderr);
}

/* setup_wall_s: the whole execution's wall time, said for a run stopped during its
 * set-up (its result has no steps and no step-loop wall time). */
static void report(const run_options_t *o, const experiment_result_t *res, double setup_wall_s)
{
    double sim_s = (double)res->steps / o->req.rate_hz;
    if (bar_drawn) /* an abort mid-run: not on the bar's line */
        fputc('\n', stderr);
    fprintf(stderr, "hilbench: %s %s", o->req.scenario, exp_status_name(res->status));
    /* a run's result from before its first step (wall_s 0) */
    bool in_setup = res->steps == 0 && res->wall_s == 0.0;
    if (res->status != EXP_FAILED && in_setup)
        fprintf(stderr, " during the set-up (after %.3f s wall)", setup_wall_s);
    else if (res->status != EXP_FAILED)
        fprintf(stderr, ": %ld steps (%.6g s simulated) in %.3f s wall", res->steps, sim_s,
                res->wall_s);
    if (res->id)
        fprintf(stderr, ", experiment %" PRId64, res->id);
    if (res->reason[0]) { /* a board's words may be in it: no raw control characters */
        fputs(": ", stderr);
        utf8_print_clean(stderr, res->reason);
    }
    fputc('\n', stderr);
    bool csv_on_stdout = o->csv && strcmp(o->csv, "-") == 0;
    if (res->id && !csv_on_stdout)
        printf("%" PRId64 "\n", res->id);
}

/* ^C, a kill and a hangup (the terminal closed) all stop the run cleanly: its rows
 * committed, the row `aborted` ("stopped"). A hangup that was ignored when we were
 * started (nohup) stays ignored: that run was meant to outlive its terminal. */
static void catch_stop_signals(void)
{
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    struct sigaction hup;
    if (sigaction(SIGHUP, NULL, &hup) == 0 && hup.sa_handler != SIG_IGN)
        signal(SIGHUP, on_signal);
    signal(SIGPIPE, SIG_IGN); /* a closed CSV pipe is a write error, not a crash */
}

static int cmd_experiment(int argc, char **argv, bool is_run)
{
    run_options_t o = {.is_run = is_run};
    experiment_request_init(&o.req);
    int rc = parse_run_options(argc, argv, &o);
    if (rc != CLI_OK)
        return rc;
    char err[256];
    if (experiment_validate(&o.req, err, sizeof err) != 0)
        return cli_bad("%s", err);
    store_t *st;
    FILE *csv;
    /* Before the store's open: a ^C while it waits on a lock (marking dead runs, a
     * migration) stops the run as one during the run's start does (exit 1). */
    catch_stop_signals();
    if ((rc = cli_open_sinks(o.db ? o.db : STORE_DEFAULT_DB, o.no_db, o.csv, &stop_requested,
                             &st, &csv)) != CLI_OK)
        return rc;
    experiment_sinks_t sinks = {.store = st, .csv = csv,
                                .hooks = {.stop = &stop_requested, .on_warning = say_warning}};
    if (isatty(STDERR_FILENO) && !(o.csv && strcmp(o.csv, "-") == 0 && isatty(STDOUT_FILENO)))
        sinks.hooks.on_progress = progress_bar;
    experiment_result_t res;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int ok = experiment_execute(&o.req, &sinks, &res);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double exec_wall_s = (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-9;
    if (csv && csv != stdout)
        fclose(csv);
    if (st)
        store_close(st);
    report(&o, &res, exec_wall_s);
    return ok == 0 ? CLI_OK : CLI_FAILED;
}

static int cmd_board(int argc, char **argv)
{
    if ((argc > 1 && cli_is_help(argv[1])) || (argc > 2 && cli_is_help(argv[2])))
        return cli_help("board");
    if (argc < 2 || strcmp(argv[1], "check") != 0)
        return cli_bad("usage: hilbench board check SPEC");
    return board_check_main(argc - 1, argv + 1);
}

static int dispatch(int argc, char **argv)
{
    if (argc < 2)
        return cli_bad("no command given (see hilbench --help)");
    const char *cmd = argv[1];
    int sub_argc = argc - 1;
    char **sub_argv = argv + 1;
    if (cli_is_help(cmd) || strcmp(cmd, "help") == 0)
        return argc > 2 ? cli_help(argv[2]) : (cli_usage_all(stdout), CLI_OK);
    if (strcmp(cmd, "--version") == 0)
        return printf("hilbench %s\n", hilbench_version()), CLI_OK;
    if (strcmp(cmd, "sim") == 0) return cmd_experiment(sub_argc, sub_argv, false);
    if (strcmp(cmd, "run") == 0) return cmd_experiment(sub_argc, sub_argv, true);
    if (strcmp(cmd, "list") == 0) return cli_list(sub_argc, sub_argv);
    if (strcmp(cmd, "show") == 0) return cli_show(sub_argc, sub_argv);
    if (strcmp(cmd, "export") == 0) return cli_export(sub_argc, sub_argv);
    if (strcmp(cmd, "scenarios") == 0) return cli_scenarios(sub_argc, sub_argv);
    if (strcmp(cmd, "airframe") == 0) return cli_airframe(sub_argc, sub_argv);
    if (strcmp(cmd, "board") == 0) return cmd_board(sub_argc, sub_argv);
    if (strcmp(cmd, "serve") == 0) return serve_main(sub_argc, sub_argv);
    return cli_bad("unknown command '%s' (see hilbench --help)", cmd);
}

int main(int argc, char **argv)
{
    int rc = dispatch(argc, argv);
    rc = rc == CLI_HELP ? CLI_OK : rc;
    /* what a command printed must have reached its reader (a full disk, a closed pipe
     * given to `list > file`): not a silent exit 0 with nothing written */
    if ((fflush(stdout) == EOF || ferror(stdout)) && rc == CLI_OK) {
        fprintf(stderr, "hilbench: cannot write the output: %s\n", strerror(errno ? errno : EIO));
        return 1;
    }
    return rc;
}
