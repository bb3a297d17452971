#!/usr/bin/env bash
# test_cli_full_disk.sh — a store that cannot be written still answers every query:
# - a run killed with SIGKILL, then opens whose write fails (HILBENCH_STORE_IOERR_AFTER=0,
#   the store's fault hook: the marking's first WAL write fails): list, show, export
#   and serve still open, warn that the dead run is not marked, and show it as it was;
#   the next open that can write marks it `interrupted` with the progress of its rows;
# - a real disk that fills up and stays full (a 3 MiB tmpfs, where this may mount
#   one): a run ends `aborted` ("disk full") with the progress of its rows, later sims
#   on the still-full disk exit 1 and leave no run queued or running, and list, show,
#   export and serve all still work.
. "$(dirname "$0")/lib.sh"

DB=$T/k.db
# sqlite3 as the last connection would checkpoint and delete the WAL and its index
# (hilbench keeps them), and a full disk has no room to make them again.
q() { sqlite3 -cmd ".dbconfig no_ckpt_on_close on" "$DB" "$@" | sed 1d; }
status_of() { q "SELECT status FROM experiments WHERE id = $1"; }
progress_ok() { # ID: the stored progress is the kept rows over the planned steps
  q "SELECT progress > 0 AND abs(progress - 1.0 * n_samples / round(duration_s * rate_hz)) < 1e-12
     FROM experiments WHERE id = $1" | grep -qx 1
}
stuck() { q "SELECT count(*) FROM experiments WHERE status IN ('queued', 'running')"; }
stop_children() {
  for pid in "${CHILDREN[@]}"; do kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; done
  CHILDREN=()
}
# serve_opens WHAT [ENV=VALUE]: serve starts on $DB (prints its address) and is stopped.
serve_opens() {
  local what=$1 port=$((20000 + RANDOM % 20000)) pid
  env ${2:+"$2"} "$HB" serve --listen "127.0.0.1:$port" --db "$DB" >"$T/serve.out" 2>&1 &
  pid=$!
  CHILDREN+=("$pid")
  wait_serving "$pid" "$T/serve.out"
  check "serve opens the store $what ($(head -c 300 "$T/serve.out"))" grep -q "http://" "$T/serve.out"
  stop_children
}

# ---- a dead run that cannot be marked ----
"$HB" run --board none --realtime --scenario hover --duration 86400 --db "$DB" >/dev/null 2>&1 &
CHILDREN+=("$!")
for _ in $(seq 1 100); do
  sleep 0.1
  [ "$(q 'SELECT n_samples FROM experiments WHERE id = 1' 2>/dev/null)" -gt 0 ] 2>/dev/null && break
done
stop_children
check "the killed run is left running with rows" eq "$(status_of 1)" running
NOWRITE=HILBENCH_STORE_IOERR_AFTER=0
env "$NOWRITE" "$HB" list --db "$DB" >"$T/list" 2>"$T/err"
check "list opens when the marking fails (exit $?: $(cat "$T/err"))" grep -q '^1 .*running' "$T/list"
check "and warns that the dead run is not marked yet" grep -q "warning: .*not marked interrupted" "$T/err"
env "$NOWRITE" "$HB" show 1 --db "$DB" --json >"$T/show" 2>/dev/null
check "show opens when the marking fails (exit $?)" grep -q '"status": "running"' "$T/show"
n=$(env "$NOWRITE" "$HB" export 1 --db "$DB" 2>/dev/null | wc -l)
check "export opens when the marking fails ($n lines)" [ "$n" -gt 1 ]
serve_opens "when the marking fails" "$NOWRITE"
check "serve warns too" grep -q "warning: .*not marked interrupted" "$T/serve.out"
"$HB" list --db "$DB" >/dev/null 2>"$T/err"
check "the next open that can write marks it interrupted" eq "$(status_of 1)" interrupted
check "without a warning" [ ! -s "$T/err" ]
check "its progress is its rows over its steps" progress_ok 1

# ---- a disk that is full and stays full ----
M=$T/m
# (as test_store_faults: without the right to mount, the part above still stands)
if ! mount_small_disk "$M" "the real full disk"; then
  summary
  exit
fi
trap 'stop_children; umount -l "$M"; cleanup' EXIT
DB=$M/f.db
id=$("$HB" sim --scenario hover --duration 300 --db "$DB" 2>"$T/err")
check "a 300 s hover fills the disk: aborted (exit $?: $(tail -n 1 "$T/err"))" grep -q "aborted.*disk full" "$T/err"
check "it is stored aborted" eq "$(status_of "$id")" aborted
check "its progress is its rows over its steps" progress_ok "$id"
# Something else takes what room is left.
dd if=/dev/zero of="$M/filler" bs=16k >/dev/null 2>&1
check "the disk is full" [ "$(df --output=avail "$M" | tail -n 1)" -lt 16 ]
for i in 1 2; do
  "$HB" sim --scenario hover --duration 300 --db "$DB" >/dev/null 2>"$T/err"
  rc=$?
  check "sim $i on the still-full disk exits 1 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 1 ]
  check "sim $i says the disk is full" grep -q "disk full" "$T/err"
  check "sim $i leaves no run queued or running" eq "$(stuck)" 0
done
for cmd in "list" "show $id" "export $id"; do
  # shellcheck disable=SC2086
  "$HB" $cmd --db "$DB" >/dev/null 2>"$T/err"
  rc=$?
  check "$cmd on the full disk exits 0 (got $rc: $(cat "$T/err"))" [ "$rc" -eq 0 ]
done
serve_opens "on the full disk"
check "the aborted run's rows are all there" eq "$("$HB" export "$id" --db "$DB" | wc -l)" \
  "$(($(q "SELECT n_samples FROM experiments WHERE id = $id") + 1))"
check "integrity_check ok" eq "$(q 'PRAGMA integrity_check')" ok
summary
