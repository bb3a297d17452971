#!/usr/bin/env bash
# bench_octave.sh — the baseline the plant benchmark is compared with: the same x525
# equations as a plain RK4 loop in GNU Octave (tests/bench/octave_rk4.m), then
# bench_plant on the same machine right after, and the ratio of the two medians.
# Octave is only needed here, so it is installed here (Debian's octave, without
# recommends) when missing and apt-get can; otherwise the baseline is skipped, said so.
# OCTAVE_STEPS (default 20000) and OCTAVE_RUNS (default 3) size the Octave runs.
set -u
cd "$(dirname "$0")/../.."
if ! command -v octave-cli >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "bench_octave: installing Debian's octave (once; about 120 packages)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends octave >/tmp/bench-octave-apt.log 2>&1 ||
      { echo "bench_octave: apt-get install octave failed (see /tmp/bench-octave-apt.log): skipped"; exit 0; }
  else
    echo "bench_octave: octave-cli not installed and cannot install it here: skipped"
    exit 0
  fi
fi
# Octave 7 prints a harmless "ignoring const execution_exception" at exit: hide it.
line=$(octave-cli --quiet --no-window-system tests/bench/octave_rk4.m "${OCTAVE_STEPS:-20000}" \
       "${OCTAVE_RUNS:-3}" 2>/dev/null | grep 'steps/s')
[ -n "$line" ] || { echo "bench_octave: the Octave run printed no figure"; exit 1; }
echo "$line"
c=$(build/bench/bench_plant 5000000 5 | grep 'steps/s')
echo "$c"
o=$(echo "$line" | sed -E 's/.*: ([0-9.]+) steps\/s.*/\1/')
m=$(echo "$c" | sed -E 's/.*median ([0-9.e+]+) steps\/s.*/\1/')
awk -v o="$o" -v m="$m" 'BEGIN { printf "C plant / Octave plain loop: %.0fx\n", m / o }'
