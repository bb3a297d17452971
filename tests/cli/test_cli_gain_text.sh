#!/usr/bin/env bash
# test_cli_gain_text.sh — a refused flight gain is echoed as typed, not rounded to 6
# digits: ARM_MIN_FRAMES=3.0000001 "is not a whole number" must not read as 3. So is
# any refused number (a rate, a duration, a scenario parameter): 0.9999999 Hz below the
# 1 Hz minimum must not read as "1 Hz out of range (1 to 10000)".
. "$(dirname "$0")/lib.sh"

"$HB" sim --scenario hover --set ARM_MIN_FRAMES=3.0000001 --no-db >/dev/null 2>"$T/err"
rc=$?
check "ARM_MIN_FRAMES=3.0000001 is refused (exit $rc)" [ "$rc" -ne 0 ]
check "and echoed as typed ($(cat "$T/err"))" grep -q "ARM_MIN_FRAMES=3.0000001 is not a whole number" "$T/err"
"$HB" sim --scenario hover --set ARM_MIN_FRAMES=1234567.5 --no-db >/dev/null 2>"$T/err"
check "an out-of-range gain is echoed in full ($(cat "$T/err"))" grep -q "ARM_MIN_FRAMES=1234567.5 out of range" "$T/err"
# refused_as LINE ARGS...: sim ARGS exits 2 with exactly LINE on stderr.
refused_as() {
  local line=$1; shift
  "$HB" sim "$@" --no-db >/dev/null 2>"$T/err"
  local rc=$?
  check "sim $* is refused (exit $rc)" [ "$rc" -eq 2 ]
  check "and says '$line' ($(cat "$T/err"))" grep -qxF "hilbench: $line" "$T/err"
}
refused_as "rate 0.9999999 Hz out of range (1 to 10000)" --scenario hover --rate 0.9999999
refused_as "rate 10000.000001 Hz out of range (1 to 10000)" --scenario hover --rate 10000.000001
refused_as "duration 86400.00001 s out of range (more than 0, at most 86400)" \
  --scenario hover --duration 86400.00001
refused_as "parameter alt_m=100.0000001 out of range (0.2 to 100 m)" \
  --scenario step-alt --set alt_m=100.0000001
refused_as "flight gain ARM_MIN_FRAMES=10.0000000001 is not a whole number (1 to 16)" \
  --scenario hover --set ARM_MIN_FRAMES=10.0000000001
summary
