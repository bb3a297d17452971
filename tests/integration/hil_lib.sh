# tests/integration/hil_lib.sh — shared by the HIL integration tests: a private temp
# dir removed on exit (children killed first), pass/fail counting, the summary line
# tests/run-tests adds up, and helpers to start the test MAVLink peer and read what
# `hilbench show` stored. Source it.
set -u
cd "$(dirname "$0")/../.."
HB=${HB:-$PWD/build/hilbench}
PEER=$PWD/build/tests/hil_peer
T=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-hil.XXXXXX")
CHILDREN=()
cleanup() {
  for pid in "${CHILDREN[@]}"; do kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; done
  rm -rf "$T"
}
trap cleanup EXIT
PASS=0 FAILED=0
ok() { PASS=$((PASS + 1)); }
fail() { FAILED=$((FAILED + 1)); echo "FAIL $*"; }
check() { local what=$1; shift; if "$@"; then ok; else fail "$what"; fi; }
summary() { echo "$PASS passed, $FAILED failed"; [ "$FAILED" -eq 0 ]; }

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

# A metric or field from `hilbench show ID` text ("  name   value").
metric() { "$HB" show "$2" --db "$1" | awk -v k="$3" '$1 == k { print $2; exit }'; }
field() { metric "$@"; }
reason() { "$HB" show "$2" --db "$1" --json | sed -n 's/^  "reason": "\(.*\)",$/\1/p'; }
le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 <= b + 0) }'; }
ge() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 >= b + 0) }'; }
gt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 > b + 0) }'; }
eq() { [ "$1" = "$2" ]; }

# The stored samples without the wall-clock columns (latency_ms, wall_s): what two
# lockstep runs with the same seed must agree on.
rows_sans_wall() {
  "$HB" export "$2" --db "$1" --format csv | awk -F, '
    NR == 1 { for (i = 1; i <= NF; i++) if ($i == "latency_ms" || $i == "wall_s") skip[i] = 1 }
    { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out $i ","; print out }'
}
