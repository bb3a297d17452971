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

port=$((20000 + RANDOM % 20000))
"$HB" serve --listen "127.0.0.1:$port" --db "$T/db" --board "serial:$T/tty" \
  --board "serial:$dev@57600" >"$T/serve.out" 2>"$T/serve.err" &
srv=$!
CHILDREN+=($srv)
check "serve starts" wait_serving "$srv" "$T/serve.err"

post() {
  curl -s -H 'Content-Type: application/json' -d "$1" "http://127.0.0.1:$port/api/experiments"
}
first=$(post "{\"scenario\":\"hover\",\"board\":\"serial:$T/tty\",\"duration_s\":1,\"props_off\":true}")
second=$(post "{\"scenario\":\"hover\",\"board\":\"serial:$dev@57600\",\"duration_s\":1,\"props_off\":true}")
check "the run on the symlink starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the run on the device behind it queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"

kill -TERM "$srv"
wait "$srv"

tport=$((20000 + RANDOM % 20000))
socat "tcp-listen:$tport,bind=127.0.0.1,reuseaddr,fork" system:"sleep 20" 2>"$T/tsocat.err" &
CHILDREN+=($!)
for _ in $(seq 50); do (exec 3<>"/dev/tcp/127.0.0.1/$tport") 2>/dev/null && break; sleep 0.1; done
port=$((20000 + RANDOM % 20000))
"$HB" serve --listen "127.0.0.1:$port" --db "$T/db" --board "tcp:127.0.0.1:$tport" \
  --board "tcp:127.0.0.1:$tport,reset" >"$T/serve.out" 2>"$T/serve.err" &
srv=$!
CHILDREN+=($srv)
check "serve starts with a tcp bridge named both ways" wait_serving "$srv" "$T/serve.err"
first=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:127.0.0.1:$tport\",\"duration_s\":1,\"props_off\":true}")
second=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:127.0.0.1:$tport,reset\",\"duration_s\":1,\"props_off\":true}")
check "the run on tcp: starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the run on the same bridge with ,reset queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"
kill -TERM "$srv"
wait "$srv"

port=$((20000 + RANDOM % 20000))
"$HB" serve --listen "127.0.0.1:$port" --db "$T/db" --board "tcp:127.0.0.1:$tport" \
  --board "tcp:localhost:$tport" --board "tcp:LOCALHOST:$tport" --board "tcp:[::1]:$tport" \
  >"$T/serve.out" 2>"$T/serve.err" &
srv=$!
CHILDREN+=($srv)
check "serve starts with one bridge spelt four ways" wait_serving "$srv" "$T/serve.err"
first=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:localhost:$tport\",\"duration_s\":1,\"props_off\":true}")
check "the run on tcp:localhost starts ($first)" grep -q '"status": *"running"' <<<"$first"
place=1
for spelling in "127.0.0.1" "LOCALHOST" "[::1]"; do
  next=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:$spelling:$tport\",\"duration_s\":1,\"props_off\":true}")
  check "the run on tcp:$spelling queues behind it, place $place ($next)" \
    grep -q "\"status\": *\"queued\".*\"place\": *$place" <<<"$next"
  place=$((place + 1))
done
kill -TERM "$srv"
wait "$srv"

# A name whose lookup fails for a moment (after the first run started): its key was
# worked out once, at start-up, and kept, so the second run queues behind the first
# instead of keying by the name's text and flying the bridge beside it.
cc -shared -fPIC -o "$T/flaky_dns.so" "$(dirname "$0")/flaky_dns.c" -ldl
check "the flaky-lookup shim builds" [ -f "$T/flaky_dns.so" ]
port=$((20000 + RANDOM % 20000))
rm -f "$T/dns-down"
FLAKY_DNS_FAIL_FILE="$T/dns-down" LD_PRELOAD="$T/flaky_dns.so" "$HB" serve \
  --listen "127.0.0.1:$port" --db "$T/db" --board "tcp:flaky.example:$tport" \
  >"$T/serve.out" 2>"$T/serve.err" &
srv=$!
CHILDREN+=($srv)
check "serve starts with a bridge by name" wait_serving "$srv" "$T/serve.err"
first=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:flaky.example:$tport\",\"duration_s\":1,\"props_off\":true}")
touch "$T/dns-down"
second=$(post "{\"scenario\":\"hover\",\"board\":\"tcp:flaky.example:$tport\",\"duration_s\":1,\"props_off\":true}")
check "the first run on it starts ($first)" grep -q '"status": *"running"' <<<"$first"
check "the second, its name's lookup now failing, queues behind it ($second)" \
  grep -q '"status": *"queued".*"place": *1' <<<"$second"
kill -TERM "$srv"
wait "$srv"
summary
