#!/usr/bin/env bash
# test_cli_stop.sh — Ctrl-C (SIGINT) or SIGTERM on a running `hilbench sim` stops the
# run cleanly: exit 1, status `aborted` with reason "stopped", every row up to the stop
# committed; and `run` on a board this build cannot drive fails with its reason.
. "$(dirname "$0")/lib.sh"

DB=$T/stop.db
for sig in INT TERM; do
  # A live run (board none in real time): it runs until it is stopped.
  "$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >"$T/out" 2>"$T/err" &
  pid=$!
  CHILDREN=("$pid")
  for _ in $(seq 1 100); do
    sleep 0.05
    n=$("$HB" list --db "$DB" --status running 2>/dev/null | awk 'NR == 2 { print $7 }')
    [ "${n:-0}" -gt 0 ] && break
  done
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
