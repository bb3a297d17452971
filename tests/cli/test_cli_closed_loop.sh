#!/usr/bin/env bash
# test_cli_closed_loop.sh — the closed-loop scenarios as a user runs them
# (`hilbench sim`, board none, default gains), judged by the metrics the run stores
# (metrics.h: a step's response is its change from the 0.5 s before the step).
# "noise on" runs use seeds 1-3, all of which must pass.
#   hover 20 s, noise on:          rms_error (alt, after 5 s) <= 0.05 m
#   step-roll 10 deg, noise off:   overshoot <= 15 %, settling (2 %) <= 1.5 s
#   step-roll 10 deg, noise on:    |steady_state_error| <= 0.5 deg
#   step-pitch 10 deg:             the same bounds as roll
#   step-yaw 30 deg, noise off:    overshoot <= 20 %, settling <= 3 s; noise on |sse| <= 1 deg
#   step-alt +0.5 m, noise off:    overshoot <= 20 %, settling <= 4 s; noise on |sse| <= 5 cm
#   motor-step 1300 -> 1600 us:    rise time within 20 % of tau ln 9 (first-order motor)
. "$(dirname "$0")/lib.sh"

DB=$T/cl.db
SEEDS="1 2 3"
abs() { awk -v a="$1" 'BEGIN { if (a == "") exit 1; print (a < 0 ? -a : a) }'; }
sim() { "$HB" sim --db "$DB" "$@" 2>/dev/null; }
show() { echo "  $1: $("$HB" show "$2" --db "$DB" | awk '/^  (rise_time_s|overshoot_pct|settling_time_s|steady_state_error|rms_error) / { printf "%s=%.4g ", $1, $2 }')"; }

for seed in $SEEDS; do
  id=$(sim --scenario hover --duration 20 --seed "$seed")
  show "hover seed $seed" "$id"
  rms=$(metric "$DB" "$id" rms_error)
  check "hover seed $seed holds altitude: rms $rms m <= 0.05" le "$rms" 0.05
done

# step_noise_off SCENARIO DURATION MAX_OVERSHOOT MAX_SETTLING [SIM OPTIONS...]
step_noise_off() {
  local id os ts sc=$1 dur=$2 max_os=$3 max_ts=$4
  shift 4
  id=$(sim --scenario "$sc" --no-noise --duration "$dur" "$@")
  show "$sc noise off $*" "$id"
  os=$(metric "$DB" "$id" overshoot_pct) ts=$(metric "$DB" "$id" settling_time_s)
  check "$sc noise off $*: overshoot $os % <= $max_os" le "$os" "$max_os"
  check "$sc noise off $*: settling $ts s <= $max_ts" le "$ts" "$max_ts"
}
# step_noise_on SCENARIO DURATION MAX_ABS_SSE (in the variable's unit)
step_noise_on() {
  local id sse seed
  for seed in $SEEDS; do
    id=$(sim --scenario "$1" --duration "$2" --seed "$seed")
    show "$1 seed $seed" "$id"
    sse=$(abs "$(metric "$DB" "$id" steady_state_error)")
    check "$1 noise on, seed $seed: |sse| $sse <= $3" le "$sse" "$3"
  done
}

for axis in roll pitch; do
  step_noise_off step-$axis 4 15 1.5
  # paper numbers its motors its own way: flown through the quad X map, the same bounds
  step_noise_off step-$axis 4 15 1.5 --airframe paper
  step_noise_on step-$axis 4 0.0087266   # 0.5 deg
done
step_noise_off step-yaw 6 20 3
step_noise_on step-yaw 6 0.017453         # 1 deg
# Yaw wraps at +-180 deg: the metrics follow it across (the yaw rate limit makes a
# half turn take longer: settling within 3 s), and the error is the wrapped difference.
for deg in 180 170; do
  step_noise_off step-yaw 6 15 3 --set step_deg=$deg
  id=$(sim --scenario step-yaw --no-noise --duration 6 --set step_deg=$deg)
  sse=$(abs "$(metric "$DB" "$id" steady_state_error)")
  check "step-yaw $deg deg noise off: |sse| $sse <= 0.5 deg" le "$sse" 0.0087266
done
step_noise_off step-alt 8 20 4
step_noise_on step-alt 8 0.05

tau=$("$HB" airframe show x525 | tr -d '\n ' | grep -o '"motor_tau_s":{"value":[-0-9.e+]*' | grep -o '[-0-9.e+]*$')
id=$(sim --scenario motor-step --rate 1000)
show motor-step "$id"
rt=$(metric "$DB" "$id" rise_time_s)
want=$(awk -v t="$tau" 'BEGIN { print t * log(9) }')
check "motor-step rise time $rt s ~ tau ln 9 = $want s" \
  awk -v a="$rt" -v b="$want" 'BEGIN { exit !(a != "" && a > 0.8 * b && a < 1.2 * b) }'
summary
