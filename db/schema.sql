-- db/schema.sql — the hilbench store, schema version 2.
--
-- Embedded into the binary at build time (mk/store.mk), applied by store_open to a new
-- file; an older store is brought up to date by the migrations in
-- server/store_migrations.c (version 1 -> 2: experiment ids are never reused). Times
-- are unix seconds (UTC, REAL); JSON columns hold objects as text and can be queried
-- with json_extract (see db/queries.sql). The samples table has one REAL column per
-- sample_t column, in server/sample.h's order (tests/unit/test_store_schema.c checks
-- it); NULL is a value that does not apply (NaN in memory).
--
-- store_open sets page_size 16384 and WAL before this runs.

-- One run: what was asked for, what became of it, and what produced it. AUTOINCREMENT:
-- the id of a deleted run (even the newest) is never given to another, so a bookmark
-- or a downloaded file never points at a different run.
CREATE TABLE experiments (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    scenario    TEXT    NOT NULL,
    airframe    TEXT    NOT NULL,
    board       TEXT    NOT NULL,
    mode        TEXT    NOT NULL CHECK (mode IN ('lockstep', 'realtime')),
    rate_hz     REAL    NOT NULL,
    duration_s  REAL    NOT NULL,
    seed        INTEGER NOT NULL,
    props_off   INTEGER NOT NULL DEFAULT 0,
    status      TEXT    NOT NULL DEFAULT 'queued'
                CHECK (status IN ('queued', 'running', 'done', 'aborted', 'failed',
                                  'interrupted')),
    reason      TEXT,
    progress    REAL    NOT NULL DEFAULT 0,
    n_samples   INTEGER NOT NULL DEFAULT 0,  -- rows committed (kept by the writer)
    created_at  REAL    NOT NULL,
    started_at  REAL,
    finished_at REAL,
    params      TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(params)),
    provenance  TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(provenance)),
    metrics     TEXT    NOT NULL DEFAULT '{}' CHECK (json_valid(metrics)),
    -- The process that owns a queued or running run: pid, its start time in clock
    -- ticks after boot (/proc/PID/stat field 22) and the boot id, so a reused pid or a
    -- reboot is never mistaken for the owner.
    owner_pid   INTEGER,
    owner_start INTEGER,
    owner_boot  TEXT
);
CREATE INDEX experiments_by_status   ON experiments (status, board, id);
CREATE INDEX experiments_by_scenario ON experiments (scenario, created_at);
CREATE INDEX experiments_by_created  ON experiments (created_at);

-- One row per step. sample_key = experiment_id * 2^32 + seq keeps a run's rows
-- contiguous and in order in the table's own b-tree, with no second index to update
-- (inserts are the hot path: no index, no generated column). experiment_id is stored
-- for plain queries; a fast per-run query uses the key range, and the view
-- samples_seq adds seq (see db/queries.sql).
CREATE TABLE samples (
    sample_key    INTEGER PRIMARY KEY,
    experiment_id INTEGER NOT NULL,
    -- truth from the plant
    t_s REAL,
    x_m REAL,
    y_m REAL,
    z_m REAL,
    alt_m REAL,
    vx_ms REAL,
    vy_ms REAL,
    vz_ms REAL,
    roll_rad REAL,
    pitch_rad REAL,
    yaw_rad REAL,
    p_rads REAL,
    q_rads REAL,
    r_rads REAL,
    rpm1 REAL,
    rpm2 REAL,
    rpm3 REAL,
    rpm4 REAL,
    -- the board's motor outputs
    pwm1_us REAL,
    pwm2_us REAL,
    pwm3_us REAL,
    pwm4_us REAL,
    -- synthetic sensors as sent
    acc_x_ms2 REAL,
    acc_y_ms2 REAL,
    acc_z_ms2 REAL,
    gyro_x_rads REAL,
    gyro_y_rads REAL,
    gyro_z_rads REAL,
    mag_x_ga REAL,
    mag_y_ga REAL,
    mag_z_ga REAL,
    baro_hpa REAL,
    baro_alt_m REAL,
    -- scenario setpoints
    sp_roll_rad REAL,
    sp_pitch_rad REAL,
    sp_yaw_rad REAL,
    sp_alt_m REAL,
    sp_thrust REAL,
    -- the flight code's own estimate
    est_roll_rad REAL,
    est_pitch_rad REAL,
    est_yaw_rad REAL,
    est_alt_m REAL,
    -- link and timing
    latency_ms REAL,
    held REAL,
    wall_s REAL
);

CREATE VIEW samples_seq AS
    SELECT sample_key & 4294967295 AS seq, * FROM samples;

-- The writer's summary: for each block of (up to) 64 consecutive rows starting at
-- seq_first, per column, the minimum and maximum (non-NULL values; little-endian
-- float64 arrays in column order, NaN if none) and whether the minimum came first
-- (one byte per column). Downsampling a long run reads these instead of every row.
CREATE TABLE sample_blocks (
    experiment_id INTEGER NOT NULL,
    seq_first     INTEGER NOT NULL,
    n_rows        INTEGER NOT NULL,
    t_first       REAL,
    t_last        REAL,
    min_values    BLOB    NOT NULL,
    max_values    BLOB    NOT NULL,
    min_first     BLOB    NOT NULL,
    PRIMARY KEY (experiment_id, seq_first)
) WITHOUT ROWID;

-- What happened during a run: status changes with their reasons, notes from the
-- runner. at = wall clock (unix s), t_s = run time (NULL if none).
CREATE TABLE events (
    id            INTEGER PRIMARY KEY,
    experiment_id INTEGER NOT NULL,
    at            REAL    NOT NULL,
    t_s           REAL,
    kind          TEXT    NOT NULL,
    message       TEXT    NOT NULL
);
CREATE INDEX events_by_experiment ON events (experiment_id, id);

PRAGMA application_id = 1212763202;  -- 'HILB'
PRAGMA user_version = 2;
