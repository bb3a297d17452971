#!/usr/bin/env bash
# run-fuzz.sh — runs the codec's libFuzzer target for FUZZ_TIME seconds (`make fuzz`
# sets it, 600 by default), else FUZZ_BRIEF_S (`make test` sets it, 20 by default in
# mk/codec.mk), else 20, from the generated seed corpus and
# the kept regression inputs. Crashing inputs land in build/fuzz/crashes/; keep them
# under tests/fuzz/regressions/ once fixed (test_mavlink_regressions replays them).
# Prints "fuzz: N passed, N failed" last.
set -u
cd "$(dirname "$0")/../.."
time_s=${FUZZ_TIME:-${FUZZ_BRIEF_S:-20}}
bin=build/fuzz/fuzz_mavlink
corpus=build/fuzz/corpus
mkdir -p "$corpus" build/fuzz/crashes
log=$(mktemp)
trap 'rm -f "$log"' EXIT
"$bin" -max_total_time="$time_s" -timeout=5 -rss_limit_mb=1024 -max_len=4096 -print_final_stats=1 \
  -artifact_prefix=build/fuzz/crashes/ "$corpus" build/fuzz/seed tests/fuzz/regressions >"$log" 2>&1
rc=$?
grep -E '^(#[0-9]+ +DONE|Done|stat::number_of_executed_units|stat::peak_rss)' "$log" | sed 's/^/  /'
seeds=$(ls build/fuzz/seed | wc -l)
if [ "$rc" -eq 0 ] && [ "$seeds" -gt 0 ]; then
  echo "fuzz: $(grep -Eo 'Done [0-9]+ runs' "$log") over ${time_s}s, no crash, $seeds seeds"
  echo "fuzz: 1 passed, 0 failed"
  exit 0
fi
tail -n 40 "$log"
echo "fuzz: 0 passed, 1 failed"
exit 1
