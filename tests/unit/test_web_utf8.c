/* test_web_utf8.c — the clean-up that keeps client bytes and board text fit for JSON
 * (server/utf8.c): well-formed UTF-8 passes untouched, every other byte becomes \xNN,
 * nothing is cut inside a character or an escape, and jansson takes every result. */
#include <jansson.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "utf8.h"

static void clean_is(const char *in, size_t n, const char *want)
{
    char out[256];
    size_t len = utf8_clean(in, n, out, sizeof out);
    CHECK(!strcmp(out, want) && len == strlen(want), "clean -> '%s' (want '%s')", out, want);
    json_t *j = json_string(out);
    CHECK(j != NULL, "jansson takes '%s'", out);
    json_decref(j);
}

/* utf8_clean_controls: the same, and no control character left for a terminal. */
static void controls_is(const char *in, size_t n, const char *want)
{
    char out[256];
    size_t len = utf8_clean_controls(in, n, out, sizeof out);
    CHECK(!strcmp(out, want) && len == strlen(want), "clean controls -> '%s' (want '%s')", out,
          want);
    bool raw = false;
    for (const unsigned char *c = (const unsigned char *)out; *c; c++)
        raw |= *c < 0x20 || *c == 0x7F || (c[0] == 0xC2 && c[1] >= 0x80 && c[1] <= 0x9F);
    CHECK(!raw, "no control character left in '%s'", out);
    char again[256];
    utf8_clean_controls(out, len, again, sizeof again);
    CHECK(!strcmp(again, out), "cleaning it again changes nothing: '%s'", again);
}
/* the literal's bytes, a NUL inside it included */
#define CONTROLS_IS(lit, want) controls_is(lit, sizeof lit - 1, want)

int main(void)
{
    clean_is("plain", 5, "plain");
    clean_is("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9a\x81", 15, "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9a\x81");
    clean_is("\xff", 1, "\\xFF");
    clean_is("a\xc3\x28", 3, "a\\xC3(");                 /* a lead byte without its tail */
    clean_is("cut \xc3", 5, "cut \\xC3");                /* cut inside a character */
    clean_is("\xc0\xaf", 2, "\\xC0\\xAF");               /* overlong '/' */
    clean_is("\xed\xa0\x80", 3, "\\xED\\xA0\\x80");      /* a surrogate */
    clean_is("\xf4\x90\x80\x80", 4, "\\xF4\\x90\\x80\\x80"); /* above U+10FFFF */
    clean_is("\xe0\x80\xaf", 3, "\\xE0\\x80\\xAF");      /* overlong 3-byte */
    clean_is("ab\0cd", 5, "ab");                         /* a NUL ends the text */
    CHECK(utf8_valid("caf\xc3\xa9", 5) && !utf8_valid("\xff", 1) && !utf8_valid("\xc3", 1),
          "utf8_valid");

    /* A full buffer: never half a character, never half an escape. */
    char out[6];
    utf8_clean("ab\xc3\xa9\xc3\xa9", 6, out, 5);
    CHECK(!strcmp(out, "ab\xc3\xa9"), "stops before a character that does not fit: '%s'", out);
    utf8_clean("abc\xff", 4, out, 6);
    CHECK(!strcmp(out, "abc"), "stops before an escape that does not fit: '%s'", out);

    /* A board's failsafe text with an OSC title and a clear-screen: shown, not obeyed. */
    CONTROLS_IS("failsafe \x1b]0;PWNED\x07\x1b[2J", "failsafe \\x1B]0;PWNED\\x07\\x1B[2J");
    CONTROLS_IS("tab\there\nline\r", "tab\\x09here\\x0Aline\\x0D");
    CONTROLS_IS("del\x7f", "del\\x7F");
    CONTROLS_IS("csi \xc2\x9b" "2J nel \xc2\x85", "csi \\xC2\\x9B2J nel \\xC2\\x85");
    CONTROLS_IS("nbsp \xc2\xa0 caf\xc3\xa9 \\x41", "nbsp \xc2\xa0 caf\xc3\xa9 \\x41");
    CONTROLS_IS("bad \xff\x1b", "bad \\xFF\\x1B");
    CONTROLS_IS("ab\0\x1b", "ab"); /* a NUL ends it, as utf8_clean's */
    clean_is("esc \x1b kept", 10, "esc \x1b kept"); /* utf8_clean is for JSON: it keeps them */
    utf8_clean_controls("abc\x1b", 4, out, 6);
    CHECK(!strcmp(out, "abc"), "a control's escape that does not fit is left out whole: '%s'", out);
    char *cdup = utf8_clean_controls_dup("\x1b[31mred");
    CHECK(cdup && !strcmp(cdup, "\\x1B[31mred"), "clean_controls_dup: '%s'", cdup ? cdup : "(null)");
    free(cdup);

    char *dup = utf8_clean_dup("x\xff\xfe");
    CHECK(dup && !strcmp(dup, "x\\xFF\\xFE"), "clean_dup: '%s'", dup ? dup : "(null)");
    free(dup);
    return check_summary();
}
