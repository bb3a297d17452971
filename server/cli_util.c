/* cli_util.c — strict parsing for the command line: a number is the whole argument,
 * in plain decimal (decimal.h), or it is bad input ("10s", "", "nan", "0x10" are all
 * refused). */
#include "cli.h"

#include "decimal.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

int cli_bad(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("hilbench: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return CLI_BAD_INPUT;
}

bool cli_parse_double(const char *text, double *out, const char **why)
{
    decimal_result_t r = decimal_parse(text, out);
    if (why)
        *why = decimal_result_str(r);
    return r == DECIMAL_OK;
}

bool cli_parse_u64(const char *text, uint64_t *out)
{
    char *end;
    if (!*text || strspn(text, "0123456789") != strlen(text))
        return false;
    errno = 0;
    unsigned long long v = strtoull(text, &end, 10);
    if (*end || errno == ERANGE)
        return false;
    *out = (uint64_t)v;
    return true;
}

int cli_opt_value(int argc, char **argv, int *i, const char *name, const char **value)
{
    const char *arg = argv[*i];
    size_t n = strlen(name);
    if (strncmp(arg, name, n) != 0)
        return 0;
    if (arg[n] == '=') {
        *value = arg + n + 1;
    } else if (arg[n] != '\0') {
        return 0;
    } else if (*i + 1 >= argc) {
        cli_bad("option %s needs a value", name);
        return -1;
    } else {
        *value = argv[++*i];
    }
    if (!**value) {
        cli_bad("option %s needs a value, got an empty one", name);
        return -1;
    }
    return 1;
}

bool cli_is_help(const char *arg)
{
    return strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0;
}

int cli_once(cli_seen_t *seen, const char *name, const char *value)
{
    /* without case: gains are matched so (--set atc_rat_rll_p is ATC_RAT_RLL_P), and
     * no two options differ only by it */
    for (int i = 0; i < seen->n; i++)
        if (strcasecmp(seen->given[i].name, name) == 0)
            return !value[0] && !seen->given[i].value[0] /* a flag */
                       ? cli_bad("%s given twice: give it once", name)
                       : cli_bad("%s given twice ('%s', then '%.40s'): give it once", name,
                                 seen->given[i].value, value);
    if (seen->n < CLI_SEEN_MAX) {
        snprintf(seen->given[seen->n].name, sizeof seen->given[0].name, "%s", name);
        snprintf(seen->given[seen->n].value, sizeof seen->given[0].value, "%s", value);
        seen->n++;
    }
    return CLI_OK;
}

int cli_store_fail(int store_code, const char *err)
{
    if (store_code == STORE_BAD_INPUT || store_code == STORE_NOT_FOUND)
        return cli_bad("%s", err);
    fprintf(stderr, "hilbench: %s\n", err);
    return CLI_FAILED;
}
