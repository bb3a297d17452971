#!/usr/bin/env bash
# test_hil_serial_rt.sh — real-time runs over a serial port at 115200 baud (a socat pty
# bridged to the test peer, whose HIL_PEER_LOG says what the server sent), where the
# link's byte rate is the server's budget (a tcp link has none):
# 1. at the default 100 Hz the unchanged setpoint is refreshed once a second (both of
#    hover's messages: attitude and position target), half a second after it was set:
#    a copy lost to corruption is repaired (a per-period check blocked every refresh
#    on serial and the virtual board: 72 + 47 B > 115 B a period);
# 2. near the link's capacity (140 Hz of its 153) HIL_GPS and HEARTBEAT, which wait a
#    few steps for room rather than push the next sensor frame out, still go at 10 Hz
#    and 1 Hz of frame time: none lost, none waiting more than HIL_EXTRA_WAIT (5) steps.
# 3. a board whose build text says another baud than the spec (a pty to a BAUD=N
#    board): its word is the run's link_baud and budget, with a warning; said late in
#    the set-up, it is taken in as it comes.
# 4. the virtual board behind its pty (serial:PTY, 115200 in the spec, 11 bits a byte
#    in simavr's UART) at 150 Hz, above the link's capacity: the budget follows the
#    rate the answers show, so frames are skipped instead of queued (a 10-bit figure
#    queued them: p50 ~300 ms after a few seconds).
# 5. a board slower than its link (answers 12 ms late): the bound on frames in flight
#    skips the steps it cannot take instead of queueing them in its input.
# 6. a link too slow for real time at all (below ~24 kbaud the frame forced every 40 ms,
#    the GPS, heartbeat and setpoint refresh alone exceed it): refused before arming,
#    a failed run naming the least baud and --lockstep; lockstep at that baud, and
#    real time at 38400, run.
# The figures of 1-3 are the frames' own times, not wall-clock: a loaded machine moves
# none.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/serial.db

# peer_tty: a fresh pty at $T/tty bridged (socat) to the peer on $PEER_PORT.
peer_tty() {
  rm -f "$T/tty"
  socat pty,raw,echo=0,link="$T/tty" "tcp:127.0.0.1:$PEER_PORT" >/dev/null 2>"$T/socat.err" &
  CHILDREN+=($!)
  for _ in $(seq 250); do [ -e "$T/tty" ] && break; sleep 0.02; done
}

# serial_run LOG RATE DURATION: a hover run over a fresh pty to a fresh peer logging
# to LOG; sets ID (not in a command substitution: the children are the test's).
serial_run() {
  HIL_PEER_LOG=$1 start_peer "${@:4}"
  peer_tty
  ID=$("$HB" run --db "$DB" --props-off --board "serial:$T/tty@115200" --scenario hover \
    --realtime --rate "$2" --duration "$3" 2>"$T/err" </dev/null)
}

# armed_report LOG RATE: between the arm and the disarm command, in frame time (a
# message's time is the newest sensor frame's before it, a GPS its own): "name value"
# lines: att and pos (setpoint messages), sp_gap_min_s and sp_gap_max_s (between
# attitude targets), gps, gps_max_gap_s, hb, hb_gap_min_s, hb_gap_max_s.
armed_report() {
  awk '
    function gap(name, t) { if (name in prev) { d = t - prev[name]; if (!(name in mx) || d > mx[name]) mx[name] = d
                                                if (!(name in mn) || d < mn[name]) mn[name] = d }
                            prev[name] = t }
    $1 == "rx" && $2 == 76 && $3 == 400 { armed = ($4 == 1) }
    $1 == "rx" && $2 == 107 { last = $3 }
    armed && $1 == "rx" && $2 == 82 { att++; gap("sp", last) }
    armed && $1 == "rx" && $2 == 84 { pos++ }
    armed && $1 == "rx" && $2 == 113 { gps++; gap("gps", $3) }
    armed && $1 == "rx" && $2 == 0 { hb++; gap("hb", last) }
    END { printf "att %d\npos %d\nsp_gap_min_s %.4f\nsp_gap_max_s %.4f\ngps %d\ngps_max_gap_s %.4f\nhb %d\nhb_gap_min_s %.4f\nhb_gap_max_s %.4f\n",
      att, pos, mn["sp"] / 1e6, mx["sp"] / 1e6, gps, mx["gps"] / 1e6, hb, mn["hb"] / 1e6, mx["hb"] / 1e6 }' "$1"
}
in_range() { awk -v v="$1" -v lo="$2" -v hi="$3" 'BEGIN { exit !(v != "" && v + 0 >= lo && v + 0 <= hi) }'; }

# ---- 1. the setpoint refresh at 100 Hz -----------------------------------------------
serial_run "$T/p100.msgs" 100 4; id=$ID
check "100 Hz over the pty: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "100 Hz: every frame sent ($(metric "$DB" "$id" frames_skipped) skipped)" \
  eq "$(metric "$DB" "$id" frames_skipped)" 0
r=$(armed_report "$T/p100.msgs")
echo "100 Hz: $(tr '\n' ' ' <<<"$r")"
# hover's setpoint never changes: armed, its first copy (before the steps) and then a
# refresh at 0.51, 1.51, 2.51 and 3.51 s of the 4 s
att=$(report_value "$r" att) pos=$(report_value "$r" pos)
check "100 Hz: the setpoint refreshed about once a second ($att attitude targets in 4 s)" in_range "$att" 4 6
check "100 Hz: both messages refreshed ($pos position targets)" eq "$pos" "$att"
check "100 Hz: refreshes a second apart ($(report_value "$r" sp_gap_min_s) .. $(report_value "$r" sp_gap_max_s) s)" \
  in_range "$(report_value "$r" sp_gap_max_s)" 0.95 1.06
check "100 Hz: none sooner" in_range "$(report_value "$r" sp_gap_min_s)" 0.45 1.06

# ---- 2. GPS and heartbeat near the link's capacity -------------------------------------
serial_run "$T/p140.msgs" 140 5; id=$ID
check "140 Hz over the pty: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "140 Hz: below the link's capacity ($(metric "$DB" "$id" link_capacity_hz) Hz)" \
  gt "$(metric "$DB" "$id" link_capacity_hz)" 140
check "140 Hz: every frame sent" eq "$(metric "$DB" "$id" frames_skipped)" 0
r=$(armed_report "$T/p140.msgs")
echo "140 Hz: $(tr '\n' ' ' <<<"$r")"
# 5 s of steps and the few set-up frames after arming: 50 GPS, 5 heartbeats
check "140 Hz: HIL_GPS at 10 Hz of frame time ($(report_value "$r" gps) in 5 s)" \
  in_range "$(report_value "$r" gps)" 49 52
check "140 Hz: no GPS waited more than 5 steps ($(report_value "$r" gps_max_gap_s) s apart at most)" \
  in_range "$(report_value "$r" gps_max_gap_s)" 0.099 "$(awk 'BEGIN { print 0.1 + 5 / 140 + 1e-6 }')"
check "140 Hz: HEARTBEAT at 1 Hz ($(report_value "$r" hb) in 5 s)" in_range "$(report_value "$r" hb)" 4 6
check "140 Hz: heartbeats a second apart ($(report_value "$r" hb_gap_min_s) .. $(report_value "$r" hb_gap_max_s) s)" \
  in_range "$(report_value "$r" hb_gap_max_s)" 0.99 "$(awk 'BEGIN { print 1 + 5 / 140 + 1e-6 }')"
check "140 Hz: none sooner" in_range "$(report_value "$r" hb_gap_min_s)" "$(awk 'BEGIN { print 1 - 5 / 140 - 1e-6 }')" 1.04

# ---- 3. the board's stated baud over the spec's -------------------------------------
start_peer --says-baud 500000
peer_tty
id=$(HILBENCH_PRIME_S=0.2 "$HB" run --db "$DB" --props-off --board "serial:$T/tty@115200" \
  --scenario hover --lockstep --duration 0.3 2>"$T/err" </dev/null)
check "a board saying 500000 baud: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "its link_baud is the board's ($(field "$DB" "$id" link_baud))" eq "$(field "$DB" "$id" link_baud)" 500000
check "its capacity is reckoned at 500000 ($(metric "$DB" "$id" link_capacity_hz) Hz)" \
  gt "$(metric "$DB" "$id" link_capacity_hz)" 600
check "the disagreement is said on stderr" \
  grep -q "warning: the board says its UART runs at 500000 baud, the spec 115200" "$T/err"
# The same said late (its own text at the 30th frame, in the set-up's gains stage),
# and a run that then fails at the arming (never reaching the end, where the baud was
# once first taken in): the row stored as the run began has the board's baud, and
# the warning was said.
start_peer --says-baud 500000 --baud-text-at 30 --refuse-arm
peer_tty
id=$(HILBENCH_PRIME_S=0.2 "$HB" run --db "$DB" --props-off --board "serial:$T/tty@115200" \
  --scenario hover --lockstep --duration 0.3 2>"$T/err" </dev/null)
check "the baud said late, arming refused: failed ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" failed
check "the baud said late: the stored link_baud is the board's ($(field "$DB" "$id" link_baud))" \
  eq "$(field "$DB" "$id" link_baud)" 500000
check "the baud said late: the disagreement is said" \
  grep -q "warning: the board says its UART runs at 500000 baud, the spec 115200" "$T/err"
check "the baud said late: and stored as a warning" \
  grep -q "warning.*the board says its UART runs at 500000 baud" <("$HB" show "$id" --db "$DB")

# ---- 4. a pty-vboard above the link's capacity --------------------------------------
VB=$PWD/build/hilbench-vboard FW=$PWD/build/firmware_shim.elf
rm -f "$T/board"
"$VB" --realtime --link "$T/board" "$FW" >"$T/vb.out" 2>"$T/vb.err" &
CHILDREN+=($!)
for _ in $(seq 100); do [ -s "$T/vb.out" ] && [ -L "$T/board" ] && break; sleep 0.05; done
id=$(HILBENCH_PRIME_S=1 "$HB" run --db "$DB" --props-off --board "serial:$T/board" \
  --scenario hover --realtime --rate 150 --duration 4 2>"$T/err" </dev/null)
p50=$(metric "$DB" "$id" latency_p50_ms)
echo "pty-vboard 150 Hz: p50 $p50 ms p99 $(metric "$DB" "$id" latency_p99_ms) ms, skipped $(metric "$DB" "$id" frames_skipped), measured $(metric "$DB" "$id" link_measured_Bps) B/s"
check "pty-vboard 150 Hz: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "pty-vboard 150 Hz: latency p50 under 50 ms ($p50)" le "$p50" 50
check "pty-vboard 150 Hz: the rate measured is simavr's, not 115200/10 ($(metric "$DB" "$id" link_measured_Bps))" \
  in_range "$(metric "$DB" "$id" link_measured_Bps)" 9500 11000

# ---- 5. a board slower than its link ------------------------------------------------
# It answers each frame 12 ms late (an AVR whose step is longer than a frame's byte
# time, as at 500000 baud): it reads about 80 frames a second of the 100 offered, and
# the queue is in its own input, which the byte model cannot see; the bound on frames
# in flight keeps the latency that of the board (before it: p50 0.3-2 s, frames lost).
serial_run /dev/null 100 4 --answer-delay-ms 12; id=$ID
p50=$(metric "$DB" "$id" latency_p50_ms)
check "a board 12 ms slow at 100 Hz: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "... its latency p50 under 100 ms ($p50)" le "$p50" 100
check "... the steps it cannot take are skipped ($(metric "$DB" "$id" frames_skipped))" \
  gt "$(metric "$DB" "$id" frames_skipped)" 20
check "... and no frame lost ($(metric "$DB" "$id" frames_lost))" le "$(metric "$DB" "$id" frames_lost)" 2

# ---- 6. a link too slow for real time ----------------------------------------------
# slow_run BAUD MODE [PEER OPTIONS]: a short hover run over a fresh pty (which carries
# any rate: the refusal is the server's reckoning from the baud) to a fresh peer whose
# log is $T/slow.msgs; sets ID.
slow_run() {
  HIL_PEER_LOG=$T/slow.msgs start_peer "${@:3}"
  peer_tty
  ID=$(HILBENCH_PRIME_S=0.2 "$HB" run --db "$DB" --props-off --board "serial:$T/tty@$1" \
    --scenario hover "--$2" --duration 0.5 2>"$T/err" </dev/null)
  RC=$?
}
armed_never() { ! grep -q '^rx 76 400 1' "$T/slow.msgs"; }
slow_run 19200 realtime; id=$ID
why=$(reason "$DB" "$id")
check "real time at 19200 baud: failed, exit 1 ($RC: $why)" eq "$(field "$DB" "$id" status)/$RC" failed/1
check "... the reason says why and what to do" \
  grep -q "^the link is too slow for real time: even skipping steps it sends 2365 B/s .* 19200 baud carries 1920: it needs 23650 baud or more (38400); run it --lockstep$" <<<"$why"
check "... said on stderr" grep -q "too slow for real time" "$T/err"
check "... refused before arming (no arm command sent)" armed_never
check "... no step flown" eq "$(field "$DB" "$id" samples)" 0
slow_run 115200 realtime --says-baud 19200; id=$ID
check "a board saying 19200 baud behind a 115200 spec: refused by its word ($(reason "$DB" "$id" | head -c 80))" \
  grep -q "19200 baud carries 1920: it needs" <<<"$(reason "$DB" "$id")"
check "... before arming" armed_never
slow_run 19200 lockstep; id=$ID
check "lockstep at 19200 baud: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
slow_run 38400 realtime; id=$ID
check "real time at 38400 baud: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "... warned that 100 Hz is above its capacity" grep -q "more than the link's 3840 B/s" "$T/err"

summary
