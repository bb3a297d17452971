#!/usr/bin/env bash
# test_hil_serial_boot.sh — a serial board is listened to before it is spoken to.
# Opening a real board's USB port resets it, and its bootloader can stay in charge
# while bytes keep arriving: so on a serial: board `run` and `board check` send nothing
# until the board's first heartbeat (up to HIL_BOOT_QUIET_S, 4 s), and stream to a
# board still silent then. A pseudo-terminal held by serial_boot_probe.py stands in for
# the board and records when the first byte came.
. "$(dirname "$0")/hil_lib.sh"
PROBE="python3 $(dirname "$0")/serial_boot_probe.py"
field_of() { python3 -c 'import json,sys; v=json.load(sys.stdin).get(sys.argv[1]); print("" if v is None else v)' "$1"; }

# silent board: nothing for the quiet time, then the stream, then "no heartbeat"
$PROBE --seconds 12 -- "$HB" board check "serial:{PTY}" >"$T/silent.json"
first=$(field_of first_byte_s <"$T/silent.json")
check "silent board: nothing sent for 3.5 s after the open (first byte at ${first:-never} s)" \
  awk -v f="$first" 'BEGIN { exit !(f != "" && f >= 3.5) }'
check "silent board: then the stream, to wake a board that only answers (first byte at $first s)" \
  awk -v f="$first" 'BEGIN { exit !(f != "" && f <= 5.5) }'
check "silent board: board check says no heartbeat" grep -q "heartbeat" <(field_of output <"$T/silent.json")
check "silent board: board check exits non-zero" [ "$(field_of status <"$T/silent.json")" != 0 ]

# a board whose heartbeat comes 1 s after the open: spoken to only after it
$PROBE --seconds 4 --heartbeat-at 1.0 -- "$HB" run --db "$T/boot.db" --props-off \
  --board "serial:{PTY}" --scenario hover --duration 1 >"$T/hb.json"
first=$(field_of first_byte_s <"$T/hb.json")
check "heartbeat at 1 s: nothing sent before it (first byte at ${first:-never} s)" \
  awk -v f="$first" 'BEGIN { exit !(f != "" && f >= 1.0) }'
check "heartbeat at 1 s: the stream starts right after it (first byte at $first s)" \
  awk -v f="$first" 'BEGIN { exit !(f != "" && f < 1.8) }'
# unplugged while it is listened to: a failed run whose reason says so
$PROBE --seconds 10 --close-at 1.0 -- "$HB" run --db "$T/boot.db" --props-off \
  --board "serial:{PTY}" --scenario hover --duration 1 >"$T/gone.json"
id=$(field_of output <"$T/gone.json" | grep -E "^[0-9]+$" | tail -n 1)
why=$("$HB" show "$id" --db "$T/boot.db" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["reason"])')
check "unplugged before its heartbeat: failed" eq "$(field "$T/boot.db" "$id" status)" failed
check "unplugged before its heartbeat: the reason names the device ($why)" \
  grep -qE "unplugged|closed|hung up|no longer" <<<"$why"
summary
