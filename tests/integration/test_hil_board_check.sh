#!/usr/bin/env bash
# test_hil_board_check.sh — `hilbench board check` (and `run`) on a serial port that
# cannot be had, in the words a student sees: a port another hilbench has open, one
# another program holds with an exclusive flock, one held with TIOCEXCL (as a ground
# station does; root ignores it, so the check runs as nobody when the test is root),
# and one the user may not open (mode 000; as nobody when root). Each says what is
# wrong (port busy / permission denied) and what to do (close the other program / the
# dialout group), exits 1, and a run on it is a failed run with that reason. A silent
# port says no firmware is answering; one full of bytes that never parse says so and
# asks about the baud rate. The ports are pseudo-terminals made by socat.
# On the virtual board, the one-at-a-time figure is labelled a round-trip rate and the
# link's capacity is said apart; a board whose heartbeat says armed is not streamed
# to (the test peer, tcp:) and is not OK.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/check.db
not_grep() { ! grep -q "$1" "$2"; }
# a pty pair: $T/ttyA is the port under test (its other end, ttyB, is silent)
socat pty,raw,echo=0,link="$T/ttyA" pty,raw,echo=0,link="$T/ttyB" 2>"$T/socat.err" &
CHILDREN+=($!)
for _ in $(seq 100); do [ -e "$T/ttyA" ] && break; sleep 0.02; done
PTY=$(readlink -f "$T/ttyA")
check "a pty for the test ($PTY)" [ -c "$PTY" ]

# as_user CMD...: CMD as a user without root's overrides (nobody when root).
if [ "$(id -u)" -eq 0 ]; then
  as_user() { setpriv --reuid=65534 --regid=65534 --clear-groups -- "$@"; }
else
  as_user() { "$@"; }
fi
# hold MODE: a process holding the port (MODE flock: an exclusive flock; excl:
# TIOCEXCL), until killed; its pid in $holder.
hold() {
  python3 -c '
import fcntl, os, sys, termios, time
fd = os.open(sys.argv[2], os.O_RDWR | os.O_NOCTTY)
if sys.argv[1] == "flock": fcntl.flock(fd, fcntl.LOCK_EX)
else: fcntl.ioctl(fd, termios.TIOCEXCL)
print("held", flush=True)
time.sleep(60)' "$1" "$PTY" >"$T/hold.out" &
  holder=$!
  CHILDREN+=($holder)
  for _ in $(seq 200); do grep -q held "$T/hold.out" 2>/dev/null && break; sleep 0.02; done
}
release() { kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null; }
# says_busy WHAT FILE: the busy message and its hint
says_busy() {
  check "$1: says the port is busy" grep -q "port busy: .* is open in another program" "$2"
  check "$1: says what to do" grep -q "what to do: close the other program that has the port open" "$2"
}

# Another hilbench has it: the first waits for a heartbeat that never comes.
"$HB" board check "serial:$T/ttyA" >"$T/first.out" 2>&1 &
first=$!
CHILDREN+=($first)
# (its stdout is a file, so buffered: wait for its flock on the port instead)
for _ in $(seq 500); do flock -n "$PTY" true || break; sleep 0.02; done
"$HB" board check "serial:$T/ttyA" >"$T/out" 2>&1
rc=$?
grep -q "port busy" "$T/out" || { echo "second board check said:"; cat "$T/out"; }
check "held by another hilbench: exits 1 ($rc)" [ "$rc" -eq 1 ]
says_busy "held by another hilbench" "$T/out"
check "held by another hilbench: names it among the suspects" grep -q "another hilbench" "$T/out"
wait "$first"
rc=$?
check "a silent port: exits 1 ($rc)" [ "$rc" -eq 1 ]
grep -q "board NOT OK" "$T/first.out" || { echo "first board check said:"; cat "$T/first.out"; }
check "a silent port: no firmware answering" grep -q "no heartbeat within .* no firmware is answering" "$T/first.out"
check "a silent port: says to flash the firmware" grep -q "Flash firmware_shim" "$T/first.out"
check "a silent port: board NOT OK" grep -q "board NOT OK" "$T/first.out"

# A port full of bytes that never parse (a wrong baud rate looks like this): not "no
# firmware answering" but what arrived, and the baud rate to check. The bytes are a
# fixed pseudo-random stream at about the link's rate, so what parses is the same
# every time (nothing: no frame's checksum comes out right).
# (a pty of the feeder's own, its slave end closed: no other process holds the port,
# which board check would call busy)
cat >"$T/noise.py" <<'PY'
import os, random, sys, time
master, slave = os.openpty()
os.symlink(os.ttyname(slave), sys.argv[1])
os.close(slave)
os.set_blocking(master, False)
r = random.Random(5)
for _ in range(400):
    try:
        os.write(master, bytes(r.randrange(256) for _ in range(600)))
    except OSError:
        pass  # nobody reading yet: the pty's buffer is full, or no slave open
    time.sleep(0.05)
PY
python3 "$T/noise.py" "$T/ttyG" &
CHILDREN+=($!)
for _ in $(seq 100); do [ -e "$T/ttyG" ] && break; sleep 0.02; done
timeout 30 "$HB" board check "serial:$T/ttyG" >"$T/noise.out" 2>&1
check "garbage on the port: exits 1" [ $? -eq 1 ]
grep -q "no MAVLink frame parses" "$T/noise.out" || cat "$T/noise.out"
check "garbage on the port: bytes arrive but no frame parses" \
  grep -q "no heartbeat within .* [0-9]* bytes arrived but no MAVLink frame parses" "$T/noise.out"
check "garbage on the port: wrong baud rate?" grep -q "wrong baud rate?" "$T/noise.out"
check "garbage on the port: not called silent" not_grep "no firmware is answering" "$T/noise.out"
check "a silent port: not called garbage" not_grep "bytes arrived" "$T/first.out"

# An exclusive flock by another program (what a second hilbench meets, even as root).
hold flock
"$HB" board check "serial:$T/ttyA" >"$T/out" 2>&1
check "flock held: exits 1" [ $? -eq 1 ]
says_busy "flock held" "$T/out"
id=$("$HB" run --db "$DB" --props-off --board "serial:$T/ttyA" --scenario hover 2>"$T/err")
check "flock held: run exits 1" [ $? -eq 1 ]
check "flock held: a failed run" eq "$(field "$DB" "$id" status)" failed
check "flock held: its reason says busy ($(reason "$DB" "$id"))" grep -q "port busy" <<<"$(reason "$DB" "$id")"
release
# Once released, the port opens again (a silent one: no heartbeat, but opened).
timeout 10 "$HB" board check "serial:$T/ttyA" >"$T/out" 2>&1
check "released: the port opens" grep -q "opened (pty)" "$T/out"

# TIOCEXCL (a ground station's claim), met by a user who is not root.
chmod 666 "$PTY"
hold excl
as_user "$HB" board check "serial:$PTY" >"$T/out" 2>&1
check "TIOCEXCL held: exits 1" [ $? -eq 1 ]
says_busy "TIOCEXCL held" "$T/out"
release

# Permission denied: the port's mode 000 (a user outside dialout meets the same).
chmod 000 "$PTY"
as_user "$HB" board check "serial:$PTY" >"$T/out" 2>&1
check "mode 000: exits 1" [ $? -eq 1 ]
check "mode 000: says permission denied" grep -q "permission denied opening $PTY" "$T/out"
check "mode 000: the dialout command" grep -q "sudo usermod -aG dialout \$USER" "$T/out"
check "mode 000: what to do" grep -q "what to do: join the group the message names (or give the port to dialout), then log out and in" "$T/out"
chmod 711 "$T" # for nobody to reach its own directory in it
mkdir -m 777 "$T/nobody"
id=$(as_user "$HB" run --db "$T/nobody/db" --props-off --board "serial:$PTY" --scenario hover 2>"$T/err")
check "mode 000: run exits 1" [ $? -eq 1 ]
check "mode 000: a failed run" eq "$(field "$T/nobody/db" "$id" status)" failed
check "mode 000: its reason says permission denied" grep -q "permission denied" <<<"$(reason "$T/nobody/db" "$id")"
chmod 620 "$PTY"

# What the link figures mean. One frame at a time is a round-trip rate (74 Hz on the
# virtual board), not what the link carries streamed: that is said apart, for the
# virtual board at simavr's UART timing (11 bits a byte), as a run reckons it
# (link_capacity_hz): floor((115200 / 11 - 457) / 72) = 139.
if [ -e build/hilbench-vboard ] && [ -e build/firmware_shim.elf ]; then
  "$HB" board check virtual >"$T/out" 2>&1
  check "virtual: exits 0" [ $? -eq 0 ]
  check "virtual: the round trips are not the capacity" grep -q "sensor frames answered in 1 s, each sent only once the last was answered (a round-trip rate, not the link's capacity)" "$T/out"
  cap=$(awk 'BEGIN { printf "%d", int((115200 / 11 - 457) / 72) }')
  check "virtual: the capacity at simavr's UART timing, $cap frames a second" \
    grep -q "capacity: at 115200 baud (simavr's UART timing, 11 bits a byte) the link carries at most about $cap sensor frames per second streamed" "$T/out"
  rt=$(sed -n 's/.*link: \([0-9]*\) sensor frames answered.*/\1/p' "$T/out")
  check "virtual: the round-trip rate ($rt) below the capacity" [ "${rt:-999}" -lt "$cap" ]
else
  check "the virtual board is built (make)" false
fi

# A board whose heartbeat says it is armed: no stream of frames that would fly it,
# and not "board OK".
export HIL_PEER_LOG=$T/armed.log
start_peer --says-armed
unset HIL_PEER_LOG
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "armed: exits 1" [ $? -eq 1 ]
check "armed: says so" grep -q "ARMED: the board says it is armed" "$T/out"
check "armed: says what to do" grep -q "Disarm it" "$T/out"
check "armed: board NOT OK" grep -q "^board NOT OK: it is armed" "$T/out"
check "armed: not board OK" not_grep "^board OK" "$T/out"
frames=$(grep -c '^rx 107' "$T/armed.log")
check "armed: the link not measured ($frames sensor frames, those before its heartbeat)" le "$frames" 10
# the same peer disarmed is measured (thousands of frames over loopback)
export HIL_PEER_LOG=$T/disarmed.log
start_peer
unset HIL_PEER_LOG
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "disarmed: board OK" grep -q "^board OK" "$T/out"
check "disarmed: the link measured ($(grep -c '^rx 107' "$T/disarmed.log") frames)" ge "$(grep -c '^rx 107' "$T/disarmed.log")" 100
check "disarmed: no wrong echo reported (the heartbeat wait's own frames are not)" bash -c '! grep -q "$0" "$1"' "named no frame sent" "$T/out"

# A bridge's own child holds the pty's slave too (socat PTY,... EXEC:cmd): it is the
# pty's other side, not a second reader: no "port busy".
socat PTY,link="$T/ttyE",raw,echo=0 EXEC:"sleep 30" 2>/dev/null &
bridge=$!
CHILDREN+=($bridge)
for _ in $(seq 100); do [ -e "$T/ttyE" ] && break; sleep 0.02; done
"$HB" board check "serial:$T/ttyE" >"$T/out" 2>&1
check "socat EXEC bridge: its child is not 'another program' ($(tr '\n' '|' <"$T/out"))" \
  bash -c '! grep -q "port busy" "$0" && grep -q "not a byte came" "$0"' "$T/out"
pkill -P "$bridge" 2>/dev/null; kill "$bridge" 2>/dev/null; wait "$bridge" 2>/dev/null

# answers that do not name their frame, some or all; answers that come late; twice
start_peer --wrong-every 2
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "every 2nd echo wrong: exit 1" [ $? -eq 1 ]
check "every 2nd echo wrong: counted and NOT OK ($(tr '\n' '|' <"$T/out"))" \
  grep -q "answers: [1-9][0-9]* named no frame sent" "$T/out"
check "every 2nd echo wrong: board NOT OK" grep -q "^board NOT OK" "$T/out"
start_peer --wrong-every 1 --from 1
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "every echo wrong: said so ($(tr '\n' '|' <"$T/out"))" grep -q "its [0-9]* answers name no sensor frame it was sent (wrong echo" "$T/out"
start_peer --answer-delay-ms 1500
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "answers 1.5 s late: said to be late, not missing ($(tr '\n' '|' <"$T/out"))" grep -q "the board answers, but late" "$T/out"
start_peer --answer-delay-ms 600
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "answers 0.6 s late: late, not lost ($(tr '\n' '|' <"$T/out"))" \
  bash -c 'grep -q "the board answers, but late" "$0" && ! grep -q "the link lost" "$0"' "$T/out"
start_peer --dup-every 3
"$HB" board check "tcp:127.0.0.1:$PEER_PORT" >"$T/out" 2>&1
check "answers twice: counted, still OK" grep -q "^board OK" "$T/out"
check "answers twice: reported" grep -q "[1-9][0-9]* came twice" "$T/out"

summary
