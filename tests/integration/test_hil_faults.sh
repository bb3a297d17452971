#!/usr/bin/env bash
# test_hil_faults.sh — the HIL runner's set-up and board faults against the test peer
# (tcp:): a board that stops answering during the set-up fails the run within seconds
# ("board silent during set-up"), lockstep and real time, and is sent a disarm; a
# parameter the board clamps or ignores fails the run with the read-back's words;
# `board check` asks a board for its build id when it does not say it unasked; the
# "no heartbeat" advice for a tcp board speaks of the bridge; a board that rounds what
# it stores confirms the values asked (recorded as it holds them); a parameter list
# that stops short or comes slowly; a board that reboots mid-run ends the run saying so; a real-time run
# without SCHED_FIFO/mlockall says so as its thread starts, not at the end; motor-step
# values a board's motor test cannot do are refused before anything is stored, a
# motor test the board refuses fails the run with its reason, and a run longer than
# the firmware's 600 s motor test keeps its motor running; HIL_GPS goes at 10 Hz at
# a rate that 10 does not divide (25 Hz); a stop during the set-up says so (and its
# wall time); `run` on a terminal says what the set-up is doing, and an abort mid-run
# goes on a line of its own, not after the progress bar.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/faults.db
run() { "$HB" run --db "$DB" --props-off "$@" 2>"$T/err"; }
now_ms() { date +%s%3N; }
not_grep() { ! grep -q "$1" "$2"; }
events() { "$HB" show "$1" --db "$DB" | sed -n '/^events:/,$p'; }

# ---- a board that goes silent during the set-up ------------------------------------
# Frozen after 300 frames, in the middle of the 10 s priming (1000 frames): without
# the check each unanswered frame waited its 250 ms and the next went out (minutes).
export HIL_PEER_LOG=$T/freeze.log
start_peer --freeze-after 300
unset HIL_PEER_LOG
t0=$(now_ms)
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 2)
rc=$? dt=$(($(now_ms) - t0))
check "frozen in set-up (lockstep): exits 1" [ "$rc" -eq 1 ]
check "frozen in set-up (lockstep): failed" eq "$(field "$DB" "$id" status)" failed
check "frozen in set-up (lockstep): the reason ($(reason "$DB" "$id"))" \
  grep -q "^board silent during set-up (priming its estimator.*): no answer to a sensor frame for 2 s" <<<"$(reason "$DB" "$id")"
check "frozen in set-up (lockstep): over within 5 s (${dt} ms)" le "$dt" 5000
frozen_at=$(awk '$1 == "rx" && $2 == 107 { n++ } n == 300 { print NR; exit }' "$T/freeze.log")
check "frozen in set-up: a disarm sent after the board froze" \
  awk -v from="$frozen_at" 'NR > from && $1 == "rx" && $2 == 76 && $3 == 400 && $4 == 0 { f = 1 } END { exit !f }' "$T/freeze.log"

# Real time, a long priming (300 s): silent is noticed just as soon.
start_peer --freeze-after 100
t0=$(now_ms)
id=$(HILBENCH_PRIME_S=300 run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --duration 2)
dt=$(($(now_ms) - t0))
check "frozen in set-up (real time): failed" eq "$(field "$DB" "$id" status)" failed
check "frozen in set-up (real time): board silent" grep -q "^board silent during set-up" <<<"$(reason "$DB" "$id")"
check "frozen in set-up (real time): over within 5 s (${dt} ms)" le "$dt" 5000

# Frozen while the gains are set (the list and the first PARAM_SET come at frames 1, 2).
start_peer --freeze-after 2
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 2)
check "frozen while its gains are set: board silent, and says when ($(reason "$DB" "$id"))" \
  grep -q "^board silent during set-up (reading and setting its gains)" <<<"$(reason "$DB" "$id")"

# A board that answers, but slowly (20 ms a frame: the 10 s priming would take 20 s):
# the set-up's wall-time limit (HILBENCH_SETUP_MAX_S for the test; by default 60 s
# plus three times the priming) fails it.
start_peer --answer-delay-ms 20
t0=$(now_ms)
id=$(HILBENCH_SETUP_MAX_S=2 run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 2)
dt=$(($(now_ms) - t0))
check "a slow set-up: failed" eq "$(field "$DB" "$id" status)" failed
check "a slow set-up: the reason ($(reason "$DB" "$id"))" grep -q "^the set-up took more than 2 s (priming" <<<"$(reason "$DB" "$id")"
check "a slow set-up: over within 4 s (${dt} ms)" le "$dt" 4000

# ---- the parameter read-back ---------------------------------------------------------
export HILBENCH_PRIME_S=1
start_peer --clamp-param ATC_RAT_RLL_P
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set ATC_RAT_RLL_P=0.2)
check "a clamped gain: exits 1" [ $? -eq 1 ]
check "a clamped gain: failed" eq "$(field "$DB" "$id" status)" failed
check "a clamped gain: the reason names both values ($(reason "$DB" "$id"))" \
  grep -q "^the board kept ATC_RAT_RLL_P = 0.1, not 0.2 as asked" <<<"$(reason "$DB" "$id")"
start_peer --ignore-param ATC_RAT_RLL_P
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set ATC_RAT_RLL_P=0.2)
check "an ignored gain: failed" eq "$(field "$DB" "$id" status)" failed
check "an ignored gain: not confirmed ($(reason "$DB" "$id"))" \
  grep -q "^the board did not confirm ATC_RAT_RLL_P = 0.2" <<<"$(reason "$DB" "$id")"
start_peer --stale-param ATC_RAT_RLL_P
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set ATC_RAT_RLL_P=0.2)
check "a stale PARAM_VALUE before the reply: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
check "a stale PARAM_VALUE before the reply: the confirmed gain is the one asked" \
  grep -q '"ATC_RAT_RLL_P": 0.2000000029' <<<"$("$HB" show "$id" --db "$DB" --json)"
start_peer --clamp-param ATC_RAT_PIT_P
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set ATC_RAT_RLL_P=0.2)
check "a clamp on a gain the run leaves alone: done" eq "$(field "$DB" "$id" status)" done

# A board that stores what it is sent with its own rounding (--rounding: a float a ULP
# away from the value asked, the PWM and timeout parameters as integers, INT16): its
# read-backs confirm, and the provenance holds the values as the board confirmed them;
# a fraction asked of an integer parameter, or a clamped value, still fails.
gain() { "$HB" show "$1" --db "$DB" --json | python3 -c 'import json, sys
g = json.load(sys.stdin)["provenance"]["gains"]
print(g.get(sys.argv[1], "absent"))' "$2"; }
board_value() { awk -v n="$2" '$1 == "tx" && $2 == 22 && $3 == n { v = $4 } END { print v }' "$1"; }
# same_float A B: A and B are one float32 (and, with a third argument, not that one)
same_float() { python3 -c 'import struct, sys
f = lambda x: struct.unpack("<f", struct.pack("<f", float(x)))[0]
sys.exit(not (f(sys.argv[1]) == f(sys.argv[2]) and (len(sys.argv) < 4 or f(sys.argv[1]) != f(sys.argv[3]))))' "$@"; }
export HIL_PEER_LOG=$T/round.log
start_peer --rounding
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 \
  --set ATC_RAT_RLL_P=0.2 --set MOT_PWM_MIN=1150 --set FS_TIMEOUT_MS=200)
check "a board that rounds: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
held=$(board_value "$T/round.log" ATC_RAT_RLL_P)
check "a board that rounds: it holds ATC_RAT_RLL_P a ULP off 0.2 ($held)" same_float "$held" "$held" 0.2
check "a board that rounds: the provenance has the board's value ($(gain "$id" ATC_RAT_RLL_P))" \
  same_float "$(gain "$id" ATC_RAT_RLL_P)" "$held"
check "a board that rounds: COMPASS_DEC as it confirmed it too" \
  same_float "$(gain "$id" COMPASS_DEC)" "$(board_value "$T/round.log" COMPASS_DEC)"
check "a board that rounds: integer MOT_PWM_MIN 1150 ($(gain "$id" MOT_PWM_MIN))" eq "$(gain "$id" MOT_PWM_MIN)" 1150.0
check "a board that rounds: integer FS_TIMEOUT_MS 200 ($(gain "$id" FS_TIMEOUT_MS))" eq "$(gain "$id" FS_TIMEOUT_MS)" 200.0
check "a board that rounds: said INT16 for them" grep -q '^tx 22 MOT_PWM_MIN 1150 4$' "$T/round.log"
check "a board that rounds: each gain set once" eq "$(grep -c '^rx 23 ATC_RAT_RLL_P ' "$T/round.log")" 1
start_peer --rounding
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set MOT_PWM_MIN=1150.4)
check "a fraction of an integer parameter: failed" eq "$(field "$DB" "$id" status)" failed
check "a fraction of an integer parameter: says why ($(reason "$DB" "$id"))" \
  grep -q "^the board kept MOT_PWM_MIN = 1150, not 1150.4 as asked (an integer parameter on the board" <<<"$(reason "$DB" "$id")"
start_peer --rounding --clamp-param ATC_RAT_RLL_P
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set ATC_RAT_RLL_P=0.2)
check "a board that rounds and clamps: failed ($(reason "$DB" "$id"))" \
  grep -q "^the board kept ATC_RAT_RLL_P = 0.1, not 0.2 as asked" <<<"$(reason "$DB" "$id")"

# ---- the parameter list --------------------------------------------------------------
# What a board that lists at once gets: one request, the gains that differ set.
export HIL_PEER_LOG=$T/list.log
start_peer
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "a whole list: done" eq "$(field "$DB" "$id" status)" done
listed=$(awk '$1 == "rx" && $2 == 23 { exit } $1 == "tx" && $2 == 22 { print $3 }' "$T/list.log")
sets=$(grep -c '^rx 23 ' "$T/list.log")
check "a whole list: $(wc -l <<<"$listed") values, asked once" eq "$(grep -c '^rx 21$' "$T/list.log")" 1
# A list that stops short (its last 3 entries, the last index among them, never come):
# it is asked again, then what is missing is set and read back one by one.
export HIL_PEER_LOG=$T/short.log
start_peer --list-drop-tail 3
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "a list short of its tail: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
check "a list short of its tail: asked again ($(grep -c '^rx 21$' "$T/short.log") requests)" \
  ge "$(grep -c '^rx 21$' "$T/short.log")" 2
for name in $(tail -n 3 <<<"$listed"); do
  check "a list short of its tail: $name set one by one, and read back" \
    awk -v n="$name" '$1 == "rx" && $2 == 23 && $3 == n { set = 1 } set && $1 == "tx" && $2 == 22 && $3 == n { ok = 1 }
      END { exit !ok }' "$T/short.log"
done
# (the trims among them the level calibration sets again; the last is as confirmed)
last=$(tail -n 1 <<<"$listed")
check "a list short of its tail: $last in the provenance as confirmed ($(gain "$id" "$last"))" \
  same_float "$(gain "$id" "$last")" "$(board_value "$T/short.log" "$last")"
check "a list short of its tail: 3 PARAM_SETs more than a whole list" \
  eq "$(grep -c '^rx 23 ' "$T/short.log")" "$((sets + 3))"
# ...and one of the missing ones it does not answer either: the run fails, naming it.
start_peer --list-drop-tail 1 --ignore-param "$last"
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "a list short of $last, which it never confirms: failed" eq "$(field "$DB" "$id" status)" failed
check "a list short of $last, which it never confirms: names it ($(reason "$DB" "$id"))" \
  grep -q "^the board did not confirm $last = " <<<"$(reason "$DB" "$id")"
# A board that lists slowly (a value every 40 frames, longer than the 25 frames of
# quiet that end a list otherwise): waited for at its pace, not asked again (each
# request restarted its list), and only what differs set, as for a whole list.
export HIL_PEER_LOG=$T/slow.log
start_peer --list-every 40
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "a slow list: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
check "a slow list: asked once ($(grep -c '^rx 21$' "$T/slow.log"))" eq "$(grep -c '^rx 21$' "$T/slow.log")" 1
check "a slow list: all of it came before the first PARAM_SET" eq \
  "$(awk '$1 == "rx" && $2 == 23 { exit } $1 == "tx" && $2 == 22 { print $3 }' "$T/slow.log")" "$listed"
check "a slow list: as many PARAM_SETs as a whole list ($(grep -c '^rx 23 ' "$T/slow.log"), $sets)" \
  eq "$(grep -c '^rx 23 ' "$T/slow.log")" "$sets"

# ---- a board that reboots during the run ---------------------------------------------
# At its 350th frame (some 2 s into a 3 s run) it boots again, as another build: the
# run ends there saying so (it is disarmed, on its power-on gains), its rows kept; the
# set-up's build id stays the run's, the other one beside it, and its text an event
# at its time.
for mode in lockstep realtime; do
  start_peer --reboot-at 350 --reboot-build "hilbench-peer 1.1 build other"
  id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --$mode --duration 3)
  check "a reboot mid-run ($mode): aborted" eq "$(field "$DB" "$id" status)" aborted
  check "a reboot mid-run ($mode): says so ($(reason "$DB" "$id"))" \
    grep -q '^the board rebooted during the run at t = [0-9.]* s (it said \\"hilbench-peer 1.1 build other\\" unasked): it came back disarmed' <<<"$(reason "$DB" "$id")"
  prov=$("$HB" show "$id" --db "$DB" --json | python3 -c 'import json, sys
o = json.load(sys.stdin)
p = o["provenance"]
print(p["firmware_build"], "|", p.get("firmware_build_after_reboot"), "|",
      [e["t_s"] for e in o["events"] if e["kind"] == "board" and "1.1 build other" in e["message"]])')
  check "a reboot mid-run ($mode): the set-up's build id kept, the other beside it ($prov)" \
    grep -q '^hilbench-peer 1.0 build test | hilbench-peer 1.1 build other | \[[0-9.]*\]$' <<<"$prov"
  rows=$("$HB" export "$id" --db "$DB" --format csv | wc -l)
  check "a reboot mid-run ($mode): the rows before it kept ($rows)" gt "$rows" 50
done
start_peer --reboot-at 350
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "a reboot into the same build: says so ($(reason "$DB" "$id"))" \
  grep -q '^the board rebooted during the run at t = [0-9.]* s (it said \\"hilbench-peer 1.0 build test\\" unasked)' <<<"$(reason "$DB" "$id")"
check "a reboot into the same build: no second build id" not_grep firmware_build_after_reboot <("$HB" show "$id" --db "$DB" --json)
start_peer --reboot-at 150
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step --lockstep --duration 3)
check "a reboot during a motor test (open loop): aborted, saying so ($(reason "$DB" "$id"))" \
  grep -q '^the board rebooted during the run' <<<"$(reason "$DB" "$id")"
# The build text said again with no reboot behind it (firmware_shim says it after 3 s
# without a server heartbeat: lost on a corrupted link): the run flies on, done, with
# a note; closed and open loop.
for scenario in hover motor-step; do
  start_peer --build-again-at 300
  id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario $scenario --lockstep --duration 3)
  check "the build text again, no reboot ($scenario): done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
  check "the build text again, no reboot ($scenario): a note says so" \
    grep -q "note.*the board said its build id again during the run, unasked (1 time, the last at t = " <(events "$id")
done
# A text that merely has "build" in it is no build id: the run flies on, with no note.
start_peer --say-at 300 "prearm: rebuild the EKF"
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "a text with \"build\" in it: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
check "a text with \"build\" in it: stored" grep -q "board.*prearm: rebuild the EKF" <(events "$id")
check "a text with \"build\" in it: no note" not_grep "said its build id again" <(events "$id")
# ...and a board that flew on after it, then disarmed without a word, disarmed: no reboot.
start_peer --build-again-at 300 --disarm-after 350
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "the build text again, then a silent disarm later: disarmed itself ($(reason "$DB" "$id"))" \
  grep -q '^the board disarmed itself' <<<"$(reason "$DB" "$id")"
unset HILBENCH_PRIME_S

# ---- board check asks for the build id -----------------------------------------------
start_peer --build-when-asked
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out"
check "board check on a board that says its build only when asked: OK" grep -q "board OK" "$T/out"
check "board check asked for the build id ($(grep build "$T/out"))" \
  grep -q "firmware build: hilbench-peer 1.0 build test" "$T/out"

# ---- no heartbeat through a tcp bridge: advice about the bridge ----------------------
start_peer --no-heartbeat
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out"
check "board check, no heartbeat over tcp: speaks of the bridge" grep -q "the bridge accepted the connection" "$T/out"
check "board check, no heartbeat over tcp: the reset on connect" grep -q "resets the board" "$T/out"
start_peer --no-heartbeat
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "run, no heartbeat over tcp: the reason speaks of the bridge" grep -q "is the bridge connected to a board" <<<"$(reason "$DB" "$id")"

# ---- text instead of MAVLink (a console, another firmware, a wrong baud rate) ---------
# The run's reason tells it apart from silence, as board check does.
gport=$((20000 + RANDOM % 20000))
socat TCP-LISTEN:$gport,bind=127.0.0.1,reuseaddr,fork SYSTEM:'yes AT+GARBAGE | head -c 200000; sleep 10' 2>/dev/null &
garbage=$!
CHILDREN+=($garbage)
for _ in $(seq 50); do (exec 3<>/dev/tcp/127.0.0.1/$gport) 2>/dev/null && break; sleep 0.05; done
id=$(run --board "tcp:127.0.0.1:$gport" --scenario hover --lockstep --duration 1)
check "run on a board sending text: failed" eq "$(field "$DB" "$id" status)" failed
check "run on a board sending text: the reason says no frame parses ($(reason "$DB" "$id"))" \
  grep -q "no heartbeat from .*: bytes came but no MAVLink frame parses: wrong baud rate" <<<"$(reason "$DB" "$id")"
pkill -P "$garbage" 2>/dev/null; kill "$garbage" 2>/dev/null

# ---- motor-step on a board -------------------------------------------------------------
before=$("$HB" list --db "$DB" | wc -l)
for bad in others_us=1200 from_us=900 to_us=1950; do
  "$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:1" --scenario motor-step --set "$bad" >/dev/null 2>"$T/err"
  check "motor-step $bad on a board: exits 2" [ $? -eq 2 ]
  check "motor-step $bad on a board: says why ($(cat "$T/err"))" grep -q "cannot run on board tcp:127.0.0.1:1" "$T/err"
done
check "motor-step refused values stored nothing" eq "$("$HB" list --db "$DB" | wc -l)" "$before"
"$HB" sim --db "$DB" --scenario motor-step --set others_us=1200 >/dev/null 2>&1
check "motor-step others_us=1200 on board none: still runs" [ $? -eq 0 ]
start_peer --refuse-motor-test
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step)
check "a refused motor test: exits 1" [ $? -eq 1 ]
check "a refused motor test: failed" eq "$(field "$DB" "$id" status)" failed
check "a refused motor test: the board's reason ($(reason "$DB" "$id"))" \
  grep -q "^the board refused the motor test: denied (it said: motor test refused: peer told to)" <<<"$(reason "$DB" "$id")"
# 700 s at 50 Hz (lockstep, ~2 s here): the test (at most 600 s on the board) is
# renewed, so the motor still runs at to_us at the end.
export HIL_PEER_LOG=$T/motor.log
start_peer
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step --rate 50 --duration 700 --set step_time_s=50)
check "700 s motor-step: done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
late=$("$HB" export "$id" --db "$DB" --format csv | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "pwm1_us") c = i; if ($i == "t_s") t = i }; next }
  $t + 0 > 660 && $c != 1600 { n++ } END { print n + 0 }')
check "700 s motor-step: the motor still at to_us after 660 s ($late rows not)" eq "$late" 0
check "700 s motor-step: the test renewed" ge "$(grep -c '^rx 76 209' "$T/motor.log")" 3

# ---- HIL_GPS at 10 Hz at 25 Hz ---------------------------------------------------------
export HIL_PEER_LOG=$T/gps.log
start_peer
unset HIL_PEER_LOG
id=$(HILBENCH_PRIME_S=1 run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --rate 25 --duration 4)
check "25 Hz run done" eq "$(field "$DB" "$id" status)" done
# GPS per second of frame time over the last 4 s of frames (the run's steps)
gps_hz=$(awk '$1 == "rx" && $2 == 107 { last = $3 } $1 == "rx" && $2 == 113 { g[n++] = $3 }
  END { from = last - 4e6; for (i = 0; i < n; i++) if (g[i] > from && g[i] <= last) c++; print c / 4 }' "$T/gps.log")
check "25 Hz: HIL_GPS at 10 Hz of frame time ($gps_hz Hz; a divisor in steps gave 12.5)" \
  awk -v g="$gps_hz" 'BEGIN { exit !(g >= 9.5 && g <= 10.5) }'

# ---- a stop as the arming begins -----------------------------------------------------
# The arm command is held to go out with what follows when the stop comes: the
# wind-down must not send it after all, and must disarm whatever the board made of
# an arm (before the fix the held ARM went out last, with no disarm after it).
for mode in lockstep realtime; do
  export HIL_PEER_LOG=$T/stoparm.$mode.log
  start_peer
  unset HIL_PEER_LOG
  id=$(HILBENCH_PRIME_S=1 HILBENCH_TEST_STOP_AT_STAGE=arming run --board "tcp:127.0.0.1:$PEER_PORT" \
    --scenario hover --$mode --duration 2)
  check "stopped as the arming begins ($mode): aborted" eq "$(field "$DB" "$id" status)" aborted
  arms=$(grep -c '^rx 76 400 1' "$T/stoparm.$mode.log")
  last_arm=$(awk '$1 == "rx" && $2 == 76 && $3 == 400 && $4 == 1 { n = NR } END { print n + 0 }' "$T/stoparm.$mode.log")
  last_disarm=$(awk '$1 == "rx" && $2 == 76 && $3 == 400 && $4 == 0 { n = NR } END { print n + 0 }' "$T/stoparm.$mode.log")
  check "stopped as the arming begins ($mode): the held arm never sent ($arms sent)" eq "$arms" 0
  check "stopped as the arming begins ($mode): a disarm all the same (log line $last_disarm)" \
    [ "$last_disarm" -gt "$last_arm" ]
  # no steps and no step-loop wall time: the set-up's wall time, not "in 0.000 s wall"
  check "stopped as the arming begins ($mode): says so ($(cat "$T/err"))" \
    grep -qE "^hilbench: hover aborted during the set-up \(after [0-9]+\.[0-9]{3} s wall\), experiment $id: stopped" "$T/err"
  check "stopped as the arming begins ($mode): no 0.000 s wall" not_grep "in 0.000 s wall" "$T/err"
  setup_s=$(sed -n 's/.*during the set-up (after \([0-9.]*\) s wall).*/\1/p' "$T/err")
  check "stopped as the arming begins ($mode): the set-up took time ($setup_s s)" gt "$setup_s" 0
done

# A stop as the motor test's stream begins: acted on there (during the set-up), before
# its 50 frames and with no motor test sent (it was noticed only once the loop began).
export HIL_PEER_LOG=$T/stopmotor.log
start_peer
unset HIL_PEER_LOG
id=$(HILBENCH_PRIME_S=1 HILBENCH_TEST_STOP_AT_STAGE="streaming sensor frames before the motor test" \
  run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step --realtime --duration 2)
check "stopped before the motor test's stream: aborted" eq "$(field "$DB" "$id" status)" aborted
check "stopped before the motor test's stream: said as during the set-up ($(tail -n 1 "$T/err"))" \
  grep -q "during the set-up" "$T/err"
check "stopped before the motor test's stream: no motor test sent" not_grep '^rx 76 209' "$T/stopmotor.log"

# ---- what a terminal sees ------------------------------------------------------------
start_peer
HILBENCH_PRIME_S=1 script -qec "'$HB' run --db '$DB' --props-off --board tcp:127.0.0.1:$PEER_PORT --scenario hover --lockstep --duration 1" \
  /dev/null >"$T/tty.out" 2>&1
check "run on a terminal: says it sets up the board" grep -q "setting up the board (tcp:127.0.0.1:$PEER_PORT): waiting for its heartbeat" "$T/tty.out"
check "run on a terminal: and the priming" grep -q "setting up the board .*: priming its estimator" "$T/tty.out"
check "run not on a terminal: quiet" not_grep "setting up" "$T/err"
# aborted mid-run (the peer dies after 100 frames of priming and 150 of the run): the
# reason on a line of its own, not after the progress bar's figure
start_peer --die-after 250
HILBENCH_PRIME_S=1 script -qec "'$HB' run --db '$DB' --props-off --board tcp:127.0.0.1:$PEER_PORT --scenario hover --lockstep --duration 3" \
  /dev/null >"$T/tty.out" 2>&1
check "aborted on a terminal: the progress bar was drawn" grep -q '\] *[0-9]*%' "$T/tty.out"
check "aborted on a terminal: the bar stopped short of 100 %" not_grep '100%' "$T/tty.out"
check "aborted on a terminal: the reason on a line of its own" grep -q "^hilbench: hover aborted: .* link lost" "$T/tty.out"
check "aborted on a terminal: not on the bar's line" not_grep "%hilbench" "$T/tty.out"

# ---- SCHED_FIFO / mlockall not permitted: said as the thread starts -------------------
start_peer
capsh --drop=cap_sys_nice,cap_ipc_lock -- -c "HILBENCH_PRIME_S=1 exec '$HB' run --db '$DB' --props-off \
  --board tcp:127.0.0.1:$PEER_PORT --scenario hover --realtime --rate 100 --duration 30" \
  >"$T/rt.out" 2>"$T/rt.err" &
hb=$!
CHILDREN+=($hb)
for _ in $(seq 100); do "$HB" list --db "$DB" --status running | grep -q tcp && break; sleep 0.1; done
sleep 1
rid=$("$HB" list --db "$DB" --status running | awk '/tcp/ { print $1; exit }')
check "not permitted: said on stderr while the run is running" grep -q "SCHED_FIFO not permitted" "$T/rt.err"
check "not permitted: the warning stored while it runs" grep -q "warning.*SCHED_FIFO not permitted" <(events "$rid")
check "not permitted: the advice names the capability and the binary ($(grep -o 'To allow.*' "$T/rt.err"))" \
  grep -q "To allow .*: sudo setcap cap_sys_nice[a-z_,]*+ep $HB, or rtprio 99.* in /etc/security/limits.conf" "$T/rt.err"
check "not permitted: the stored warning carries the advice" grep -q "warning.*sudo setcap cap_sys_nice.*limits.conf" <(events "$rid")
kill -INT "$hb"
wait "$hb"
check "not permitted: said once" eq "$(grep -c "SCHED_FIFO not permitted" "$T/rt.err")" 1

summary
