#!/usr/bin/env bash
# bench_pty_vboard.sh — real-time hover runs on the virtual board reached through its
# pty (serial:PTY, the way a user would point the server at `hilbench-vboard
# --realtime --link PATH`), where the server's link budget is its own model of the
# serial link (simavr times a byte as 11 bits; the spec says 115200): prints the
# latency, held and skipped figures of each run. Not a test: a measurement.
#   tests/integration/bench_pty_vboard.sh [RATE_HZ ...]   (default 100 150)
# DURATION_S (default 10) and RUNS (default 3) from the environment; HB as in lib.sh.
. "$(dirname "$0")/hil_lib.sh"
VB=$PWD/build/hilbench-vboard
FW=$PWD/build/firmware_shim.elf
export HILBENCH_PRIME_S=1
DB=$T/pty.db
BOARD=$T/board
rates=${*:-100 150}
for rate in $rates; do
  for i in $(seq "${RUNS:-3}"); do
    "$VB" --realtime --link "$BOARD" "$FW" >"$T/vb.out" 2>"$T/vb.err" &
    vb=$!
    CHILDREN+=($vb)
    for _ in $(seq 100); do [ -s "$T/vb.out" ] && [ -L "$BOARD" ] && break; sleep 0.05; done
    id=$("$HB" run --db "$DB" --props-off --board "serial:$BOARD" --scenario hover --realtime \
      --rate "$rate" --duration "${DURATION_S:-10}" 2>"$T/err" </dev/null)
    printf '%s Hz run %s: %s p50 %s ms p99 %s ms, held %s, skipped %s, lost %s, capacity %s Hz, measured %s B/s\n' \
      "$rate" "$i" "$(field "$DB" "$id" status)" "$(metric "$DB" "$id" latency_p50_ms)" \
      "$(metric "$DB" "$id" latency_p99_ms)" "$(metric "$DB" "$id" held_steps)" \
      "$(metric "$DB" "$id" frames_skipped)" "$(metric "$DB" "$id" frames_lost)" \
      "$(metric "$DB" "$id" link_capacity_hz)" "$(metric "$DB" "$id" link_measured_Bps)"
    [ "$(field "$DB" "$id" status)" = done ] || echo "  ($(reason "$DB" "$id"))"
    kill "$vb" 2>/dev/null; wait "$vb" 2>/dev/null
    rm -f "$BOARD"
  done
done
echo "0 passed, 0 failed"
