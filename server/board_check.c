/* board_check.c — `hilbench board check SPEC`: is there a working board at SPEC?
 *
 * Opens the board (for `virtual`, starts the vboard), waits for its heartbeat with
 * the bootloader's allowance, reads its build id (asking for it when the board does
 * not say it unasked) and MAVLink version, then measures
 * the link: sensor frames at rest sent one at a time, each waiting for its answer,
 * for about a second (a round-trip rate and the answer latency: not the capacity,
 * which is said apart from the baud). What is wrong is said in words a student can
 * act on (a silent port apart from one whose bytes never parse: a wrong baud rate); exit 0 when the board answers, 1 when it does not or says it is armed
 * (no frames are streamed to an armed board), 2 for a spec that cannot be parsed. */
#include "board_check.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "hil_board.h"
#include "hil_session.h"
#include "hil_stats.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* A level vehicle at rest at sea level (what the board's estimator expects). */
static void rest_frame(sensor_frame_t *f)
{
    memset(f, 0, sizeof *f);
    f->acc_ms2[2] = -9.80665;
    f->mag_ga[0] = 0.27;
    f->mag_ga[2] = 0.32;
    f->abs_pressure_hpa = 1013.25;
    f->temperature_c = 15.0;
    f->lat_deg = 18.4224;
    f->lon_deg = -66.0579;
}

/* What to do, by what failed and on which kind of link: a tcp: board has no USB
 * cable or dialout group, a serial one no host name or port number. */
static const char *hint_for(link_err_t kind, link_kind_t link)
{
    if (link == LINK_KIND_TCP) {
        switch (kind) {
        case LINK_ERR_NO_DEVICE: return "check the host name, and that the machine running the "
                                        "bridge is up and reachable from here";
        case LINK_ERR_REFUSED: return "nothing listens on that port: start the bridge or peer "
                                      "there, or check the port number";
        case LINK_ERR_TIMEOUT: return "the host did not answer: check that it is reachable "
                                      "(network, firewall) and the bridge is running";
        default: return "check that the bridge is running and reachable at that address";
        }
    }
    switch (kind) {
    case LINK_ERR_PERMISSION: return "join the group the message names (or give the port to "
                                     "dialout), then log out and in";
    case LINK_ERR_BUSY: return "close the other program that has the port open (Mission Planner, "
                               "a serial monitor, another hilbench)";
    case LINK_ERR_NO_DEVICE: return "plug the board in; `ls /dev/ttyACM*` should show it";
    case LINK_ERR_NOT_SERIAL: return "name the board's serial port, e.g. serial:/dev/ttyACM0";
    default: return "";
    }
}

/* Heartbeat wait: ours every 0.5 s and sensor frames at rest at 50 Hz (firmware that
 * takes its clock from the frames, and the vboard, move on input), the board's within
 * the allowance. */
static bool wait_heartbeat(hil_session_t *s, hil_board_t *b, int allowance_s, uint64_t *t_us)
{
    int64_t end = now_ns() + (int64_t)allowance_s * 1000000000;
    /* a serial board (or a tcp: one said to reset) has just been reset by the port's
     * opening: listen first, and
     * stream only to one still silent (HIL_BOOT_QUIET_S) */
    int64_t quiet_end = now_ns() + (int64_t)HIL_BOOT_QUIET_S * 1000000000;
    while (b->resets_on_open && !s->have_heartbeat && now_ns() < quiet_end) {
        char why[256];
        if (!hil_board_alive(b, why, sizeof why) || hil_pump(s, 50) < 0)
            return false;
    }
    int64_t next_hb = 0, next_frame = 0;
    sensor_frame_t f;
    rest_frame(&f);
    while (!s->have_heartbeat && now_ns() < end) {
        if (now_ns() >= next_hb) {
            if (hil_send_heartbeat(s) != 0)
                return false;
            next_hb = now_ns() + 500000000;
        }
        if (now_ns() >= next_frame) {
            *t_us += 20000;
            if (hil_send_sensor(s, &f, *t_us) != 0)
                return false;
            next_frame = now_ns() + 20000000;
        }
        char why[256];
        if (!hil_board_alive(b, why, sizeof why) || hil_pump(s, 5) < 0)
            return false;
    }
    /* the build id follows the first heartbeat after a reset; a board that did not
     * reset as the port opened (a tcp bridge, a board already running) said it long
     * ago: ask (MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, which firmware_shim answers
     * with its build text), as the run's set-up does, a few times on a lossy link */
    for (int ask = 0; s->have_heartbeat && !s->build_id[0] && ask < 4; ask++) {
        if (ask > 0) {
            float p[7] = { 1, 0, 0, 0, 0, 0, 0 };
            if (hil_send_command(s, HIL_MAV_CMD_REQUEST_CAPABILITIES, p, 0) != 0)
                return false;
        }
        int64_t text_end = now_ns() + 500000000;
        while (!s->build_id[0] && now_ns() < text_end)
            if (hil_pump(s, 50) < 0)
                return false;
    }
    return s->have_heartbeat;
}

/* What the link carries streamed, in sensor frames a second, as a run reckons it
 * (hil.c's link_budget, the link_capacity_hz it stores): bytes a second less HIL_GPS
 * at 10 Hz and a HEARTBEAT a second (457 B), over a 72-byte HIL_SENSOR. */
#define CHECK_SENSOR_FRAME_BYTES 72.0
#define CHECK_OTHER_BYTES_PER_S 457.0

static double capacity_hz(double baud, double bits_per_byte)
{
    return floor((baud / bits_per_byte - CHECK_OTHER_BYTES_PER_S) / CHECK_SENSOR_FRAME_BYTES);
}

/* The capacity line: by the board's own baud when it said it, else the spec's (a
 * virtual board at the firmware's default); simavr's UART times a byte as 11 bits, a
 * real port as 10 (8N1). Over tcp without a baud the bridge's serial side is the
 * limit, and only its usual rates can be named. */
static void print_capacity(const hil_session_t *s, const link_spec_t *ls, bool is_virtual)
{
    if (ls->kind == LINK_KIND_TCP && s->board_baud <= 0) {
        printf("  capacity: over tcp the limit is the bridge's serial link to the board: at "
               "most about %.0f sensor frames per second streamed at 115200 baud 8N1, %.0f at "
               "57600\n", capacity_hz(115200, 10), capacity_hz(57600, 10));
        return;
    }
    double baud = s->board_baud > 0 ? (double)s->board_baud
                  : is_virtual ? LINK_DEFAULT_BAUD : (double)ls->baud;
    printf("  capacity: at %.0f baud (%s) the link carries at most about %.0f sensor frames "
           "per second streamed\n", baud, is_virtual ? "simavr's UART timing, 11 bits a byte" : "8N1",
           capacity_hz(baud, is_virtual ? 11 : 10));
}

/* No heartbeat: a silent port (nothing flashed, the wrong port, a board not powered)
 * and one where bytes arrive but no MAVLink frame parses (a wrong baud rate, other
 * firmware, a console) need different fixes: the bytes received and the frames the
 * parser rejected tell them apart. */
static void say_no_heartbeat(const hil_session_t *s, const hil_board_t *b, const link_spec_t *ls,
                             int allowance_s)
{
    uint64_t bytes_in = link_counters(b->link).bytes_read;
    const mavlink_stats_t *ps = hil_rx_stats(s);
    hil_quiet_t quiet = hil_quiet_kind(s, bytes_in);
    if (quiet == HIL_QUIET_GARBAGE) {
        bool tcp = ls->kind == LINK_KIND_TCP;
        printf("  no heartbeat within %d s: %llu bytes arrived but no MAVLink frame parses "
               "(%u with a bad checksum, %u malformed): wrong baud rate%s? The firmware runs "
               "115200 on USB, 57600 on a radio, or the BAUD of its build (make firmware "
               "BAUD=N; %s); other firmware (ArduCopter, "
               "a sketch printing text) or a console on the port gives the same.\n",
               allowance_s, (unsigned long long)bytes_in, ps->crc_errors, ps->bad_frames,
               tcp ? " on the bridge's serial side" : "",
               tcp ? "set the bridge's serial side to the same" : "give serial:PATH@BAUD");
    } else if (ls->kind == LINK_KIND_TCP) {
        printf("  no heartbeat within %d s: the bridge accepted the connection but no "
               "firmware is answering through it (%s). Check that the bridge "
               "(ser2net, socat, esp-link) is connected to the board's port at the firmware's "
               "baud rate (115200 on USB, 57600 on a radio) and that firmware_shim is flashed; "
               "a bridge that opens the port only when a client connects resets the board "
               "(~2 s in its bootloader), and each connect does it again: %s, or keep the "
               "port open on the bridge (ser2net: no DTR/hangup on connect).\n",
               allowance_s, quiet == HIL_QUIET_NO_HEARTBEAT ? "MAVLink frames came, but no HEARTBEAT"
                                                             : "not a byte came back",
               ls->resets ? "this check already waited for such a boot"
                          : "check it as tcp:HOST:PORT,reset (which waits for the boot)");
    } else if (quiet == HIL_QUIET_NO_HEARTBEAT) {
        printf("  no heartbeat within %d s: %u MAVLink frames arrived (%llu bytes) but no "
               "HEARTBEAT among them: is it firmware_shim? Flash it (make flash PORT=...).\n",
               allowance_s, ps->frames, (unsigned long long)bytes_in);
    } else {
        printf("  no heartbeat within %d s: no firmware is answering (the port is silent: not "
               "a byte came). Flash firmware_shim (make flash PORT=...), check that this is "
               "the board's port and that the board is powered.\n",
               allowance_s);
    }
}

typedef struct probe {
    hil_stats_t st;
    uint64_t t0_us;     /* time_usec of frame 0; frame k is t0 + 10 ms k */
    long frames_answered;
    long frames_sent;
    long wrong_echoes;  /* answers naming no frame sent */
    uint32_t wrong_echo; /* the last of them, for the report */
} probe_t;

static void on_probe_answer(void *ctx, const hil_answer_t *a)
{
    probe_t *p = ctx;
    int32_t since = (int32_t)(a->echo - (uint32_t)p->t0_us);
    if (since < 0)
        return; /* a frame of the heartbeat wait's */
    uint32_t d = (uint32_t)since;
    if (d % 10000 != 0 || (long)(d / 10000) >= p->frames_sent) {
        p->wrong_echoes++;
        p->wrong_echo = a->echo;
        return;
    }
    if (!isnan(hil_stats_answer(&p->st, (long)(d / 10000), a->rx_ns)))
        p->frames_answered++;
}

/* Frames one at a time for about a second: the lockstep rate and latency. An answer
 * that comes after its frame was given up on still counts for the latency. */
static void measure(hil_session_t *s, probe_t *p, uint64_t t_us)
{
    sensor_frame_t f;
    rest_frame(&f);
    p->t0_us = t_us + 10000;
    s->on_answer = on_probe_answer;
    s->on_answer_ctx = p;
    int64_t end = now_ns() + 1000000000;
    for (long k = 0; now_ns() < end; k++) {
        if (hil_send_sensor(s, &f, p->t0_us + (uint64_t)k * 10000) != 0)
            break;
        p->frames_sent = k + 1;
        hil_stats_sent(&p->st, k, now_ns());
        int64_t give_up = now_ns() + 500000000;
        while (now_ns() < give_up && !hil_stats_is_answered(&p->st, k))
            if (hil_pump(s, 5) < 0)
                goto out;
    }
    int64_t drain = now_ns() + 300000000;
    while (now_ns() < drain)
        if (hil_pump(s, 10) < 0)
            break;
out:
    s->on_answer = NULL;
    hil_stats_close(&p->st);
}

int board_check_main(int argc, char **argv)
{
    if (argc != 2) {
        /* one line, as every bad input: what was wrong, then the usage */
        if (argc < 2)
            fprintf(stderr, "hilbench: board check needs a board SPEC; ");
        else
            fprintf(stderr, "hilbench: board check takes one SPEC and no options ('%s' is extra); ",
                    argv[2]);
        fprintf(stderr, "usage: hilbench board check SPEC (virtual, serial:/dev/PATH[@BAUD], "
                        "tcp:HOST:PORT[,reset])\n");
        return 2;
    }
    const char *spec = argv[1];
    if (!strcmp(spec, "none")) {
        fprintf(stderr, "hilbench: board none is the flight code built into hilbench: there "
                        "is no link to check (check virtual, serial:/dev/PATH or tcp:HOST:PORT)\n");
        return 2;
    }
    bool is_virtual;
    link_spec_t ls;
    link_error_t e;
    if (hil_board_spec_parse(spec, &is_virtual, &ls, &e) != 0) {
        fprintf(stderr, "hilbench: %s\n", e.msg);
        return 2;
    }
    hil_board_t b;
    if (hil_board_open(&b, spec, false, NULL, &e) != 0) {
        const char *hint = hint_for(e.kind, ls.kind);
        printf("board %s: cannot open: %s\n%s%s%s", spec, e.msg, hint[0] ? "  what to do: " : "",
               hint, hint[0] ? "\n" : "");
        return 1;
    }
    printf("board %s: opened (%s)\n", spec, link_kind_name(link_kind(b.link)));
    hil_session_t s;
    hil_session_init(&s, b.link);
    int allowance_s = b.resets_on_open ? HIL_HEARTBEAT_S_SERIAL : HIL_HEARTBEAT_S;
    int status = 1;
    uint64_t t_us = 1000000;
    if (!wait_heartbeat(&s, &b, allowance_s, &t_us)) {
        char why[256] = "";
        link_error_t le = link_last_error(b.link);
        if (!hil_board_alive(&b, why, sizeof why) || le.kind != LINK_OK)
            printf("  no heartbeat: %s\n", why[0] ? why : le.msg);
        else
            say_no_heartbeat(&s, &b, &ls, allowance_s);
    } else {
        printf("  heartbeat: system %u component %u, MAVLink v%d%s\n", s.board_sysid,
               s.board_compid, s.version, s.armed ? ", ARMED" : ", disarmed");
        printf("  firmware build: %s\n", s.build_id[0] ? s.build_id : "(not reported)");
        probe_t p;
        if (s.armed) {
            /* sensor frames fly an armed board: its motors would answer them */
            printf("  ARMED: the board says it is armed, and a stream of sensor frames would "
                   "spin its motors; not measuring the link. Disarm it (from the ground "
                   "station, or stop whatever armed it and wait for its failsafe) and check "
                   "again.\n");
        } else if (hil_stats_init(&p.st) == 0) {
            p.frames_answered = p.frames_sent = p.wrong_echoes = 0;
            measure(&s, &p, t_us);
            uint64_t answers_before = s.answers;
            if (p.frames_answered == 0 && p.wrong_echoes == 0) {
                /* nothing within 0.8 s: a late answer still says the board is there */
                int64_t until = now_ns() + 2000000000;
                while (s.answers == answers_before && now_ns() < until)
                    if (hil_pump(&s, 20) < 0)
                        break;
            }
            if (p.frames_answered == 0 && p.wrong_echoes > 0) {
                printf("  link: the board answers, but its %ld answers name no sensor frame it "
                       "was sent (wrong echo, e.g. time_usec %" PRIu32 "): is it firmware_shim "
                       "of this version?\n", p.wrong_echoes, p.wrong_echo);
            } else if (p.frames_answered == 0 && s.answers != answers_before) {
                printf("  link: the board answers, but late: no answer came within 0.5 s of "
                       "its frame (a loaded machine, or a slow bridge between them?)\n");
            } else if (p.frames_answered == 0) {
                printf("  link: the board sent a heartbeat but answered no HIL_SENSOR frame: "
                       "is it firmware_shim, and not ArduCopter?\n");
            } else {
                printf("  link: %ld sensor frames answered in 1 s, each sent only once the "
                       "last was answered (a round-trip rate, not the link's capacity), "
                       "latency p50 %.2f ms, p99 %.2f ms, %llu lost, %u CRC errors\n",
                       p.frames_answered, hil_hist_quantile(&p.st.latency_ms, 0.5),
                       hil_hist_quantile(&p.st.latency_ms, 0.99),
                       (unsigned long long)p.st.frames_lost, hil_rx_stats(&s)->crc_errors);
                print_capacity(&s, &ls, is_virtual);
                status = 0;
                if (p.wrong_echoes || p.st.answers_duplicate)
                    printf("  answers: %ld named no frame sent (wrong echo), %llu came twice\n",
                           p.wrong_echoes, (unsigned long long)p.st.answers_duplicate);
                /* a run flies a held step for each lost frame */
                if (p.wrong_echoes) {
                    printf("  the board's answers do not all name the frame they answer: a "
                           "run would fly on held steps\n");
                    status = 1;
                } else if (hil_hist_quantile(&p.st.latency_ms, 0.5) > 250.0) {
                    /* frames given up on after 0.5 s count as lost: late, not lost */
                    printf("  the board answers, but late (latency p50 %.0f ms): a loaded "
                           "machine, or a slow bridge between them? A run would fly on held "
                           "steps\n", hil_hist_quantile(&p.st.latency_ms, 0.5));
                    status = 1;
                } else if (p.st.frames_lost * 20 > (uint64_t)p.frames_sent) {
                    printf("  the link lost %llu of %ld frames (more than 5 %%): a run would fly "
                           "on held steps; check the cable, the baud rate, the bridge\n",
                           (unsigned long long)p.st.frames_lost, p.frames_sent);
                    status = 1;
                }
            }
            hil_stats_free(&p.st);
        }
    }
    bool armed = s.have_heartbeat && s.armed;
    hil_session_free(&s);
    hil_board_close(&b);
    hil_board_forget(&b);
    printf("%s\n", status == 0 ? "board OK" : armed ? "board NOT OK: it is armed" : "board NOT OK");
    return status;
}
