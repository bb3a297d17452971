#!/usr/bin/env bash
# test_cli_store_open.sh — opening the store, in the user's words and with the right
# exit status: a path where no store can be made (/proc/self/status, a directory of
# /sys) is bad input (exit 2) said as such, not SQLite's "unable to open database
# file"; an I/O error while the store is set up is a failure (exit 1), not bad input,
# and leaves no file behind; the store's test hooks given a value that is not a whole
# number say so on stderr (once) and change nothing; `list` keeps its columns when an
# airframe is a file (its basename, cut to the column) or a board spec is long; and a
# run on board none names what flew in its provenance's firmware_build, as a board's
# build id is named (open loop: null).
. "$(dirname "$0")/lib.sh"

DB=$T/open.db
# ---- paths where no store can be made: exit 2, one line, in words ----
"$HB" sim --scenario paper-fig4 --duration 0.1 --db /proc/self/status >"$T/out" 2>"$T/err"
rc=$?
check "/proc/self/status: exit 2 (got $rc)" [ "$rc" -eq 2 ]
check "/proc/self/status: one line ($(cat "$T/err"))" [ "$(wc -l <"$T/err")" -eq 1 ]
check "/proc/self/status: says it cannot be a store and why" \
  grep -q "cannot use /proc/self/status as a store: its write-ahead log /proc/self/status-wal cannot be made beside it" "$T/err"
check "/proc/self/status: not SQLite's words" sh -c "! grep -q 'unable to open database file\|PRAGMA' '$T/err'"
"$HB" sim --scenario paper-fig4 --duration 0.1 --db /sys/kernel/hilbench-test.db >"$T/out" 2>"$T/err"
rc=$?
check "/sys/kernel/x.db: exit 2 (got $rc)" [ "$rc" -eq 2 ]
check "/sys/kernel/x.db: says so ($(cat "$T/err"))" grep -q "cannot open /sys/kernel/hilbench-test.db as a store" "$T/err"

# ---- an I/O error while the new store is set up: exit 1, nothing left ----
mkdir "$T/io"
HILBENCH_STORE_IOERR_AFTER=0 "$HB" sim --scenario paper-fig4 --duration 0.1 --db "$T/io/a.db" >"$T/out" 2>"$T/err"
rc=$?
check "I/O error at open: exit 1, not 2 (got $rc: $(cat "$T/err"))" [ "$rc" -eq 1 ]
check "I/O error at open: says it ($(cat "$T/err"))" grep -q "cannot open the store $T/io/a.db: I/O error" "$T/err"
check "I/O error at open: no file left ($(ls "$T/io"))" [ -z "$(ls -A "$T/io")" ]
# ...and on list, of a store that exists (reading needs no write: it works).
"$HB" sim --scenario paper-fig4 --duration 0.1 --db "$DB" >/dev/null 2>&1
check "list under the I/O hook reads the store" sh -c "HILBENCH_STORE_IOERR_AFTER=0 '$HB' list --db '$DB' >/dev/null 2>&1"

# ---- the test hooks: a value that is not a whole number is said and ignored ----
for spec in "HILBENCH_STORE_MAX_PAGES abc" "HILBENCH_STORE_MAX_PAGES -1" "HILBENCH_STORE_MAX_PAGES 0" \
            "HILBENCH_STORE_IOERR_AFTER abc" "HILBENCH_STORE_IOERR_AFTER -1" "HILBENCH_STORE_SLOW_WRITE_MS 20000"; do
  read -r var val <<<"$spec"
  id=$(env "$var=$val" "$HB" sim --scenario hover --duration 2 --db "$DB" 2>"$T/err")
  rc=$?
  check "$var=$val: the run works, unhurt (exit $rc)" [ "$rc" -eq 0 ]
  check "$var=$val: all 500 rows" [ "$(sqlite3 "$DB" "SELECT count(*) FROM samples WHERE experiment_id = $id")" -eq 500 ]
  check "$var=$val: says it is ignored ($(head -n 1 "$T/err"))" grep -q "warning: $var='$val' is not a whole number.*: ignored" "$T/err"
  check "$var=$val: once ($(grep -c warning "$T/err"))" [ "$(grep -c "warning: $var" "$T/err")" -eq 1 ]
done
HILBENCH_STORE_MAX_PAGES=80 "$HB" sim --scenario hover --duration 60 --db "$T/small.db" >/dev/null 2>"$T/err"
rc=$?
check "a good hook value still works (MAX_PAGES=80: the disk fills, exit $rc)" [ "$rc" -eq 1 ]
check "and says no warning" sh -c "! grep -q 'warning: HILBENCH' '$T/err'"

# ---- list's columns with a file airframe and a long board spec ----
"$HB" airframe show x525 >"$T/a_frame_with_a_long_name.json"
"$HB" sim --scenario hover --duration 0.1 --airframe "$T/a_frame_with_a_long_name.json" --db "$DB" >/dev/null 2>&1
"$HB" airframe show x525 >"$T/f.json"
id_f=$("$HB" sim --scenario hover --duration 0.1 --airframe "$T/f.json" --db "$DB" 2>/dev/null)
sqlite3 "$DB" "UPDATE experiments SET board = 'serial:/dev/serial/by-id/usb-Arduino_Mega_2560-if00' WHERE id = 1"
"$HB" list --db "$DB" >"$T/list"
cat "$T/list" | head -n 4 | sed 's/^/  /'
status_col=$(awk 'NR == 1 { print index($0, "STATUS") }' "$T/list")
check "every row has the header's 8 columns" awk 'NF != 8 { exit 1 }' "$T/list"
check "every row's status is under STATUS" awk -v c="$status_col" \
  'NR > 1 && substr($0, c, 4) != "done" { exit 1 }' "$T/list"
check "a file airframe shown by its basename (f.json)" grep -q ' f\.json ' "$T/list"
check "a long one cut to the column (a_frame~)" grep -q ' a_frame~ ' "$T/list"
check "the long board spec cut to its column" grep -q ' serial:/dev/serial/by~ ' "$T/list"
check "the full path is in show" grep -q "airframe *$T/f.json" <("$HB" show "$id_f" --db "$DB")

# ---- provenance: what flew on board none ----
prov() { "$HB" show "$1" --db "$DB" --json | python3 -c 'import json, sys; print(json.dumps(json.load(sys.stdin)["provenance"].get("firmware_build")))'; }
id=$("$HB" sim --scenario hover --duration 0.1 --db "$DB" 2>/dev/null)
version=$("$HB" --version | awk '{ print $2 }')
fw=$(prov "$id")
check "hover on none: firmware_build is the host flight code of this version ($fw)" eq "$fw" "\"host flight code (hilbench $version)\""
id=$("$HB" sim --scenario paper-fig4 --duration 0.1 --db "$DB" 2>/dev/null)
check "open loop: no flight code flew (firmware_build null)" eq "$(prov "$id")" null
summary
