#!/usr/bin/env bash
# test_hil_tcp_rt.sh — real time over tcp:, where the server has no baud to budget by
# (a bridge to a serial board, a peer): the bound on frames sent and not yet answered,
# taken from the answers' own lowest latency, keeps the latency that of the board.
# 1. a board slower than the offered rate (the test peer answering each frame 12 ms
#    late: about 80 of the 100 frames a second): the steps it cannot take are skipped
#    (frames_skipped, held steps, a warning naming the rate it took), the latency p50
#    stays bounded (without the bound the frames queued in its input: p50 ~0.8 s
#    after 5 s, ~100 frames lost) and no frame goes unanswered; the skips never leave the board HIL_SKIP_MAX_GAP_MS (40
#    ms) without a frame, which the peer's log shows in the frames' own time;
# 2. a board that keeps up gets no skips (unless it stalled: its latency says so);
# 3. the same slow board in lockstep: every step waits for its answer, nothing is
#    skipped (the bound is real time's only).
# The bounds are loose on purpose (the figures are wall-clock on a shared machine):
# a p50 under 150 ms against the ~80 ms the 12 ms board holds with the bound (the
# window, 6 frames, times its step), and the seconds without it.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/tcp_rt.db
export HILBENCH_PRIME_S=1
not() { ! "$@"; }
run() { "$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover "$@" 2>"$T/err" </dev/null; }

# ---- 1. a board slower than the offered rate ---------------------------------------
HIL_PEER_LOG=$T/slow.msgs start_peer --answer-delay-ms 12
id=$(run --realtime --rate 100 --duration 5)
p50=$(metric "$DB" "$id" latency_p50_ms) skipped=$(metric "$DB" "$id" frames_skipped)
echo "slow peer 100 Hz: p50 $p50 ms p99 $(metric "$DB" "$id" latency_p99_ms) ms, skipped $skipped, held $(metric "$DB" "$id" held_steps), lost $(metric "$DB" "$id" frames_lost)"
check "a board 12 ms slow at 100 Hz over tcp: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "... 500 steps recorded" eq "$(field "$DB" "$id" samples)" 500
check "... its latency p50 under 150 ms ($p50)" le "$p50" 150
check "... the steps it cannot take are skipped ($skipped)" gt "$skipped" 20
# (a skipped step is held unless an answer came in it)
check "... held steps counted ($(metric "$DB" "$id" held_steps) held)" ge "$(metric "$DB" "$id" held_steps)" "$((skipped / 2))"
check "... no frame lost ($(metric "$DB" "$id" frames_lost))" le "$(metric "$DB" "$id" frames_lost)" 2
# (misses are the host's stalls, a few on a loaded machine, not one per skip)
check "... skips are no deadline misses ($(metric "$DB" "$id" deadline_misses))" le "$(metric "$DB" "$id" deadline_misses)" "$((skipped / 4))"
accounting "slow peer" "$id"
check "... warned, with the rate it took ($(grep -o 'took fewer.*' "$T/err" | head -c 200))" \
  grep -q "warning: the board took fewer frames than offered over tcp: $skipped of 500 steps not sent .* use --rate [0-9]* or less" "$T/err"
# in the frames' own time (the peer's log): between the arm and the disarm, no two
# sensor frames further apart than the forced frame's 40 ms and a period (the board
# fails safe at 100 ms)
gap=$(awk '$1 == "rx" && $2 == 76 && $3 == 400 { armed = ($4 == 1); last = 0 }
  armed && $1 == "rx" && $2 == 107 && $3 != last { if (last) { d = $3 - last; if (d > m) m = d } last = $3 }
  END { print m / 1000 }' "$T/slow.msgs")
check "... never more than 40 ms and a period without a frame ($gap ms at most)" le "$gap" 50.001

# ---- 2. a board that keeps up ------------------------------------------------------
start_peer
id=$(run --realtime --rate 100 --duration 4)
echo "peer 100 Hz: p50 $(metric "$DB" "$id" latency_p50_ms) ms p99 $(metric "$DB" "$id" latency_p99_ms) ms, skipped $(metric "$DB" "$id" frames_skipped)"
check "a board that keeps up over tcp: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
# A skip needs more frames unanswered than the bound (here 5, 50 ms of the 100 Hz
# periods): only a stall of the peer (an ordinary process on a loaded machine: 90 ms
# seen) makes one, and its answer's latency then shows it.
skipped=$(metric "$DB" "$id" frames_skipped) max=$(metric "$DB" "$id" latency_max_ms)
check "... nothing skipped, unless the peer stalled ($skipped skipped, latency max $max ms)" \
  awk -v n="$skipped" -v m="$max" 'BEGIN { exit !(n == 0 || (m + 0 >= 40 && n <= 20)) }'
check "... nothing lost" eq "$(metric "$DB" "$id" frames_lost)" 0
check "... and no word of frames not taken" not grep -q "took fewer frames" "$T/err"

# ---- 3. the slow board in lockstep -------------------------------------------------
start_peer --answer-delay-ms 12
id=$(run --lockstep --rate 100 --duration 1)
check "the slow board in lockstep: done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "... every step answered ($(metric "$DB" "$id" frames_received))" eq "$(metric "$DB" "$id" frames_received)" 100
check "... nothing skipped (${skipped_l:=$(metric "$DB" "$id" frames_skipped)})" \
  awk -v v="$skipped_l" 'BEGIN { exit !(v == "" || v == 0) }'
check "... no frame lost" eq "$(metric "$DB" "$id" frames_lost)" 0

summary
