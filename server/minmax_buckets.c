/* minmax_buckets.c — rows into min/max buckets (see minmax_buckets.h): what a live
 * stream sends when more rows came than an event carries. */
#include "minmax_buckets.h"

#include <string.h>

/* Rows [from, to) into one point (one row) or two at out; returns the points. */
static size_t bucket_points(const double *rows, size_t from, size_t to, size_t ncols,
                            double *out)
{
    if (to - from == 1) {
        memcpy(out, rows + from * ncols, ncols * sizeof *out);
        return 1;
    }
    out[0] = rows[from * ncols];
    out[ncols] = rows[(to - 1) * ncols];
    for (size_t f = 1; f < ncols; f++) {
        mm_cell_t c;
        mm_cell_reset(&c);
        for (size_t i = from; i < to; i++) {
            double v = rows[i * ncols + f];
            mm_cell_add(&c, v, (int64_t)i, v, (int64_t)i);
        }
        mm_cell_points(&c, &out[f], &out[ncols + f]);
    }
    return 2;
}

size_t mm_rows_to_points(const double *rows, size_t n, size_t ncols, size_t max_points,
                         double *out)
{
    if (n == 0 || ncols == 0 || max_points < 2)
        return 0;
    if (n <= max_points) {
        memcpy(out, rows, n * ncols * sizeof *out);
        return n;
    }
    size_t buckets = max_points / 2;
    size_t width = (n + buckets - 1) / buckets;
    size_t points = 0;
    size_t first = n % width ? n % width : width;
    for (size_t from = 0, to = first; from < n; from = to, to += width)
        points += bucket_points(rows, from, to, ncols, out + points * ncols);
    return points;
}
