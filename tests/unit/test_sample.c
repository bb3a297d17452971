/* test_sample.c — the sample vocabulary: names, order and lookups. */
#include "check.h"
#include "sample.h"

#include <string.h>

int main(void)
{
    CHECK(SAMPLE_NCOLS > 20, "have %d columns", SAMPLE_NCOLS);
    CHECK(strcmp(sample_column_names[0], "t_s") == 0, "first column is t_s");
    CHECK(sample_column_index("alt_m") == 4, "alt_m at %d", sample_column_index("alt_m"));
    CHECK(sample_column_index("pwm4_us") > 0, "pwm4_us present");
    CHECK(sample_column_index("nope") == -1, "unknown column");
    sample_t s;
    sample_clear(&s);
    CHECK(isnan(s.wall_s) && isnan(s.t_s), "cleared to NaN");
    s.rpm3 = 5.0;
    CHECK(((double *)&s)[sample_column_index("rpm3")] == 5.0, "index matches struct order");
    return check_summary();
}
