# tests/cli/lib.sh — shared by the CLI test scripts: a private temp dir removed on exit
# (with any child left running), pass/fail counting, and the summary line that
# tests/run-tests adds up. Source it; then call ok/fail/check and finally `summary`.
set -u
cd "$(dirname "$0")/../.."
HB=${HB:-$PWD/build/hilbench}
T=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-cli.XXXXXX")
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
# A metric from `hilbench show ID` text output ("  name   value"); empty if absent.
metric() { "$HB" show "$2" --db "$1" | awk -v k="$3" '$1 == k { print $2 }'; }
# The field of `show` text output ("name value").
field() { "$HB" show "$2" --db "$1" | awk -v k="$3" '$1 == k { print $2 }'; }
# awk comparisons: le A B (A <= B), ge A B
le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 <= b + 0) }'; }
ge() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && a + 0 >= b + 0) }'; }
