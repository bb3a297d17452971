#!/usr/bin/env bash
# tests/web/run.sh — the page in Debian's chromium (browser_test.mjs starts its server).
set -u
cd "$(dirname "$0")/../.."
# playwright-core needs Node.js 20: an older one is said as that, not as a crash.
scripts/deps.sh --need-node || exit 1
exec timeout 420 node tests/web/browser_test.mjs
