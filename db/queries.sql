-- db/queries.sql — example research queries on a hilbench store.
--
--   sqlite3 -header -column var/hilbench.db < db/queries.sql
--   sqlite3 var/hilbench.db "SELECT ..."          (one at a time)
--
-- Times are unix seconds: datetime(created_at, 'unixepoch') shows them. params,
-- provenance and metrics are JSON objects: json_extract(metrics, '$.rise_time_s').
-- A run's samples are the key range [id << 32, (id << 32) + 4294967295] of the
-- samples table (fast: no index needed); WHERE experiment_id = N also works but
-- reads the whole table. The view samples_seq adds each row's seq.
-- The queries below use run 1 where they need one; change the number.

-- 1. The last 20 runs with their outcome.
SELECT id, scenario, board, status, reason,
       datetime(created_at, 'unixepoch') AS created,
       round(finished_at - started_at, 3) AS wall_s, n_samples
FROM experiments ORDER BY id DESC LIMIT 20;

-- 2. Step-roll runs by board with their control metrics, best settling first.
SELECT id, board, seed,
       json_extract(metrics, '$.rise_time_s')     AS rise_time_s,
       json_extract(metrics, '$.overshoot_pct')   AS overshoot_pct,
       json_extract(metrics, '$.settling_time_s') AS settling_time_s
FROM experiments
WHERE scenario = 'step-roll' AND status = 'done'
ORDER BY json_extract(metrics, '$.settling_time_s') IS NULL, settling_time_s;

-- 3. Mean and spread of overshoot per board and scenario (what the real board does
--    against the host build of the same flight code).
SELECT scenario, board, count(*) AS runs,
       round(avg(json_extract(metrics, '$.overshoot_pct')), 2) AS mean_overshoot_pct,
       round(min(json_extract(metrics, '$.overshoot_pct')), 2) AS min_pct,
       round(max(json_extract(metrics, '$.overshoot_pct')), 2) AS max_pct
FROM experiments
WHERE status = 'done' AND json_extract(metrics, '$.overshoot_pct') IS NOT NULL
GROUP BY scenario, board ORDER BY scenario, board;

-- 4. Link health of real-time runs: rate, losses, latency and jitter.
SELECT id, board, rate_hz,
       json_extract(metrics, '$.link_rate_hz')   AS link_rate_hz,
       json_extract(metrics, '$.frames_lost')    AS frames_lost,
       json_extract(metrics, '$.crc_errors')     AS crc_errors,
       json_extract(metrics, '$.held_steps')     AS held_steps,
       json_extract(metrics, '$.latency_p99_ms') AS latency_p99_ms,
       json_extract(metrics, '$.jitter_p99_us')  AS jitter_p99_us
FROM experiments WHERE mode = 'realtime' ORDER BY id DESC;

-- 5. Which gains produced which overshoot (gains as the board confirmed them).
SELECT id, json_extract(provenance, '$.gains') AS gains,
       json_extract(metrics, '$.overshoot_pct') AS overshoot_pct
FROM experiments WHERE scenario = 'step-roll' ORDER BY id DESC LIMIT 10;

-- 6. Runs that did not finish, and why (every status change is an event).
SELECT e.id, e.scenario, e.board, e.status, ev.message,
       datetime(ev.at, 'unixepoch') AS at
FROM experiments e JOIN events ev ON ev.experiment_id = e.id
WHERE e.status IN ('aborted', 'failed', 'interrupted') AND ev.kind = 'status'
ORDER BY ev.id DESC LIMIT 20;

-- 7. One run's altitude and roll against the setpoint, first second (fast key range).
SELECT t_s, alt_m, sp_alt_m, roll_rad, sp_roll_rad, est_roll_rad
FROM samples
WHERE sample_key BETWEEN (1 << 32) AND (1 << 32) + 4294967295 AND t_s <= 1.0;

-- 8. Estimator error of one run: RMS of (board estimate - truth) in roll and pitch.
SELECT sqrt(avg((est_roll_rad - roll_rad) * (est_roll_rad - roll_rad)))   AS rms_roll_err_rad,
       sqrt(avg((est_pitch_rad - pitch_rad) * (est_pitch_rad - pitch_rad))) AS rms_pitch_err_rad,
       count(est_roll_rad) AS rows_with_estimate
FROM samples
WHERE sample_key BETWEEN (1 << 32) AND (1 << 32) + 4294967295;

-- 9. Motor outputs of one run, one row per tenth of a second.
SELECT round(t_s, 1) AS t_s, avg(pwm1_us) AS pwm1_us, avg(pwm2_us) AS pwm2_us,
       avg(pwm3_us) AS pwm3_us, avg(pwm4_us) AS pwm4_us, max(held) AS any_held
FROM samples
WHERE sample_key BETWEEN (1 << 32) AND (1 << 32) + 4294967295
GROUP BY round(t_s, 1) ORDER BY 1 LIMIT 50;

-- 10. Steps with the worst sensor-to-actuator latency in one run.
SELECT seq, t_s, latency_ms, held
FROM samples_seq
WHERE sample_key BETWEEN (1 << 32) AND (1 << 32) + 4294967295
ORDER BY latency_ms DESC LIMIT 10;

-- 11. Storage per run (rows and approximate bytes: 45 doubles a row).
SELECT id, scenario, n_samples, round(n_samples * 45 * 8 / 1048576.0, 1) AS approx_mib
FROM experiments ORDER BY n_samples DESC LIMIT 10;
