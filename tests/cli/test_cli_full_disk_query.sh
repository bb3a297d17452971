#!/usr/bin/env bash
# test_cli_full_disk_query.sh — queries open a store on a full disk whose -wal and -shm
# are gone (a run killed with SIGKILL, its log checkpointed away by sqlite3, then the
# disk filled): the wal-index (-shm) a reader must make finds no room. The store's
# ballast (FILE-reserve) is given up for the open and made again after it (the open
# marks the dead run interrupted, which frees that run's own ballast); where the store
# has no ballast of its own, a run's (FILE-reserve-ID) is not taken, and the error
# names the ballast files there. On a 3 MiB tmpfs (root only; else not tested).
. "$(dirname "$0")/lib.sh"

M=$T/m
if ! mount_small_disk "$M" "a query's open on a full disk"; then
  summary
  exit
fi
trap 'kill -9 $RUN 2>/dev/null; umount -l "$M"; cleanup' EXIT
DB=$M/h.db
fill() { # what room there is on the tmpfs, taken (never outside it)
  mountpoint -q "$M" || { echo "FAIL $M is not the tmpfs"; exit 1; }
  rm -f "$M/filler"
  dd if=/dev/zero of="$M/filler" bs=16k >/dev/null 2>&1
}
kill_a_run() { # a realtime run killed with rows stored, its -wal and -shm then gone
  rm -f "$M/filler"
  "$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >/dev/null 2>&1 &
  RUN=$!
  for _ in $(seq 1 100); do
    sleep 0.1
    [ -e "$DB-reserve-$1" ] && [ "$(sqlite3 "$DB" "SELECT n_samples FROM experiments WHERE id = $1" 2>/dev/null)" -gt 0 ] 2>/dev/null && break
  done
  kill -9 $RUN; wait $RUN 2>/dev/null
  sqlite3 "$DB" "PRAGMA wal_checkpoint(TRUNCATE)" >/dev/null
}

kill_a_run 1
check "run 1's ballast is there" [ -e "$DB-reserve-1" ]
check "no -wal nor -shm after the checkpoint" [ ! -e "$DB-wal" ] && [ ! -e "$DB-shm" ]
fill
check "the disk is full" [ "$(df --output=avail "$M" | tail -n 1)" -lt 16 ]
"$HB" list --db "$DB" >"$T/list" 2>"$T/err"
check "list opens on the full disk (exit $?: $(cat "$T/err"))" grep -q '^1 .*interrupted' "$T/list"
"$HB" show 1 --db "$DB" --json >"$T/show" 2>"$T/err"
check "show opens on the full disk ($(cat "$T/err"))" grep -q '"status": "interrupted"' "$T/show"
check "the store's ballast is made again" [ -e "$DB-reserve" ]

# A store without its own ballast: a dead run's is not taken by a query.
kill_a_run 2
rm -f "$DB-reserve"
fill
"$HB" list --db "$DB" >"$T/list" 2>"$T/err"
rc=$?
check "list fails on the full disk without the store's ballast (exit $rc)" [ "$rc" -ne 0 ]
check "it says disk full ($(cat "$T/err"))" grep -q "disk full" "$T/err"
check "and names the ballast there ($(cat "$T/err"))" grep -q "h.db-reserve-2" "$T/err"
check "run 2's ballast is left in place" [ -e "$DB-reserve-2" ]
rm -f "$M/filler"
"$HB" list --db "$DB" >"$T/list" 2>"$T/err"
check "with room again, list marks run 2 interrupted ($(cat "$T/err"))" grep -q '^2 .*interrupted' "$T/list"
summary
