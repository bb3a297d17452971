#!/usr/bin/env bash
# bench_tcp_link.sh — real-time hover runs over tcp:, where the server has no baud to
# budget by: (1) a TCP-to-serial bridge (socat) in front of the virtual board behind
# its pty (115200 in simavr's UART, ~141 sensor frames a second), at rates below and
# above what it carries; (2) the test peer answering every frame 12 ms late (a board
# slower than the offered 100 Hz), and the peer keeping up. Prints latency, held,
# skipped and lost frames of each run. Not a test: a measurement.
#   tests/integration/bench_tcp_link.sh [CASE ...]
#   (cases: bridge150 bridge100 slow100 peer100; default all)
# DURATION_S (default 10) and RUNS (default 3) from the environment; HB as in lib.sh.
. "$(dirname "$0")/hil_lib.sh"
VB=$PWD/build/hilbench-vboard
FW=$PWD/build/firmware_shim.elf
export HILBENCH_PRIME_S=1
DB=$T/tcp.db
BOARD=$T/board

report() { # CASE RUN ID
  printf '%s run %s: %s p50 %s ms p99 %s ms, held %s, skipped %s, lost %s, misses %s\n' \
    "$1" "$2" "$(field "$DB" "$3" status)" "$(metric "$DB" "$3" latency_p50_ms)" \
    "$(metric "$DB" "$3" latency_p99_ms)" "$(metric "$DB" "$3" held_steps)" \
    "$(metric "$DB" "$3" frames_skipped)" "$(metric "$DB" "$3" frames_lost)" \
    "$(metric "$DB" "$3" deadline_misses)"
  [ "$(field "$DB" "$3" status)" = done ] || { echo "  ($(reason "$DB" "$3"))"; [ -z "${KEEP_SHOW:-}" ] || "$HB" show "$3" --db "$DB" >"$KEEP_SHOW.$3"; }
}
hb_run() { # BOARD RATE: the run's id on stdout
  "$HB" run --db "$DB" --props-off --board "$1" --scenario hover --realtime \
    --rate "$2" --duration "${DURATION_S:-10}" 2>"$T/err" </dev/null
}
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()'; }
listening() { ss -ltnH "sport = :$1" 2>/dev/null | grep -q .; }

bridge_case() { # CASE RATE RUN
  "$VB" --realtime --link "$BOARD" "$FW" >"$T/vb.out" 2>"$T/vb.err" &
  local vb=$! port
  CHILDREN+=($vb)
  for _ in $(seq 100); do [ -s "$T/vb.out" ] && [ -L "$BOARD" ] && break; sleep 0.05; done
  port=$(free_port)
  socat "TCP-LISTEN:$port,bind=127.0.0.1,reuseaddr" "FILE:$BOARD,raw,echo=0" 2>"$T/socat.err" &
  local br=$!
  CHILDREN+=($br)
  for _ in $(seq 100); do listening "$port" && break; sleep 0.02; done
  if ! listening "$port"; then echo "$1 run $3: the bridge did not bind port $port"; else
    report "$1" "$3" "$(hb_run "tcp:127.0.0.1:$port" "$2")"
  fi
  kill "$br" "$vb" 2>/dev/null; wait "$br" "$vb" 2>/dev/null
  rm -f "$BOARD"
}
peer_case() { # CASE RATE RUN [PEER OPTIONS]
  start_peer "${@:4}"
  report "$1" "$3" "$(hb_run "tcp:127.0.0.1:$PEER_PORT" "$2")"
}

for c in ${*:-bridge150 bridge100 slow100 peer100}; do
  for i in $(seq "${RUNS:-3}"); do
    case $c in
      bridge150) bridge_case "$c" 150 "$i" ;;
      bridge100) bridge_case "$c" 100 "$i" ;;
      slow100) peer_case "$c" 100 "$i" --answer-delay-ms 12 ;;
      peer100) peer_case "$c" 100 "$i" ;;
      *) echo "unknown case $c" ;;
    esac
  done
done
echo "0 passed, 0 failed"
