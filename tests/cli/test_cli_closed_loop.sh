#!/usr/bin/env bash
# test_cli_closed_loop.sh — the closed-loop scenarios as a user runs them
# (`hilbench sim`, board none, default gains), judged by the metrics the run stores:
#   hover 20 s, noise on:          rms_error (alt, after 5 s) <= 0.05 m
#   step-roll 10 deg, noise off:   overshoot <= 15 %, settling (2 %) <= 1.5 s
#   step-roll 10 deg, noise on:    |steady_state_error| <= 0.5 deg
#   step-pitch 10 deg:             the same bounds as roll
#   step-yaw 30 deg, noise off:    overshoot <= 20 %, settling <= 3 s; noise on |sse| <= 1 deg
#   step-alt +0.5 m, noise off:    overshoot <= 20 %, settling <= 4 s; noise on |sse| <= 5 cm
#   motor-step 1300 -> 1600 us:    rise time within 20 % of tau ln 9 (first-order motor)
. "$(dirname "$0")/lib.sh"

DB=$T/cl.db
abs() { awk -v a="$1" 'BEGIN { if (a == "") exit 1; print (a < 0 ? -a : a) }'; }
sim() { "$HB" sim --db "$DB" "$@" 2>/dev/null; }

id=$(sim --scenario hover --duration 20)
rms=$(metric "$DB" "$id" rms_error)
check "hover holds altitude: rms $rms m <= 0.05" le "$rms" 0.05

for axis in roll pitch; do
  id=$(sim --scenario step-$axis --no-noise --duration 4)
  os=$(metric "$DB" "$id" overshoot_pct) ts=$(metric "$DB" "$id" settling_time_s)
  check "step-$axis noise off: overshoot $os % <= 15" le "$os" 15
  check "step-$axis noise off: settling $ts s <= 1.5" le "$ts" 1.5
  id=$(sim --scenario step-$axis --duration 4)
  sse=$(abs "$(metric "$DB" "$id" steady_state_error)")
  check "step-$axis noise on: |sse| $sse rad <= 0.5 deg" le "$sse" 0.0087266
done

id=$(sim --scenario step-yaw --no-noise --duration 6)
os=$(metric "$DB" "$id" overshoot_pct) ts=$(metric "$DB" "$id" settling_time_s)
check "step-yaw noise off: overshoot $os % <= 20" le "$os" 20
check "step-yaw noise off: settling $ts s <= 3" le "$ts" 3
id=$(sim --scenario step-yaw --duration 6)
sse=$(abs "$(metric "$DB" "$id" steady_state_error)")
check "step-yaw noise on: |sse| $sse rad <= 1 deg" le "$sse" 0.017453

id=$(sim --scenario step-alt --no-noise --duration 8)
os=$(metric "$DB" "$id" overshoot_pct) ts=$(metric "$DB" "$id" settling_time_s)
check "step-alt noise off: overshoot $os % <= 20" le "$os" 20
check "step-alt noise off: settling $ts s <= 4" le "$ts" 4
id=$(sim --scenario step-alt --duration 8)
sse=$(abs "$(metric "$DB" "$id" steady_state_error)")
check "step-alt noise on: |sse| $sse m <= 0.05" le "$sse" 0.05

tau=$("$HB" airframe show x525 | tr -d '\n ' | grep -o '"motor_tau_s":{"value":[-0-9.e+]*' | grep -o '[-0-9.e+]*$')
id=$(sim --scenario motor-step --rate 1000)
rt=$(metric "$DB" "$id" rise_time_s)
want=$(awk -v t="$tau" 'BEGIN { print t * log(9) }')
check "motor-step rise time $rt s ~ tau ln 9 = $want s" \
  awk -v a="$rt" -v b="$want" 'BEGIN { exit !(a != "" && a > 0.8 * b && a < 1.2 * b) }'
summary
