#!/usr/bin/env bash
# bench_sim.sh — a 60 s hover on board none (physics 1 kHz, 250 steps/s: 15,000 steps,
# 60,000 RK4 substeps, 15,000 sample rows) stored in SQLite, as `hilbench sim` runs it.
# Reports, over RUNS runs of the whole process (start, store open, run, writer flush,
# exit), its median, mean and slowest wall time, the run's own wall_s metric and the
# process CPU. Goal: <= 100 ms, for the median and the mean.
#
# HB_BEFORE=/path/to/another/hilbench measures that binary too, run for run in turn
# with this one (each on its own database), so both see the same load: an A/B.
set -u
cd "$(dirname "$0")/../.."
HB=${HB:-$PWD/build/hilbench}
HB_BEFORE=${HB_BEFORE:-}
RUNS=${RUNS:-7}
T=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-bench.XXXXXX")
trap 'rm -rf "$T"' EXIT

bins=("$HB")
[ -n "$HB_BEFORE" ] && bins+=("$HB_BEFORE")
for k in "${!bins[@]}"; do # create each file
  "${bins[$k]}" sim --scenario hover --duration 1 --db "$T/$k.db" >/dev/null 2>&1
done
load=$(cut -d' ' -f1-3 /proc/loadavg)
rows=0
# one K: a run of binary K; appends "process_us cpu_us wall_s_us" to $T/K.runs.
one() {
  local k=$1 hb=${bins[$1]} db=$T/$1.db t0 t1 id
  t0=$(date +%s%N)
  (TIMEFORMAT='%U %S'; { time "$hb" sim --scenario hover --duration 60 --rate 250 --db "$db" \
      2>/dev/null >"$T/id"; } 2>"$T/cpu") || { echo "run failed: $hb"; exit 1; }
  t1=$(date +%s%N)
  id=$(cat "$T/id")
  "$hb" show "$id" --db "$db" >"$T/show"
  rows=$(awk '$1 == "samples" { print $2 }' "$T/show")
  echo "$(( (t1 - t0) / 1000 )) $(awk '{ printf "%d", ($1 + $2) * 1e6 }' "$T/cpu")" \
       "$(awk '$1 == "wall_s" { printf "%d", $2 * 1e6 }' "$T/show")" >>"$T/$k.runs"
}
for i in $(seq 1 "$RUNS"); do
  for k in "${!bins[@]}"; do one "$k" || exit 1; done
done

ms() { awk -v u="$1" 'BEGIN { printf "%.1f", u / 1000 }'; }
col() { awk -v c="$2" '{ print $c }' "$1" | sort -n; }
median() { awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
mean() { awk '{ s += $1 } END { printf "%d", s / NR }'; }
ncols=$(awk '/#define SAMPLE_COLUMNS/,/^$/' server/sample.h | grep -o 'X([a-z0-9_]*)' | wc -l)
echo "sim hover 60 s, board none, 250 steps/s, physics 1 kHz, stored ($rows rows of $ncols doubles), $RUNS runs, load average before: $load"
over=0
for k in "${!bins[@]}"; do
  f=$T/$k.runs
  mp=$(col "$f" 1 | median) mm=$(col "$f" 1 | mean) mx=$(col "$f" 1 | tail -n 1)
  mc=$(col "$f" 2 | median) mw=$(col "$f" 3 | median)
  label=$([ "$k" = 0 ] && echo "$HB" || echo "before: $HB_BEFORE")
  echo "  $label"
  echo "    process wall median $(ms "$mp") ms, mean $(ms "$mm") ms, slowest $(ms "$mx") ms (goal <= 100 ms)"
  echo "    run wall_s median $(ms "$mw") ms; process CPU (all threads) median $(ms "$mc") ms; real-time factor $(awk -v u="$mp" 'BEGIN { printf "%.0f", 60e6 / u }')x"
  [ "$k" = 0 ] && { [ "$mp" -le 100000 ] && [ "$mm" -le 100000 ] || over=1; }
done
# The step loop alone (sensors, flight code, 4 RK4 substeps, metrics), not stored.
loops=()
for i in $(seq 1 "$RUNS"); do
  loops+=($("$HB" sim --scenario hover --duration 600 --no-db 2>&1 >/dev/null |
            sed -n 's/.* in \([0-9.]*\) s wall.*/\1/p' | awk '{ printf "%d", $1 * 1e6 }'))
done
ml=$(printf '%s\n' "${loops[@]}" | sort -n | median)
echo "  step loop alone (hover 600 s, --no-db): $(awk -v u="$ml" 'BEGIN { printf "%.1f ms, %.0f steps/s", u / 1000, 150000 / (u / 1e6) }')"
[ "$over" = 0 ] || { echo "  ABOVE GOAL (median or mean)"; exit 1; }
