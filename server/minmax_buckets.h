/* minmax_buckets.h — rows thinned for a plot without losing a spike: per field its
 * minimum and maximum over a bucket of rows, in the order they occurred.
 *
 * One implementation for every place the bench thins samples: the stored-samples
 * downsampler (store_downsample.c, over summary blocks and rows), the rows a live
 * stream sends (api_live.c, and store_samples_since for a run of another process), and
 * the live ring itself (queue.c, on the stepping thread: the cell operations are
 * inline, allocate nothing and never block). A NaN (a field the run does not have)
 * is skipped; a cell that saw only NaN stays NaN. */
#ifndef HILBENCH_MINMAX_BUCKETS_H
#define HILBENCH_MINMAX_BUCKETS_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* One field over one bucket: its extremes and the order keys of where they occurred
 * (a row's sequence number, or anything that grows along the rows). */
typedef struct mm_cell {
    double lo, hi;
    int64_t k_lo, k_hi;
} mm_cell_t;

static inline void mm_cell_reset(mm_cell_t *c)
{
    c->lo = c->hi = NAN;
    c->k_lo = c->k_hi = 0;
}

/* A unit of rows with minimum lo (at key k_lo) and maximum hi (at key k_hi); a single
 * row is lo == hi at one key. On a tie the earlier one stays. */
static inline void mm_cell_add(mm_cell_t *c, double lo, int64_t k_lo, double hi, int64_t k_hi)
{
    if (!isnan(lo) && (isnan(c->lo) || lo < c->lo)) {
        c->lo = lo;
        c->k_lo = k_lo;
    }
    if (!isnan(hi) && (isnan(c->hi) || hi > c->hi)) {
        c->hi = hi;
        c->k_hi = k_hi;
    }
}

/* The cell as two values in the order they occurred (the minimum first on a tie). */
static inline void mm_cell_points(const mm_cell_t *c, double *first, double *second)
{
    bool lo_first = isnan(c->hi) || c->k_lo <= c->k_hi;
    *first = lo_first ? c->lo : c->hi;
    *second = lo_first ? c->hi : c->lo;
}

/* n rows of ncols doubles (row-major; column 0 is the x, t_s) into at most max_points
 * points (max_points >= 2) in out[max_points * ncols]. n <= max_points: every row as
 * it is. Otherwise buckets of ceil(n / (max_points / 2)) rows counted from the newest
 * row back (so the newest row always closes a bucket; the oldest bucket may be
 * shorter), each giving two points: x at the bucket's first and last row, every other
 * column its minimum and maximum in the order they occurred; a bucket of one row gives
 * that row. Returns the number of points written. */
size_t mm_rows_to_points(const double *rows, size_t n, size_t ncols, size_t max_points,
                         double *out);

#endif
