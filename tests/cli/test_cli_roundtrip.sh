#!/usr/bin/env bash
# test_cli_roundtrip.sh — a sim run is stored and comes back whole: list shows it,
# show --json has the design's fields and provenance, export gives the vocabulary's
# header and one row per step, bit-exact against the CSV the run streamed itself;
# `--csv -` writes only CSV to stdout with round-trip precision; --no-db stores nothing.
. "$(dirname "$0")/lib.sh"

DB=$T/runs.db
vocab=$(awk '/#define SAMPLE_COLUMNS/,/^$/' server/sample.h | grep -o 'X([a-z0-9_]*)' |
        sed 's/X(\(.*\))/\1/' | paste -sd, -)

id=$("$HB" sim --scenario step-roll --duration 2 --seed 7 --db "$DB" --csv "$T/run.csv" 2>"$T/err")
check "sim exits 0 and prints the id ($id)" [ -n "$id" ]
check "stderr names the outcome" grep -q 'done' "$T/err"
check "list shows the run" sh -c "'$HB' list --db '$DB' | awk '\$1 == \"$id\" && \$2 == \"step-roll\" && \$5 == \"done\"' | grep -q ."

check "list --filter on a metric keeps it" sh -c "'$HB' list --db '$DB' --filter min_rise_time_s=0 | awk 'NR > 1' | grep -q step-roll"
check "list --filter on a metric drops it" sh -c "! '$HB' list --db '$DB' --filter max_rise_time_s=0 | awk 'NR > 1' | grep -q ."
"$HB" show "$id" --json --db "$DB" >"$T/show.json"
for key in '"id"' '"scenario": "step-roll"' '"airframe": "x525"' '"board": "none"' \
           '"status": "done"' '"seed": 7' '"rate_hz"' '"params"' '"provenance"' '"metrics"' \
           '"server_version"' '"gains"' '"ATC_RAT_RLL_P"' '"mass_kg"' '"rise_time_s"' '"wall_s"'; do
  check "show --json has $key" grep -q "$key" "$T/show.json"
done
check "show text" sh -c "'$HB' show '$id' --db '$DB' | grep -q '^status *done'"
check "show --json carries the run's events (running, then done)" sh -c "grep -A2 '\"kind\": \"status\"' '$T/show.json' | grep -q '\"message\": \"done\"'"
check "show lists the events" sh -c "'$HB' show '$id' --db '$DB' | grep -q '^events:'"

# Closing keeps the WAL (no checkpoint on close: store.c); the next process reads it.
check "the WAL is kept after the run's process ends" [ -s "$DB-wal" ]
"$HB" export "$id" --db "$DB" >"$T/export.csv"
check "export header is the vocabulary" [ "$(head -n 1 "$T/export.csv")" = "$vocab" ]
check "export has 500 rows for 2 s at 250 Hz" [ "$(($(wc -l <"$T/export.csv") - 1))" -eq 500 ]
check "streamed CSV header" [ "$(head -n 1 "$T/run.csv")" = "$vocab" ]
# Stored and streamed rows are the same doubles: every column but wall_s is identical text.
wall=$(echo "$vocab" | tr , '\n' | grep -n '^wall_s$' | cut -d: -f1)
cut -d, -f"$wall" --complement "$T/export.csv" >"$T/a"
cut -d, -f"$wall" --complement "$T/run.csv" >"$T/b"
check "stored rows bit-exact with the streamed ones" cmp -s "$T/a" "$T/b"

# A run that stays on the ground (motor-step: z = 0 throughout) streams alt_m = 0, not
# -0, so its CSV is the exported one again, and no column anywhere shows -0.
mid=$("$HB" sim --scenario motor-step --duration 1 --db "$T/motor.db" --csv "$T/motor.csv" 2>/dev/null)
"$HB" export "$mid" --db "$T/motor.db" >"$T/motor-export.csv"
cut -d, -f"$wall" --complement "$T/motor-export.csv" >"$T/a"
cut -d, -f"$wall" --complement "$T/motor.csv" >"$T/b"
check "motor-step: streamed CSV equals the exported one" cmp -s "$T/a" "$T/b"
check "motor-step: no -0 in the streamed CSV" sh -c "! grep -qE '(^|,)-0(,|\$)' '$T/motor.csv'"
# (awk's END runs after an exit in the main rule and its exit wins: keep a flag)
check "motor-step: alt_m is 0 on the ground" awk -F, 'NR > 1 && $5 != "0" { bad = 1 } END { exit bad || NR < 2 }' "$T/motor.csv"

"$HB" export "$id" --format json --db "$DB" >"$T/export.json"
check "export json has rows" grep -q '"rows"' "$T/export.json"

"$HB" sim --scenario paper-fig4 --duration 0.5 --no-db --csv - >"$T/stdout.csv" 2>"$T/err2"
check "--csv -: header first" [ "$(head -n 1 "$T/stdout.csv")" = "$vocab" ]
check "--csv -: 125 rows and nothing else" [ "$(wc -l <"$T/stdout.csv")" -eq 126 ]
check "--csv -: every row has every column" \
  awk -F, -v n="$(echo "$vocab" | tr , '\n' | wc -l)" 'NF != n { exit 1 }' "$T/stdout.csv"
# Full precision: each number reprints to itself with %.17g (what it was written with),
# and an inexact value such as alt_m carries 17 significant digits.
check "--csv -: numbers round-trip with %.17g" awk -F, 'NR > 1 { for (i = 1; i <= NF; i++)
  if ($i != "" && sprintf("%.17g", $i + 0) != $i) { print "field " i ": " $i; exit 1 } }' "$T/stdout.csv"
alt=$(awk -F, 'NR == 100 { print $5 }' "$T/stdout.csv")
check "--csv -: alt_m at full precision ($alt)" [ "$(echo "$alt" | tr -d '.-' | sed 's/e.*//' | wc -c)" -ge 16 ]
check "--csv -: NaN as empty (no board estimate on open loop)" \
  awk -F, -v c="$(echo "$vocab" | tr , '\n' | grep -n '^est_roll_rad$' | cut -d: -f1)" \
  'NR > 1 && $c != "" { exit 1 }' "$T/stdout.csv"
# Edges of what is accepted: the lowest arming rate, the largest seed, a subnormal.
check "hover at 40 Hz (the arming minimum) runs" "$HB" sim --scenario hover --rate 40 --duration 2 --set settle_s=1 --no-db 2>/dev/null
check "ARM_MIN_FRAMES=16 at 150.016 Hz runs" "$HB" sim --scenario hover --rate 150.016 --set ARM_MIN_FRAMES=16 --duration 1 --set settle_s=0.5 --no-db 2>/dev/null
check "ARM_MIN_FRAMES=1 at 10 Hz runs" "$HB" sim --scenario hover --rate 10 --set ARM_MIN_FRAMES=1 --duration 2 --set settle_s=1 --no-db 2>/dev/null
check "hover shorter than its default settle_s runs" "$HB" sim --scenario hover --duration 2 --no-db 2>/dev/null
check "step-roll with the step just before the end runs" "$HB" sim --scenario step-roll --set step_time_s=3.9 --no-db 2>/dev/null
check "--set rpm1=1e-320 (a subnormal) is accepted" "$HB" sim --scenario paper-fig4 --duration 0.1 --set rpm1=1e-320 --no-db 2>/dev/null
sid=$("$HB" sim --scenario paper-fig4 --duration 0.1 --seed 9223372036854775807 --db "$T/seed.db" 2>/dev/null)
check "seed INT64_MAX is stored as itself" [ "$(field "$T/seed.db" "$sid" seed | head -n 1)" = 9223372036854775807 ]
# A speed given in rpm is stored as given: rpm1=3000 goes to rad/s and back, which alone
# gives 3000.0000000000005.
rid=$("$HB" sim --scenario paper-fig4 --duration 0.1 --set rpm1=3000 --set rpm3=1999.9 --db "$T/rpm.db" 2>/dev/null)
"$HB" export "$rid" --db "$T/rpm.db" >"$T/rpm.csv"
check "rpm1=3000 and rpm3=1999.9 are in every row as given" \
  awk -F, 'NR > 1 && ($15 + 0 != 3000 || $16 + 0 != 2010 || $17 + 0 != 1999.9) { bad = 1 }
    END { exit bad || NR < 2 }' "$T/rpm.csv"
# A duration that is not a whole number of steps: what ran is stored, and a note says so.
did=$("$HB" sim --scenario paper-fig4 --duration 0.01 --db "$T/dur.db" 2>/dev/null)
check "--duration 0.01 at 250 Hz: 3 steps stored as 0.012 s" \
  sh -c "[ \"\$('$HB' show $did --db '$T/dur.db' --json | python3 -c 'import json, sys; d = json.load(sys.stdin); print(d[\"duration_s\"], d[\"samples\"])')\" = '0.012 3' ]"
check "and a note says what was asked" sh -c "'$HB' show $did --db '$T/dur.db' --json | grep -q 'duration 0.01 s is not a whole number of steps at 250 Hz: ran 3 steps, 0.012 s'"
check "the motor range message ends cleanly" sh -c "'$HB' sim --scenario motor-step --set motor=7 --no-db 2>&1 | grep -qx 'hilbench: parameter motor=7 out of range (a whole number, 1 to 4)'"
check "list sorts and filters on a link metric name" "$HB" list --db "$DB" --sort frames_lost --filter max_latency_p99_ms=5 >/dev/null
check "--no-db stores nothing" [ "$("$HB" list --db "$DB" | wc -l)" -eq 2 ]

# Board none in real time is paced to the wall clock (0.5 s run: 0.45-1.5 s of wall).
t0=$(date +%s%N)
rid=$("$HB" run --board none --realtime --scenario hover --duration 0.5 --db "$DB" 2>/dev/null)
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
check "run --board none --realtime takes at least the run's duration ($ms ms)" [ "$ms" -ge 450 ]
check "and not much more ($ms ms <= 1500)" [ "$ms" -le 1500 ]
check "and is stored as realtime" [ "$(field "$DB" "$rid" mode)" = realtime ]
summary
