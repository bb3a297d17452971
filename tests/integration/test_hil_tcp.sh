#!/usr/bin/env bash
# test_hil_tcp.sh — the HIL runner against a MAVLink peer written for the test
# (build/tests/hil_peer: the host flight code behind tcp:), for the protocol's corner
# cases: duplicated, late and wrong answers change nothing in lockstep (the rows are
# identical to a clean run); a board that refuses to arm, or never sends a heartbeat,
# is a failed run with the reason; a board that dies mid-run is an aborted run with
# every row it made kept (one per frame it answered), and one that fails safe or
# disarms by itself is aborted with its rows kept; real time records jitter, held
# steps and latency; MAVLink v2 is detected; `board check` tells its round-trip rate
# from the link's capacity;
# a spec that cannot be parsed is refused (exit 2, nothing stored), and so is a run
# without --props-off (the flag is stored with the run); a serial path that does not
# exist is a failed run.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/hil.db
not() { ! "$@"; }
# The peer stands in for a real board behind a bridge, which needs --props-off.
run() { "$HB" run --db "$DB" --props-off "$@" 2>"$T/err"; }

# A clean lockstep step-roll: the reference.
start_peer
id_ref=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario step-roll --lockstep --duration 3)
rc=$? # (before the check: the $(cat) in its message would reset $?)
check "clean run exits 0 ($(cat "$T/err"))" [ "$rc" -eq 0 ]
check "clean run done" eq "$(field "$DB" "$id_ref" status)" done
check "300 samples" eq "$(field "$DB" "$id_ref" samples)" 300
check "no frame lost" eq "$(metric "$DB" "$id_ref" frames_lost)" 0
check "300 answers" eq "$(metric "$DB" "$id_ref" frames_received)" 300
check "build id recorded" eq "$(metric "$DB" "$id_ref" firmware_build)" '"hilbench-peer'
check "MAVLink v1 detected" eq "$(metric "$DB" "$id_ref" mavlink_version)" 1
check "gains read back from the board" ge "$(metric "$DB" "$id_ref" ATC_RAT_RLL_P)" 0.001
check "latency recorded" gt "$(metric "$DB" "$id_ref" latency_p99_ms)" 0
check "level calibrated before arming" eq "$(metric "$DB" "$id_ref" level_calibration)" '"accepted"'
check "the board's level trim recorded" ge "$(metric "$DB" "$id_ref" level_trim_x_deg)" -10
check "the trim in the gains too" ge "$(metric "$DB" "$id_ref" AHRS_TRIM_Y)" -0.2
n_est=$("$HB" export "$id_ref" --db "$DB" --format csv | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "est_alt_m") c = i; next } $c != "" { n++ } END { print n + 0 }')
check "the board's altitude estimate recorded ($n_est of 300 rows)" ge "$n_est" 290
rows_sans_wall "$DB" "$id_ref" >"$T/ref.csv"
# The propellers-off confirmation is stored with the run; without it a run on a board
# behind tcp: or on serial: is refused before anything is stored.
check "--props-off stored: show --json says \"props_off\": true" \
  python3 -c 'import json,sys; sys.exit(0 if json.load(sys.stdin)["props_off"] is True else 1)' \
  <<<"$("$HB" show "$id_ref" --db "$DB" --json)"
before=$("$HB" list --db "$DB" | wc -l)
for spec in "tcp:127.0.0.1:$PEER_PORT" serial:/dev/ttyACM-hilbench-missing; do
  "$HB" run --db "$DB" --board "$spec" --scenario hover >/dev/null 2>"$T/err"
  check "$spec without --props-off: refused (exit 2)" [ $? -eq 2 ]
  check "$spec without --props-off: says why" grep -q "needs --props-off" "$T/err"
done
check "without --props-off: nothing stored" eq "$("$HB" list --db "$DB" | wc -l)" "$before"

# A low rate (set-up frames at 50 Hz, steps at 20 Hz): the board arms and flies it.
start_peer
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --rate 20 --duration 1)
check "hover at 20 Hz done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "hover at 20 Hz: 20 samples" eq "$(field "$DB" "$id" samples)" 20
check "hover at 20 Hz: no answer unmatched" eq "$(metric "$DB" "$id" answers_unmatched)" 0

# Older firmware: the calibration is UNSUPPORTED, a warning and not a failure; a run
# that sets the trims skips it.
start_peer --no-calibrate
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "calibration unsupported: run done" eq "$(field "$DB" "$id" status)" done
check "calibration unsupported: recorded" eq "$(metric "$DB" "$id" level_calibration)" '"unsupported'
start_peer
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1 --set AHRS_TRIM_X=0.01)
check "trims set: calibration skipped" eq "$(metric "$DB" "$id" level_calibration)" '"skipped:'
check "trims set: kept" eq "$(metric "$DB" "$id" AHRS_TRIM_X)" 0.01

# The same run with each kind of answer trouble: identical rows, the trouble counted.
same_rows() {
  local what=$1 id=$2
  rows_sans_wall "$DB" "$id" >"$T/got.csv"
  check "$what: done" eq "$(field "$DB" "$id" status)" done
  check "$what: rows identical to the clean run" cmp -s "$T/ref.csv" "$T/got.csv"
  check "$what: 300 frames answered" eq "$(metric "$DB" "$id" frames_received)" 300
  accounting "$what" "$id"
}
start_peer --dup-every 7
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario step-roll --lockstep --duration 3)
same_rows "duplicated answers" "$id"
check "duplicates counted" gt "$(metric "$DB" "$id" answers_duplicate)" 10

start_peer --wrong-every 50 --from 1000
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario step-roll --lockstep --duration 3)
same_rows "answers to the wrong frame" "$id"
check "wrong answers counted" ge "$(metric "$DB" "$id" answers_unmatched)" 4
check "wrong answers retried" ge "$(metric "$DB" "$id" sensor_retries)" 4
check "nothing lost" eq "$(metric "$DB" "$id" frames_lost)" 0

# Real time: answers that name no frame sent are no sign of life (the motors would fly
# a stale answer for good): 2 s of them abort the run, and in the set-up fail it.
start_peer --wrong-every 1 --from 300
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --duration 4)
check "wrong echoes only, real time: aborted ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" aborted
check "wrong echoes only, real time: the reason says so" grep -q "board silent: no answer named a sensor frame sent for 2 s ([0-9]* answers with a wrong echo)" <<<"$(reason "$DB" "$id")"
check "wrong echoes only, real time: rows kept" gt "$(field "$DB" "$id" samples)" 150
start_peer --wrong-every 1 --from 5
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --duration 4)
check "wrong echoes in the set-up: failed" eq "$(field "$DB" "$id" status)" failed
check "wrong echoes in the set-up: the reason says so" grep -q "no answer named a sensor frame it was sent (wrong echo" <<<"$(reason "$DB" "$id")"

# A disarm the board never confirms is said (its motors may still turn), on stderr
# and as a warning; a board that confirms gets no such word.
export HIL_PEER_DEBUG=1; start_peer --ignore-disarm; unset HIL_PEER_DEBUG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "disarm unconfirmed: the run is done" eq "$(field "$DB" "$id" status)" done
check "disarm unconfirmed: the board was asked" grep -q "disarm ignored" "$PEER_LOG"
check "disarm unconfirmed: said on stderr" grep -q "warning: the board did not confirm the disarm" "$T/err"
check "disarm unconfirmed: stored as a warning" grep -q "warning  the board did not confirm the disarm" <<<"$("$HB" show "$id" --db "$DB")"
# a board gone silent (here: answers that name no frame) while armed is sent one
# disarm, not waited for: unconfirmed, and said
export HIL_PEER_DEBUG=1; start_peer --ignore-disarm --wrong-every 1 --from 300; unset HIL_PEER_DEBUG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --duration 4)
check "silent while armed: aborted" eq "$(field "$DB" "$id" status)" aborted
check "silent while armed: the disarm was sent" grep -q "disarm ignored" "$PEER_LOG"
check "silent while armed: the unconfirmed disarm said" grep -q "warning: the board did not confirm the disarm" "$T/err"
check "a confirmed disarm is not warned about" not grep -q "did not confirm the disarm" <<<"$("$HB" show "$id_ref" --db "$DB")"

# A board that heartbeats and answers nothing (another firmware, ArduCopter put back):
# the run fails saying so, naming the stage it was in, whole.
start_peer --heartbeat-only
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "heartbeat only: failed" eq "$(field "$DB" "$id" status)" failed
check "heartbeat only: the reason asks whether it is firmware_shim ($(reason "$DB" "$id"))" \
  grep -q "^board silent during set-up (reading its build id): it sends heartbeats but answered no sensor frame in 2 s: is it firmware_shim, not ArduCopter?" <<<"$(reason "$DB" "$id")"

# A board that is armed before the run (something else armed it): the run fails
# with the reason before any gain is set or the level calibrated, and the board is
# sent a disarm on the way out.
export HIL_PEER_LOG=$T/armed.log
start_peer --says-armed
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "already armed: failed" eq "$(field "$DB" "$id" status)" failed
check "already armed: the reason says so" grep -q "the board was already armed when the run began" <<<"$(reason "$DB" "$id")"
check "already armed: no PARAM_SET sent (23)" not grep -q '^rx 23' "$T/armed.log"
check "already armed: sent a disarm (command 400, param1 0)" grep -q '^rx 76 400 0' "$T/armed.log"

start_peer --late-every 60 --from 1000
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario step-roll --lockstep --duration 3)
same_rows "late answers" "$id"
check "late answers retried" ge "$(metric "$DB" "$id" sensor_retries)" 3

# Real time at 100 Hz with late answers: held steps, jitter, latency recorded.
start_peer --late-every 20
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 2)
check "real-time run done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "real time: 200 samples" eq "$(field "$DB" "$id" samples)" 200
check "real time: held steps counted" ge "$(metric "$DB" "$id" held_steps)" 5
check "real time: jitter recorded" ge "$(metric "$DB" "$id" jitter_p99_us)" 0
check "real time: deadline misses recorded" ge "$(metric "$DB" "$id" deadline_misses)" 0
check "real time: a late answer's latency is a step or more" ge "$(metric "$DB" "$id" latency_max_ms)" 9
check "real time: link rate near 100 Hz" le "$(metric "$DB" "$id" link_rate_hz)" 105

# motor-step on a board is MAV_CMD_DO_MOTOR_TEST; the rotor follows the board's PWM
# as it follows the commanded PWM on board none.
start_peer
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step)
id_none=$("$HB" sim --db "$DB" --scenario motor-step --rate 100 2>/dev/null)
check "motor-step on the board done" eq "$(field "$DB" "$id" status)" done
for m in rise_time_s settling_time_s; do
  check "motor-step $m as on none" eq "$(metric "$DB" "$id" $m)" "$(metric "$DB" "$id_none" $m)"
done
check "motor-step: the rotor held from_us before the step" \
  eq "$("$HB" export "$id" --db "$DB" --format csv | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "pwm1_us") c = i; next } NR == 11 { print $c }')" 1300

# A motor test whose last command is 1000 us still holds the board's test until its
# timeout (arming is refused meanwhile): the run's end disarms, which ends it.
export HIL_PEER_DEBUG=1; start_peer; unset HIL_PEER_DEBUG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step --set to_us=1000)
check "motor-step down to 1000 us: done" eq "$(field "$DB" "$id" status)" done
check "motor-step down to 1000 us: the board disarmed at the end" grep -q disarmed "$PEER_LOG"

# Stopped from outside (SIGINT, as the page's Stop does through the same flag): the
# run is aborted with "stopped", its rows so far kept, and the board disarmed.
export HIL_PEER_DEBUG=1; start_peer; unset HIL_PEER_DEBUG
"$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime \
  --duration 60 >"$T/stop.out" 2>"$T/stop.err" &
hb=$!
CHILDREN+=($hb)
for _ in $(seq 100); do "$HB" list --db "$DB" --status running | grep -q tcp && break; sleep 0.1; done
sleep 1
kill -INT "$hb"
wait "$hb"
check "stopped run exits 1" [ $? -eq 1 ]
id=$(tail -n 1 "$T/stop.out")
check "stopped: aborted" eq "$(field "$DB" "$id" status)" aborted
check "stopped: reason" eq "$(reason "$DB" "$id")" stopped
check "stopped: rows kept" ge "$(field "$DB" "$id" samples)" 50
check "stopped: the board was disarmed" grep -q disarmed "$PEER_LOG"

# MAVLink v2.
start_peer --v2
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "v2 run done" eq "$(field "$DB" "$id" status)" done
check "MAVLink v2 detected" eq "$(metric "$DB" "$id" mavlink_version)" 2

# A board that refuses to arm, one that never sends a heartbeat: failed, with why.
start_peer --refuse-arm
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "refused arm exits 1" [ $? -eq 1 ]
check "refused arm: failed" eq "$(field "$DB" "$id" status)" failed
check "refused arm: reason says so" grep -q "refused to arm" <<<"$(reason "$DB" "$id")"
check "refused arm: the board's message kept" grep -q "peer told to" <<<"$(reason "$DB" "$id")"

start_peer --no-heartbeat
start=$(date +%s)
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "no heartbeat exits 1" [ $? -eq 1 ]
check "no heartbeat: failed" eq "$(field "$DB" "$id" status)" failed
check "no heartbeat: reason" grep -q "no heartbeat" <<<"$(reason "$DB" "$id")"
check "no heartbeat: gives up within 6 s" le $(($(date +%s) - start)) 6

# A board frozen mid-run (lockstep, at about step 50 of 100): aborted after its 2 s of
# silence, which count in wall_s (the steps' wall time runs to the abort, not to the
# last step flown).
start_peer --freeze-after 181
id=$(HILBENCH_PRIME_S=1 run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "frozen mid-run: board silent ($(reason "$DB" "$id"))" grep -q "^board silent" <<<"$(reason "$DB" "$id")"
check "frozen mid-run: rows kept ($(field "$DB" "$id" samples))" gt "$(field "$DB" "$id" samples)" 10
check "frozen mid-run: wall_s counts the 2 s of silence ($(metric "$DB" "$id" wall_s))" \
  ge "$(metric "$DB" "$id" wall_s)" 2.0
check "frozen mid-run: the CLI's wall time is the same figure" \
  grep -q "in $(metric "$DB" "$id" wall_s | cut -c1-3)[0-9]* s wall" "$T/err"

# A bridge that resets its board as it connects (ser2net to a USB APM): its
# bootloader's 3.5 s of silence fail a plain tcp: spec (3 s), not one said ",reset"
# (the serial allowance: listen up to 4 s, then stream, 6 s in all).
start_peer --boot-ms 3500
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 0.2)
check "a board booting 3.5 s behind tcp: failed ($(reason "$DB" "$id"))" \
  grep -q "^no heartbeat from tcp:127.0.0.1:$PEER_PORT within 3 s" <<<"$(reason "$DB" "$id")"
start_peer --boot-ms 3500
HILBENCH_PRIME_S=0.2 run --board "tcp:127.0.0.1:$PEER_PORT,reset" --scenario hover --lockstep --duration 0.2 >/dev/null
rc=$?
check "a board booting 3.5 s behind tcp:...,reset: done ($rc: $(cat "$T/err"))" [ $rc -eq 0 ]
start_peer --boot-ms 3500
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/bc" 2>&1
check "board check of a board booting 3.5 s behind plain tcp: suggests ,reset ($(grep -o 'each connect.*' "$T/bc" | head -c 200))" \
  grep -q "check it as tcp:HOST:PORT,reset" "$T/bc"
start_peer --boot-ms 3500
"$HB" board check "tcp:127.0.0.1:$PEER_PORT,reset" >"$T/bc" 2>&1
rc=$?
check "... and checked as tcp:...,reset it is found ($rc: $(tail -n 2 "$T/bc" | tr '\n' ' '))" [ $rc -eq 0 ]

# A board that dies mid-run (after the 10 s priming and 1.5 s of the run): aborted,
# every row kept, and the next run works. The peer answers 1150 distinct sensor frames
# and closes on the next; the run's are those after the arm's ACK but the first (the
# set-up frame sent with the arm command): each is a row, none more.
export HIL_PEER_LOG=$T/die.log
start_peer --die-after 1150
unset HIL_PEER_LOG
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "died: exit 1" [ $? -eq 1 ]
check "died: aborted" eq "$(field "$DB" "$id" status)" aborted
check "died: reason link lost" grep -q "link lost" <<<"$(reason "$DB" "$id")"
n=$(field "$DB" "$id" samples)
answered=$(awk '$1 == "rx" && $2 == 107 && $3 != last { n++; last = $3 } END { print n - 1 }' "$T/die.log")
expected=$(awk '$1 == "tx" && $2 == 77 && $3 == 400 && $4 == 0 { ack = NR; delete seen; k = 0 }
  ack && $1 == "tx" && $2 == 36 && !($3 in seen) { seen[$3] = 1; k++ } END { print k - 1 }' "$T/die.log")
steps=$(sed -n 's/^hilbench: hover aborted: \([0-9]*\) steps .*/\1/p' "$T/err")
check "died: the peer answered 1150 frames ($answered)" eq "$answered" 1150
check "died: rows kept ($n)" ge "$n" 100
check "died: not all rows" le "$n" 299
check "died: a row for every run frame the peer answered ($n rows, $expected answered)" eq "$n" "$expected"
check "died: as many rows as the command line's steps ($steps)" eq "$n" "$steps"
check "died: as many rows as frames received ($(metric "$DB" "$id" frames_received))" \
  eq "$n" "$(metric "$DB" "$id" frames_received)"
start_peer
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 1)
check "the next run works" eq "$(field "$DB" "$id" status)" done

# Bad specs: refused before anything is stored; a missing device: a failed run.
before=$("$HB" list --db "$DB" | wc -l)
for spec in "tcp:127.0.0.1" "tcp:host:99999" "serial:dev/ttyACM0" "serial:/dev/ttyACM0@fast" "usb:0"; do
  "$HB" run --db "$DB" --board "$spec" --scenario hover >"$T/out" 2>"$T/err"
  check "spec '$spec' exits 2" [ $? -eq 2 ]
  check "spec '$spec' says why in one line" [ "$(wc -l <"$T/err")" -eq 1 ]
done
"$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:1" --scenario hover --rate 15 >"$T/out" 2>"$T/err"
check "closed loop below the failsafe's rate on a board exits 2" [ $? -eq 2 ]
check "below the failsafe's rate: says why" grep -q "too low for a closed-loop scenario" "$T/err"
check "bad specs stored nothing" eq "$("$HB" list --db "$DB" | wc -l)" "$before"
id=$(run --board serial:/dev/ttyACM-hilbench-missing --scenario hover)
check "missing device exits 1" [ $? -eq 1 ]
check "missing device: failed" eq "$(field "$DB" "$id" status)" failed
check "missing device: reason" grep -q "no such device" <<<"$(reason "$DB" "$id")"
# a port nothing listens on: one the kernel just handed out and took back (port 1 is
# not safe: another test's server may be listening there)
CLOSED=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()')
id=$(run --board "tcp:127.0.0.1:$CLOSED" --scenario hover)
check "refused connection: failed" eq "$(field "$DB" "$id" status)" failed
check "refused connection: reason" grep -q "connection refused" <<<"$(reason "$DB" "$id")"

# board check against the peer, and against nothing.
start_peer
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out"
check "board check OK exits 0" [ $? -eq 0 ]
check "board check reports the build" grep -q "hilbench-peer 1.0 build test" "$T/out"
check "board check reports the version" grep -q "MAVLink v1" "$T/out"
check "board check measures the link" grep -q "sensor frames answered" "$T/out"
check "board check: the round trips are not the capacity" grep -q "a round-trip rate, not the link's capacity" "$T/out"
check "board check over tcp: the capacity is the bridge's serial side's" \
  grep -q "capacity: over tcp the limit is the bridge's serial link to the board: at most about 153 sensor frames per second streamed at 115200 baud 8N1" "$T/out"
"$HB" board check serial:/dev/null >"$T/out"
check "board check /dev/null exits 1" [ $? -eq 1 ]
check "board check /dev/null: not a serial device" grep -q "not a serial device" "$T/out"
"$HB" board check tcp:nohost.invalid:5760 >"$T/out"
check "board check unknown host exits 1" [ $? -eq 1 ]
check "board check unknown host: tcp hint" grep -q "check the host name" "$T/out"
check "board check unknown host: no serial hint" not grep -q "ttyACM" "$T/out"
"$HB" board check "tcp:127.0.0.1:$CLOSED" >"$T/out"
check "board check refused: nothing listens" grep -q "nothing listens on that port" "$T/out"
"$HB" board check serial:/dev/ttyACM-hilbench-missing >"$T/out"
check "board check missing serial: serial hint" grep -q "plug the board in" "$T/out"
"$HB" board check "tcp:[::1" >"$T/out" 2>"$T/err"
check "board check bad spec exits 2" [ $? -eq 2 ]

# 1 % of the bytes corrupted both ways (half the 72-byte sensor frames lost): the
# set-up (parameter list and sets, level calibration, arming) retries with backoff and
# the lockstep run completes and hovers, on every seed tried. (The peer's clock is the
# frames' time, so lockstep retries never trip its failsafe; the virtual board's
# MCU clock does: see test_hil_virtual.sh.)
export HILBENCH_PRIME_S=1
for seed in 1 2 3; do
  start_peer
  id=$(HILBENCH_LINK_CORRUPT=0.01 run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3 --seed $seed)
  check "1 % corrupted, seed $seed: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
  check "1 % corrupted, seed $seed: CRC errors counted" gt "$(metric "$DB" "$id" crc_errors)" 50
  dev=$("$HB" export "$id" --db "$DB" --format csv | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "alt_m") c = i; next }
    { d = $c - 1.0; if (d < 0) d = -d; if (d > m) m = d } END { print m + 0 }')
  check "1 % corrupted, seed $seed: hovers within 15 cm of 1 m ($dev m)" le "$dev" 0.15
  echo "1 % corrupted (tcp peer), seed $seed: $(field "$DB" "$id" status); crc_errors $(metric "$DB" "$id" crc_errors), sensor_retries $(metric "$DB" "$id" sensor_retries), max off 1 m $dev m"
done
unset HILBENCH_PRIME_S

# A board that fails safe or disarms by itself mid-run (lockstep, after the priming
# and 1.5 s of the run): aborted with the board's reason, rows kept, exit 1.
start_peer --failsafe-after 1150
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "failed safe: exit 1" [ $? -eq 1 ]
check "failed safe: aborted" eq "$(field "$DB" "$id" status)" aborted
check "failed safe: the board's reason" \
  grep -q "the board failed safe: failsafe: peer told to" <<<"$(reason "$DB" "$id")"
n=$(field "$DB" "$id" samples)
check "failed safe: rows kept, run cut short ($n)" awk -v n="$n" 'BEGIN { exit !(n > 0 && n < 300) }'
# The board's message is an event carrying the run time it came at (within the run).
ev_t=$("$HB" show "$id" --db "$DB" | awk '/^events:/ { on = 1 } on && /peer told to/ { sub(/^t=/, "", $2); print $2; exit }')
check "failed safe: the board's message is an event at its run time ($ev_t s)" \
  awk -v t="$ev_t" 'BEGIN { exit !(t != "" && t + 0 > 0 && t + 0 < 3) }'
start_peer --disarm-after 1150
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --lockstep --duration 3)
check "disarmed itself: exit 1" [ $? -eq 1 ]
check "disarmed itself: aborted" eq "$(field "$DB" "$id" status)" aborted
check "disarmed itself: reason" grep -q "the board disarmed itself" <<<"$(reason "$DB" "$id")"
n=$(field "$DB" "$id" samples)
check "disarmed itself: rows kept, run cut short ($n)" awk -v n="$n" 'BEGIN { exit !(n > 0 && n < 300) }'
# It said nothing and its next heartbeat is 50 frames away: the answers tell, within
# HIL_IDLE_ANSWERS (3) steps, so at most 2 rows fly disarmed.
idle=$("$HB" export "$id" --db "$DB" --format csv | awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "pwm1_us") c = i; next }
  { n = ($c == 1000 && $(c + 1) == 1000 && $(c + 2) == 1000 && $(c + 3) == 1000) ? n + 1 : 0 } END { print n + 0 }')
check "disarmed itself: noticed from the answers, $idle rows at 1000 us (heartbeat: ~50)" \
  awk -v n="$idle" 'BEGIN { exit !(n >= 1 && n <= 2) }'
check "disarmed itself: the reason says how" grep -q "answers in a row" <<<"$(reason "$DB" "$id")"
# The same in real time.
start_peer --disarm-after 450
id=$(run --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --duration 3)
check "disarmed itself, real time: aborted" eq "$(field "$DB" "$id" status)" aborted
check "disarmed itself, real time: from the answers" grep -q "answers in a row" <<<"$(reason "$DB" "$id")"

summary
