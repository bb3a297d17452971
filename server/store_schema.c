/* store_schema.c — db/schema.sql, embedded at build time (mk/store.mk generates the
 * included file from it), so the binary creates its database from any directory. */
#include "store_internal.h"

const char store_schema_sql[] =
#include "build/gen/store_schema.inc"
    ;
