#!/usr/bin/env bash
# test_cli_stop.sh — Ctrl-C (SIGINT), SIGTERM or a hangup (SIGHUP: the terminal
# closed) on a running `hilbench run` stops the run cleanly: exit 1, status `aborted`
# with reason "stopped", every row up to the stop committed; under nohup (SIGHUP
# ignored) a hangup leaves it running; and `run` on a board this build cannot drive
# fails with its reason.
. "$(dirname "$0")/lib.sh"

DB=$T/stop.db
# wait_rows: until the running run has committed rows (at most 5 s).
wait_rows() {
  for _ in $(seq 1 100); do
    sleep 0.05
    n=$("$HB" list --db "$DB" --status running 2>/dev/null | awk 'NR == 2 { print $7 }')
    [ "${n:-0}" -gt 0 ] && break
  done
}
for sig in INT TERM HUP NOHUP; do
  # A live run (board none in real time): it runs until it is stopped.
  if [ $sig = NOHUP ]; then
    nohup "$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >"$T/out" 2>"$T/err" &
  else
    "$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >"$T/out" 2>"$T/err" &
  fi
  pid=$!
  CHILDREN=("$pid")
  wait_rows
  if [ $sig = NOHUP ]; then
    # nohup: the hangup is ignored, as nohup means; then ^C stops it as usual.
    kill -HUP "$pid"
    sleep 0.3
    check "nohup: SIGHUP ignored, still running" kill -0 "$pid"
    check "nohup: still running in the store" \
      [ "$("$HB" list --db "$DB" --status running | awk 'NR > 1' | wc -l)" -eq 1 ]
    sig=INT
  fi
  kill -$sig "$pid"
  wait "$pid"
  rc=$?
  CHILDREN=()
  id=$(cat "$T/out")
  check "SIG$sig: exit 1 (got $rc)" [ "$rc" -eq 1 ]
  check "SIG$sig: prints the id ($id)" [ -n "$id" ]
  check "SIG$sig: status aborted" [ "$(field "$DB" "$id" status)" = aborted ]
  check "SIG$sig: reason stopped" [ "$(field "$DB" "$id" reason)" = stopped ]
  rows=$(field "$DB" "$id" samples)
  check "SIG$sig: rows kept ($rows), all exported" [ "$("$HB" export "$id" --db "$DB" | wc -l)" -eq $((rows + 1)) ]
  check "SIG$sig: wall_s recorded" [ -n "$(metric "$DB" "$id" wall_s)" ]
done
check "integrity_check ok" [ "$(sqlite3 "$DB" 'PRAGMA integrity_check')" = ok ]

# A sim faster than real time waits for the writer's room: a stop while it waits ends
# the run at the step before, no row lost and no "rows not stored" warning (two sims
# on one store make the writer the bottleneck). Three rounds: it was 1 in 3 before.
SDB=$T/sims.db
for round in 1 2 3; do
  "$HB" sim --scenario step-roll --duration 20000 --db "$SDB" >/dev/null 2>"$T/sa" &
  a=$!
  "$HB" sim --scenario step-roll --duration 20000 --db "$SDB" >/dev/null 2>"$T/sb" &
  b=$!
  CHILDREN=("$a" "$b")
  sleep 1.2
  kill -INT "$a" "$b"
  wait "$a" "$b"
  for f in sa sb; do
    id=$(grep -o 'experiment [0-9]*' "$T/$f" | awk '{ print $2 }')
    steps=$(grep -o '[0-9]* steps' "$T/$f" | awk '{ print $1 }')
    check "stopped sim $round/$f: aborted, stopped ($(tail -n 1 "$T/$f"))" grep -q "aborted: .*stopped" "$T/$f"
    check "stopped sim $round/$f: no row reported lost" bash -c '! grep -q "not stored" "$0"' "$T/$f"
    check "stopped sim $round/$f: samples = steps ($steps)" eq "$(field "$SDB" "$id" samples)" "$steps"
    check "stopped sim $round/$f: no rows_dropped metric" eq "$(metric "$SDB" "$id" rows_dropped)" ""
  done
done

"$HB" run --board tcp:127.0.0.1:9 --props-off --scenario hover --db "$DB" >"$T/out" 2>"$T/err"
rc=$?
check "run on a board that cannot be driven exits non-zero ($rc)" [ "$rc" -ne 0 ]
check "and says why: $(head -c 120 "$T/err")" grep -q '127.0.0.1:9' "$T/err"
summary
