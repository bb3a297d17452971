/* cli.h — pieces of the command line shared by its commands (main.c, cli_query.c):
 * strict number parsing, option matching, and the store's commands.
 *
 * Exit statuses: 0 success, 1 a run or an operation that did not succeed, 2 bad
 * input (one line on stderr, nothing written). */
#ifndef HILBENCH_CLI_H
#define HILBENCH_CLI_H

#include <stdbool.h>
#include <stdint.h>

#define CLI_OK 0
#define CLI_FAILED 1
#define CLI_BAD_INPUT 2

/* Prints "hilbench: <message>" on stderr; returns CLI_BAD_INPUT. */
int cli_bad(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Whole-string plain decimal number (decimal.h); false with *why (when why is not
 * NULL) saying what is wrong with it: "is not a decimal number", "is too large"... */
bool cli_parse_double(const char *text, double *out, const char **why);
/* Whole-string decimal unsigned 64-bit integer. */
bool cli_parse_u64(const char *text, uint64_t *out);

/* Option matching: argv[*i] is "--name" (value in argv[*i + 1], *i advanced) or
 * "--name=value". Returns 1 and *value when it matches, 0 when it is another option,
 * -1 when the value is missing (message printed). */
int cli_opt_value(int argc, char **argv, int *i, const char *name, const char **value);

int cli_list(int argc, char **argv);
int cli_show(int argc, char **argv);
int cli_export(int argc, char **argv);
int cli_scenarios(int argc, char **argv);
int cli_airframe(int argc, char **argv);

#endif
