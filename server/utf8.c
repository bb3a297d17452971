/* utf8.c — well-formed UTF-8 checks and the \xNN clean-up (see utf8.h). */
#include "utf8.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The length of the well-formed sequence at s (n bytes left), or 0 when it is not
 * one. The second byte's range excludes overlong forms, surrogates and code points
 * above U+10FFFF (RFC 3629, table 3-7 of the Unicode standard). */
static size_t sequence_len(const unsigned char *s, size_t n)
{
    unsigned char c = s[0], lo = 0x80, hi = 0xBF;
    size_t len;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF) {
        len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        lo = c == 0xE0 ? 0xA0 : 0x80;
        hi = c == 0xED ? 0x9F : 0xBF;
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        lo = c == 0xF0 ? 0x90 : 0x80;
        hi = c == 0xF4 ? 0x8F : 0xBF;
    } else {
        return 0;
    }
    if (n < len || s[1] < lo || s[1] > hi)
        return 0;
    for (size_t i = 2; i < len; i++)
        if (s[i] < 0x80 || s[i] > 0xBF)
            return 0;
    return len;
}

bool utf8_valid(const char *in, size_t n)
{
    const unsigned char *s = (const unsigned char *)in;
    for (size_t i = 0; i < n;) {
        size_t len = sequence_len(s + i, n - i);
        if (!len)
            return false;
        i += len;
    }
    return true;
}

/* controls: also escape C0, DEL and C1 (see utf8_clean_controls). */
static size_t clean(const char *in, size_t n, char *out, size_t cap, bool controls)
{
    const unsigned char *s = (const unsigned char *)in;
    size_t o = 0;
    for (size_t i = 0; i < n && s[i];) {
        size_t len = sequence_len(s + i, n - i);
        if (len && memchr(s + i, 0, len))
            len = 0; /* a NUL inside a sequence ends the text: the lead byte is bad */
        bool control = controls && ((len == 1 && (s[i] < 0x20 || s[i] == 0x7F)) ||
                                    (len == 2 && s[i] == 0xC2 && s[i + 1] <= 0x9F));
        size_t escaped = len ? len : 1; /* bytes written as \xNN */
        size_t need = len && !control ? len : 4 * escaped;
        if (o + need >= cap)
            break;
        if (len && !control) {
            memcpy(out + o, s + i, len);
        } else {
            for (size_t k = 0; k < escaped; k++)
                snprintf(out + o + 4 * k, 5, "\\x%02X", s[i + k]);
        }
        i += escaped;
        o += need;
    }
    out[o] = '\0';
    return o;
}

size_t utf8_clean(const char *in, size_t n, char *out, size_t cap)
{
    return clean(in, n, out, cap, false);
}

size_t utf8_clean_controls(const char *in, size_t n, char *out, size_t cap)
{
    return clean(in, n, out, cap, true);
}

static char *clean_dup(const char *in, bool controls)
{
    size_t n = strlen(in);
    char *out = malloc(4 * n + 1);
    if (out)
        clean(in, n, out, 4 * n + 1, controls);
    return out;
}

char *utf8_clean_dup(const char *in)
{
    return clean_dup(in, false);
}

char *utf8_clean_controls_dup(const char *in)
{
    return clean_dup(in, true);
}

void utf8_print_clean(FILE *f, const char *text)
{
    char *clean = utf8_clean_controls_dup(text);
    fputs(clean ? clean : "(text not shown: out of memory)", f);
    free(clean);
}
