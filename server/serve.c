/* serve.c — `hilbench serve`: the bench's daemon, start to finish.
 *
 *   1. options: --listen HOST:PORT (127.0.0.1:8080), --db FILE (var/hilbench.db),
 *      --board SPEC (repeatable; the boards this bench drives besides `none`; the
 *      virtual board is one whenever it is built), --host NAME (repeatable; the names
 *      the bench is called by, for the Host and Origin checks), --token-file FILE
 *      (required for any address but 127.0.0.1), --web DIR;
 *   2. open the store, which marks `interrupted` the runs a dead process left behind;
 *   3. the run queues (one runner thread per board, created on its first run);
 *   4. the HTTP server;
 *   5. wait for SIGINT, SIGTERM or SIGHUP (the handler only writes a byte to a pipe);
 *   6. shut down: stop each running experiment (its runner disarms the board and
 *      commits its rows; it ends `aborted`), end runs still queued `aborted`, close
 *      the live streams (each of a run this server flew once its end is stored, or
 *      a few seconds at most), stop the HTTP server, join the runners, close the store. Another process
 *      holding the store's write lock is waited for once in all (bk_shutdown_begin),
 *      not once per run; ends it kept out are named on stderr and marked interrupted
 *      by the next open. */
#include "serve.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <limits.h>
#include <netdb.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api.h"
#include "api_backend.h"
#include "cli.h"
#include "hil.h"
#include "hil_board.h"
#include "http.h"
#include "queue.h"

typedef struct serve_opts {
    char host[256];
    uint16_t port;
    const char *db;
    const char *token_file;
    const char *web_dir;
    const char *names[HTTP_MAX_NAMES]; /* --host, as matched (into name_text) */
    char name_text[HTTP_MAX_NAMES][256];
    int n_names;
    api_config_t api;
    cli_seen_t seen; /* the options given once (--listen, --db, --token-file, --web) */
} serve_opts_t;

static int g_wake[2] = {-1, -1};

static void on_signal(int sig)
{
    (void)sig;
    int saved = errno;
    if (write(g_wake[1], "x", 1) < 0) { /* nothing more a handler may do */ }
    errno = saved;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: hilbench serve [--listen HOST:PORT] [--db FILE] [--board SPEC]...\n"
               "                      [--host NAME]... [--token-file FILE] [--web DIR]\n"
               "  --listen      address and port (default 127.0.0.1:8080; [::1]:PORT for IPv6;\n"
               "                0.0.0.0:PORT for every address; any address but 127.0.0.1\n"
               "                needs --token-file)\n"
               "  --db          the SQLite store (default var/hilbench.db)\n"
               "  --board       a board this bench drives besides `none` (virtual,\n"
               "                serial:/dev/ttyACM0[@BAUD], tcp:HOST:PORT[,reset]); repeatable; the\n"
               "                virtual board is listed anyway when it is built\n"
               "  --host        a name this server is called by (bench.lab.example.edu), taken\n"
               "                in the Host and Origin headers besides its address; repeatable\n"
               "  --token-file  a file holding the bearer token that requests which change\n"
               "                something must carry; required for any address but 127.0.0.1\n"
               "  --web         the page's directory, holding index.html (default: web/ next\n"
               "                to build/, else ./web)\n");
}

static int parse_listen(const char *text, serve_opts_t *o)
{
    const char *colon;
    size_t n;
    if (text[0] == '[') {
        const char *end = strchr(text, ']');
        if (!end || end[1] != ':')
            return -1;
        n = (size_t)(end - text - 1);
        if (n >= sizeof o->host)
            return -1;
        memcpy(o->host, text + 1, n);
        if (!memchr(o->host, ':', n))
            return -2; /* [127.0.0.1]:P: brackets are for an IPv6 address (RFC 3986) */
        colon = end + 1;
    } else {
        colon = strrchr(text, ':');
        if (!colon)
            return -1;
        n = (size_t)(colon - text);
        if (n >= sizeof o->host || memchr(text, ':', n))
            return -1;
        memcpy(o->host, text, n);
    }
    o->host[n] = '\0';
    if (n == 0)
        return -1; /* ":8080" names no address */
    char *end;
    long port = strtol(colon + 1, &end, 10);
    if (!colon[1] || *end || port < 1 || port > 65535)
        return -1;
    o->port = (uint16_t)port;
    return 0;
}

/* A DNS name or an address literal, as a Host header would carry it (no port). */
static int add_name(serve_opts_t *o, const char *name)
{
    if (o->n_names == HTTP_MAX_NAMES)
        return cli_bad("serve takes at most %d --host options", HTTP_MAX_NAMES);
    if (!http_name_valid(name, o->name_text[o->n_names], sizeof o->name_text[0]))
        return cli_bad("--host wants a name such as bench.lab.example.edu or an address "
                       "(no port, no scheme), not '%s'", name);
    /* names are matched without case (RFC 4343): BENCH and bench are one name */
    for (int i = 0; i < o->n_names; i++)
        if (!strcasecmp(o->names[i], o->name_text[o->n_names]))
            return cli_bad("--host %s given twice: give it once", name);
    o->names[o->n_names] = o->name_text[o->n_names];
    o->n_names++;
    return CLI_OK;
}

static int add_board(serve_opts_t *o, const char *spec)
{
    if (!strcmp(spec, "none"))
        return CLI_OK;
    if (o->api.n_boards == API_MAX_BOARDS)
        return cli_bad("serve takes at most %d --board options", API_MAX_BOARDS);
    for (int i = 0; i < o->api.n_boards; i++)
        if (!strcmp(o->api.boards[i], spec))
            return cli_bad("--board %s given twice", spec);
    o->api.boards[o->api.n_boards++] = spec;
    return CLI_OK;
}

/* One option with a value; CLI_OK, CLI_BAD_INPUT, or 1 when argv[*i] is not one. */
static int parse_valued(int argc, char **argv, int *i, serve_opts_t *o)
{
    const char *v;
    int m;
    if ((m = cli_opt_value(argc, argv, i, "--listen", &v)) != 0) {
        if (m < 0 || cli_once(&o->seen, "--listen", v) != CLI_OK) return CLI_BAD_INPUT;
        int bad = parse_listen(v, o);
        if (bad == -2)
            return cli_bad("--listen %s: brackets are for an IPv6 address such as [::1]:PORT; "
                           "give an IPv4 address without them (127.0.0.1:PORT)", v);
        if (bad)
            return cli_bad("--listen wants HOST:PORT or [V6]:PORT, not '%s'", v);
        return CLI_OK;
    }
    if ((m = cli_opt_value(argc, argv, i, "--board", &v)) != 0)
        return m < 0 ? CLI_BAD_INPUT : add_board(o, v);
    if ((m = cli_opt_value(argc, argv, i, "--host", &v)) != 0)
        return m < 0 ? CLI_BAD_INPUT : add_name(o, v);
    static const char *const names[] = {"--db", "--token-file", "--web", NULL};
    const char **slots[] = {&o->db, &o->token_file, &o->web_dir};
    for (int k = 0; names[k]; k++)
        if ((m = cli_opt_value(argc, argv, i, names[k], slots[k])) != 0)
            return m < 0 || cli_once(&o->seen, names[k], *slots[k]) != CLI_OK ? CLI_BAD_INPUT
                                                                               : CLI_OK;
    return 1;
}

/* The other commands' rules: one line and exit 2 for anything unknown, --help on
 * stdout. */
static int parse_opts(int argc, char **argv, serve_opts_t *o)
{
    snprintf(o->host, sizeof o->host, "127.0.0.1");
    o->port = 8080;
    o->db = STORE_DEFAULT_DB;
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) {
            usage(stdout);
            return CLI_HELP;
        }
        int r = parse_valued(argc, argv, &i, o);
        if (r == 1 && argv[i][0] == '-')
            return cli_bad("unknown option '%s' for serve (see hilbench --help)", argv[i]);
        if (r == 1)
            return cli_bad("serve takes no argument '%s' (see hilbench serve --help)", argv[i]);
        if (r != CLI_OK)
            return r;
    }
    return CLI_OK;
}

/* The token: the file's first line, trimmed of spaces and tabs at both ends (an
 * editor's indent or a pasted space is no part of it: a client would never send it,
 * so nobody could sign in); at least 16 characters, no NUL byte. */
static char *read_token(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "hilbench serve: cannot read the token file %s: %s\n", path,
                strerror(errno));
        return NULL;
    }
    /* A token others can read guards nothing: refuse it, as ssh refuses such keys. */
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode) || (st.st_mode & 077)) {
        fprintf(stderr, "hilbench serve: the token file %s must be a file only its owner can "
                        "read (chmod 600 %s)\n", path, path);
        fclose(f);
        return NULL;
    }
    /* read byte by byte: fgets would hide a NUL (the line would seem to end there) */
    char line[512];
    size_t n = 0;
    bool nul = false, too_long = false;
    int c;
    while ((c = getc(f)) != EOF && c != '\n' && c != '\r') {
        if (c == '\0')
            nul = true;
        if (n < sizeof line - 1)
            line[n++] = (char)c;
        else
            too_long = true; /* a byte dropped: the token would be cut */
    }
    fclose(f);
    line[n] = '\0';
    if (nul) {
        fprintf(stderr, "hilbench serve: the token in %s contains a NUL byte; write it as "
                        "text on the first line\n", path);
        return NULL;
    }
    if (too_long) {
        fprintf(stderr, "hilbench serve: the token in %s is longer than %zu characters\n",
                path, sizeof line - 2);
        return NULL;
    }
    while (n && (line[n - 1] == ' ' || line[n - 1] == '\t'))
        line[--n] = '\0';
    size_t lead = strspn(line, " \t");
    memmove(line, line + lead, n - lead + 1);
    n -= lead;
    if (n < 16) {
        fprintf(stderr, "hilbench serve: the token in %s must be at least 16 characters\n",
                path);
        return NULL;
    }
    return strdup(line);
}

/* The virtual board is this bench's whenever it is built (the vboard and the
 * firmware): a student needs no hardware and the operator no --board virtual. */
static void add_virtual_if_built(serve_opts_t *o)
{
    for (int i = 0; i < o->api.n_boards; i++)
        if (!strcmp(o->api.boards[i], "virtual"))
            return;
    if (o->api.n_boards < API_MAX_BOARDS && hil_board_virtual_built())
        o->api.boards[o->api.n_boards++] = "virtual";
}

/* As http_listen takes it (AI_NUMERICHOST): an IPv4 or IPv6 literal, no name. */
static bool is_numeric_address(const char *host)
{
    struct addrinfo hints = {.ai_socktype = SOCK_STREAM, .ai_flags = AI_NUMERICHOST};
    struct addrinfo *ai = NULL;
    if (getaddrinfo(host, NULL, &hints, &ai))
        return false;
    freeaddrinfo(ai);
    return true;
}

static bool is_loopback(const char *host)
{
    return !strncmp(host, "127.", 4) || !strcmp(host, "::1");
}

/* A directory holding the page (its index.html). */
static bool is_page_dir(const char *dir)
{
    char index[PATH_MAX];
    struct stat st;
    if (stat(dir, &st) || !S_ISDIR(st.st_mode))
        return false;
    snprintf(index, sizeof index, "%s/index.html", dir);
    return stat(index, &st) == 0 && S_ISREG(st.st_mode);
}

/* web/ and the uPlot files, found next to the binary (build/hilbench -> ./web), or the
 * --web DIR given, which must hold the page: a typo there would otherwise serve 404s
 * to every student. 0, or CLI_BAD_INPUT with the reason on stderr. */
static int find_dirs(const char *web_opt, char *web, char *vendor, size_t cap)
{
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    exe[n > 0 ? n : 0] = '\0';
    char *dir = n > 0 ? dirname(exe) : ".";
    struct stat st;
    if (web_opt) {
        if (!is_page_dir(web_opt))
            return cli_bad("--web %s: not a directory holding the page (no %s/index.html)",
                           web_opt, web_opt);
        snprintf(web, cap, "%s", web_opt);
    } else {
        snprintf(web, cap, "%s/../web", dir);
        if (!is_page_dir(web))
            snprintf(web, cap, "web"); /* an installed binary run from the source tree */
        if (!is_page_dir(web))
            return cli_bad("cannot find the page: neither %s/../web nor ./web holds "
                           "index.html (give --web DIR)", dir);
    }
    char real[PATH_MAX];
    if (realpath(web, real))
        snprintf(web, cap, "%s", real);
    snprintf(vendor, cap, "%s/web-vendor", dir);
    if (stat(vendor, &st) || !S_ISDIR(st.st_mode))
        snprintf(vendor, cap, "%s/../node_modules/uplot/dist", dir);
    return CLI_OK;
}

static int install_signals(void)
{
    if (pipe2(g_wake, O_CLOEXEC))
        return -1;
    struct sigaction sa = {.sa_handler = on_signal};
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    /* The terminal it ran in closed (an ssh session gone): the same clean stop, so a
     * running board is disarmed and its run ends `aborted`, not killed mid-flight.
     * Unless it was started to outlive that terminal (nohup, or a parent that ignores
     * SIGHUP for it): an ignored SIGHUP stays ignored. */
    struct sigaction hup;
    if (sigaction(SIGHUP, NULL, &hup) != 0 || hup.sa_handler != SIG_IGN)
        sigaction(SIGHUP, &sa, NULL);
    signal(SIGPIPE, SIG_IGN); /* a browser that goes away mid-download is not fatal */
    return 0;
}

static void wait_for_signal(void)
{
    char b;
    while (read(g_wake[0], &b, 1) < 0 && errno == EINTR)
        ;
}

int serve_main(int argc, char **argv)
{
    serve_opts_t o = {0};
    int bad = parse_opts(argc, argv, &o);
    if (bad == CLI_HELP)
        return CLI_OK;
    if (bad != CLI_OK)
        return bad;
    /* A name first: the token rule below is about addresses, and a name is not one. */
    if (!is_numeric_address(o.host)) {
        fprintf(stderr, "hilbench serve: --listen %s: give a numeric address (127.0.0.1; "
                        "[::1], 0.0.0.0 for every address and any other need --token-file), "
                        "not a name\n",
                o.host);
        return 2;
    }
    bool default_addr = !strcmp(o.host, "127.0.0.1");
    if (!default_addr && !o.token_file) {
        fprintf(stderr, "hilbench serve: listening on %s (not 127.0.0.1) needs --token-file: "
                        "anyone who can reach it could start motors\n", o.host);
        return 2;
    }
    for (int i = 0; i < o.api.n_boards; i++) {
        char why[300];
        if (hil_board_spec_check(o.api.boards[i], why, sizeof why)) {
            fprintf(stderr, "hilbench serve: --board %s: %s\n", o.api.boards[i], why);
            return 2;
        }
    }
    add_virtual_if_built(&o);
    queue_board_keys_warm(o.api.boards, o.api.n_boards); /* tcp names looked up here, once */
    char *token = o.token_file ? read_token(o.token_file) : NULL;
    if (o.token_file && !token)
        return 2;

    char web[PATH_MAX], vendor[PATH_MAX];
    if (find_dirs(o.web_dir, web, vendor, sizeof web) != CLI_OK) {
        free(token);
        return CLI_BAD_INPUT;
    }

    http_config_t hc = {.port = o.port, .web_dir = web, .vendor_dir = vendor,
                        .token = token, .loopback = is_loopback(o.host)};
    snprintf(hc.host, sizeof hc.host, "%s", o.host);
    memcpy(hc.names, o.names, sizeof hc.names);
    hc.n_names = o.n_names;
    char err[512];
    /* the port first: a server that cannot listen leaves no new store behind */
    int listen_rc = http_listen(&hc, err, sizeof err);
    if (listen_rc) {
        fprintf(stderr, "hilbench serve: %s\n", err);
        free(token);
        return listen_rc == -2 ? CLI_BAD_INPUT : 1;
    }
    if (bk_open(o.db, err, sizeof err)) {
        /* As for sim: a --db that cannot be a store (not a database, another program's,
         * a newer schema, an unusable path) is bad input, refused before serving (the
         * port, bound just before to know it is free, is let go unused). */
        close(hc.listen_fd);
        free(token);
        return cli_bad("%s", err);
    }
    if (store_open_warning(bk_store()))
        fprintf(stderr, "hilbench serve: warning: %s\n", store_open_warning(bk_store()));
    int recovered = store_recovered_count(bk_store());
    if (recovered)
        fprintf(stderr, "hilbench serve: marked %d unfinished run(s) interrupted\n", recovered);

    int rc = 1;
    if (install_signals() || queue_start() || api_init(&o.api)) {
        close(hc.listen_fd);
        fprintf(stderr, "hilbench serve: cannot start the run queues\n");
        goto out_store;
    }
    if (http_start(&hc, err, sizeof err)) {
        fprintf(stderr, "hilbench serve: %s\n", err);
        goto out_queues;
    }
    bool v6 = strchr(o.host, ':') != NULL;
    fprintf(stderr, "hilbench serve: http://%s%s%s:%u/ (store %s; boards: none",
            v6 ? "[" : "", o.host, v6 ? "]" : "", o.port, o.db);
    for (int i = 0; i < o.api.n_boards; i++)
        fprintf(stderr, ", %s", o.api.boards[i]);
    fprintf(stderr, "%s)\n", token ? "; token required" : "");
    for (int i = 0; i < o.n_names; i++)
        fprintf(stderr, "hilbench serve: also called %s\n", o.names[i]);
    fprintf(stderr, "hilbench serve: the page from %s\n", web);

    wait_for_signal();
    fprintf(stderr, "hilbench serve: shutting down\n");
    rc = 0;
    bk_shutdown_begin(); /* a held write lock is waited for once, not once per run */
    /* The runs are told to stop first, so that a live stream of one can send the end
     * its runner stores (the streams wait a moment for it, see api_live_stop). */
    queue_shutdown_begin();
    api_shutdown(); /* the live streams first: MHD cannot stop with parked connections */
    http_stop();
out_queues:
    api_shutdown(); /* (a no-op when done above) */
    queue_shutdown();
out_store:
    bk_close();
    free(token);
    fprintf(stderr, "hilbench serve: stopped\n");
    return rc;
}
