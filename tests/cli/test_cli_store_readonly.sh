#!/usr/bin/env bash
# test_cli_store_readonly.sh — a store on a read-only file system (a read-only bind
# mount, made in a mount namespace of this test's own so that nothing outlives it)
# is read by list, show, export and serve in each shape a copy can have:
# - with its -wal but no -shm (SQLite's mode=ro cannot open it: read with the log's
#   index in memory), with the note on stderr that a concurrent writer is not seen;
# - with -wal and -shm (mode=ro);
# - checkpointed, without -wal or -shm (immutable=1), with its note;
# and every run (sim, run) on it exits 2 naming the read-only directory, with every
# file of the store byte for byte as it was. And a store another user owns, in a
# directory both may write (a shared class folder): reading it makes no -shm or -wal
# of the reader's, so the owner's next run still works.
# Without a way to mount (no unshare, no right to mount; or HB_RO_NOMOUNT=1) a
# directory this user may not write stands in (as root: hilbench run as nobody); with
# neither the test says what is not tested.
if [ -z "${HB_RO_NS:-}${HB_RO_NOMOUNT:-}" ] && command -v unshare >/dev/null 2>&1; then
  flag=-m
  [ "$(id -u)" -ne 0 ] && flag=-rm
  if unshare $flag true 2>/dev/null; then
    HB_RO_NS=1 exec unshare $flag bash "$0" "$@"
  fi
fi
. "$(dirname "$0")/lib.sh"

SRC=$T/src RO=$T/ro
mkdir -p "$SRC" "$RO"
MOUNTED=0 AS=()
ro_mount() { # the read-only view of $SRC at $RO
  if [ "${#AS[@]}" -eq 0 ] && [ -z "${HB_RO_NOMOUNT:-}" ] && mount --bind "$SRC" "$RO" 2>"$T/mount.err" &&
     mount -o remount,ro,bind "$RO" 2>>"$T/mount.err"; then
    MOUNTED=1
    return 0
  fi
  umount "$RO" 2>/dev/null
  # no mount: a directory this user may not write stands in (root ignores the mode:
  # then hilbench runs as nobody, as test_cli_store_leftovers does)
  if [ "$(id -u)" -ne 0 ] ||
     { setpriv --reuid=65534 --regid=65534 --clear-groups -- true 2>/dev/null &&
       AS=(setpriv --reuid=65534 --regid=65534 --clear-groups --); }; then
    [ -L "$RO" ] || { rmdir "$RO" && ln -s "$SRC" "$RO"; }
    chmod 711 "$T" && chmod a-w "$SRC" && return 0
  fi
  echo "cannot make a read-only mount ($(cat "$T/mount.err")) nor run as another user:" \
    "the read-only store is not tested"
  return 1
}
ro_umount() {
  if [ "$MOUNTED" = 1 ]; then umount "$RO"; MOUNTED=0; else chmod u+w "$SRC"; fi
}
trap 'ro_umount 2>/dev/null; cleanup' EXIT
hb() { "${AS[@]}" "$HB" "$@"; }

DB=$SRC/h.db
"$HB" sim --scenario hover --duration 1 --db "$DB" >/dev/null 2>&1
"$HB" sim --scenario step-roll --duration 2 --db "$DB" >/dev/null 2>&1
"$HB" export 2 --db "$DB" >"$T/export.want"
rm -f "$DB-reserve"
sums() { (cd "$SRC" && ls -a && md5sum h.db*) 2>&1; }

# reads_all SHAPE NOTE: list, show, export and serve on $RO/h.db; NOTE (a regex) is
# what stderr must say, or "" for nothing
reads_all() {
  local shape=$1 note=$2 rdb=$RO/h.db
  hb list --db "$rdb" >"$T/list" 2>"$T/err"
  rc=$?
  check "$shape: list exits 0 ($rc: $(cat "$T/err"))" [ $rc -eq 0 ]
  check "$shape: list shows both runs done" eq "$(grep -c ' done ' "$T/list")" 2
  if [ -n "$note" ]; then
    check "$shape: the note says what a concurrent writer means ($(cat "$T/err"))" \
      grep -q "warning: .*read-only.*$note" "$T/err"
  else
    check "$shape: nothing on stderr ($(cat "$T/err"))" [ ! -s "$T/err" ]
  fi
  hb show 2 --db "$rdb" --json >"$T/show" 2>/dev/null
  check "$shape: show gives run 2 done" grep -q '"status": "done"' "$T/show"
  hb export 2 --db "$rdb" >"$T/export" 2>/dev/null
  check "$shape: export gives every row" cmp -s "$T/export" "$T/export.want"
  local port=$((20000 + RANDOM % 20000)) pid
  "${AS[@]}" "$HB" serve --listen "127.0.0.1:$port" --db "$rdb" >"$T/serve.out" 2>&1 &
  pid=$!
  CHILDREN+=("$pid")
  if wait_serving "$pid" "$T/serve.out"; then
    local got
    got=$(curl -s "http://127.0.0.1:$port/api/experiments" | grep -o '"status": *"done"' | wc -l)
    check "$shape: serve lists both runs done ($got)" eq "$got" 2
    local code
    code=$(curl -s -o "$T/post" -w '%{http_code}' -H 'Content-Type: application/json' \
      -d '{"scenario": "hover", "board": "none", "duration_s": 1}' \
      "http://127.0.0.1:$port/api/experiments")
    check "$shape: serve refuses a new run ($code: $(head -c 200 "$T/post"))" \
      grep -q "read-only" "$T/post"
    check "$shape: ... as 409, not a 5xx that says try again ($code)" eq "$code" 409
    check "$shape: ... with no 'try again'" bash -c "! grep -q 'try again' '$T/post'"
    code=$(curl -s -o "$T/del" -w '%{http_code}' -X DELETE -H 'Content-Type: application/json' \
      "http://127.0.0.1:$port/api/experiments/1")
    check "$shape: serve refuses a delete as 409 ($code: $(head -c 200 "$T/del"))" eq "$code" 409
  else
    fail "$shape: serve opens the store ($(head -c 300 "$T/serve.out"))"
  fi
  kill "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  CHILDREN=()
}

# refuses_runs SHAPE: sim and run exit 2 naming the directory; nothing changes
refuses_runs() {
  local shape=$1 before
  before=$(sums)
  hb sim --scenario hover --duration 1 --db "$RO/h.db" >/dev/null 2>"$T/err"
  rc=$?
  check "$shape: sim exits 2 ($rc)" [ $rc -eq 2 ]
  check "$shape: naming the read-only directory ($(cat "$T/err"))" \
    grep -q "cannot store a run in $RO/h.db: its directory $RO is read-only" "$T/err"
  hb run --board none --scenario hover --duration 1 --db "$RO/h.db" >/dev/null 2>"$T/err"
  rc=$?
  check "$shape: run exits 2 ($rc: $(cat "$T/err"))" [ $rc -eq 2 ]
  hb sim --scenario hover --duration 1 --db "$RO/new.db" >/dev/null 2>"$T/err"
  rc=$?
  check "$shape: a new store there exits 2 ($rc)" [ $rc -eq 2 ]
  check "$shape: naming the directory ($(cat "$T/err"))" grep -q "its directory $RO is read-only" "$T/err"
  check "$shape: nothing stored changed" eq "$(sums)" "$before"
}

if ! ro_mount; then
  summary
  exit
fi
ro_umount

# ---- a copy with its write-ahead log but no -shm ----
rm -f "$DB-shm"
check "the runs' last commits are in the write-ahead log" [ -s "$DB-wal" ]
ro_mount && reads_all "no -shm" "write-ahead log indexed in this process's memory.*without the locks.*read half-way" &&
  refuses_runs "no -shm"
ro_umount

# ---- a whole copy: -wal and -shm ----
"$HB" list --db "$DB" >/dev/null 2>&1 # makes the -shm again
check "the -shm is back" [ -e "$DB-shm" ]
ro_mount && reads_all "with -shm" "" && refuses_runs "with -shm"
ro_umount

# ---- checkpointed: no -wal, no -shm ----
sqlite3 "$DB" "PRAGMA wal_checkpoint(TRUNCATE);" >/dev/null
check "sqlite3 took the -wal and -shm away" [ ! -e "$DB-wal" ] && [ ! -e "$DB-shm" ]
ro_mount && reads_all "no -wal" "database file alone.*not seen" && refuses_runs "no -wal"
ro_umount

# ---- another user's store in a shared, writable (sticky) directory ----
NB=(setpriv --reuid=65534 --regid=65534 --clear-groups --)
if [ "$(id -u)" -eq 0 ] && "${NB[@]}" true 2>/dev/null; then
  SH=$T/shared
  mkdir -p "$SH" && chmod 1777 "$SH" && chmod 755 "$T"
  "${NB[@]}" "$HB" sim --scenario hover --duration 1 --db "$SH/o.db" >/dev/null 2>&1
  sqlite3 "$SH/o.db" "PRAGMA wal_checkpoint(TRUNCATE);" >/dev/null 2>&1
  chown 65534:65534 "$SH"/o.db* 2>/dev/null
  rm -f "$SH/o.db-wal" "$SH/o.db-shm"
  check "the owner's store has no -wal or -shm now" [ ! -e "$SH/o.db-wal" ] && [ ! -e "$SH/o.db-shm" ]
  # root may write any file: the case is a reader that may not (a third user)
  setpriv --reuid=65533 --regid=65533 --clear-groups -- "$HB" list --db "$SH/o.db" >"$T/list" 2>"$T/err"
  rc=$?
  check "another user's store, read by a third user: list exits 0 ($rc: $(cat "$T/err"))" [ $rc -eq 0 ]
  check "... and shows its run" grep -q ' done ' "$T/list"
  check "... leaving no side file of the reader's ($(ls -ln "$SH" | awk 'NR>1 {print $3, $9}' | tr '\n' ' '))" \
    [ -z "$(find "$SH" -uid 65533)" ]
  "${NB[@]}" "$HB" sim --scenario hover --duration 1 --db "$SH/o.db" >/dev/null 2>"$T/err"
  rc=$?
  check "... and the owner's next run works ($rc: $(cat "$T/err"))" [ $rc -eq 0 ]
else
  echo "not root (or no setpriv): the store of another user is not tested"
fi

summary
