#!/usr/bin/env bash
# test_hil_vboard_faults.sh — the virtual board's faults and the run's process
# hygiene: a vboard frozen (SIGSTOP) during the set-up fails the run within seconds
# (it used to wait 5 s per frame), and one frozen mid-run in lockstep aborts it
# within ~3 s (it used to take 10) with "board silent"; a Ctrl-C to the terminal's
# process group stops the run ("stopped", the board disarmed, rows kept), since the
# vboard has its own process group and does not die first; a SIGKILLed hilbench
# takes its vboard with it and leaves no log file behind (the log is unlinked at once,
# in $TMPDIR); a real-time rate above the link's capacity is warned about and its
# latency stays bounded (frames that would queue are skipped and counted, as held
# steps and not as deadline misses).
. "$(dirname "$0")/hil_lib.sh"

for f in build/hilbench-vboard build/firmware_shim.elf; do
  [ -e "$f" ] || { echo "missing $f (run make)"; echo "0 passed, 1 failed"; exit 1; }
done
DB=$T/vfaults.db
now_ms() { date +%s%3N; }
# vboard_of PID: the vboard child of hilbench PID, once the run is running (or set-up
# has begun, with "setup"); sets VB.
vboard_of() {
  VB=""
  for _ in $(seq 150); do
    VB=$(pgrep -P "$1" -f hilbench-vboard | head -n 1)
    if [ -n "$VB" ]; then
      [ "${2:-}" = setup ] && break
      "$HB" list --db "$DB" --status running | grep -q virtual && break
    fi
    sleep 0.1
  done
}
gone() { ! kill -0 "$1" 2>/dev/null; }

# ---- frozen during the set-up (lockstep, a 300 s priming: ~30 s of frames) ---------
HILBENCH_PRIME_S=300 "$HB" run --db "$DB" --board virtual --scenario hover --lockstep --duration 2 \
  >"$T/out" 2>"$T/err" &
hb=$!
CHILDREN+=($hb)
vboard_of "$hb" setup
CHILDREN+=($VB)
sleep 2
kill -STOP "$VB"
t0=$(now_ms)
wait "$hb"
rc=$? dt=$(($(now_ms) - t0))
id=$(tail -n 1 "$T/out")
check "vboard frozen in set-up: exits 1" [ "$rc" -eq 1 ]
check "vboard frozen in set-up: failed" eq "$(field "$DB" "$id" status)" failed
check "vboard frozen in set-up: board silent ($(reason "$DB" "$id"))" grep -q "^board silent during set-up" <<<"$(reason "$DB" "$id")"
check "vboard frozen in set-up: over within 4 s of the freeze (${dt} ms)" le "$dt" 4000
check "vboard frozen in set-up: the frozen vboard reaped" gone "$VB"

# ---- frozen mid-run ----------------------------------------------------------------------
# freeze_mid_run MODE: a 600 s hover in MODE whose vboard is SIGSTOPped after 1 s of
# steps; sets id and dt (ms from the freeze to the run's end).
freeze_mid_run() {
  HILBENCH_PRIME_S=1 "$HB" run --db "$DB" --board virtual --scenario hover "$1" --duration 600 \
    >"$T/out" 2>"$T/err" &
  hb=$!
  CHILDREN+=($hb)
  vboard_of "$hb"
  CHILDREN+=($VB)
  sleep 1
  kill -STOP "$VB"
  t0=$(now_ms)
  wait "$hb"
  dt=$(($(now_ms) - t0))
  id=$(tail -n 1 "$T/out")
}
freeze_mid_run --lockstep
check "vboard frozen mid-run: aborted" eq "$(field "$DB" "$id" status)" aborted
check "vboard frozen mid-run: board silent ($(reason "$DB" "$id"))" \
  grep -q "^board silent: \(no answer to the sensor frame of t = .* for 2 s\|the virtual board answered the sensor frame of t = .* but did not finish its step for 2 s\)" <<<"$(reason "$DB" "$id")"
check "vboard frozen mid-run: over within 3.5 s (${dt} ms; was 10 s)" le "$dt" 3500
check "vboard frozen mid-run: rows kept" gt "$(field "$DB" "$id" samples)" 50
check "vboard frozen mid-run: the frozen vboard reaped" gone "$VB"
# In real time the frames the frozen board leaves unanswered soon pass the bound on
# frames in flight, so the steps after them are skipped (a frame every 40 ms still
# goes): its 2 s of silence end the run, or, where the link's buffer fills first, the
# write deadline; the reason says which.
freeze_mid_run --realtime
check "vboard frozen in real time: aborted" eq "$(field "$DB" "$id" status)" aborted
check "vboard frozen in real time: board silent or stopped reading ($(reason "$DB" "$id"))" \
  grep -q "^\(link lost: the board stopped reading its link (the virtual board: wrote [0-9]* of [0-9]* bytes before the deadline)\|board silent: no answer for 2 s\)" <<<"$(reason "$DB" "$id")"
check "vboard frozen in real time: over within 3.5 s (${dt} ms)" le "$dt" 3500
check "vboard frozen in real time: the frozen vboard reaped" gone "$VB"

# ---- Ctrl-C: SIGINT to the whole process group -----------------------------------------
HILBENCH_PRIME_S=1 setsid "$HB" run --db "$DB" --board virtual --scenario hover --realtime --duration 60 \
  >"$T/out" 2>"$T/err" &
sid=$!
CHILDREN+=($sid)
hb=""
for _ in $(seq 50); do
  hb=$(pgrep -f "hilbench run --db $DB --board virtual --scenario hover --realtime" | head -n 1)
  [ -n "$hb" ] && break
  sleep 0.1
done
vboard_of "$hb"
CHILDREN+=($VB)
check "the vboard has a process group of its own" \
  [ "$(ps -o pgid= -p "$VB" | tr -d ' ')" != "$(ps -o pgid= -p "$hb" | tr -d ' ')" ]
sleep 1.5
kill -INT -- "-$(ps -o pgid= -p "$hb" | tr -d ' ')"
for _ in $(seq 100); do gone "$hb" && break; sleep 0.1; done
id=$(tail -n 1 "$T/out")
check "Ctrl-C: aborted" eq "$(field "$DB" "$id" status)" aborted
check "Ctrl-C: the reason is stopped ($(reason "$DB" "$id"))" eq "$(reason "$DB" "$id")" stopped
check "Ctrl-C: the board disarmed (its message kept)" grep -q "board *disarmed" <("$HB" show "$id" --db "$DB")
check "Ctrl-C: rows kept" gt "$(field "$DB" "$id" samples)" 50
check "Ctrl-C: no vboard left behind" gone "$VB"

# The same for `serve --board virtual` (a terminal's Ctrl-C to the server).
PORT=$((20000 + RANDOM % 20000))
HILBENCH_PRIME_S=1 setsid "$HB" serve --listen "127.0.0.1:$PORT" --db "$T/serve.db" --board virtual \
  >"$T/serve.out" 2>"$T/serve.err" &
CHILDREN+=($!)
for _ in $(seq 50); do curl -s "http://127.0.0.1:$PORT/api/scenarios" >/dev/null && break; sleep 0.1; done
curl -s -X POST -H 'Content-Type: application/json' \
  -d '{"scenario":"hover","board":"virtual","mode":"realtime","duration_s":60}' \
  "http://127.0.0.1:$PORT/api/experiments" >"$T/post.json"
srv=$(pgrep -f "hilbench serve --listen 127.0.0.1:$PORT" | head -n 1)
for _ in $(seq 100); do "$HB" list --db "$T/serve.db" --status running 2>/dev/null | grep -q virtual && break; sleep 0.1; done
VB=$(pgrep -P "$srv" -f hilbench-vboard | head -n 1)
CHILDREN+=($VB)
sleep 1.5
kill -INT -- "-$(ps -o pgid= -p "$srv" | tr -d ' ')"
for _ in $(seq 100); do gone "$srv" && break; sleep 0.1; done
check "serve, Ctrl-C: the run aborted as stopped ($(reason "$T/serve.db" 1))" \
  grep -q "^stopped" <<<"$(reason "$T/serve.db" 1)"
check "serve, Ctrl-C: the board disarmed" grep -q "board *disarmed" <("$HB" show 1 --db "$T/serve.db")
check "serve, Ctrl-C: no vboard left behind" gone "$VB"

# ---- hilbench SIGKILLed: its vboard dies, no log file is left ------------------------
mkdir "$T/tmp"
HILBENCH_PRIME_S=1 TMPDIR=$T/tmp "$HB" run --db "$DB" --board virtual --scenario hover --realtime \
  --duration 60 >/dev/null 2>&1 &
hb=$!
CHILDREN+=($hb)
vboard_of "$hb"
CHILDREN+=($VB)
log=$(readlink "/proc/$VB/fd/2")
check "the vboard's log is in \$TMPDIR, unlinked ($log)" grep -q "^$T/tmp/hilbench-vboard-.* (deleted)$" <<<"$log"
kill -9 "$hb"
wait "$hb" 2>/dev/null
for _ in $(seq 30); do gone "$VB" && break; sleep 0.1; done
check "hilbench SIGKILLed: its vboard dies with it" gone "$VB"
check "hilbench SIGKILLed: no log file left" [ -z "$(ls -A "$T/tmp")" ]

# ---- a real-time rate above the link's capacity ----------------------------------------
id=$(HILBENCH_PRIME_S=1 "$HB" run --db "$DB" --board virtual --scenario hover --realtime --rate 200 \
  --duration 3 2>"$T/err")
check "200 Hz (above the ~139 frames/s of 115200 baud): done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "200 Hz: warned on stderr" grep -q "real time at 200 Hz needs about .* more than the link's" "$T/err"
check "200 Hz: the warning stored" grep -q "warning *real time at 200 Hz needs" <("$HB" show "$id" --db "$DB")
p99=$(metric "$DB" "$id" latency_p99_ms)
check "200 Hz: the latency stays bounded (p99 $p99 ms; it grew to a second)" le "$p99" 60
check "200 Hz: the skipped frames counted" gt "$(metric "$DB" "$id" frames_skipped)" 100
skipped=$(metric "$DB" "$id" frames_skipped) miss=$(metric "$DB" "$id" deadline_misses)
# a skipped frame is the link's lateness, not the step's (DESIGN.md): held, and not a
# deadline miss (a loaded machine may still miss a few steps of its own)
check "200 Hz: and as held steps" ge "$(metric "$DB" "$id" held_steps)" "$((skipped / 2))"
check "200 Hz: but not as deadline misses ($miss of $skipped)" le "$miss" "$((skipped / 10))"
# held, row by row, where frames are skipped: 1 exactly where no fresh answer (no
# latency) was applied; a skipped step that applies one that came is not held
rows=$("$HB" export "$id" --db "$DB" --format csv | awk -F, '
  NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
  { h = $c["held"]; l = $c["latency_ms"]; if ((h == 1) != (l == "")) bad++; if (h == 0) fresh++ }
  END { printf "%d %d\n", bad, fresh }')
read -r bad fresh <<<"$rows"
check "200 Hz: held = no fresh answer applied, every row ($bad disagree)" eq "$bad" 0
check "200 Hz: the steps that applied an answer are not held ($fresh of 600)" \
  eq "$fresh" "$((600 - $(metric "$DB" "$id" held_steps)))"
id=$(HILBENCH_PRIME_S=1 "$HB" run --db "$DB" --board virtual --scenario hover --realtime --rate 100 \
  --duration 2 2>"$T/err")
check "100 Hz: done" eq "$(field "$DB" "$id" status)" done
check "100 Hz: no warning" [ "$(grep -c "needs about" "$T/err")" -eq 0 ]
check "100 Hz: nothing skipped" eq "$(metric "$DB" "$id" frames_skipped)" 0

# A vboard stopped by SIGTERM mid-run (someone's kill, a shutdown): the run's reason
# says the signal, from the vboard's last word, not just "exited".
HILBENCH_PRIME_S=0.5 "$HB" run --db "$DB" --board virtual --scenario hover --realtime --rate 100 \
  --duration 20 >"$T/sigterm.id" 2>"$T/err" &
run_pid=$!
vb_pid=
for _ in $(seq 200); do
  vb_pid=$(pgrep -P "$run_pid" hilbench-vboard | head -n 1)
  [ -n "$vb_pid" ] && grep -q . <("$HB" list --db "$DB" --status running | awk 'NR > 1') && break
  sleep 0.05
done
sleep 1.5 # into the steps
[ -n "$vb_pid" ] && kill -TERM "$vb_pid"
wait "$run_pid"
id=$(cat "$T/sigterm.id")
check "vboard SIGTERM mid-run: aborted" eq "$(field "$DB" "$id" status)" aborted
check "vboard SIGTERM mid-run: the reason names the signal ($(reason "$DB" "$id"))" \
  grep -q "link lost: the virtual board exited: vboard: stopped by signal 15 (Terminated)" <<<"$(reason "$DB" "$id")"

# A vboard or firmware the environment names but that is not there: the variable and
# the path are named (not "run make", which would not help).
for var in HILBENCH_VBOARD HILBENCH_FIRMWARE_ELF; do
  id=$(env "$var=$T/no-such-file" "$HB" run --db "$DB" --board virtual --scenario hover --duration 1 2>"$T/err")
  check "$var missing: failed" eq "$(field "$DB" "$id" status)" failed
  check "$var missing: the reason names it and its path" \
    grep -q "$var names $T/no-such-file, which cannot be read" <<<"$(reason "$DB" "$id")"
done

# A stop while the virtual board is still starting (one that never says it is up) is
# answered then, not when the start-up allowance runs out, and the run ends for the
# stop: aborted, "stopped", the stage named.
printf '#!/bin/sh\nexec sleep 1000\n' >"$T/slow-vboard"
chmod +x "$T/slow-vboard"
HILBENCH_VBOARD="$T/slow-vboard" "$HB" run --db "$DB" --board virtual --scenario hover \
  --duration 1 >"$T/slow.id" 2>"$T/slow.err" &
run_pid=$!
for _ in $(seq 1 100); do [ -n "$(pgrep -P "$run_pid")" ] && break; sleep 0.05; done # its child
sleep 0.3
kill -INT "$run_pid"
wait "$run_pid"
id=$(cat "$T/slow.id")
check "stop while the vboard starts: aborted ($(field "$DB" "$id" status))" eq "$(field "$DB" "$id" status)" aborted
check "stop while the vboard starts: the stop is the reason ($(reason "$DB" "$id"))" \
  grep -q "^stopped while the virtual board was starting" <<<"$(reason "$DB" "$id")"

summary
