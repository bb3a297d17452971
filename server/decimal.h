/* decimal.h — the one parser of numbers typed by a user (command-line flags, --set
 * values, list filters, query strings): plain decimal only, as a person writes it.
 *
 * Accepted: an optional sign, digits with at most one decimal point (at least one
 * digit), and an optional exponent (e or E, optional sign, digits): "2.5", "-0.1",
 * "1e-3", ".5". Refused: anything strtod takes beyond that (hex "0x10", "inf", "nan",
 * leading blanks, "1,5"), and values beyond a double's range. A value below the
 * smallest normal double (a subnormal, 1e-320) is kept as strtod gives it; one that
 * underflows to zero ("1e-400") is refused as too small. */
#ifndef HILBENCH_DECIMAL_H
#define HILBENCH_DECIMAL_H

typedef enum {
    DECIMAL_OK = 0,
    DECIMAL_SYNTAX,    /* not a plain decimal number */
    DECIMAL_TOO_LARGE, /* beyond +-1.8e308 */
    DECIMAL_TOO_SMALL  /* nonzero digits, but closer to 0 than 4.9e-324 */
} decimal_result_t;

decimal_result_t decimal_parse(const char *text, double *out);

/* "is not a decimal number", "is too large", "is too small (it rounds to 0)". */
const char *decimal_result_str(decimal_result_t r);

/* v as the shortest decimal that reads back as the same double (%g at the fewest
 * significant digits that do, up to 17): how a message quotes a number, so that a
 * rejected 0.9999999 is never said as its bound, 1 (as %g would). The text lives in the
 * returned struct, so decimal_shortest(x).s may be passed to printf within one
 * expression (C11 6.2.4p8), several of them at once. */
typedef struct decimal_text { char s[32]; } decimal_text_t;
decimal_text_t decimal_shortest(double v);

#endif
