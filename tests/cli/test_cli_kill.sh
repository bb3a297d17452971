#!/usr/bin/env bash
# test_cli_kill.sh — a long live run (`hilbench run --board none --realtime`) killed
# with SIGKILL mid-run: the next
# process that opens the store marks it `interrupted`, the file passes
# PRAGMA integrity_check, and the committed rows are kept. While the run is alive,
# other processes opening the same store (list, show) never mark it interrupted.
. "$(dirname "$0")/lib.sh"

DB=$T/kill.db
# A live run (board none in real time, 250 rows a second of wall time): it cannot end
# on its own during the test however slow the machine is, and its file stays small.
"$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >"$T/out" 2>"$T/err" &
pid=$!
CHILDREN+=("$pid")

# Wait (bounded) for the row to be running with some committed samples.
id="" samples=0
for _ in $(seq 1 100); do
  sleep 0.1
  line=$("$HB" list --db "$DB" 2>/dev/null | awk 'NR == 2')
  id=$(echo "$line" | awk '{ print $1 }')
  st=$(echo "$line" | awk '{ print $5 }')
  samples=$(echo "$line" | awk '{ print $7 }')
  [ "$st" = running ] && [ "${samples:-0}" -gt 0 ] && break
done
check "the run is running with rows committed (id $id, $samples rows)" [ "${samples:-0}" -gt 0 ]

# Other processes open the store repeatedly while it runs: never interrupted.
live_ok=1
for _ in 1 2 3 4 5; do
  st=$("$HB" show "$id" --db "$DB" | awk '$1 == "status" { print $2 }')
  [ "$st" = running ] || { live_ok=0; echo "status while alive: $st"; }
  "$HB" list --db "$DB" --status interrupted | awk 'NR > 1' | grep -q . && live_ok=0
done
check "a live run is never marked interrupted by other processes" [ "$live_ok" = 1 ]
check "the run is still alive" kill -0 "$pid"

kill -9 "$pid"
wait "$pid" 2>/dev/null
CHILDREN=()

st=$("$HB" show "$id" --db "$DB" | awk '$1 == "status" { print $2 }')
check "after kill -9 the next open marks it interrupted (got $st)" [ "$st" = interrupted ]
rows=$("$HB" show "$id" --db "$DB" | awk '$1 == "samples" { print $2 }')
check "committed rows kept ($rows >= $samples)" [ "${rows:-0}" -ge "${samples:-1}" ]
check "integrity_check ok" [ "$(sqlite3 "$DB" 'PRAGMA integrity_check')" = ok ]
exported=$("$HB" export "$id" --db "$DB" | wc -l)
check "the rows export ($exported lines)" [ "$exported" -eq $((rows + 1)) ]
# The store is usable again: a new run completes.
id2=$("$HB" sim --scenario paper-fig4 --duration 0.2 --db "$DB" 2>/dev/null)
check "a new run after the crash is done" [ "$(field "$DB" "$id2" status)" = done ]
summary
