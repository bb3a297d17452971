#!/usr/bin/env bash
# bench_mavlink_avr.sh — flash and SRAM the codec adds to an ATmega2560 image.
#
# Compares avr-size of build/avr/codec_probe.elf (a minimal main that encodes every
# message and runs a parser, avr-gcc -Os) with the same main without the codec, and
# lists the codec's largest symbols. Fails if the codec needs more than 6 KB of flash,
# or its parser and send buffer more than 300 B of SRAM; the last line counts those two
# checks ("N passed, N failed"), so make test runs it too.
set -u
cd "$(dirname "$0")/../.."
with=build/avr/codec_probe.elf base=build/avr/codec_probe_base.elf
for f in "$with" "$base"; do
  [ -f "$f" ] || { echo "missing $f (make bench builds it)"; exit 1; }
done
size_of() { avr-size -A "$1" | awk -v s="$2" '$1 == s { print $2 }'; }
text=$(( $(size_of "$with" .text) - $(size_of "$base" .text) ))
data=$(( $(size_of "$with" .data) - $(size_of "$base" .data) ))
bss=$(( $(size_of "$with" .bss) - $(size_of "$base" .bss) ))
flash=$((text + data)) ram=$((data + bss))
sym() { avr-nm -S -t d "$with" | awk -v n="$1" '$4 == n { print $2 + 0 }'; }
echo "codec AVR flash: $flash bytes (text $text + data $data), limit 6144"
echo "codec AVR SRAM: $ram bytes with the probe's message buffer (data $data + bss $bss):" \
     "parser $(sym parser) B, frame buffer $(sym frame_buf) B, message union $(sym msg) B"
echo "largest codec symbols (flash):"
avr-nm -S --size-sort -t d "$with" | awk '$3 ~ /[tTrR]/ { printf "  %5d %s\n", $2, $4 }' | tail -n 8
pass=0 fail=0
if [ "$flash" -le 6144 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL flash $flash > 6144"; fi
state=$(( $(sym parser) + $(sym frame_buf) ))
if [ "$state" -le 300 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL parser + buffer $state > 300"; fi
echo "avr-size: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
