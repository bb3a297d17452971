#!/usr/bin/env bash
# tests/sanitize/stress.sh — a short concurrency stress of `hilbench serve`, meant for
# the sanitizer builds (HB=build-asan/hilbench or build-tsan/hilbench; see
# mk/sanitize.mk), and useful against the normal one.
#
# For STRESS_S seconds (default 30) at once: downsampled samples requests of random
# max_points, CSV/JSON downloads cut off mid-body (curl -m), HEADs, live (SSE) clients
# that connect and drop, POST/stop/DELETE races on one run, bursts of POSTs past the
# queue limit, and runs on the virtual board (the real-time stepping thread and the
# simavr child). Then SIGTERM in the middle of all that. It passes when the server
# exits 0 within 20 s, nothing is left queued or running in the store, the store
# passes PRAGMA integrity_check, and no sanitizer wrote a report (SAN_LOGS).
set -u
TEST_TAG=sanitize
. "$(dirname "$0")/../lib.sh"
. tests/sanitize/env.sh
STRESS_S=${STRESS_S:-30}
PORT=$((20000 + RANDOM % 20000))
BASE=http://127.0.0.1:$PORT
DB=$T/hilbench.db
BOARDS=(--board virtual)
[ -x "$HILBENCH_VBOARD" ] || BOARDS=()

"$HB" serve --listen 127.0.0.1:$PORT --db "$DB" "${BOARDS[@]}" 2>"$T/serve.log" &
SERVER=$!
CHILDREN+=("$SERVER")
for _ in $(seq 100); do curl -fs "$BASE/api/health" >/dev/null && break; sleep 0.1; done
check "the server answers /api/health" curl -fs "$BASE/api/health" -o /dev/null

post() { curl -s -m 5 -H 'Content-Type: application/json' -X POST -d "$2" "$BASE$1"; }
id_of() { sed -n 's/.*"id":\([0-9]*\).*/\1/p'; }

# Rows to read: two short lockstep runs, finished before the stress starts.
SEED=()
for _ in 1 2; do
  SEED+=("$(post /api/experiments '{"scenario":"paper-fig4","board":"none","duration_s":20}' | id_of)")
done
for _ in $(seq 300); do
  st=$(curl -s "$BASE/api/experiments/${SEED[1]}" | sed -n 's/.*"status":"\([a-z]*\)".*/\1/p')
  [ "$st" = done ] && break
  sleep 0.1
done
check "the seed runs finish" [ "${st:-}" = done ]
# A long real-time run whose live view the SSE clients watch.
LIVE=$(post /api/experiments '{"scenario":"hover","board":"none","duration_s":86400,"mode":"realtime"}' | id_of)

END=$((SECONDS + STRESS_S + 3)) # the loops outlive the SIGTERM by a few seconds
loop() { while [ $SECONDS -lt $END ]; do "$@"; done >/dev/null 2>&1; }
samples() {
  local id=${SEED[$((RANDOM % 2))]}
  curl -s -m 5 "$BASE/api/experiments/$id/samples?fields=t_s,alt_m&max_points=$((RANDOM % 3000))" -o /dev/null
}
aborted_download() {
  local id=${SEED[$((RANDOM % 2))]} f=samples.csv
  [ $((RANDOM % 2)) = 0 ] && f=export.json
  curl -s -m 0.$((1 + RANDOM % 4)) "$BASE/api/experiments/$id/$f" -o /dev/null
}
heads() {
  local id=${SEED[$((RANDOM % 2))]}
  curl -s -m 2 -I "$BASE/api/experiments/$id/samples.csv" -o /dev/null
  curl -s -m 2 -I "$BASE/api/experiments/$id/export.json" -o /dev/null
  curl -s -m 2 -I "$BASE/api/experiments/$LIVE/live" -o /dev/null
}
sse() { curl -s -N -m 0.$((2 + RANDOM % 7)) "$BASE/api/experiments/$LIVE/live" -o /dev/null; }
race_one_run() {
  local id
  id=$(post /api/experiments '{"scenario":"hover","board":"none","duration_s":5,"mode":"realtime"}' | id_of)
  [ -n "$id" ] || return
  post "/api/experiments/$id/stop" '{}' >/dev/null &
  curl -s -m 5 -X DELETE -H 'Content-Type: application/json' "$BASE/api/experiments/$id" >/dev/null &
  curl -s -N -m 0.3 "$BASE/api/experiments/$id/live" -o /dev/null &
  post "/api/experiments/$id/stop" '{}' >/dev/null
  wait
  curl -s -m 5 -X DELETE -H 'Content-Type: application/json' "$BASE/api/experiments/$id" >/dev/null
}
queue_burst() {
  local ids=() i
  for i in $(seq 24); do
    post /api/experiments '{"scenario":"paper-fig4","board":"none","duration_s":1}' >"$T/burst.$i" &
  done
  wait
  for i in $(seq 24); do ids+=($(id_of <"$T/burst.$i")); done
  for i in "${ids[@]}"; do post "/api/experiments/$i/stop" '{}' >/dev/null & done
  wait
}
virtual_run() {
  [ ${#BOARDS[@]} -gt 0 ] || { sleep 1; return; }
  local id
  id=$(post /api/experiments '{"scenario":"hover","board":"virtual","duration_s":3}' | id_of)
  sleep 0.$((RANDOM % 9))
  [ -n "$id" ] && curl -s -N -m 0.5 "$BASE/api/experiments/$id/live" -o /dev/null
  [ -n "$id" ] && post "/api/experiments/$id/stop" '{}' >/dev/null
}

PIDS=()
for w in samples samples samples aborted_download aborted_download heads sse sse \
         race_one_run queue_burst virtual_run; do
  loop "$w" & PIDS+=($!)
done
sleep "$STRESS_S"
# SIGTERM with everything still going.
kill -TERM "$SERVER"
rc=124
for _ in $(seq 200); do
  if ! kill -0 "$SERVER" 2>/dev/null; then wait "$SERVER"; rc=$?; break; fi
  sleep 0.1
done
for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null; done
check "SIGTERM: the server exits 0 within 20 s (rc $rc)" [ "$rc" = 0 ]
check "it says it stopped" grep -q "hilbench serve: stopped" "$T/serve.log"
left=$(sqlite3 "$DB" "SELECT count(*) FROM experiments WHERE status IN ('queued','running')")
check "no run is left queued or running ($left)" [ "$left" = 0 ]
ic=$(sqlite3 "$DB" "PRAGMA integrity_check")
check "the store passes integrity_check ($ic)" [ "$ic" = ok ]
n=$(sqlite3 "$DB" "SELECT count(*) FROM experiments")
check "runs were made ($n)" [ "${n:-0}" -gt 10 ]
reports=$(ls "$SAN_LOGS" 2>/dev/null | wc -l)
check "no sanitizer report in $SAN_LOGS ($reports)" [ "$reports" = 0 ]
if [ "$reports" != 0 ]; then grep -h -A12 -E "^(WARNING|ERROR|SUMMARY)|runtime error" "$SAN_LOGS"/* | head -80; fi
if [ "$FAILED" != 0 ]; then tail -20 "$T/serve.log"; fi
summary
