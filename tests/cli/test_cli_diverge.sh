#!/usr/bin/env bash
# test_cli_diverge.sh — a run whose plant leaves what RK4 can integrate (paper-fig6
# with motors 1 and 4 at 20000 rpm, 2 and 3 stopped: it spins up past one radian per
# physics step at about 0.1 s) is stored `aborted` with the reason, a "plant" event at
# the time it happened, and its samples up to then; sim exits 1. (Airframes that RK4
# cannot integrate at all are refused up front: test_cli_bad_input.sh.)
. "$(dirname "$0")/lib.sh"

DB=$T/div.db
"$HB" sim --scenario paper-fig6 --duration 1 --set rpm1=20000 --set rpm4=20000 \
  --set rpm2=0 --set rpm3=0 --db "$DB" >"$T/id" 2>"$T/err"
rc=$?
check "sim exits 1 for an aborted run (got $rc)" [ "$rc" -eq 1 ]
check "stderr says why" grep -q "the plant diverged at t = 0.09" "$T/err"
"$HB" show "$(cat "$T/id")" --db "$DB" --json >"$T/show.json"
py() { python3 -c "import json, sys; d = json.load(open(sys.argv[1])); $1" "$T/show.json"; }
check "stored aborted" [ "$(py 'print(d["status"])')" = aborted ]
check "reason names the divergence" sh -c "'$HB' show $(cat "$T/id") --db '$DB' | grep -q 'turn per physics step'"
n=$(py 'print(d["samples"])')
check "samples up to it kept ($n of 250)" sh -c "[ '$n' -gt 10 ] && [ '$n' -lt 250 ]"
ev=$(py 'print(",".join("%s@%s" % (e["kind"], e["t_s"]) for e in d["events"] if e["kind"] == "plant"))')
check "a plant event at its time ($ev)" sh -c "echo '$ev' | grep -Eq '^plant@0\.09[0-9]*$'"
rows=$("$HB" export "$(cat "$T/id")" --db "$DB" | tail -n +2 | wc -l)
check "the exported rows are those samples ($rows)" [ "$rows" = "$n" ]
summary
