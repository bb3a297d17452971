#!/usr/bin/env bash
# tests/web/run.sh — the page in Debian's chromium (browser_test.mjs starts its server).
set -u
cd "$(dirname "$0")/../.."
exec timeout 240 node tests/web/browser_test.mjs
