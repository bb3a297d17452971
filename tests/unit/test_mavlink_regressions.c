/* test_mavlink_regressions.c — replays kept fuzz inputs through the fuzzer's checks.
 *
 * Every file under tests/fuzz/regressions/ (inputs that once crashed or that probe a
 * corner: runs of magics, a signed 255-byte frame of an unknown id, truncated
 * headers, an empty v2 payload, frames of an unknown id in sequence full of magics) must pass fuzz_check_input(), the same expectations
 * the libFuzzer target enforces, here in the plain unit-test build. A few of them also
 * have a known outcome, checked below. Run from the repository root. */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>

#include "../fuzz/fuzz_checks.h"
#include "check.h"

#define REGRESSIONS "tests/fuzz/regressions"

static size_t read_file(const char *path, uint8_t *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    size_t n = fread(buf, 1, cap, f);
    fclose(f);
    return n;
}

static uint32_t frames_in(const uint8_t *buf, size_t n, mavlink_parser_t *p)
{
    mavlink_parser_init(p);
    for (size_t i = 0; i < n; i++)
        mavlink_parse_byte(p, buf[i]);
    return p->stats.frames;
}

int main(void)
{
    static uint8_t buf[1 << 20];
    DIR *dir = opendir(REGRESSIONS);
    CHECK(dir != NULL, "open %s", REGRESSIONS);
    int files = 0;
    struct dirent *e;
    while (dir && (e = readdir(dir)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char path[1024];
        snprintf(path, sizeof(path), "%s/%s", REGRESSIONS, e->d_name);
        size_t n = read_file(path, buf, sizeof(buf));
        CHECK(fuzz_check_input(buf, n), "%s passes the fuzz checks", e->d_name);
        files++;
    }
    if (dir)
        closedir(dir);
    CHECK(files >= 4, "%d regression inputs", files);

    mavlink_parser_t p;
    size_t n = read_file(REGRESSIONS "/signed_unknown_255_then_heartbeat", buf, sizeof(buf));
    CHECK(frames_in(buf, n, &p) == 1 && p.stats.unknown_ids == 1,
          "unknown signed frame skipped whole, heartbeat after it delivered");
    n = read_file(REGRESSIONS "/v2_heartbeat_len0", buf, sizeof(buf));
    CHECK(frames_in(buf, n, &p) == 1, "empty v2 payload accepted");
    n = read_file(REGRESSIONS "/truncated_header", buf, sizeof(buf));
    CHECK(frames_in(buf, n, &p) == 1 && p.stats.unknown_ids == 1,
          "frame right after a truncated one delivered");
    n = read_file(REGRESSIONS "/unknown_in_sequence", buf, sizeof(buf));
    CHECK(frames_in(buf, n, &p) == 4 && p.stats.unknown_ids == 2 && p.stats.seq_lost == 0 &&
              p.stats.bad_frames == 0,
          "unknown frames full of magics, in sequence, skipped whole (v1, v2)");
    n = read_file(REGRESSIONS "/magic_run", buf, sizeof(buf));
    CHECK(frames_in(buf, n, &p) == 0, "no frame from magics alone");
    return check_summary();
}
