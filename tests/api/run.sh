#!/usr/bin/env bash
# tests/api/run.sh — the HTTP API tests (api_test.mjs starts its own server).
set -u
cd "$(dirname "$0")/../.."
exec timeout 480 node tests/api/api_test.mjs
