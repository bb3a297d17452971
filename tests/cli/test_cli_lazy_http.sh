#!/usr/bin/env bash
# test_cli_lazy_http.sh — hilbench loads libmicrohttpd (and GnuTLS) only when `serve`
# starts the daemon (server/mhd_lazy.c): the binary does not need it at start, a
# `sim` or `list` never maps it, and `serve` still loads it and answers requests.
. "$(dirname "$0")/lib.sh"

needed=$(readelf -d "$HB" | awk '/NEEDED/ { print $NF }')
check "hilbench does not need libmicrohttpd at start (NEEDED: $(echo $needed))" \
  sh -c "! echo '$needed' | grep -q microhttpd"

LD_DEBUG=libs "$HB" sim --scenario hover --duration 0.2 --db "$T/a.db" >/dev/null 2>"$T/sim.libs"
check "a sim run stores its run" [ "$("$HB" list --db "$T/a.db" | awk 'NR > 1' | wc -l)" -eq 1 ]
check "a sim run loads neither libmicrohttpd nor GnuTLS" \
  sh -c "! grep -Eq 'libmicrohttpd|libgnutls' '$T/sim.libs'"
LD_DEBUG=libs "$HB" list --db "$T/a.db" >/dev/null 2>"$T/list.libs"
check "list loads neither libmicrohttpd nor GnuTLS" \
  sh -c "! grep -Eq 'libmicrohttpd|libgnutls' '$T/list.libs'"

# serve on a free loopback port (a few tries: another test may hold one).
pid="" port=""
for _ in 1 2 3 4 5; do
  port=$((20000 + RANDOM % 20000))
  "$HB" serve --listen "127.0.0.1:$port" --db "$T/a.db" >"$T/serve.out" 2>&1 &
  pid=$!
  CHILDREN+=("$pid")
  wait_serving "$pid" "$T/serve.out" && kill -0 "$pid" 2>/dev/null && break
  pid=""
done
check "serve starts ($(head -c 300 "$T/serve.out"))" [ -n "$pid" ]
if [ -n "$pid" ]; then
  check "serve has libmicrohttpd loaded" grep -q libmicrohttpd "/proc/$pid/maps"
  curl -s -m 5 "http://127.0.0.1:$port/api/scenarios" >"$T/scenarios.json"
  check "serve answers GET /api/scenarios" grep -q '"hover"' "$T/scenarios.json"
  code=$(curl -s -m 5 -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/api/experiments/999999")
  check "serve answers an unknown run with 404 (got $code)" [ "$code" = 404 ]
  kill "$pid"
  wait "$pid" 2>/dev/null
  CHILDREN=()
fi
summary
