# tests/integration/hil_lib.sh — shared by the HIL integration tests: the common test
# kit (tests/lib.sh), helpers to start the test MAVLink peer, and readers of what
# `hilbench show` and `export` stored. Source it.
TEST_TAG=hil
. "$(dirname "$0")/../lib.sh"
PEER=$PWD/build/tests/hil_peer

# start_peer [PEER OPTIONS]: sets PEER_PORT and PEER_LOG (its stderr, with
# HIL_PEER_DEBUG=1 in the environment) and remembers the pid for cleanup.
start_peer() {
  local out=$T/peer.$RANDOM
  PEER_LOG=$out.log
  "$PEER" "$@" >"$out" 2>"$PEER_LOG" &
  CHILDREN+=($!)
  for _ in $(seq 100); do [ -s "$out" ] && break; sleep 0.02; done
  PEER_PORT=$(head -n 1 "$out")
}

reason() { "$HB" show "$2" --db "$1" --json | sed -n 's/^  "reason": "\(.*\)",$/\1/p'; }

# The stored samples without the wall-clock columns (latency_ms, wall_s): what two
# lockstep runs with the same seed must agree on.
rows_sans_wall() {
  "$HB" export "$2" --db "$1" --format csv | awk -F, '
    NR == 1 { for (i = 1; i <= NF; i++) if ($i == "latency_ms" || $i == "wall_s") skip[i] = 1 }
    { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out $i ","; print out }'
}

# ---- the peer's message log (HIL_PEER_LOG, see hil_peer.c) -------------------------

# stream_report LOG RATE_HZ: what the server streamed, in frame time, as "name value"
# lines: span_s (first to last sensor frame), sensors (distinct frames), gps, gps_off
# (GPS gaps other than 0.1 s of frame time or other than RATE/10 sensor frames),
# gps_max_gap_s, gps_unmatched (GPS whose time is no sensor frame's), hb (heartbeats),
# hb_off (heartbeat gaps outside 1 s +-10 ms) and hb_max_gap_s; a heartbeat's time is
# the newest sensor frame's before it (the set-up sends it before its frame, a step
# after); frame_gaps_off (consecutive sensor frames further apart in frame time than
# one period, 1/RATE: set-up and run alike when RATE >= 50) and frame_gap_max_s.
stream_report() {
  awk -v rate="$2" '
    $1 == "rx" && $2 == 107 && $3 != last { s[ns++] = $3; last = $3; is_s[$3] = 1 }
    $1 == "rx" && $2 == 113 { g[ng++] = $3 }
    $1 == "rx" && $2 == 0 { nh++; if (ns) h[nt++] = last }
    END {
      per = rate / 10; j = 0
      for (i = 0; i < ng; i++) {
        if (!(g[i] in is_s)) gu++
        while (j < ns && s[j] <= g[i]) j++
        idx[i] = j # sensor frames up to this GPS
        if (!i) continue
        d = g[i] - g[i - 1]; if (d > gm) gm = d
        if (d != 100000 || idx[i] - idx[i - 1] != per) go++
      }
      for (i = 1; i < nt; i++) { d = h[i] - h[i - 1]; if (d > hm) hm = d; if (d < 990000 || d > 1010000) ho++ }
      period = 1e6 / rate
      for (i = 1; i < ns; i++) { d = s[i] - s[i - 1]; if (d > fm) fm = d; if (d != period) fo++ }
      printf "span_s %.3f\nsensors %d\ngps %d\ngps_off %d\ngps_max_gap_s %.3f\ngps_unmatched %d\nhb %d\nhb_off %d\nhb_max_gap_s %.3f\nframe_gaps_off %d\nframe_gap_max_s %.3f\n",
        ns ? (s[ns - 1] - s[0]) / 1e6 : 0, ns, ng, go, gm / 1e6, gu, nh, ho, hm / 1e6, fo, fm / 1e6 }' "$1"
}
report_value() { awk -v k="$2" '$1 == k { print $2 }' <<<"$1"; }

# teardown_report LOG: where the run ended, as "name value" lines (line numbers in the
# log; 0 when absent): disarm (the last disarm command), ack (the disarm's ACK after
# it), last_sensor, sensors_after_ack (distinct sensor frames after the ACK),
# last_motor_test, answers_after_ack (answers sent after it) and
# spinning_after_ack (of those, answers with a motor above 1000 us).
teardown_report() {
  awk '
    $1 == "rx" && $2 == 76 && $3 == 400 && $4 == 0 { disarm = NR; ack = 0; after = 0; ans = 0; spin = 0 }
    $1 == "tx" && $2 == 77 && $3 == 400 && disarm && !ack { ack = NR }
    $1 == "rx" && $2 == 76 && $3 == 209 { motor = NR }
    $1 == "rx" && $2 == 107 { last = NR; if (ack && $3 != t) after++; t = $3 }
    $1 == "tx" && $2 == 36 && ack { ans++; if ($4 > 1000 || $5 > 1000 || $6 > 1000 || $7 > 1000) spin++ }
    END { printf "disarm %d\nack %d\nlast_sensor %d\nsensors_after_ack %d\nlast_motor_test %d\nanswers_after_ack %d\nspinning_after_ack %d\n",
      disarm, ack, last, after, motor, ans, spin }' "$1"
}

# accounting WHAT ID (reads $DB): every frame a run sent is answered or lost, once:
# received + lost = sent - retries, whatever the board does with its answers
# (duplicates and strays are counted apart).
accounting() {
  local what=$1 id=$2 sent recv lost retries
  sent=$(metric "$DB" "$id" frames_sent); recv=$(metric "$DB" "$id" frames_received)
  lost=$(metric "$DB" "$id" frames_lost); retries=$(metric "$DB" "$id" sensor_retries)
  check "$what: received $recv + lost $lost = sent $sent - retries $retries" \
    [ "$((recv + lost))" -eq "$((sent - retries))" ]
}
