/* test_live_minmax.c — minmax_buckets: rows thinned to at most max_points points keep
 * every field's minimum and maximum (a one-row spike anywhere survives), in the order
 * they occurred, with the newest row closing the last bucket; NaN is skipped. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "minmax_buckets.h"

#define NC 3 /* t_s, a field with one spike, a field with a dip */

static void fill(double *rows, size_t n, size_t spike_at)
{
    for (size_t i = 0; i < n; i++) {
        rows[i * NC] = 0.01 * (double)i;
        rows[i * NC + 1] = i == spike_at ? 99.0 : sin((double)i * 0.1);
        rows[i * NC + 2] = i == n - 1 - spike_at ? -50.0 : 1.0;
    }
}

static void extremes(const double *pts, size_t np, size_t f, double *lo, double *hi)
{
    *lo = INFINITY;
    *hi = -INFINITY;
    for (size_t i = 0; i < np; i++) {
        double v = pts[i * NC + f];
        if (isnan(v))
            continue;
        *lo = fmin(*lo, v);
        *hi = fmax(*hi, v);
    }
}

static void spikes_survive(void)
{
    enum { N = 1000, MAX = 200 };
    static double rows[N * NC], pts[MAX * NC];
    int lost = 0, over = 0, last_t = 0, first_t = 0;
    for (size_t at = 0; at < N; at++) {
        fill(rows, N, at);
        size_t np = mm_rows_to_points(rows, N, NC, MAX, pts);
        double lo, hi, lo2, hi2;
        extremes(pts, np, 1, &lo, &hi);
        extremes(pts, np, 2, &lo2, &hi2);
        lost += hi != 99.0 || lo2 != -50.0 || hi2 != 1.0;
        over += np > MAX || np < 2;
        last_t += pts[(np - 1) * NC] != rows[(N - 1) * NC];
        first_t += pts[0] != rows[0];
    }
    CHECK(lost == 0, "a one-row spike lost at %d of %d places", lost, N);
    CHECK(over == 0, "more points than max_points (or none) %d times", over);
    CHECK(last_t == 0 && first_t == 0, "first/last t_s not the rows' first/last: %d/%d", first_t, last_t);
}

static void small_is_copied(void)
{
    double rows[5 * NC], pts[10 * NC];
    fill(rows, 5, 2);
    size_t np = mm_rows_to_points(rows, 5, NC, 10, pts);
    CHECK(np == 5 && !memcmp(rows, pts, sizeof rows), "5 rows, max 10: copied as they are (np %zu)", np);
    CHECK(mm_rows_to_points(rows, 0, NC, 10, pts) == 0, "no rows, no points");
    CHECK(mm_rows_to_points(rows, 5, NC, 1, pts) == 0, "max_points 1 is refused (0 points)");
}

/* The order of a bucket's extremes follows the rows; t_s goes first, then last. */
static void order_and_nan(void)
{
    /* 6 rows, max 4 points: 2 buckets of 3 rows. */
    double rows[6 * NC] = {
        0, 5, NAN,   1, 9, NAN,   2, 1, NAN,  /* field 1: max (9) before min (1) */
        3, 2, NAN,   4, 3, 7,     5, 8, NAN,  /* min (2) before max (8); field 2 one value */
    };
    double pts[4 * NC];
    size_t np = mm_rows_to_points(rows, 6, NC, 4, pts);
    CHECK(np == 4, "two buckets of three rows give 4 points, got %zu", np);
    CHECK(pts[0] == 0 && pts[NC] == 2 && pts[2 * NC] == 3 && pts[3 * NC] == 5,
          "t_s at each bucket's first and last row: %g %g %g %g", pts[0], pts[NC], pts[2 * NC], pts[3 * NC]);
    CHECK(pts[1] == 9 && pts[NC + 1] == 1, "max first when it came first: %g %g", pts[1], pts[NC + 1]);
    CHECK(pts[2 * NC + 1] == 2 && pts[3 * NC + 1] == 8, "min first when it came first: %g %g",
          pts[2 * NC + 1], pts[3 * NC + 1]);
    CHECK(isnan(pts[2]) && isnan(pts[NC + 2]), "an all-NaN bucket stays NaN");
    CHECK(pts[2 * NC + 2] == 7 && pts[3 * NC + 2] == 7, "NaN skipped: the one value twice");
}

/* 7 rows into 3 buckets counted from the newest back: widths 1, 3, 3. */
static void newest_closes(void)
{
    double rows[7 * NC];
    fill(rows, 7, 100);
    double pts[6 * NC];
    size_t np = mm_rows_to_points(rows, 7, NC, 6, pts);
    CHECK(np == 5, "widths 1+3+3: 1 + 2 + 2 points, got %zu", np);
    CHECK(pts[0] == rows[0] && pts[NC] == rows[NC] && pts[(np - 1) * NC] == rows[6 * NC],
          "the oldest row alone, the newest closing the last bucket");
}

/* The cell operations the live ring and the store's downsampler share. */
static void cell(void)
{
    mm_cell_t c;
    mm_cell_reset(&c);
    double a, b;
    mm_cell_points(&c, &a, &b);
    CHECK(isnan(a) && isnan(b), "an empty cell is NaN");
    mm_cell_add(&c, 3, 0, 3, 0);
    mm_cell_add(&c, NAN, 1, NAN, 1);
    mm_cell_add(&c, 1, 4, 6, 2); /* a block: max at key 2, min at key 4 */
    mm_cell_points(&c, &a, &b);
    CHECK(a == 6 && b == 1, "a block's max before its min: %g then %g", a, b);
    mm_cell_add(&c, 6, 9, 6, 9);
    mm_cell_points(&c, &a, &b);
    CHECK(a == 6 && b == 1 && c.k_hi == 2, "a tie keeps the earlier extreme");
}

int main(void)
{
    spikes_survive();
    small_is_copied();
    order_and_nan();
    newest_closes();
    cell();
    return check_summary();
}
