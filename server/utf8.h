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

/* n bytes of in into out (cap > 0 bytes, always NUL-terminated), never cutting a
 * character or an escape short; returns the length written. A NUL in the input ends
 * it. */
size_t utf8_clean(const char *in, size_t n, char *out, size_t cap);

/* The whole NUL-terminated text, cleaned, in a malloc'd copy (NULL when out of memory). */
char *utf8_clean_dup(const char *in);

/* True when the n bytes are well-formed UTF-8 (RFC 3629: no overlong form, surrogate
 * or code point above U+10FFFF). */
bool utf8_valid(const char *in, size_t n);

#endif
