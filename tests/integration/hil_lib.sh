# tests/integration/hil_lib.sh — shared by the HIL integration tests: the common test
# kit (tests/lib.sh), helpers to start the test MAVLink peer, and readers of what
# `hilbench show` and `export` stored. Source it.
TEST_TAG=hil
. "$(dirname "$0")/../lib.sh"
PEER=$PWD/build/tests/hil_peer

# start_peer [PEER OPTIONS]: sets PEER_PORT and PEER_LOG (its stderr, with
# HIL_PEER_DEBUG=1 in the environment) and remembers the pid for cleanup.
start_peer() {
  local out=$T/peer.$RANDOM
  PEER_LOG=$out.log
  "$PEER" "$@" >"$out" 2>"$PEER_LOG" &
  CHILDREN+=($!)
  for _ in $(seq 100); do [ -s "$out" ] && break; sleep 0.02; done
  PEER_PORT=$(head -n 1 "$out")
}

reason() { "$HB" show "$2" --db "$1" --json | sed -n 's/^  "reason": "\(.*\)",$/\1/p'; }

# The stored samples without the wall-clock columns (latency_ms, wall_s): what two
# lockstep runs with the same seed must agree on.
rows_sans_wall() {
  "$HB" export "$2" --db "$1" --format csv | awk -F, '
    NR == 1 { for (i = 1; i <= NF; i++) if ($i == "latency_ms" || $i == "wall_s") skip[i] = 1 }
    { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out $i ","; print out }'
}
