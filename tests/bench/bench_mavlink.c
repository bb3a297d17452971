/* bench_mavlink.c — host figures for the codec: parser throughput and encode time.
 *
 * Parser: a 4 MB stream of random frames of every message (v1 and v2 mixed) with 1 %
 * of its bytes corrupted (overwritten or inserted), parsed byte by byte; MB/s of
 * input. Encode: mavlink_encode_hil_sensor into a frame buffer, v1 and v2, ns per
 * frame; and parse + decode of one HIL_SENSOR frame. Each figure is the median of 7
 * runs of thread CPU time, with the best run beside it (the machine is shared: cache
 * and core contention still move the median). Prints one line per figure. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mavlink/mavlink.h"

#define RUNS 7
#define STREAM_FRAMES 100000

static uint64_t rng = 88172645463325252ull;
static uint64_t rnd(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}

/* CPU time of this thread: on the shared machine, time spent descheduled while other
 * programs run is not the codec's. */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* sorts v: v[0] is then the smallest, v[n / 2] the median */
static double median(double *v, int n)
{
    qsort(v, n, sizeof(double), cmp_double);
    return v[n / 2];
}

static size_t make_stream(uint8_t *out)
{
    size_t n = 0;
    mavlink_sender_t tx[2] = {{1, 1, 1, 0}, {2, 1, 2, 0}};
    for (int i = 0; i < STREAM_FRAMES; i++) {
        mavlink_msg_info_t info;
        mavlink_msg_info_at((uint8_t)(rnd() % mavlink_msg_count()), &info);
        union { uint64_t a; uint8_t b[256]; } msg;
        uint8_t payload[MAVLINK_MAX_PAYLOAD_LEN];
        for (unsigned k = 0; k < info.full_len; k++)
            payload[k] = (uint8_t)rnd();
        mavlink_unpack_payload(info.msgid, payload, info.full_len, msg.b);
        uint8_t frame[MAVLINK_MAX_FRAME_LEN];
        size_t len = mavlink_encode(&tx[rnd() % 2], info.msgid, msg.b, frame);
        for (size_t k = 0; k < len; k++) {
            if (rnd() % 100 == 0) { /* 1 % of bytes corrupted */
                if (rnd() % 2)
                    out[n++] = (uint8_t)rnd();
                else {
                    out[n++] = frame[k] ^ (uint8_t)(1 + rnd() % 255);
                    continue;
                }
            }
            out[n++] = frame[k];
        }
    }
    return n;
}

static void bench_parser(void)
{
    uint8_t *stream = malloc((size_t)STREAM_FRAMES * MAVLINK_MAX_FRAME_LEN * 2);
    size_t n = make_stream(stream);
    double mbs[RUNS];
    uint32_t frames = 0;
    for (int r = 0; r < RUNS; r++) {
        static mavlink_parser_t p;
        mavlink_parser_init(&p);
        double t0 = now_s();
        for (size_t i = 0; i < n; i++)
            mavlink_parse_byte(&p, stream[i]);
        double dt = now_s() - t0;
        mbs[r] = n / dt / 1e6;
        frames = p.stats.frames;
    }
    double med = median(mbs, RUNS);
    printf("codec parser throughput: %.1f MB/s (median of %d, best %.1f; %.1f MB mixed v1/v2 "
           "stream, 1%% bytes corrupted, %u frames delivered)\n",
           med, RUNS, mbs[RUNS - 1], n / 1e6, frames);
    free(stream);
}

static void bench_encode(int version)
{
    mavlink_hil_sensor_t s;
    memset(&s, 0, sizeof(s));
    s.time_usec = 1234567;
    s.xacc = 0.1f;
    s.yacc = -0.2f;
    s.zacc = -9.8f;
    s.xgyro = 0.01f;
    s.abs_pressure = 1013.0f;
    s.pressure_alt = 12.0f;
    s.temperature = 20.0f;
    s.fields_updated = 0x1FFF;
    enum { N = 1000000 };
    static uint8_t frame[MAVLINK_MAX_FRAME_LEN];
    volatile uint8_t sink = 0;
    double ns[RUNS];
    for (int r = 0; r < RUNS; r++) {
        mavlink_sender_t tx = {(uint8_t)version, 1, 1, 0};
        double t0 = now_s();
        for (int i = 0; i < N; i++) {
            s.time_usec++;
            sink ^= frame[mavlink_encode_hil_sensor(&tx, &s, frame) - 1];
        }
        ns[r] = (now_s() - t0) / N * 1e9;
    }
    (void)sink;
    double med = median(ns, RUNS);
    printf("codec encode HIL_SENSOR v%d: %.0f ns/frame (median of %d x %d, best %.0f)\n",
           version, med, RUNS, N, ns[0]);
}

static void bench_decode(void)
{
    mavlink_hil_sensor_t s, out;
    memset(&s, 0, sizeof(s));
    s.time_usec = 1;
    s.zacc = -9.8f;
    s.fields_updated = 0x1FFF;
    uint8_t frame[MAVLINK_MAX_FRAME_LEN];
    mavlink_sender_t tx = {1, 1, 1, 0};
    size_t n = mavlink_encode_hil_sensor(&tx, &s, frame);
    enum { N = 200000 };
    double ns[RUNS];
    volatile uint32_t sink = 0;
    for (int r = 0; r < RUNS; r++) {
        static mavlink_parser_t p;
        mavlink_parser_init(&p);
        double t0 = now_s();
        for (int i = 0; i < N; i++)
            for (size_t k = 0; k < n; k++) {
                const mavlink_frame_t *f = mavlink_parse_byte(&p, frame[k]);
                if (f && mavlink_decode_hil_sensor(f, &out))
                    sink += out.fields_updated;
            }
        ns[r] = (now_s() - t0) / N * 1e9;
    }
    (void)sink;
    double med = median(ns, RUNS);
    printf("codec parse+decode HIL_SENSOR v1: %.0f ns/frame (median of %d x %d, best %.0f)\n",
           med, RUNS, N, ns[0]);
}

int main(void)
{
    bench_parser();
    bench_encode(1);
    bench_encode(2);
    bench_decode();
    return 0;
}
