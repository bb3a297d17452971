#!/usr/bin/env bash
# test_cli_store_two_full.sh — two runs at once, in two processes, fill a small disk
# (a 3 MiB tmpfs, where this may mount one) while a reader's snapshot keeps the
# write-ahead log from starting over (as a long export would): both end `aborted`
# ("disk full") with that reason stored, none left running or `interrupted`, each
# run's own ballast (FILE-reserve-ID) gone with its end, and the store intact.
# (tests/unit/test_store_reserve.c makes the same race certain, step by step.)
. "$(dirname "$0")/lib.sh"

M=$T/m
if ! mount_small_disk "$M" "two runs ending on one full disk"; then
  summary
  exit
fi
trap 'for p in "${CHILDREN[@]}"; do kill -9 "$p" 2>/dev/null; wait "$p" 2>/dev/null; done; umount -l "$M"; cleanup' EXIT
q() { sqlite3 -cmd ".dbconfig no_ckpt_on_close on" "$DB" "$@" | sed 1d; }

for trial in 1 2 3; do
  rm -f "$M"/*
  DB=$M/f$trial.db
  "$HB" sim --scenario hover --duration 1 --db "$DB" >/dev/null 2>&1
  check "$trial: the store is made" [ -s "$DB" ]
  { echo "BEGIN; SELECT count(*) FROM experiments;"; sleep 3; echo "COMMIT;"; } |
    sqlite3 "$DB" >/dev/null 2>&1 &
  reader=$!
  CHILDREN+=("$reader")
  sleep 0.2
  "$HB" sim --scenario hover --duration 300 --db "$DB" >/dev/null 2>"$T/a.err" &
  a=$!
  "$HB" sim --scenario hover --duration 300 --seed 2 --db "$DB" >/dev/null 2>"$T/b.err" &
  b=$!
  wait "$a"; rc_a=$?
  wait "$b"; rc_b=$?
  kill "$reader" 2>/dev/null
  wait "$reader" 2>/dev/null
  CHILDREN=()
  check "$trial: both exit 1 ($rc_a, $rc_b)" [ "$rc_a" -eq 1 ] && [ "$rc_b" -eq 1 ]
  # every run with a row has its end and reason stored: aborted when its rows began,
  # failed ("could not start: disk full") when the disk was full before they could
  for id in $(q "SELECT id FROM experiments WHERE id > 1"); do
    st=$(q "SELECT status || ': ' || coalesce(reason, '') FROM experiments WHERE id = $id")
    check "$trial: run $id's end is stored, disk full ($st)" \
      grep -Eq "^(aborted: .*|failed: could not start: )disk full" <<<"$st"
    check "$trial: run $id's own ballast is gone" [ ! -e "$DB-reserve-$id" ]
  done
  check "$trial: a run met the full disk with rows" \
    [ "$(q "SELECT count(*) FROM experiments WHERE status = 'aborted' AND n_samples > 0")" -ge 1 ]
  check "$trial: none left running or interrupted" \
    eq "$(q "SELECT count(*) FROM experiments WHERE status IN ('queued', 'running', 'interrupted')")" 0
  check "$trial: integrity_check ok" eq "$(q 'PRAGMA integrity_check')" ok
done
check "integrity_check ok" eq "$(q 'PRAGMA integrity_check')" ok
summary
