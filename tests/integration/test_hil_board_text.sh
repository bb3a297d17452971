#!/usr/bin/env bash
# test_hil_board_text.sh — a board's words never reach a terminal raw: a STATUSTEXT
# "failsafe ESC]0;PWNED BEL ESC[2J" (a window-title change and a cleared screen) ends the
# run as a failsafe, and its text is kept, shown and logged with each control character
# as \xNN: in the stored reason and events, `run`'s stderr, `show`'s text and the serve
# log. (The test peer says TEXT at its Nth sensor frame: --say-at.)
. "$(dirname "$0")/hil_lib.sh"

DB=$T/text.db
export HILBENCH_PRIME_S=1
EVIL=$'failsafe \e]0;PWNED\a\e[2J'
SHOWN='failsafe \x1B]0;PWNED\x07\x1B[2J'
# no_controls FILE: not one byte of C0 (but the newline) or DEL in it
no_controls() { ! LC_ALL=C grep -q $'[\x01-\x09\x0b-\x1f\x7f]' "$1"; }

start_peer --say-at 300 "$EVIL"
id=$("$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$PEER_PORT" --scenario hover \
  --lockstep --duration 5 2>"$T/err")
check "the run ends on the board's failsafe ($(field "$DB" "$id" status))" \
  eq "$(field "$DB" "$id" status)" aborted
check "run's stderr: no control character" no_controls "$T/err"
check "run's stderr: the text shown as \\xNN" grep -qF "$SHOWN" "$T/err"
"$HB" show "$id" --db "$DB" >"$T/show"
check "show: no control character" no_controls "$T/show"
check "show: the reason with the text as \\xNN" grep -qF "the board failed safe: $SHOWN" "$T/show"
check "show: the board's event with it" grep -qF "board    $SHOWN" "$T/show"
"$HB" show "$id" --db "$DB" --json >"$T/show.json"
check "show --json: the stored reason holds the escapes as text" \
  grep -qF '"reason": "the board failed safe: failsafe \\x1B]0;PWNED\\x07\\x1B[2J"' "$T/show.json"

# The serve log (a terminal, often) says the run's end with its reason, cleaned too.
start_peer --say-at 300 "$EVIL"
port=$((20000 + RANDOM % 20000))
"$HB" serve --listen "127.0.0.1:$port" --db "$T/serve.db" --board "tcp:127.0.0.1:$PEER_PORT" \
  >"$T/serve.out" 2>"$T/serve.err" &
srv=$!
CHILDREN+=($srv)
for _ in $(seq 100); do grep -q "http://" "$T/serve.err" && break; sleep 0.1; done
check "serve starts" grep -q "http://" "$T/serve.err"
curl -s -H 'Content-Type: application/json' -d "{\"scenario\":\"hover\",\"board\":\"tcp:127.0.0.1:$PEER_PORT\",\"duration_s\":5,\"props_off\":true,\"mode\":\"lockstep\"}" \
  "http://127.0.0.1:$port/api/experiments" >"$T/post"
for _ in $(seq 300); do grep -q "run 1 on .*: aborted" "$T/serve.err" && break; sleep 0.1; done
check "the serve log says the run's end ($(tail -n 1 "$T/serve.err" | cat -v))" grep -q "run 1 on .*: aborted" "$T/serve.err"
check "the serve log: no control character" no_controls "$T/serve.err"
check "the serve log: the text shown as \\xNN" grep -qF "$SHOWN" "$T/serve.err"
kill -TERM "$srv"
wait "$srv"
summary
