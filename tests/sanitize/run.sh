#!/usr/bin/env bash
# tests/sanitize/run.sh BIN... — for each instrumented hilbench: the API test, the CLI
# tests, the HIL integration tests and the stress, with the sanitizers' reports
# written to one log dir per binary; a report fails that binary's run. The summary
# line adds up every test script's counts plus one check per binary for the reports
# (test_hil_virtual's timing checks are not counted under TSan, see below).
set -u
cd "$(dirname "$0")/../.."
total_pass=0 total_fail=0
for bin in "$@"; do
  export SAN_LOGS
  SAN_LOGS=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-san.XXXXXX")
  echo "# $bin (reports in $SAN_LOGS)"
  export HB=$PWD/$bin HILBENCH_BIN=$PWD/$bin
  for t in tests/api/run.sh tests/cli/test_*.sh tests/integration/test_hil_tcp.sh \
           tests/integration/test_hil_virtual.sh tests/sanitize/stress.sh; do
    # the sanitizer options come from env.sh, in the stress itself and here for the rest
    out=$(. tests/sanitize/env.sh; timeout 600 "$t" 2>&1)
    rc=$?
    last=$(echo "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed' | tail -1)
    p=$(echo "$last" | awk '{print $1}'); f=$(echo "$last" | awk '{print $3}')
    [ -n "$p" ] || { p=0; f=1; }
    [ $rc = 0 ] || [ "$f" != 0 ] || f=1
    # Under TSan (5-15x slower) the virtual board's real-time checks miss their
    # deadlines (the firmware fails safe: sensor stream lost); there only the
    # sanitizer's reports count.
    if [ "$f" != 0 ] && [[ $bin == *tsan* && $t == *test_hil_virtual.sh ]]; then
      echo "$t: ${last:-rc $rc} (timing checks, not counted under TSan)"; p=0; f=0
      continue
    fi
    total_pass=$((total_pass + p)); total_fail=$((total_fail + f))
    echo "$t: ${last:-no summary (rc $rc)}"
    [ "$f" = 0 ] || echo "$out" | grep -E '^FAIL' | head -5
  done
  n=$(ls "$SAN_LOGS" | wc -l)
  if [ "$n" = 0 ]; then total_pass=$((total_pass + 1)); echo "no sanitizer reports";
  else total_fail=$((total_fail + 1)); echo "FAIL $n sanitizer report(s):"
       grep -h -E '^(WARNING|ERROR|SUMMARY)|runtime error' "$SAN_LOGS"/* | sort | uniq -c | head -20; fi
done
echo "$total_pass passed, $total_fail failed"
[ "$total_fail" = 0 ]
