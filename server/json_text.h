/* json_text.h — JSON text with reals in their shortest exact spelling (json_text.c). */
#ifndef HILBENCH_JSON_TEXT_H
#define HILBENCH_JSON_TEXT_H

#include <jansson.h>
#include <stddef.h>

/* In place: every real outside strings to its shortest spelling that reads back as
 * the same double (jansson's style: no '+' in exponents, ".0" on whole numbers). */
void json_text_shorten_reals(char *text);
/* json_dumps(j, flags) with reals at full precision, then shortened; free() it. */
char *json_text_dumps(const json_t *j, size_t flags);

#endif
