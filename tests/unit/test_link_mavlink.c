/* test_link_mavlink.c — real MAVLink frames through the transports.
 *
 * Thousands of HIL_SENSOR and SERVO_OUTPUT_RAW frames with random fields (v1 and v2)
 * are encoded by the project's codec, written through a link (in-memory pipe with a
 * tiny FIFO, a pty pair, loopback tcp) at full speed, read back in random small pieces
 * and parsed: every frame arrives once, in order, with its fields intact, and the
 * parser drops nothing. */
#include "check.h"
#include "test_link_stream.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <sys/socket.h>

#include "mavlink/mavlink.h"

enum { FRAMES = 3000 };

typedef struct frames_job {
    link_t *w;       /* write side */
    int w_fd;        /* or a raw fd */
    uint64_t seed;
    int version;
    int failed;
} frames_job_t;

static float rnd_f(uint64_t *s) { return (float)((int32_t)stream_rand(s) - (1 << 30)) / 1e4f; }

/* Frame i of a stream: even i HIL_SENSOR, odd i SERVO_OUTPUT_RAW. */
static void make_frame(uint64_t *rng, int i, mavlink_hil_sensor_t *hs,
                       mavlink_servo_output_raw_t *so)
{
    memset(hs, 0, sizeof *hs);
    memset(so, 0, sizeof *so);
    if (i % 2 == 0) {
        hs->time_usec = ((uint64_t)stream_rand(rng) << 32) | stream_rand(rng);
        hs->xacc = rnd_f(rng);
        hs->ygyro = rnd_f(rng);
        hs->zmag = rnd_f(rng);
        hs->abs_pressure = rnd_f(rng);
        hs->fields_updated = stream_rand(rng);
    } else {
        so->time_usec = stream_rand(rng);
        so->servo1_raw = (uint16_t)stream_rand(rng);
        so->servo4_raw = (uint16_t)stream_rand(rng);
        so->port = (uint8_t)stream_rand(rng);
    }
}

static void *frames_writer(void *arg)
{
    frames_job_t *j = arg;
    mavlink_sender_t tx = { .version = (uint8_t)j->version, .sysid = 1, .compid = 1 };
    uint64_t rng = j->seed;
    uint8_t buf[MAVLINK_MAX_FRAME_LEN];
    for (int i = 0; i < FRAMES; i++) {
        mavlink_hil_sensor_t hs;
        mavlink_servo_output_raw_t so;
        make_frame(&rng, i, &hs, &so);
        size_t n = i % 2 == 0 ? mavlink_encode_hil_sensor(&tx, &hs, buf)
                              : mavlink_encode_servo_output_raw(&tx, &so, buf);
        stream_end_t e = { j->w, j->w_fd };
        if (end_write(&e, buf, n) != (ssize_t)n) {
            j->failed = 1;
            return NULL;
        }
    }
    return NULL;
}

/* Read and parse FRAMES frames from r (a link, or an fd when r is NULL). */
static void check_frames(const char *what, link_t *r, int r_fd, link_t *w, int w_fd, int version)
{
    frames_job_t j = { w, w_fd, 99 + (uint64_t)version, version, 0 };
    pthread_t t;
    pthread_create(&t, NULL, frames_writer, &j);
    mavlink_parser_t p;
    mavlink_parser_init(&p);
    uint64_t rng = j.seed, chunk_rng = 7;
    int got = 0, wrong = 0;
    uint8_t buf[256];
    while (got < FRAMES) {
        stream_end_t e = { r, r_fd };
        ssize_t n = end_read(&e, buf, 1 + stream_rand(&chunk_rng) % sizeof buf);
        if (n <= 0)
            break;
        for (ssize_t i = 0; i < n; i++) {
            const mavlink_frame_t *f = mavlink_parse_byte(&p, buf[i]);
            if (!f)
                continue;
            mavlink_hil_sensor_t hs, hs2;
            mavlink_servo_output_raw_t so, so2;
            make_frame(&rng, got, &hs, &so);
            memset(&hs2, 0, sizeof hs2); /* padding compares equal below */
            memset(&so2, 0, sizeof so2);
            if (got % 2 == 0)
                wrong += !mavlink_decode_hil_sensor(f, &hs2) || memcmp(&hs, &hs2, sizeof hs) != 0;
            else
                wrong += !mavlink_decode_servo_output_raw(f, &so2) ||
                         memcmp(&so, &so2, sizeof so) != 0;
            wrong += f->version != version;
            got++;
        }
    }
    pthread_join(t, NULL);
    CHECK(!j.failed, "%s v%d: writer failed", what, version);
    CHECK(got == FRAMES, "%s v%d: %d of %d frames", what, version, got, FRAMES);
    CHECK(wrong == 0, "%s v%d: %d frames differ", what, version, wrong);
    CHECK(p.stats.crc_errors == 0 && p.stats.bad_frames == 0 && p.stats.garbage_bytes == 0 &&
              p.stats.seq_lost == 0, "%s v%d: parser dropped crc %u bad %u garbage %u lost %u",
          what, version, p.stats.crc_errors, p.stats.bad_frames, p.stats.garbage_bytes,
          p.stats.seq_lost);
}

int main(void)
{
    for (int v = 1; v <= 2; v++) {
        link_t *a, *b;
        CHECK(link_pipe_pair(13, &a, &b) == 0, "pipe");
        check_frames("pipe (13-byte FIFO)", b, -1, a, -1, v);
        link_close(a);
        link_close(b);

        char name[128];
        int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
        CHECK(m >= 0 && grantpt(m) == 0 && unlockpt(m) == 0 && ptsname_r(m, name, sizeof name) == 0,
              "pty");
        char spec[160];
        snprintf(spec, sizeof spec, "serial:%s", name);
        link_error_t e;
        link_t *l = link_open(spec, 0, &e);
        CHECK(l != NULL, "open pty: %s", e.msg);
        if (l) {
            check_frames("pty, link writes", NULL, m, l, -1, v);
            check_frames("pty, link reads", l, -1, NULL, m, v);
            link_close(l);
        }
        close(m);

        int ls = socket(AF_INET, SOCK_STREAM, 0);
        struct sockaddr_in sa = { .sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK) };
        socklen_t len = sizeof sa;
        CHECK(bind(ls, (struct sockaddr *)&sa, sizeof sa) == 0 && listen(ls, 1) == 0 &&
                  getsockname(ls, (struct sockaddr *)&sa, &len) == 0, "listen");
        snprintf(spec, sizeof spec, "tcp:127.0.0.1:%d", ntohs(sa.sin_port));
        l = link_open(spec, 2000, &e);
        int peer = accept(ls, NULL, NULL);
        CHECK(l != NULL && peer >= 0, "tcp: %s", e.msg);
        if (l && peer >= 0) {
            check_frames("tcp, link reads", l, -1, NULL, peer, v);
            check_frames("tcp, link writes", NULL, peer, l, -1, v);
        }
        link_close(l);
        close(peer);
        close(ls);
    }
    return check_summary();
}
