#!/usr/bin/env bash
# test_hil_virtual.sh — the HIL runner on the virtual board (firmware_shim.elf on
# simavr behind a pty), issue 5's tests: hover in lockstep holds altitude; step-roll
# gives metrics within 10 % of board none (the same flight code on the host; with
# noise off every metric, with noise on all but the noise-dominated overshoot), a
# steady-state error within 0.05 deg of none's, an altitude trace within 2 cm RMS of
# it, and the board's own attitude estimate within measured RMS bounds of the truth;
# two lockstep runs with the same seed store identical rows; a real-time run at 100 Hz
# for 10 s has 1000 rows, its link rate within 2 % of 100 Hz, its latency between the
# link's byte-time floor and two periods, few held steps or lost frames, and its
# jitter and misses recorded; lockstep runs faster than real time (--fast); killing
# the board mid-run aborts the run within 2 s with every row it made kept (one per
# answered step, also when the board dies between its answer and going idle), and
# the next run works; 0.1 % corrupted bytes complete with the CRC errors counted (1 %
# is reported); a 300 ms stall of this process (SIGSTOP) mid-run in real time trips
# the board's failsafe and aborts the run with its reason, the stall counted in full
# as jitter. Runs other than the comparison with none prime the board for 1 s instead
# of 10 (HILBENCH_PRIME_S) to keep the test short.
. "$(dirname "$0")/hil_lib.sh"

for f in build/hilbench-vboard build/firmware_shim.elf; do
  [ -e "$f" ] || { echo "missing $f (run make)"; echo "0 passed, 1 failed"; exit 1; }
done
DB=$T/virtual.db
run() { "$HB" run --db "$DB" "$@" 2>"$T/err"; }
col() { # col ID NAME: one column of the stored samples
  "$HB" export "$2" --db "$1" --format csv | awk -F, -v c="$3" '
    NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i; next } { print $k }'
}
lacks() { ! grep -q "$1" <<<"$2"; }
within_pct() { awk -v a="$1" -v b="$2" -v p="$3" 'BEGIN {
  d = a - b; if (d < 0) d = -d; m = b < 0 ? -b : b; exit !(a != "" && b != "" && d <= p / 100 * m) }'; }

# Step-roll against board none: same flight code, host build vs AVR build on simavr.
# Noise off first: every metric, overshoot too, within 10 % of none's. (They agree to
# 0.3 %; what is left is the AVR's float library and the link's whole-µs PWM.)
id_nq=$("$HB" sim --db "$DB" --scenario step-roll --rate 100 --no-noise 2>/dev/null)
id_vq=$(run --board virtual --scenario step-roll --lockstep --no-noise)
check "noise-free step-roll on virtual done ($(cat "$T/err"))" eq "$(field "$DB" "$id_vq" status)" done
for m in rise_time_s settling_time_s rms_error overshoot_pct; do
  a=$(metric "$DB" "$id_vq" $m) b=$(metric "$DB" "$id_nq" $m)
  check "noise-free step-roll $m within 10 % of none ($a vs $b)" within_pct "$a" "$b" 10
done
check "noise-free step-roll overshoots at all (so the comparison means something: $(metric "$DB" "$id_nq" overshoot_pct) %)" \
  gt "$(metric "$DB" "$id_nq" overshoot_pct)" 0.1
# With the sensor noise on (the default), the same seed on both.
id_none=$("$HB" sim --db "$DB" --scenario step-roll --rate 100 2>/dev/null)
id_v=$(run --board virtual --scenario step-roll --lockstep)
check "step-roll on virtual done ($(cat "$T/err"))" eq "$(field "$DB" "$id_v" status)" done
for m in rise_time_s settling_time_s rms_error; do
  a=$(metric "$DB" "$id_v" $m) b=$(metric "$DB" "$id_none" $m)
  check "step-roll $m within 10 % of none ($a vs $b)" within_pct "$a" "$b" 10
done
# With noise on, the overshoot of this well-damped step is the noise's: on none alone
# it is 0.34, 0.23 and 1.77 % for seeds 1, 2, 3, and the board's level calibration
# (on the primed frames' mean, 0.02 deg from none's on the last frame) moves it by
# 0.1 point. So: within 10 %, or within 1 point (0.1 deg of a 10 deg step).
a=$(metric "$DB" "$id_v" overshoot_pct) b=$(metric "$DB" "$id_none" overshoot_pct)
check "step-roll overshoot within 10 % or 1 point of none ($a vs $b)" \
  awk -v a="$a" -v b="$b" 'BEGIN { d = a - b; if (d < 0) d = -d; m = b < 0 ? -b : b
    exit !(a != "" && b != "" && (d <= 0.1 * m || d <= 1.0)) }'
# The steady-state error (the mean roll error over the last second) is near zero on
# both (0.002 to 0.02 deg), so 10 % of it means nothing: it must agree within 0.05 deg,
# 0.5 % of the 10 deg step and 4 times the difference measured (0.013 deg noise-free,
# 0.010 deg with noise, from the AVR's float library and the link's whole-us PWM). A
# roll setpoint 1 % too large on the link moves it by 0.1 deg (and rms_error by 0.5 %).
for pair in "noise-free $id_vq $id_nq" "noisy $id_v $id_none"; do
  read -r what v n <<<"$pair"
  a=$(metric "$DB" "$v" steady_state_error) b=$(metric "$DB" "$n" steady_state_error)
  check "$what step-roll steady_state_error within 0.05 deg of none's ($a vs $b rad)" \
    awk -v a="$a" -v b="$b" 'BEGIN { d = (a - b) * 57.29578; if (d < 0) d = -d; exit !(a != "" && b != "" && d <= 0.05) }'
done
# The board's own attitude estimate (ATTITUDE at 25 Hz, each row carrying the newest)
# against the truth: RMS per axis, in degrees, over the rows that carry one, and how
# many rows differ from the truth at all (an estimate, not the truth copied).
att_rms() {
  "$HB" export "$1" --db "$DB" --format csv | awk -F, '
    function wrap(d) { while (d > 3.14159265) d -= 6.28318531; while (d < -3.14159265) d += 6.28318531; return d }
    NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    $c["est_roll_rad"] != "" { n++
      r = wrap($c["est_roll_rad"] - $c["roll_rad"]); p = wrap($c["est_pitch_rad"] - $c["pitch_rad"])
      y = wrap($c["est_yaw_rad"] - $c["yaw_rad"]); sr += r * r; sp += p * p; sy += y * y
      if (r != 0 || p != 0 || y != 0) diff++ }
    END { k = 57.29578; if (!n) { print "0 99 99 99 0"; exit }
      printf "%d %.4f %.4f %.4f %d\n", n, k * sqrt(sr / n), k * sqrt(sp / n), k * sqrt(sy / n), diff }'
}
# Bounds, from the runs measured here (RMS roll/pitch/yaw in deg): noise-free
# 0.22/0.001/0.02, with noise 0.22/0.06/0.45. The roll figure is mostly the
# estimate's age during the step (up to 40 ms at 50 deg/s: 1.8 deg at worst; board none,
# fresh every step, has 0.05); the noisy yaw is the compass noise (none's: 0.41). So:
# roll 0.5 deg in both; pitch and yaw 0.1 deg noise-free, 0.5 and 1 deg with noise.
# (A level trim 0.5 deg off, --set AHRS_TRIM_X=0.0087, gives 0.62 deg in roll.)
for spec in "noise-free $id_vq 0.5 0.1 0.1" "noisy $id_v 0.5 0.5 1.0"; do
  read -r what v br bp by <<<"$spec"
  read -r n er ep ey diff < <(att_rms "$v")
  check "$what: the board's attitude estimate in $n of 400 rows" ge "$n" 390
  check "$what: est_roll_rad RMS error $er deg <= $br" le "$er" "$br"
  check "$what: est_pitch_rad RMS error $ep deg <= $bp" le "$ep" "$bp"
  check "$what: est_yaw_rad RMS error $ey deg <= $by" le "$ey" "$by"
  check "$what: the estimate is the board's, not the truth ($diff of $n rows differ)" ge "$diff" $((n * 9 / 10))
  echo "$what step-roll on virtual: attitude estimate RMS error roll $er, pitch $ep, yaw $ey deg ($n rows)"
done
paste -d, <(col "$DB" "$id_v" alt_m) <(col "$DB" "$id_none" alt_m) >"$T/alt.csv"
rms=$(awk -F, '{ d = $1 - $2; s += d * d; n++ } END { printf "%.6f", n ? sqrt(s / n) : 1e9 }' "$T/alt.csv")
check "step-roll altitude within 2 cm RMS of none ($rms m)" le "$rms" 0.02
# Tighter, as a guard on the GPS: both boards take HIL_GPS on the same steps (its slots
# counted from step 0's frame); with the slots offset by the set-up's frame count the
# two traces were 19 mm RMS apart, with them aligned 1.5-1.7 mm.
check "step-roll altitude within 5 mm RMS of none: GPS on the same steps ($rms m)" le "$rms" 0.005
# The board's own altitude estimate (LOCAL_POSITION_NED at 25 Hz) beside the truth and
# beside none's (the same estimator on the host, every step).
paste -d, <(col "$DB" "$id_v" est_alt_m) <(col "$DB" "$id_none" est_alt_m) <(col "$DB" "$id_v" alt_m) >"$T/est.csv"
read -r n_est rms_none rms_truth < <(awk -F, '$1 != "" { n++; d = $1 - $2; a += d * d; e = $1 - $3; b += e * e }
  END { printf "%d %.6f %.6f\n", n, n ? sqrt(a / n) : 1e9, n ? sqrt(b / n) : 1e9 }' "$T/est.csv")
check "the board's altitude estimate recorded (est_alt_m in $n_est of 400 rows)" ge "$n_est" 390
check "est_alt_m within 3 cm RMS of none's estimate ($rms_none m)" le "$rms_none" 0.03
check "est_alt_m within 5 cm RMS of the true altitude ($rms_truth m)" le "$rms_truth" 0.05
check "firmware build id recorded" grep -q hilbench-fw <<<"$(metric "$DB" "$id_v" firmware_build)"
# The board says its build id at boot, at the first heartbeat and when asked at the
# end: the run's events hold it once, a memory line from the set-up once, and the
# end's memory line (its overrun count) with its run time.
ev=$("$HB" show "$id_v" --db "$DB" --json)
check "build id stored once among the events" python3 -c 'import json,sys
e=[x for x in json.load(sys.stdin)["events"] if x["kind"]=="board"]
ids=[x for x in e if x["message"].startswith("hilbench-fw")]
mem=[x for x in e if x["message"].startswith("sram free")]
setup=[x for x in mem if x.get("t_s") is None]
sys.exit(0 if len(ids)==1 and len(setup)==1 and len(mem)==2 else 1)' <<<"$ev"
check "no frame lost" eq "$(metric "$DB" "$id_v" frames_lost)" 0
check "the firmware calibrated its level before arming" eq "$(metric "$DB" "$id_v" level_calibration)" '"accepted"'
check "the level trims it reported recorded" ge "$(metric "$DB" "$id_v" level_trim_x_deg)" -10
# It calibrates on the frames none calibrates on (the sensor model's, bias and all, not
# noise-free ones): the same trims within 0.05 deg (they were 0.4 deg apart).
for ax in x y; do
  AX=$(tr a-z A-Z <<<"$ax")
  b=$(metric "$DB" "$id_v" level_trim_${ax}_deg) n=$(metric "$DB" "$id_none" AHRS_TRIM_$AX)
  check "level trim $ax as none's ($b deg vs $n rad)" \
    awk -v b="$b" -v n="$n" 'BEGIN { d = b - n * 57.29578; if (d < 0) d = -d; exit !(b != "" && n != "" && d <= 0.05) }'
done
echo "step-roll virtual vs none: $(for m in rise_time_s settling_time_s rms_error overshoot_pct; do echo -n "$m $(metric "$DB" "$id_v" $m)/$(metric "$DB" "$id_none" $m); "; done)alt RMS $rms m; est_alt_m RMS vs none $rms_none m, vs truth $rms_truth m"
check "link rate recorded" gt "$(metric "$DB" "$id_v" link_rate_hz)" 0

export HILBENCH_PRIME_S=1

# Hover holds altitude; a second identical run stores identical rows.
id_h1=$(run --board virtual --scenario hover --lockstep --duration 3 --seed 7)
check "hover done ($(cat "$T/err"))" eq "$(field "$DB" "$id_h1" status)" done
dev=$(col "$DB" "$id_h1" alt_m | awk '{ d = $1 - 1.0; if (d < 0) d = -d; if (d > m) m = d } END { print m + 0 }')
check "hover holds 1 m within 10 cm (max off $dev m)" le "$dev" 0.10
id_h2=$(run --board virtual --scenario hover --lockstep --duration 3 --seed 7)
rows_sans_wall "$DB" "$id_h1" >"$T/h1.csv"
rows_sans_wall "$DB" "$id_h2" >"$T/h2.csv"
check "determinism: same seed, identical rows" cmp -s "$T/h1.csv" "$T/h2.csv"
check "determinism: 300 rows each" eq "$(wc -l <"$T/h2.csv")" 301
# Lockstep on the virtual board runs the vboard in --fast, faster than real time: the
# steps' wall time (wall_s, set-up excluded) of the four lockstep runs so far (1400
# steps at 100 Hz, 14 s simulated) under the time simulated. Measured 0.35 of it on an
# idle machine, 0.80 to 0.87 at a load average of 7 on 2 cores; a vboard in real time
# (no --fast) cannot go below the link's byte times and the AVR's flight step, 101 B x
# 11 bits / 115200 plus ~3 ms in each 10 ms step, 1.26 of it (measured 1.42). Which
# mode the vboard runs in is checked directly below (its command line).
read -r w n < <(for v in "$id_vq" "$id_v" "$id_h1" "$id_h2"; do
  echo "$(metric "$DB" "$v" wall_s) $(field "$DB" "$v" samples)"; done |
  awk '{ w += $1; n += $2 } END { printf "%.3f %d\n", w, n }')
check "lockstep on virtual faster than real time: $n steps at 100 Hz in $w s wall (< $n / 100 s)" \
  awk -v w="$w" -v n="$n" 'BEGIN { exit !(n == 1400 && w > 0 && w < n / 100) }'
echo "lockstep on virtual: $n steps (at 100 Hz) in $w s wall"

# A low rate: the set-up frames go at 50 Hz, so the board arms; two runs agree.
id_l1=$(run --board virtual --scenario hover --lockstep --rate 20 --duration 2 --seed 3)
check "hover at 20 Hz done ($(cat "$T/err"))" eq "$(field "$DB" "$id_l1" status)" done
dev=$(col "$DB" "$id_l1" alt_m | awk '{ d = $1 - 1.0; if (d < 0) d = -d; if (d > m) m = d } END { print m + 0 }')
# (the altitude hold runs at half the step rate: at 10 Hz it sags, but it flies; an
# unarmed board would fall the whole metre)
check "hover at 20 Hz flies: within 30 cm of 1 m (max off $dev m)" le "$dev" 0.30
id_l2=$(run --board virtual --scenario hover --lockstep --rate 20 --duration 2 --seed 3)
check "20 Hz determinism: identical rows" cmp -s <(rows_sans_wall "$DB" "$id_l1") <(rows_sans_wall "$DB" "$id_l2")
# Below what the board's failsafe allows: refused, nothing stored.
before=$("$HB" list --db "$DB" | wc -l)
"$HB" run --db "$DB" --board virtual --scenario hover --rate 15 >/dev/null 2>"$T/err"
check "virtual at 15 Hz: refused (exit 2)" [ $? -eq 2 ]
check "virtual at 15 Hz: says why" grep -q "failsafe" "$T/err"
check "virtual at 15 Hz: nothing stored" eq "$("$HB" list --db "$DB" | wc -l)" "$before"

# Real time at 100 Hz for 10 s: facts that do not depend on the machine's speed.
# - one row and one sensor frame per step: 1000; every frame answered or lost once;
# - link_rate_hz (answers per wall second) within 2 % of 100: the steps are released
#   on the clock, and each is answered;
# - latency_p50_ms at least the link's byte-time floor: HIL_SENSOR 72 B + SERVO_OUTPUT_RAW
#   29 B = 101 B, x 10 bits / 115200 = 8.77 ms (DESIGN.md's budget), and on simavr's
#   UART (11 bits a byte, 93.9 us) 9.48 ms, which the vboard cannot beat; and below one
#   period plus one more (20 ms): at 100 Hz the answers are pipelined (measured p50
#   13.1-13.6 ms: the bytes and the AVR's flight step), but an answer later than the
#   release after next would make every applied answer two steps old;
# - held_steps + frames_lost at most 5 % of the steps (measured: 1 of 1000; a held step
#   is an answer that missed its step, as a wake-up late on a loaded machine can make
#   it; a link that loses or delays answers as a rule gives hundreds);
# - jitter_p99_us and deadline_misses present and finite numbers (the p99 below one
#   period: measured 6 to 500 us).
finite() { awk -v v="$1" 'BEGIN { exit !(v ~ /^-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?$/) }'; }
id=$(run --board virtual --scenario hover --realtime --rate 100 --duration 10)
check "real time 100 Hz done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "real time: 1000 rows for 10 s" eq "$(field "$DB" "$id" samples)" 1000
check "real time: 1000 rows exported" eq "$(col "$DB" "$id" t_s | wc -l)" 1000
check "real time: 1000 sensor frames sent" eq "$(metric "$DB" "$id" frames_sent)" 1000
sent=$(metric "$DB" "$id" frames_sent) recv=$(metric "$DB" "$id" frames_received)
lost=$(metric "$DB" "$id" frames_lost) retries=$(metric "$DB" "$id" sensor_retries)
check "real time: received $recv + lost $lost = sent $sent - retries $retries" \
  [ "$((recv + lost))" -eq "$((sent - retries))" ]
rate=$(metric "$DB" "$id" link_rate_hz)
check "real time: link_rate_hz within 2 % of 100 ($rate)" within_pct "$rate" 100 2
p50=$(metric "$DB" "$id" latency_p50_ms) p99=$(metric "$DB" "$id" latency_p99_ms)
check "real time: latency_p50_ms at least the byte-time floor at 115200, 8.77 ms ($p50)" ge "$p50" 8.77
check "real time: latency_p50_ms at least simavr's UART floor, 9.48 ms ($p50)" ge "$p50" 9.48
check "real time: latency_p50_ms below one period plus one, 20 ms ($p50)" le "$p50" 20
check "real time: latency_p99_ms at least p50 ($p99)" ge "$p99" "$p50"
held=$(metric "$DB" "$id" held_steps)
check "real time: held_steps $held + frames_lost $lost at most 5 % of 1000" le "$((held + lost))" 50
n_held=$(col "$DB" "$id" held | awk '$1 == 1 { n++ } END { print n + 0 }')
check "real time: held rows as held_steps says ($n_held)" eq "$n_held" "$held"
jit=$(metric "$DB" "$id" jitter_p99_us) miss=$(metric "$DB" "$id" deadline_misses)
check "real time: jitter_p99_us a finite number ($jit)" finite "$jit"
check "real time: jitter_p99_us at least 0 and below one period" \
  awk -v j="$jit" 'BEGIN { exit !(j != "" && j >= 0 && j < 10000) }'
check "real time: deadline_misses a whole number ($miss)" grep -qxE '[0-9]+' <<<"$miss"
echo "real time 100 Hz, 10 s: $("$HB" show "$id" --db "$DB" | grep -E 'jitter_p99|held_steps|latency_p50|latency_p99|deadline|frames_lost|link_rate' | tr -s ' ' | tr '\n' ';')"

# A busy disk (every WAL write 40 ms late): a real-time run still starts and finishes.
# The run's row, its provenance and the board's "armed" went to the store between the
# arming and the first step, a pause in the sensor stream of hundreds of ms with this
# disk: the board's 100 ms failsafe then disarmed it before step 0 (aborted, 0 rows,
# as a loaded machine sometimes made it without the hook).
id=$(HILBENCH_STORE_SLOW_WRITE_MS=40 run --board virtual --scenario hover --realtime --duration 2)
check "slow disk, real time: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
check "slow disk, real time: 200 rows" eq "$(field "$DB" "$id" samples)" 200
check "slow disk, real time: no failsafe" lacks "failsafe" "$("$HB" show "$id" --db "$DB")"

# start_running NAME ARGS...: a run on the virtual board in the background (its output
# in $T/NAME.out/.err), back once the store says it is running (up to 60 s of set-up
# on a loaded machine); hb is its pid.
start_running() {
  local name=$1; shift
  "$HB" run --db "$DB" --board virtual --scenario hover "$@" >"$T/$name.out" 2>"$T/$name.err" &
  hb=$!
  CHILDREN+=($hb)
  for _ in $(seq 600); do
    "$HB" list --db "$DB" --status running | grep -q virtual && break
    sleep 0.1
  done
}

# Kill the virtual board in the middle of a run.
start_running kill --lockstep --duration 60
vb=$(pgrep -P "$hb" -f hilbench-vboard | head -n 1)
check "lockstep: the vboard runs --fast" grep -qx -- --fast < <(tr '\0' '\n' <"/proc/$vb/cmdline")
sleep 1
kill -9 "$vb" 2>/dev/null
t0=$(date +%s.%N)
for _ in $(seq 100); do kill -0 "$hb" 2>/dev/null || break; sleep 0.05; done
wait "$hb"
rc=$?
dt=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
id=$(tail -n 1 "$T/kill.out")
check "killed board: run exits 1" [ "$rc" -eq 1 ]
check "killed board: aborted within 2 s (${dt} s)" le "$dt" 2
check "killed board: status aborted" eq "$(field "$DB" "$id" status)" aborted
check "killed board: reason names the board" grep -q "virtual board" <<<"$(reason "$DB" "$id")"
# every row the run made is stored (the writer's last batch too): as many as the steps
# the command line reports, and one for every answered frame (a step whose answer came
# is a row, whether or not the board then died before saying it went idle)
steps=$(sed -n 's/^hilbench: hover aborted: \([0-9]*\) steps .*/\1/p' "$T/kill.err")
n=$(field "$DB" "$id" samples)
check "killed board: rows kept ($n)" gt "$n" 0
check "killed board: every step's row stored ($n rows, $steps steps said)" eq "$n" "$steps"
check "killed board: a row for every answered frame ($n rows, $(metric "$DB" "$id" frames_received) answered)" \
  eq "$n" "$(metric "$DB" "$id" frames_received)"
echo "killed board: noticed and aborted in $dt s; reason: $(reason "$DB" "$id")"
# The same, deterministic: the board killed (test hook) as soon as step 50's answer has
# come and before it says it went idle. Steps 0 to 50 were answered: 51 rows (the row
# of step 50 was lost, 50 stored, before the fix).
id=$(HILBENCH_TEST_KILL_BOARD_AT_STEP=50 run --board virtual --scenario hover --lockstep --duration 3)
steps=$(sed -n 's/^hilbench: hover aborted: \([0-9]*\) steps .*/\1/p' "$T/err")
check "killed after step 50's answer: aborted, link lost ($(reason "$DB" "$id"))" \
  grep -q "^link lost: the virtual board was killed" <<<"$(reason "$DB" "$id")"
check "killed after step 50's answer: 51 rows" eq "$(field "$DB" "$id" samples)" 51
check "killed after step 50's answer: 51 frames answered" eq "$(metric "$DB" "$id" frames_received)" 51
check "killed after step 50's answer: the command line says 51 steps ($steps)" eq "$steps" 51
id=$(run --board virtual --scenario hover --lockstep --duration 1)
check "after a killed board the next run works" eq "$(field "$DB" "$id" status)" done

# Kill the server itself mid-run: the board's messages so far were stored as they came.
start_running kill9 --lockstep --duration 60
sleep 0.5
kill -9 "$hb" 2>/dev/null
wait "$hb" 2>/dev/null
kid=$("$HB" list --db "$DB" --json | python3 -c 'import json,sys; print(max(e["id"] for e in json.load(sys.stdin)["experiments"]))')
ev=$("$HB" show "$kid" --db "$DB" --json)
check "server killed mid-run: marked interrupted" eq "$(field "$DB" "$kid" status)" interrupted
check "server killed mid-run: the board's build id and arming kept as events" \
  python3 -c 'import json,sys; e=[x["message"] for x in json.load(sys.stdin)["events"] if x["kind"]=="board"]; sys.exit(0 if any(m.startswith("hilbench-fw") for m in e) and any(m.startswith("armed") for m in e) else 1)' <<<"$ev"

# Corrupted bytes between server and board.
id=$(HILBENCH_LINK_CORRUPT=0.001 run --board virtual --scenario hover --lockstep --duration 3)
check "0.1 % corrupted: done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "0.1 % corrupted: CRC errors counted" gt "$(metric "$DB" "$id" crc_errors)" 0
check "0.1 % corrupted: bytes were corrupted" gt "$(metric "$DB" "$id" link_bytes_corrupted)" 0
echo "0.1 % corrupted: $("$HB" show "$id" --db "$DB" | grep -E 'crc_errors|frames_lost|sensor_retries|link_bytes_corrupted' | tr -s ' ' | tr '\n' ';')"
# 1 %: half the 72-byte sensor frames are lost. The set-up (parameters, calibration,
# arming) must succeed on every seed; the run itself may then trip the board's own
# 100 ms failsafe (eight frames in a row lost on the link, at the vboard's ~13 ms of
# MCU time per exchange), which aborts it with the board's reason. With the failsafe's
# timeout at 500 ms the run completes and hovers.
for seed in 1 2 3; do
  id=$(HILBENCH_LINK_CORRUPT=0.01 run --board virtual --scenario hover --lockstep --duration 3 --seed $seed)
  st=$(field "$DB" "$id" status) why=$(reason "$DB" "$id")
  check "1 % corrupted, seed $seed: the set-up succeeds ($st: $why)" \
    grep -qE '^(done|aborted)$' <<<"$st"
  [ "$st" = done ] || check "1 % corrupted, seed $seed: aborted only by the board's failsafe" \
    grep -qE 'the board (failed safe|disarmed itself)' <<<"$why"
  echo "1 % corrupted, seed $seed: status $st, $(field "$DB" "$id" samples) of 300 rows; $("$HB" show "$id" --db "$DB" | grep -E 'crc_errors|sensor_retries|link_bytes_corrupted' | tr -s ' ' | tr '\n' ';') $why"
done
id=$(HILBENCH_LINK_CORRUPT=0.01 run --board virtual --scenario hover --lockstep --duration 3 --seed 7 --set FS_TIMEOUT_MS=500)
check "1 % corrupted, FS_TIMEOUT_MS=500: done ($(reason "$DB" "$id"))" eq "$(field "$DB" "$id" status)" done
dev=$(col "$DB" "$id" alt_m | awk '{ d = $1 - 1.0; if (d < 0) d = -d; if (d > m) m = d } END { print m + 0 }')
check "1 % corrupted, FS_TIMEOUT_MS=500: hovers within 10 cm of 1 m ($dev m)" le "$dev" 0.10
check "1 % corrupted, FS_TIMEOUT_MS=500: CRC errors counted" gt "$(metric "$DB" "$id" crc_errors)" 50
echo "1 % corrupted, FS_TIMEOUT_MS=500: $(field "$DB" "$id" status), max off 1 m $dev m; $("$HB" show "$id" --db "$DB" | grep -E 'crc_errors|sensor_retries' | tr -s ' ' | tr '\n' ';')"

# board check on the virtual board.
"$HB" board check virtual >"$T/out"
check "board check virtual exits 0" [ $? -eq 0 ]
check "board check virtual names the firmware" grep -q "hilbench-fw" "$T/out"

# This process stalls mid-run (SIGSTOP for 300 ms, real time): the board's 100 ms
# sensor-timeout failsafe disarms it, and the run must end aborted with the board's
# reason and its rows, not done with half of them at idle PWM. (The real-time run
# above, with no stall, stays done.)
start_running stop --realtime --duration 8
vb=$(pgrep -P "$hb" -f hilbench-vboard | head -n 1)
check "real time: the vboard runs --realtime" grep -qx -- --realtime < <(tr '\0' '\n' <"/proc/$vb/cmdline")
# stalled once the steps are under way (rows stored), not during the set-up's end
for _ in $(seq 100); do
  "$HB" list --db "$DB" --status running | awk '/virtual/ && $7 > 50 { f = 1 } END { exit !f }' && break
  sleep 0.1
done
sleep 1
kill -STOP "$hb"; sleep 0.3; kill -CONT "$hb"
wait "$hb"
rc=$?
id=$(tail -n 1 "$T/stop.out")
check "stalled server: run exits 1 ($(tail -n 1 "$T/stop.err"))" [ "$rc" -eq 1 ]
check "stalled server: status aborted" eq "$(field "$DB" "$id" status)" aborted
check "stalled server: reason is the board's failsafe" \
  grep -q "the board failed safe: failsafe" <<<"$(reason "$DB" "$id")"
n=$(field "$DB" "$id" samples)
check "stalled server: rows kept ($n)" gt "$n" 0
check "stalled server: ended early ($n of 800 rows)" [ "${n:-800}" -lt 800 ]
check "stalled server: missed releases counted ($(metric "$DB" "$id" deadline_misses))" \
  ge "$(metric "$DB" "$id" deadline_misses)" 20
# the stall is jitter in full, against the release as it was due (it was taken after
# the release had been moved past the stall: 300 ms at 100 Hz stored as < 10 ms)
jmax=$(metric "$DB" "$id" jitter_max_us)
check "stalled server: the stall in jitter_max_us ($jmax us >= 250000)" ge "$jmax" 250000
echo "stalled server: $n rows; deadline_misses $(metric "$DB" "$id" deadline_misses); jitter_max_us $jmax; reason: $(reason "$DB" "$id")"

summary
