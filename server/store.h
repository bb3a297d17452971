/* store.h — the SQLite store: experiments, samples, events.
 *
 * Sketch of the contract for the store's owner, who refines it; keep these names.
 * - store_open applies db/schema.sql and migrations (PRAGMA user_version), sets WAL,
 *   and marks `interrupted` every running experiment whose owner process is gone.
 * - Sample rows go through a bounded queue to a writer thread that commits in
 *   batches; store_writer_push never blocks the stepping loop.
 * - Every function returns 0 on success or -1 with a one-line reason in err. */
#ifndef HILBENCH_STORE_H
#define HILBENCH_STORE_H

#include <stdint.h>
#include <stddef.h>

#include "sample.h"

typedef struct store store_t;
typedef struct store_writer store_writer_t;

#endif
