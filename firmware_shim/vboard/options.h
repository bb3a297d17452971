/* options.h — hilbench-vboard's command line, checked in full before anything starts.
 *
 * Every option is validated here (numbers in range, descriptors open and of the right
 * kind, the firmware an AVR ELF with code), so that a mistake is one line on stderr
 * and exit VB_EXIT_USAGE, with no pty created and no simulation begun. */
#ifndef VBOARD_OPTIONS_H
#define VBOARD_OPTIONS_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* The vboard's exit codes (also in main.c's header comment and --help). */
enum {
    VB_EXIT_OK = 0,      /* SIGTERM, `quit`, or the host closed the --link-fd socket */
    VB_EXIT_SETUP = 1,   /* a resource failed at start: pty, --link symlink, memory */
    VB_EXIT_FIRMWARE = 3, /* the firmware crashed or stopped (the reason on stderr) */
    VB_EXIT_USAGE = 64   /* a bad argument or a file that is not an AVR ELF firmware */
};

typedef struct options {
    const char *elf_path;
    const char *link_path;
    int link_fd; /* -1: a pty */
    int side_fd; /* -1: none */
    bool fast, marks, die_with_parent, radio, tx_events;
    uint32_t budget_us, tx_tail_us, gather_us;
} options_t;

void options_usage(FILE *to);
/* 0: *o is complete and checked; -1: one line went to stderr (exit VB_EXIT_USAGE);
 * 1: --help was printed to stdout (exit 0). */
int options_parse(int argc, char **argv, options_t *o);

#endif
