/* utf8.h — text from outside (a query string, a header, a board's message) made fit
 * for JSON.
 *
 * jansson refuses a string that is not valid UTF-8 (json_string and json_pack give
 * NULL), so an error message quoting a client's bad bytes, or a stored board message
 * cut in the middle of a character, would vanish or turn into a 500. These copy the
 * text with each byte that does not start a well-formed UTF-8 sequence written as the
 * four characters \xNN, which also shows the reader which byte was wrong. */
#ifndef HILBENCH_UTF8_H
#define HILBENCH_UTF8_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* n bytes of in into out (cap > 0 bytes, always NUL-terminated), never cutting a
 * character or an escape short; returns the length written. A NUL in the input ends
 * it. */
size_t utf8_clean(const char *in, size_t n, char *out, size_t cap);

/* The whole NUL-terminated text, cleaned, in a malloc'd copy (NULL when out of memory). */
char *utf8_clean_dup(const char *in);

/* As utf8_clean, and each control character also written as \xNN: C0 (0x00..0x1F,
 * tab and newline among them), DEL, and the C1 controls U+0080..U+009F (as \xC2\xNN):
 * for text from a board or another outside party that ends up on a user's terminal,
 * where ESC, BEL or CSI would start an escape sequence (retitle the window, clear the
 * screen, fake a line). Printable text, a backslash too, is kept as it is, so text
 * cleaned once comes out of a second cleaning the same. At most 4 * n characters. */
size_t utf8_clean_controls(const char *in, size_t n, char *out, size_t cap);
char *utf8_clean_controls_dup(const char *in);
/* text on f cleaned so (no newline added): for a terminal's line. */
void utf8_print_clean(FILE *f, const char *text);

/* True when the n bytes are well-formed UTF-8 (RFC 3629: no overlong form, surrogate
 * or code point above U+10FFFF). */
bool utf8_valid(const char *in, size_t n);

#endif
