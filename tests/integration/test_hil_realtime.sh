#!/usr/bin/env bash
# test_hil_realtime.sh — real-time runs, what their figures and warnings say:
# 1. a 100 Hz step-roll on the virtual board: the step where the roll setpoint changes
#    (at t = 1 s, with the second's GPS and heartbeat) does not push the next step's
#    frame off the link: no frame skipped, every step's frame sent, and a skip would be
#    frames_skipped, not a deadline miss (the one figure here a loaded machine can
#    move is bounded, not zero); held means "no fresh answer applied", row by row
#    (step 0 included: it flies the set-up's at-rest answer); wall_s is the steps'
#    wall time, the teardown and commit after the last row excluded;
#    a setpoint change sends only its changed message (the tcp peer's log, lockstep);
# 2. a board that cannot keep up (the peer answering 15 ms late at 100 Hz) ends done
#    with a warning (stderr and an event) saying so; a clean one has none, nor has a
#    run that ended aborted (a board frozen mid-run: its reason says board silent, and
#    "lower --rate" would be wrong), nor one of a single step (step 0 flies the set-up's
#    answer: held, and left out of the held fraction; under 1 s of steps is too few);
# 3. rows the store could not keep up with (a slowed store, a small ring) end the run
#    done with a warning naming how many; the final commit says how far it is, and a
#    stop during it is answered at once and the process exits once the rows are in;
#    wall_s there is the steps' 3 s, not the commit's seconds. The writer takes the
#    ring's rows a batch at a time, and a batch of ~1000 rows takes it seconds on this
#    store (50 ms a WAL write): 2 s of steps at 1000 Hz left it ~18 rows short of a drop
#    (once in 7 runs none dropped), 3 s drop ~1000 (the ring fills while the first big
#    batch is still being written). A slower store (200 ms) stalls the set-up's own
#    writes past the board's 2 s silence limit instead.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/rt.db
not() { ! "$@"; } 2>/dev/null
not_grep() { ! grep -q "$1" "$2"; }
run() { "$HB" run --db "$DB" "$@" 2>"$T/err"; }
col() { "$HB" export "$2" --db "$1" --format csv | awk -F, -v k="$3" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == k) c = i; next } { print $c }'; }

# ---- 1. the setpoint burst on the virtual board ----------------------------------
id=$(run --board virtual --scenario step-roll --realtime --rate 100 --duration 4)
check "step-roll 100 Hz real time done ($(cat "$T/err"))" eq "$(field "$DB" "$id" status)" done
skipped=$(metric "$DB" "$id" frames_skipped) miss=$(metric "$DB" "$id" deadline_misses)
echo "step-roll 100 Hz: frames_skipped $skipped deadline_misses $miss held_steps $(metric "$DB" "$id" held_steps)"
# the byte budget is deterministic: 47 + 72 + 17 + 44 B at t = 1 s fit (both setpoint
# messages, 241 B, did not, and the step after was skipped)
check "step-roll: no frame skipped ($skipped)" eq "$skipped" 0
check "step-roll: every step's frame sent" eq "$(metric "$DB" "$id" frames_sent)" 400
# (a miss is the machine's: 0 when idle; a loaded CI machine may stall the thread)
check "step-roll: deadline misses bounded on a loaded machine ($miss)" le "$miss" 20
# held, row by row: 1 exactly where no latency (no fresh answer) is recorded
bad=$("$HB" export "$id" --db "$DB" --format csv | awk -F, '
  NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
  { h = $c["held"]; l = $c["latency_ms"]; if ((h == 1) != (l == "")) n++ }
  END { print n + 0 }')
check "held = no fresh answer applied, every row ($bad disagree)" eq "$bad" 0
check "step 0 is held (the set-up's answer)" eq "$(col "$DB" "$id" held | head -n 1)" 1
n_held=$(col "$DB" "$id" held | awk '$1 == 1 { n++ } END { print n + 0 }')
check "held rows as held_steps says ($n_held)" eq "$n_held" "$(metric "$DB" "$id" held_steps)"
wall=$(metric "$DB" "$id" wall_s) last=$(col "$DB" "$id" wall_s | tail -n 1)
check "wall_s ($wall) is the steps' wall time: within 50 ms of the last row's ($last)" \
  awk -v w="$wall" -v l="$last" 'BEGIN { exit !(w != "" && w >= l && w - l < 0.05) }'
check "wall_s about the 4 s of steps ($wall)" awk -v w="$wall" 'BEGIN { exit !(w >= 3.99 && w < 4.3) }'
check "the CLI's wall time is wall_s" grep -q "in $(printf '%.3f' "$wall") s wall" "$T/err"

# Only the changed message: over the peer (lockstep), between arming and disarming no
# step's burst (the messages after one sensor frame, before the next) carries both the
# attitude and the position target (the roll change sent both before, 108 B); the
# change's attitude target is there, and the refreshes of both.
HIL_PEER_LOG=$T/peer.msgs start_peer
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario step-roll --lockstep --duration 3)
check "peer step-roll done" eq "$(field "$DB" "$id" status)" done
burst=$(awk '
  $1 == "rx" && $2 == 76 && $3 == 400 { armed = ($4 == 1) }
  $1 == "rx" && $2 == 107 && $3 != t { t = $3; if (a && p) both++; a = p = 0 }
  armed && $1 == "rx" && $2 == 82 { a = 1; n82++ }
  armed && $1 == "rx" && $2 == 84 { p = 1; n84++ }
  END { printf "%d %d %d\n", both, n82, n84 }' "$T/peer.msgs")
read -r both n82 n84 <<<"$burst"
check "a roll change sends the attitude target only ($both bursts with both)" eq "$both" 0
check "the change and the refreshes went out ($n82 attitude, $n84 position)" \
  [ "$n82" -ge 2 -a "$n84" -ge 2 ]

# A stopped real-time run waits for the answers still in flight: the board answered
# every frame it was sent, so none is counted lost (each stop once cost 1-2 "lost").
HILBENCH_PRIME_S=0.5 "$HB" run --db "$DB" --board virtual --scenario hover --realtime --rate 130 \
  --duration 20 >"$T/stop.id" 2>"$T/err" &
pid=$!
for _ in $(seq 200); do grep -q . <("$HB" list --db "$DB" --status running | awk 'NR > 1') && break; sleep 0.05; done
sleep 2
kill -INT "$pid"
wait "$pid"
id=$(cat "$T/stop.id")
check "stopped mid-run: aborted, stopped" eq "$(field "$DB" "$id" status)/$(reason "$DB" "$id")" aborted/stopped
check "stopped mid-run: no frame counted lost ($(metric "$DB" "$id" frames_lost) of $(metric "$DB" "$id" frames_sent))" \
  eq "$(metric "$DB" "$id" frames_lost)" 0

# Real time on a link that corrupts 1 % of its bytes (half the frames and answers
# lost): the set-up still arms, every time (a burst paced by the board's answers once
# spread beyond the board's 100 ms window there and failed a third of these).
armed_ok=0
for i in 1 2 3 4; do
  id=$(HILBENCH_PRIME_S=1 HILBENCH_LINK_CORRUPT=0.01 "$HB" run --db "$DB" --board virtual --scenario hover \
    --realtime --rate 100 --duration 0.5 2>"$T/err")
  st=$(field "$DB" "$id" status)
  [ "$st" != failed ] && armed_ok=$((armed_ok + 1))
  [ "$st" = failed ] && echo "  1 % corrupted, run $i: $(reason "$DB" "$id")"
done
check "1 % corrupted bytes, real time: the set-up arms in 4 of 4 runs ($armed_ok)" eq "$armed_ok" 4

# ---- 2. a board that cannot keep up ---------------------------------------------
start_peer --answer-delay-ms 15
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 3)
check "slow board: still done" eq "$(field "$DB" "$id" status)" done
check "slow board: a warning on stderr" grep -q "warning: the board did not keep up in real time" "$T/err"
check "slow board: the warning stored as an event" \
  grep -qE "warning +the board did not keep up" <<<"$("$HB" show "$id" --db "$DB")"
start_peer
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 2)
check "clean board: done" eq "$(field "$DB" "$id" status)" done
check "clean board: no keep-up warning" not_grep "did not keep up" "$T/err"
start_peer --freeze-after 400
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 10)
check "frozen board: aborted, board silent ($(reason "$DB" "$id"))" \
  grep -q "^board silent" <<<"$(reason "$DB" "$id")"
check "frozen board: no keep-up warning (the reason says why)" not_grep "did not keep up" "$T/err"
check "frozen board: nor among its events" \
  not grep -q "did not keep up" <<<"$("$HB" show "$id" --db "$DB")"
start_peer
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 0.01)
check "one step (0.01 s): done, its step held ($(metric "$DB" "$id" held_steps))" \
  eq "$(field "$DB" "$id" status) $(metric "$DB" "$id" held_steps)" "done 1"
check "one step (0.01 s): no keep-up warning" not_grep "did not keep up" "$T/err"
# one step of a whole second (open loop may run at 1 Hz): long enough to judge, and
# its one held step is step 0's
start_peer
id=$(run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario motor-step --realtime --rate 1 --duration 1)
check "one 1 s step: done, held" eq "$(field "$DB" "$id" status) $(metric "$DB" "$id" held_steps)" "done 1"
check "one 1 s step: no keep-up warning (step 0 is not counted)" not_grep "did not keep up" "$T/err"
# an empty HILBENCH_PRIME_S is unset (as the other hooks), not a priming of 0 s
start_peer
id=$(HILBENCH_PRIME_S= run --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover --realtime --rate 100 --duration 0.5)
prov=$("$HB" show "$id" --db "$DB" --json)
check "HILBENCH_PRIME_S empty: the real-time default 2 s priming" grep -q '"prime_s": 2.0' <<<"$prov"
check "HILBENCH_PRIME_S empty: not said to come from it" not grep -q prime_s_from <<<"$prov"

# ---- 3. rows the store could not take -------------------------------------------
start_peer
HILBENCH_TEST_RT_RING_ROWS=1024 HILBENCH_STORE_SLOW_WRITE_MS=50 \
  "$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover \
  --realtime --rate 1000 --duration 3 >"$T/slow.out" 2>"$T/slow.err" &
hb=$!
CHILDREN+=($hb)
for _ in $(seq 1200); do grep -q "committing its rows" "$T/slow.err" && break; sleep 0.05; done
check "slow store: the final commit says how far it is" grep -q "committing its rows: [0-9]* of [0-9]* stored" "$T/slow.err"
kill -TERM "$hb" 2>/dev/null
t0=$(date +%s)
for _ in $(seq 1200); do kill -0 "$hb" 2>/dev/null || break; sleep 0.05; done
check "slow store: a stop during the commit is answered at once" grep -q "(stopped: the rows already taken are written" "$T/slow.err"
check "slow store: it exits once the rows are in ($(($(date +%s) - t0)) s)" not kill -0 "$hb" 2>/dev/null
wait "$hb" 2>/dev/null
id=$(tail -n 1 "$T/slow.out")
dropped=$(metric "$DB" "$id" rows_dropped) samples=$(field "$DB" "$id" samples)
echo "slow store: rows_dropped $dropped samples $samples"
check "slow store: rows dropped ($dropped)" gt "$dropped" 0
wall=$(metric "$DB" "$id" wall_s)
check "slow store: wall_s ($wall) is the 3 s of steps, not the seconds of commit" \
  awk -v w="$wall" 'BEGIN { exit !(w != "" && w >= 2.99 && w < 3.5) }'
check "slow store: stored + dropped = the 3000 steps" eq "$((samples + dropped))" 3000
check "slow store: a warning on stderr names how many" grep -q "warning: $dropped of 3000 rows not stored" "$T/slow.err"
check "slow store: the warning stored as an event" \
  grep -qE "warning +$dropped of 3000 rows not stored" <<<"$("$HB" show "$id" --db "$DB")"

# Every metric these runs stored can be sorted and filtered on (README: "a metric"):
# the list's allow-list once missed frames_skipped, link_capacity_hz, link_measured_Bps.
keys=$(sqlite3 "$DB" "SELECT DISTINCT j.key FROM experiments, json_each(experiments.metrics) AS j ORDER BY 1")
check "the runs stored metrics ($(wc -w <<<"$keys") names)" [ "$(wc -w <<<"$keys")" -gt 20 ]
for k in $keys; do
  check "list --sort $k" "$HB" list --db "$DB" --sort "$k" --limit 1
  check "list --filter min_$k=0" "$HB" list --db "$DB" --filter "min_$k=0" --limit 1
done

summary
