#!/usr/bin/env bash
# test_hil_garbage_tcp.sh — a tcp bridge whose board sends bytes that never parse (a
# bridge's serial side at the wrong baud rate looks like this): the run's stored reason
# is whole (not cut mid-word) and gives a bridge's advice, its serial side's baud, not
# serial:PATH@BAUD, which a tcp user cannot give; `board check` says it the same way.
# The bytes are a fixed pseudo-random stream (seeded), so what parses is the same every
# time: nothing.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/garbage.db
not_grep_text() { ! grep -qF -- "$1" <<<"$2"; }
python3 - "$T/noise.bin" <<'PY'
import random, sys
r = random.Random(5)
open(sys.argv[1], 'wb').write(bytes(r.randrange(256) for _ in range(300000)))
PY
gport=$((20000 + RANDOM % 20000))
socat "TCP-LISTEN:$gport,bind=127.0.0.1,reuseaddr,fork" SYSTEM:"cat '$T/noise.bin'; sleep 20" \
  2>"$T/socat.err" &
CHILDREN+=($!)
for _ in $(seq 50); do (exec 3<>"/dev/tcp/127.0.0.1/$gport") 2>/dev/null && break; sleep 0.1; done
check "the garbage bridge listens" bash -c "exec 3<>/dev/tcp/127.0.0.1/$gport" 2>/dev/null

id=$("$HB" run --db "$DB" --props-off --board "tcp:127.0.0.1:$gport" --scenario hover \
  --lockstep --duration 1 2>"$T/err")
check "run on a bridge sending garbage: failed" eq "$(field "$DB" "$id" status)" failed
why=$(reason "$DB" "$id")
check "the reason says no frame parses ($why)" \
  grep -q "^no heartbeat from tcp:127.0.0.1:$gport within [0-9]* s: bytes came but no MAVLink frame parses: wrong baud rate on the bridge's serial side?" <<<"$why"
check "the reason is whole: it ends with its hint's last word" grep -q "its build's BAUD)$" <<<"$why"
check "the reason gives no serial advice" not_grep_text "serial:PATH" "$why"
check "run's stderr says the same" grep -q "bridge's serial side" "$T/err"

timeout 30 "$HB" board check "tcp:127.0.0.1:$gport" >"$T/check.out" 2>&1
check "board check on the garbage bridge: exits 1" [ $? -eq 1 ]
check "board check: bytes arrive but no frame parses" grep -q "no MAVLink frame parses" "$T/check.out"
check "board check: the bridge's serial side, as the run says" \
  grep -q "wrong baud rate on the bridge's serial side?" "$T/check.out"
check "board check: no serial:PATH@BAUD over tcp" not_grep_text "serial:PATH" "$(cat "$T/check.out")"
summary
