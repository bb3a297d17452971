/* store_migrations.c — the steps that bring an older store up to db/schema.sql's
 * version, applied in order by store_open inside one write transaction (store.c);
 * store_migrations[v] takes a store from version v to v + 1. A migration's text is
 * fixed once released: a later change to schema.sql gets a migration of its own.
 *
 * 1 -> 2: experiment ids are never reused (AUTOINCREMENT). SQLite can only add
 * AUTOINCREMENT by rebuilding the table, so the experiments table (a row per run:
 * small) is copied into a new one with the same columns, constraints and ids, the old
 * one dropped, the new one renamed and its indexes made again. samples, sample_blocks
 * and events refer to runs by id only (no foreign keys, no triggers), so they keep
 * their rows and references untouched and a store of millions of samples migrates in
 * milliseconds. The sequence starts at the highest id any table has seen, so even an
 * id whose run is gone but whose rows are not is not handed out again. The rename runs
 * with legacy_alter_table on: a view a researcher made on experiments is left as it is
 * (it names experiments, which exists again once the transaction commits) instead of
 * failing the rename while the old table is gone. */
#include "store_internal.h"

static const char migrate_1_to_2[] =
    "CREATE TABLE experiments_v2 (\n"
    "    id          INTEGER PRIMARY KEY AUTOINCREMENT,\n"
    "    scenario    TEXT    NOT NULL,\n"
    "    airframe    TEXT    NOT NULL,\n"
    "    board       TEXT    NOT NULL,\n"
    "    mode        TEXT    NOT NULL CHECK (mode IN ('lockstep', 'realtime')),\n"
    "    rate_hz     REAL    NOT NULL,\n"
    "    duration_s  REAL    NOT NULL,\n"
    "    seed        INTEGER NOT NULL,\n"
    "    props_off   INTEGER NOT NULL DEFAULT 0,\n"
    "    status      TEXT    NOT NULL DEFAULT 'queued'\n"
    "                CHECK (status IN ('queued', 'running', 'done', 'aborted', 'failed',\n"
    "                                  'interrupted')),\n"
    "    reason      TEXT,\n"
    "    progress    REAL    NOT NULL DEFAULT 0,\n"
    "    n_samples   INTEGER NOT NULL DEFAULT 0,\n"
    "    created_at  REAL    NOT NULL,\n"
    "    started_at  REAL,\n"
    "    finished_at REAL,\n"
    "    params      TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(params)),\n"
    "    provenance  TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(provenance)),\n"
    "    metrics     TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(metrics)),\n"
    "    owner_pid   INTEGER,\n"
    "    owner_start INTEGER,\n"
    "    owner_boot  TEXT\n"
    ");\n"
    "INSERT INTO experiments_v2 (id, scenario, airframe, board, mode, rate_hz, duration_s,\n"
    "    seed, props_off, status, reason, progress, n_samples, created_at, started_at,\n"
    "    finished_at, params, provenance, metrics, owner_pid, owner_start, owner_boot)\n"
    "  SELECT id, scenario, airframe, board, mode, rate_hz, duration_s, seed, props_off,\n"
    "    status, reason, progress, n_samples, created_at, started_at, finished_at, params,\n"
    "    provenance, metrics, owner_pid, owner_start, owner_boot\n"
    "  FROM experiments ORDER BY id;\n"
    "DROP TABLE experiments;\n"
    "PRAGMA legacy_alter_table = ON;\n"
    "ALTER TABLE experiments_v2 RENAME TO experiments;\n"
    "PRAGMA legacy_alter_table = OFF;\n"
    "CREATE INDEX experiments_by_status   ON experiments (status, board, id);\n"
    "CREATE INDEX experiments_by_scenario ON experiments (scenario, created_at);\n"
    "CREATE INDEX experiments_by_created  ON experiments (created_at);\n"
    /* Each max() below is one b-tree descent (rowid, primary key, index). */
    "DELETE FROM sqlite_sequence WHERE name = 'experiments';\n"
    "INSERT INTO sqlite_sequence (name, seq) SELECT 'experiments', max(\n"
    "    coalesce((SELECT max(id) FROM experiments), 0),\n"
    "    coalesce((SELECT max(sample_key) FROM samples) >> 32, 0),\n"
    "    coalesce((SELECT max(experiment_id) FROM sample_blocks), 0),\n"
    "    coalesce((SELECT max(experiment_id) FROM events), 0));\n";

const char *const store_migrations[STORE_SCHEMA_VERSION] = {
    [1] = migrate_1_to_2,
};
