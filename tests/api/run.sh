#!/usr/bin/env bash
# tests/api/run.sh — the HTTP API tests; each starts its own server. api_test.mjs: the
# endpoints, bad inputs, tokens and shutdown; http_edge_test.mjs: the request target's
# forms and message framing; shutdown_lock_test.mjs: a shutdown while another process
# holds the store's write lock; live_shutdown_test.mjs: the live streams a shutdown
# ends (with a run's stored end) or closes (for the page to reconnect). One
# "N passed, N failed" line for them all.
set -u
cd "$(dirname "$0")/../.."
# playwright-core needs Node.js 20: an older one is said as that, not as a crash.
scripts/deps.sh --need-node || exit 1
passed=0 failed=0 rc=0
for t in api_test.mjs http_edge_test.mjs shutdown_lock_test.mjs live_shutdown_test.mjs; do
    out=$(mktemp)
    timeout 480 node "tests/api/$t" | tee "$out"
    status=${PIPESTATUS[0]}
    line=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$out" | tail -1)
    rm -f "$out"
    if [ -z "$line" ]; then
        echo "FAIL tests/api/$t gave no summary (exit $status)"
        failed=$((failed + 1))
    else
        passed=$((passed + ${line%% passed*}))
        f=${line#*, }; failed=$((failed + ${f%% failed}))
    fi
    [ "$status" -ne 0 ] && rc=1
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ] && exit $rc || exit 1
