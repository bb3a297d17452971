#!/usr/bin/env bash
# test_hil_prime_env.sh — HILBENCH_PRIME_S (a board run's priming, for quick tests) takes
# only a plain decimal of seconds, more than 0 and at most 3600: anything else (text,
# nan, hex, a negative, 0, 1e308) is ignored with one warning on stderr, and the run
# primes for its default (10 s of frames in lockstep), recorded without prime_s_from.
# A good value is taken and recorded as coming from the variable.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/prime.db
not_grep() { ! grep -q -- "$1" "$2"; }
run_with() {
  start_peer
  HILBENCH_PRIME_S=$1 "$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" \
    --scenario hover --lockstep --duration 0.5 2>"$T/err"
}

for bad in abc nan -1 0 0x10 1e308 ' 2' 2s; do
  id=$(run_with "$bad")
  rc=$?
  "$HB" show "$id" --db "$DB" --json >"$T/show"
  check "HILBENCH_PRIME_S='$bad': the run still runs (exit $rc)" [ "$rc" -eq 0 ]
  check "HILBENCH_PRIME_S='$bad': warned as ignored ($(grep -c warning "$T/err") warning lines)" \
    [ "$(grep -c "^hilbench: warning: HILBENCH_PRIME_S='$bad' is not a number of seconds, more than 0 and at most 3600: ignored$" "$T/err")" -eq 1 ]
  check "HILBENCH_PRIME_S='$bad': the default 10 s priming" grep -q '"prime_s": 10.0' "$T/show"
  check "HILBENCH_PRIME_S='$bad': not said to come from it" not_grep prime_s_from "$T/show"
done

id=$(run_with 0.5)
"$HB" show "$id" --db "$DB" --json >"$T/show"
check "HILBENCH_PRIME_S=0.5: taken" grep -q '"prime_s": 0.5' "$T/show"
check "HILBENCH_PRIME_S=0.5: said to come from it" grep -q '"prime_s_from": "HILBENCH_PRIME_S"' "$T/show"
check "HILBENCH_PRIME_S=0.5: no warning" not_grep warning "$T/err"
summary
