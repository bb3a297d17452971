#!/usr/bin/env bash
# test_cli_store_csv_clash.sh — --csv naming a file SQLite wrote is refused (exit 2,
# one line, nothing written or created) whatever --db says: the default store with
# --no-db or with another --db, a store's -wal, -shm or -journal beside it (by name,
# even when that file is not there), an SQLite database of another program, and a
# copy of a write-ahead log (its magic). Before, the clash was looked for only against
# --db and only without --no-db: `sim --no-db --csv var/hilbench.db` emptied the
# default store into CSV. An ordinary file is still overwritten.
. "$(dirname "$0")/lib.sh"

W=$T/w
mkdir -p "$W"
cd "$W" || exit 1
"$HB" sim --scenario paper-fig4 --duration 0.2 >/dev/null 2>&1 # var/hilbench.db, the default
"$HB" sim --scenario paper-fig4 --duration 0.2 --db kept.db >/dev/null 2>&1
check "the default store was made" [ -s var/hilbench.db ]
check "kept.db keeps its write-ahead log after the run" [ -s kept.db-wal ]
sqlite3 other.sqlite "CREATE TABLE t (x); INSERT INTO t VALUES (1);"
cp kept.db-wal copied.wal
printf 'old text\n' >plain.csv
snap() { for f in var/hilbench.db var/hilbench.db-wal kept.db kept.db-wal other.sqlite copied.wal; do
  [ -e "$f" ] && sha256sum "$f"; done; ls -A . var; }
before=$(snap)

# refused NAME ARGS...: exit 2, one line on stderr, every file as it was, none made.
refused() {
  local name=$1; shift
  "$HB" sim --scenario paper-fig4 --duration 0.2 "$@" >out 2>err
  local rc=$?
  check "$name: exit 2 (got $rc: $(head -n 1 err))" [ "$rc" -eq 2 ]
  check "$name: one line on stderr" [ "$(wc -l <err)" -eq 1 ]
  check "$name: says to name another file" grep -q "name another file" err
  rm -f out err
  check "$name: nothing written or made" eq "$(snap)" "$before"
}
refused "--no-db, the default store" --no-db --csv var/hilbench.db
refused "--no-db, the default store by another spelling" --no-db --csv ./var/../var/hilbench.db
refused "another --db, the default store" --db new.db --csv var/hilbench.db
refused "--no-db, the default store's -wal" --no-db --csv var/hilbench.db-wal
refused "another --db, a store's -wal" --db new.db --csv kept.db-wal
refused "--no-db, a store's -shm (not there now)" --no-db --csv kept.db-shm
refused "--no-db, a store's -journal (not there now)" --no-db --csv kept.db-journal
refused "another program's SQLite database" --no-db --csv other.sqlite
refused "a copy of a write-ahead log" --db new.db --csv copied.wal
refused "a run's own ballast beside the store (not there now)" --db kept.db --csv kept.db-reserve-7
# --csv - with standard output appended to the store (the shell opened it, >>)
for db in kept.db var/hilbench.db; do
  "$HB" sim --scenario paper-fig4 --duration 0.2 --db "$db" --csv - >>"$db" 2>err
  rc=$?
  check "--csv - >> $db: exit 2 (got $rc: $(head -n 1 err))" [ "$rc" -eq 2 ]
  check "--csv - >> $db: says standard output is the store" grep -q "standard output, which is the store itself" err
  rm -f err
  check "--csv - >> $db: nothing written" eq "$(snap)" "$before"
done
check "new.db was not made by any of them" [ ! -e new.db ]
check "the default store still lists its run" eq "$("$HB" list | awk 'NR > 1' | wc -l)" 1
check "integrity_check of the default store ok" eq "$(sqlite3 var/hilbench.db 'PRAGMA integrity_check')" ok

# An ordinary file, with or without --no-db, is still truncated and written.
"$HB" sim --scenario paper-fig4 --duration 0.2 --no-db --csv plain.csv >/dev/null 2>err
rc=$?
check "an ordinary CSV file with --no-db: exit 0 ($rc: $(head -n 1 err))" [ $rc -eq 0 ]
check "and it holds the CSV now" grep -q '^t_s,' plain.csv
check "not the old text" sh -c "! grep -q 'old text' plain.csv"
summary
