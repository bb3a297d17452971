/* decimal.c — strict decimal numbers (see decimal.h). The syntax is checked by hand
 * first, so strtod only ever sees the forms it reads the same in every locale. */
#include "decimal.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>

/* Skips digits; returns how many, and whether any of them was not a zero. */
static int skip_digits(const char **p, bool *nonzero)
{
    int n = 0;
    for (; isdigit((unsigned char)**p); (*p)++, n++)
        *nonzero |= **p != '0';
    return n;
}

static bool plain_decimal(const char *s, bool *nonzero)
{
    *nonzero = false;
    if (*s == '+' || *s == '-')
        s++;
    int digits = skip_digits(&s, nonzero);
    if (*s == '.') {
        s++;
        digits += skip_digits(&s, nonzero);
    }
    if (digits == 0)
        return false;
    if (*s == 'e' || *s == 'E') {
        s++;
        if (*s == '+' || *s == '-')
            s++;
        bool ignored = false;
        if (skip_digits(&s, &ignored) == 0)
            return false;
    }
    return *s == '\0';
}

decimal_result_t decimal_parse(const char *text, double *out)
{
    bool nonzero;
    if (!text || !plain_decimal(text, &nonzero))
        return DECIMAL_SYNTAX;
    errno = 0;
    double v = strtod(text, NULL);
    if (isinf(v))
        return DECIMAL_TOO_LARGE;
    /* ERANGE also flags a subnormal result, which is a usable number: only a value
     * that came out as zero from nonzero digits is lost. */
    if (v == 0.0 && nonzero)
        return DECIMAL_TOO_SMALL;
    *out = v;
    return DECIMAL_OK;
}

const char *decimal_result_str(decimal_result_t r)
{
    switch (r) {
    case DECIMAL_OK: return "is a number";
    case DECIMAL_SYNTAX: return "is not a decimal number";
    case DECIMAL_TOO_LARGE: return "is too large";
    case DECIMAL_TOO_SMALL: return "is too small (it rounds to 0)";
    }
    return "is not a number";
}

decimal_text_t decimal_shortest(double v)
{
    decimal_text_t t;
    int prec = 1;
    for (; prec < 17; prec++) {
        snprintf(t.s, sizeof t.s, "%.*g", prec, v);
        if (!isfinite(v) || strtod(t.s, NULL) == v)
            break;
    }
    /* whole digits as such (10000, not 1e+04), as JavaScript spells them: %g keeps an
     * exponent below the precision out of the text */
    if (isfinite(v) && v != 0.0) {
        int exp10 = (int)floor(log10(fabs(v)));
        if (exp10 >= prec && exp10 < 17)
            prec = exp10 + 1;
    }
    snprintf(t.s, sizeof t.s, "%.*g", prec, v);
    return t;
}
