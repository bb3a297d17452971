#!/usr/bin/env bash
# test_cli_not_measured.sh — the "not measured: ..." note event a run writes at its end
# (run.c, note_not_measured), read as a user reads it (`hilbench show ID --json`):
#   hover 3 s (its window, from settle_s = 5 s, after the end): only the window note
#     written at the start, no "not measured" note (it would say nothing new);
#   hover 5.5 s: half a second of window: "not measured: steady_state_error";
#   hover 6 s: a whole second of window: no such note;
#   step-yaw with step_time_s exactly 1 s before the end: the note names
#     steady_state_error and step_error (the last second is the step's transient).
. "$(dirname "$0")/lib.sh"

DB=$T/nm.db
sim() { "$HB" sim --db "$DB" --no-noise "$@" 2>/dev/null | tail -1; }
# notes ID: the messages of the run's note events, one a line
notes() {
  "$HB" show "$1" --db "$DB" --json | python3 -c '
import json, sys
for e in json.load(sys.stdin).get("events", []):
    if e.get("kind") == "note":
        print(e.get("message", "").replace("\n", " "))'
}
count() { grep -c -- "$2" <<<"$1"; }

id=$(sim --scenario hover --duration 3)
n=$(notes "$id")
check "hover 3 s: one note, the window's (got: $n)" eq "$(grep -c . <<<"$n")" 1
check "hover 3 s: the window note (got: $n)" eq "$(count "$n" "measured from t = 5 s")" 1
check "hover 3 s: no 'not measured' note (got: $n)" eq "$(count "$n" "^not measured")" 0

id=$(sim --scenario hover --duration 5.5)
n=$(notes "$id")
check "hover 5.5 s: one 'not measured' note (got: $n)" eq "$(count "$n" "^not measured")" 1
check "hover 5.5 s: it names steady_state_error (got: $n)" \
  eq "$(count "$n" "^not measured: steady_state_error: less than a second")" 1
check "hover 5.5 s: not rms_error (got: $n)" eq "$(count "$n" "rms_error")" 0

id=$(sim --scenario hover --duration 6)
n=$(notes "$id")
check "hover 6 s: no 'not measured' note (got: $n)" eq "$(count "$n" "^not measured")" 0

id=$(sim --scenario step-yaw --duration 5 --set step_time_s=4)
n=$(notes "$id")
check "step-yaw, step 1 s before the end: one 'not measured' note (got: $n)" \
  eq "$(count "$n" "^not measured")" 1
check "step-yaw, step 1 s before the end: names steady_state_error, step_error (got: $n)" \
  eq "$(count "$n" "^not measured: .*steady_state_error, step_error: the step at 4 s")" 1
# two samples earlier (250 Hz): a whole second after it, those are measured
id=$(sim --scenario step-yaw --duration 5 --set step_time_s=3.992)
n=$(notes "$id")
check "step-yaw, step 1.008 s before the end: steady_state_error measured (got: $n)" \
  eq "$(count "$n" "steady_state_error")" 0
summary
