/* sample.c — the column-name table generated from SAMPLE_COLUMNS, and lookups on it. */
#include "sample.h"

#include <math.h>
#include <string.h>

const char *const sample_column_names[SAMPLE_NCOLS] = {
#define SAMPLE_NAME_(name) #name,
    SAMPLE_COLUMNS(SAMPLE_NAME_)
#undef SAMPLE_NAME_
};

_Static_assert(sizeof(sample_t) == SAMPLE_NCOLS * sizeof(double),
               "sample_t must be a plain array of doubles");

int sample_column_index(const char *name)
{
    for (int i = 0; i < SAMPLE_NCOLS; i++)
        if (strcmp(sample_column_names[i], name) == 0)
            return i;
    return -1;
}

void sample_clear(sample_t *s)
{
    double *col = (double *)s;
    for (int i = 0; i < SAMPLE_NCOLS; i++)
        col[i] = NAN;
}
