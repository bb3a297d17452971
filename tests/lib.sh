# tests/lib.sh — what every shell test shares: a private temp dir removed on exit
# (children left running are killed first), pass/fail counting, the summary line that
# tests/run-tests adds up, and readers of what `hilbench show` stored. An area's own
# lib.sh sets TEST_TAG (the temp dir's name) and sources this; then a test calls
# ok/fail/check and finally `summary`.
set -u
cd "$(dirname "$0")/../.."
HB=${HB:-$PWD/build/hilbench}
T=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-${TEST_TAG:-test}.XXXXXX")
CHILDREN=()
cleanup() {
  for pid in "${CHILDREN[@]}"; do kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; done
  rm -rf "$T"
}
trap cleanup EXIT
PASS=0 FAILED=0
ok() { PASS=$((PASS + 1)); }
fail() { FAILED=$((FAILED + 1)); echo "FAIL $*"; }
# check DESCRIPTION COMMAND...: passes when the command succeeds.
check() { local what=$1; shift; if "$@"; then ok; else fail "$what"; fi; }
summary() { echo "$PASS passed, $FAILED failed"; [ "$FAILED" -eq 0 ]; }
# metric DB ID NAME: a metric or field from `hilbench show ID` text ("  name   value");
# empty if absent.
metric() { "$HB" show "$2" --db "$1" | awk -v k="$3" '$1 == k { print $2; exit }'; }
field() { metric "$@"; }
# awk comparisons: le A B (A <= B), ge, gt; eq compares strings.
le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 <= b + 0) }'; }
ge() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 >= b + 0) }'; }
gt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 > b + 0) }'; }
eq() { [ "$1" = "$2" ]; }
