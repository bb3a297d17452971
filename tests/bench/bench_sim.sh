#!/usr/bin/env bash
# bench_sim.sh — a 60 s hover on board none (physics 1 kHz, 250 steps/s: 15,000 steps,
# 60,000 RK4 substeps, 15,000 sample rows) stored in SQLite, as `hilbench sim` runs it.
# Reports the median over RUNS runs of the whole process's wall time (start, store
# open, run, writer flush, exit) and of the run's own wall_s metric. Goal: <= 100 ms.
set -u
cd "$(dirname "$0")/../.."
HB=${HB:-$PWD/build/hilbench}
RUNS=${RUNS:-7}
T=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-bench.XXXXXX")
trap 'rm -rf "$T"' EXIT
DB=$T/bench.db
"$HB" sim --scenario hover --duration 1 --db "$DB" >/dev/null 2>&1 # create the file
procs=() walls=() cpus=()
load=$(cut -d' ' -f1-3 /proc/loadavg)
for i in $(seq 1 "$RUNS"); do
  t0=$(date +%s%N)
  id=$(TIMEFORMAT='%U %S'; { time "$HB" sim --scenario hover --duration 60 --rate 250 --db "$DB" 2>/dev/null >"$T/id"; } 2>"$T/cpu") || { echo "run failed"; exit 1; }
  t1=$(date +%s%N)
  id=$(cat "$T/id")
  cpus+=($(awk '{ printf "%d", ($1 + $2) * 1e6 }' "$T/cpu"))
  procs+=($(( (t1 - t0) / 1000 )))
  walls+=($("$HB" show "$id" --db "$DB" | awk '$1 == "wall_s" { printf "%d", $2 * 1e6 }'))
  rows=$("$HB" show "$id" --db "$DB" | awk '$1 == "samples" { print $2 }')
done
median() { printf '%s\n' "$@" | sort -n | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
mean() { printf '%s\n' "$@" | awk '{ s += $1 } END { printf "%d", s / NR }'; }
mp=$(median "${procs[@]}") mw=$(median "${walls[@]}") mc=$(median "${cpus[@]}")
mm=$(mean "${procs[@]}") mx=$(printf '%s\n' "${procs[@]}" | sort -n | tail -n 1)
echo "sim hover 60 s, board none, 250 steps/s, physics 1 kHz, stored ($rows rows of $(awk '/#define SAMPLE_COLUMNS/,/^$/' server/sample.h | grep -o 'X([a-z0-9_]*)' | wc -l) doubles):"
echo "  process wall median $(awk -v u="$mp" 'BEGIN { printf "%.1f", u / 1000 }') ms over $RUNS runs (goal <= 100 ms); run wall_s median $(awk -v u="$mw" 'BEGIN { printf "%.1f", u / 1000 }') ms"
# Closing keeps the WAL, and a commit that finds it past 1000 pages checkpoints it: the
# mean and the slowest run carry that share, which the median can hide.
echo "  process wall mean $(awk -v u="$mm" 'BEGIN { printf "%.1f", u / 1000 }') ms, slowest $(awk -v u="$mx" 'BEGIN { printf "%.1f", u / 1000 }') ms"
echo "  process CPU (both threads) median $(awk -v u="$mc" 'BEGIN { printf "%.1f", u / 1000 }') ms; load average before: $load"
echo "  real-time factor $(awk -v u="$mp" 'BEGIN { printf "%.0f", 60e6 / u }')x"
# The step loop alone (sensors, flight code, 4 RK4 substeps, metrics), not stored.
loops=()
for i in $(seq 1 "$RUNS"); do
  loops+=($("$HB" sim --scenario hover --duration 600 --no-db 2>&1 >/dev/null |
            sed -n 's/.* in \([0-9.]*\) s wall.*/\1/p' | awk '{ printf "%d", $1 * 1e6 }'))
done
ml=$(median "${loops[@]}")
echo "  step loop alone (hover 600 s, --no-db): $(awk -v u="$ml" 'BEGIN { printf "%.1f ms, %.0f steps/s", u / 1000, 150000 / (u / 1e6) }')"
awk -v u="$mp" 'BEGIN { exit !(u <= 100000) }' || { echo "  ABOVE GOAL"; exit 1; }
