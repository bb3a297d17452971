#!/usr/bin/env bash
# test_cli_gain_text.sh — a refused flight gain is echoed as typed, not rounded to 6
# digits: ARM_MIN_FRAMES=3.0000001 "is not a whole number" must not read as 3.
. "$(dirname "$0")/lib.sh"

"$HB" sim --scenario hover --set ARM_MIN_FRAMES=3.0000001 --no-db >/dev/null 2>"$T/err"
rc=$?
check "ARM_MIN_FRAMES=3.0000001 is refused (exit $rc)" [ "$rc" -ne 0 ]
check "and echoed as typed ($(cat "$T/err"))" grep -q "ARM_MIN_FRAMES=3.0000001 is not a whole number" "$T/err"
"$HB" sim --scenario hover --set ARM_MIN_FRAMES=1234567.5 --no-db >/dev/null 2>"$T/err"
check "an out-of-range gain is echoed in full ($(cat "$T/err"))" grep -q "ARM_MIN_FRAMES=1234567.5 out of range" "$T/err"
summary
