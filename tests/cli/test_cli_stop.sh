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

"$HB" run --board tcp:127.0.0.1:9 --props-off --scenario hover --db "$DB" >"$T/out" 2>"$T/err"
rc=$?
check "run on a board that cannot be driven exits non-zero ($rc)" [ "$rc" -ne 0 ]
check "and says why: $(head -c 120 "$T/err")" grep -q '127.0.0.1:9' "$T/err"
summary
