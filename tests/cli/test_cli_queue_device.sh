#!/usr/bin/env bash
# test_cli_queue_device.sh — `serve` keeps one queue per serial device, whatever the
# spec calls it: a stable symlink (as /dev/serial/by-id/usb-...) and the device's own
# path are one board, so a second start queues behind the first instead of opening the
# port the first run holds ("port busy"). The device is a pseudo-terminal from socat
# with nothing answering, so the first run waits for a heartbeat (about 6 s) meanwhile.
# Likewise tcp:HOST:PORT and tcp:HOST:PORT,reset are one bridge (a silent listener),
# and so are the spellings of one address: 127.0.0.1, localhost, LOCALHOST, [::1] (every
# loopback address is this machine's bridge).
. "$(dirname "$0")/lib.sh"

socat pty,raw,echo=0,link="$T/tty" pty,raw,echo=0,link="$T/other" 2>"$T/socat.err" &
CHILDREN+=($!)
for _ in $(seq 50); do [ -e "$T/tty" ] && break; sleep 0.1; done
dev=$(readlink -f "$T/tty")
check "socat made a pty ($dev)" [ -c "$dev" ]

# serve_boards WHAT SPEC...: serve on a fresh port with these --board specs (any
# environment given before the call is the server's), checked started as WHAT.
serve_boards() {
  local what=$1; shift
  port=$((20000 + RANDOM % 20000))
  local args=()
  for b in "$@"; do args+=(--board "$b"); done
  "$HB" serve --listen "127.0.0.1:$port" --db "$T/db" "${args[@]}" >"$T/serve.out" 2>"$T/serve.err" &
  srv=$!
  CHILDREN+=($srv)
  check "$what" wait_serving "$srv" "$T/serve.err"
}
# hover BOARD: POST a 1 s hover on BOARD, props off; prints the answer.
hover() {
  curl -s -H 'Content-Type: application/json' \
    -d "{\"scenario\":\"hover\",\"board\":\"$1\",\"duration_s\":1,\"props_off\":true}" \
    "http://127.0.0.1:$port/api/experiments"
}
stop_serve() { kill -TERM "$srv"; wait "$srv"; }

serve_boards "serve starts" "serial:$T/tty" "serial:$dev@57600"
first=$(hover "serial:$T/tty")
second=$(hover "serial:$dev@57600")
check "the run on the symlink starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the run on the device behind it queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"

stop_serve

tport=$((20000 + RANDOM % 20000))
socat "tcp-listen:$tport,bind=127.0.0.1,reuseaddr,fork" system:"sleep 20" 2>"$T/tsocat.err" &
CHILDREN+=($!)
for _ in $(seq 50); do (exec 3<>"/dev/tcp/127.0.0.1/$tport") 2>/dev/null && break; sleep 0.1; done
serve_boards "serve starts with a tcp bridge named both ways" "tcp:127.0.0.1:$tport" "tcp:127.0.0.1:$tport,reset"
first=$(hover "tcp:127.0.0.1:$tport")
second=$(hover "tcp:127.0.0.1:$tport,reset")
check "the run on tcp: starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the run on the same bridge with ,reset queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"
stop_serve

serve_boards "serve starts with one bridge spelt four ways" "tcp:127.0.0.1:$tport" \
  "tcp:localhost:$tport" "tcp:LOCALHOST:$tport" "tcp:[::1]:$tport"
first=$(hover "tcp:localhost:$tport")
check "the run on tcp:localhost starts ($first)" grep -q '"status": *"running"' <<<"$first"
place=1
for spelling in "127.0.0.1" "LOCALHOST" "[::1]"; do
  next=$(hover "tcp:$spelling:$tport")
  check "the run on tcp:$spelling queues behind it, place $place ($next)" \
    grep -q "\"status\": *\"queued\".*\"place\": *$place" <<<"$next"
  place=$((place + 1))
done
stop_serve

# A name whose lookup fails for a moment (after the first run started): its key was
# worked out once, at start-up, and kept, so the second run queues behind the first
# instead of keying by the name's text and flying the bridge beside it.
cc -shared -fPIC -o "$T/flaky_dns.so" "$(dirname "$0")/flaky_dns.c" -ldl
check "the flaky-lookup shim builds" [ -f "$T/flaky_dns.so" ]
rm -f "$T/dns-down"
FLAKY_DNS_FAIL_FILE="$T/dns-down" LD_PRELOAD="$T/flaky_dns.so" \
  serve_boards "serve starts with a bridge by name" "tcp:flaky.example:$tport"
check "the lookup shim is in the server" grep -q flaky_dns.so "/proc/$srv/maps"
first=$(hover "tcp:flaky.example:$tport")
touch "$T/dns-down"
second=$(hover "tcp:flaky.example:$tport")
check "the first run on it starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the second, its name's lookup now failing, queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"
stop_serve
summary
