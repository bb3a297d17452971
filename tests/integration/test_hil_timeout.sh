#!/usr/bin/env bash
# test_hil_timeout.sh — what a run's wall clock decides: a run that takes longer than
# its limit is aborted with the reason "timeout: ...", its rows so far kept (the limit
# is 60 s + 10 x the duration; HILBENCH_RUN_TIMEOUT_S sets it for a test), on a board
# and on `none`; a real-time run without SCHED_FIFO or mlockall keeps a warning saying
# so among its events.
. "$(dirname "$0")/hil_lib.sh"
DB=$T/timeout.db

start_peer
id=$(HILBENCH_RUN_TIMEOUT_S=1 "$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" \
  --scenario hover --realtime --rate 100 --duration 5 2>"$T/err")
rc=$?
check "real time past its limit: exits 1 ($(cat "$T/err"))" [ "$rc" -eq 1 ]
check "real time past its limit: aborted" eq "$(field "$DB" "$id" status)" aborted
check "real time past its limit: reason says timeout" grep -q "^timeout: the run took more than 1 s" <(reason "$DB" "$id")
n=$(field "$DB" "$id" samples)
check "real time past its limit: the rows of about 1 s kept ($n)" test "$n" -ge 90 -a "$n" -le 200
check "real time past its limit: the reason is an event" grep -q "timeout" <("$HB" show "$id" --db "$DB")

id=$(HILBENCH_RUN_TIMEOUT_S=0.01 "$HB" sim --db "$DB" --scenario hover --duration 3600 2>"$T/err")
check "sim past its limit: exits 1" [ $? -eq 1 ]
check "sim past its limit: aborted with timeout" grep -q "^timeout:" <(reason "$DB" "$id")
check "sim past its limit: rows kept" [ "$(field "$DB" "$id" samples)" -gt 0 ]

id=$("$HB" sim --db "$DB" --scenario hover --duration 2 2>"$T/err")
check "within the default limit: done" eq "$(field "$DB" "$id" status)" done
# without the capabilities for SCHED_FIFO and mlockall (as a user not permitted them)
start_peer
capsh --drop=cap_sys_nice,cap_ipc_lock -- -c "'$HB' run --db '$DB' --props-off \
  --board tcp:127.0.0.1:$PEER_PORT --scenario hover --realtime --rate 100 --duration 1" \
  >"$T/out" 2>"$T/err"
id=$(tail -n 1 "$T/out")
check "not permitted: the run still done ($(tail -n 1 "$T/err"))" eq "$(field "$DB" "$id" status)" done
check "not permitted: said on stderr" grep -q "SCHED_FIFO not permitted" "$T/err"
check "not permitted: kept as a warning event" grep -q "warning.*SCHED_FIFO not permitted.*mlockall not permitted" \
  <("$HB" show "$id" --db "$DB")
check "not permitted: sched_fifo false" eq "$(metric "$DB" "$id" sched_fifo)" false
summary
