/* json_text.c — JSON text with every real in its shortest exact spelling: jansson
 * 2.14 prints 17 significant digits (0.1 as 0.10000000000000001), so its text is
 * rewritten, outside strings, to the shortest form that reads back as the same double
 * (what JavaScript prints). One function for the HTTP answers and the CLI's --json, so
 * `hilbench show --json` and GET /api/experiments/ID spell a run the same. No
 * libmicrohttpd here: the CLI uses it without loading the HTTP library. */
#include "json_text.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The number starting at p (JSON's syntax), shortened into out when it is a real that
 * has a shorter spelling reading back as the same double; returns its length in the
 * text, and sets *out_len (0: leave it as it is). */
static size_t shorten_number(const char *p, char *out, size_t *out_len)
{
    size_t n = strspn(p, "-+0123456789.eE");
    *out_len = 0;
    if (n < 17 || n > 40 || !memchr(p, '.', n)) /* 16 digits or fewer: already shortest */
        return n;
    char tok[48];
    memcpy(tok, p, n);
    tok[n] = '\0';
    double v = strtod(tok, NULL);
    char buf[48];
    for (int prec = 1; prec <= 17; prec++) {
        snprintf(buf, sizeof buf, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            break;
    }
    /* jansson's spelling: no '+' or leading zeros in the exponent, ".0" on a whole number */
    char *e = strchr(buf, 'e');
    if (e) {
        char *d = e + 1, *from = e + 1;
        if (*from == '-')
            *d++ = *from++;
        else if (*from == '+')
            from++;
        while (*from == '0' && from[1])
            from++;
        memmove(d, from, strlen(from) + 1);
    } else if (!strchr(buf, '.')) {
        strcat(buf, ".0");
    }
    size_t m = strlen(buf);
    if (m < n) {
        memcpy(out, buf, m);
        *out_len = m;
    }
    return n;
}

void json_text_shorten_reals(char *text)
{
    char *w = text;
    bool in_string = false;
    for (const char *r = text; *r;) {
        char ch = *r;
        if (in_string) {
            *w++ = *r++;
            if (ch == '\\' && *r)
                *w++ = *r++;
            else if (ch == '"')
                in_string = false;
        } else if (ch == '"') {
            in_string = true;
            *w++ = *r++;
        } else if (ch == '-' || (ch >= '0' && ch <= '9')) {
            char buf[48];
            size_t m, n = shorten_number(r, buf, &m);
            if (m) {
                memcpy(w, buf, m);
                w += m;
            } else {
                memmove(w, r, n);
                w += n;
            }
            r += n;
        } else {
            *w++ = *r++;
        }
    }
    *w = '\0';
}

char *json_text_dumps(const json_t *j, size_t flags)
{
    char *text = json_dumps(j, flags | JSON_REAL_PRECISION(17));
    if (text)
        json_text_shorten_reals(text);
    return text;
}
