/* link.h — the byte link to a board: one small interface, several transports.
 *
 * Sketch of the contract for the transports' owner, who refines it; keep these names.
 * Backends: serial (libserialport), pty (termios; libserialport refuses ptys), tcp,
 * and an in-memory pipe for tests. Specs: serial:PATH[@BAUD], tcp:HOST:PORT. */
#ifndef HILBENCH_LINK_H
#define HILBENCH_LINK_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

typedef struct link link_t;

#endif
