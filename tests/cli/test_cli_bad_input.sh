#!/usr/bin/env bash
# test_cli_bad_input.sh — every kind of bad input on the command line exits 2 with
# exactly one line on stderr, nothing on stdout, and writes nothing: no file or
# directory appears anywhere in the test's directory (where each command runs, so
# relative paths and the default var/hilbench.db land there too) and none changes
# size, no experiment row is added to an existing store, a file that is not a
# database is left byte-for-byte as it was.
. "$(dirname "$0")/lib.sh"

DB=$T/existing.db
"$HB" sim --scenario paper-fig6 --duration 0.1 --db "$DB" >/dev/null 2>&1
rows_before=$("$HB" list --db "$DB" | wc -l)
# Without its ballast file, which a query must not create either (only sim, run and
# serve make it).
rm -f "$DB-reserve"
printf 'this is not a database, just text\n%.0s' {1..200} >"$T/notadb"
cp "$T/notadb" "$T/notadb.orig"
: >"$T/empty.db" # 0 bytes: a query must not turn it into a store
# The command's own output goes outside the directory that is compared.
IO=$(mktemp -d "${TMPDIR:-/tmp}/hilbench-cli-io.XXXXXX")
trap 'cleanup; rm -rf "$IO"' EXIT
# Every path under $T with its type and size.
listing() { (cd "$T" && find . -printf '%p %y %s\n' | LC_ALL=C sort); }

bad() {
  local what=$1; shift
  local fresh=$T/fresh-$PASS-$FAILED.db csvf=$T/out-$PASS-$FAILED.csv
  local args=("$@") i
  for i in "${!args[@]}"; do
    args[$i]=${args[$i]//@FRESH@/$fresh}
    args[$i]=${args[$i]//@CSV@/$csvf}
    args[$i]=${args[$i]//@DB@/$DB}
    args[$i]=${args[$i]//@NOTADB@/$T/notadb}
    args[$i]=${args[$i]//@T@/$T}
  done
  listing >"$IO/before"
  (cd "$T" && exec timeout 20 "$HB" "${args[@]}") >"$IO/out" 2>"$IO/err"
  local rc=$? lines
  listing >"$IO/after"
  lines=$(wc -l <"$IO/err")
  if [ "$rc" -ne 2 ]; then fail "$what: exit $rc, want 2"; return; fi
  if [ "$lines" -ne 1 ]; then fail "$what: $lines lines on stderr"; cat "$IO/err"; return; fi
  if [ -s "$IO/out" ]; then fail "$what: wrote to stdout"; return; fi
  if ! cmp -s "$IO/before" "$IO/after"; then
    fail "$what: changed the directory: $(diff "$IO/before" "$IO/after" | grep '^[<>]' | tr '\n' ' ')"
    return
  fi
  ok
}

bad "unknown scenario"        sim --scenario nope --db @FRESH@ --csv @CSV@
bad "missing scenario"        sim --db @FRESH@
bad "unknown airframe"        sim --scenario hover --airframe nope --db @FRESH@ --csv @CSV@
bad "airframe file missing"   sim --scenario hover --airframe /nonexistent/af.json --db @FRESH@
bad "unknown parameter"       sim --scenario hover --set nope=1 --db @FRESH@ --csv @CSV@
bad "parameter of another scenario" sim --scenario hover --set step_deg=5 --db @FRESH@
bad "flight gain on open loop" sim --scenario paper-fig4 --set ATC_RAT_RLL_P=0.1 --db @FRESH@
bad "flight gain out of range" sim --scenario hover --set ATC_RAT_RLL_P=99 --db @FRESH@
bad "flight gain just below its min" sim --scenario hover --set ATC_RATE_RP_MAX=0.0999 --db @FRESH@
bad "flight gain just above its max" sim --scenario hover --set MOT_THST_HOVER=0.901 --db @FRESH@
bad "count gain not whole"    sim --scenario hover --set ARM_MIN_FRAMES=2.5 --db @FRESH@
bad "ARM_MIN_FRAMES above a board's" run --board virtual --scenario hover --set ARM_MIN_FRAMES=15 --db @FRESH@
bad "parameter out of range"  sim --scenario step-roll --set step_deg=100 --db @FRESH@
bad "parameter not a number"  sim --scenario step-roll --set step_deg=ten --db @FRESH@
bad "set without ="           sim --scenario step-roll --set step_deg --db @FRESH@
bad "motor not whole"         sim --scenario motor-step --set motor=1.5 --db @FRESH@
bad "negative duration"       sim --scenario hover --duration -1 --db @FRESH@ --csv @CSV@
bad "zero duration"           sim --scenario hover --duration 0 --db @FRESH@
bad "non-numeric duration"    sim --scenario hover --duration abc --db @FRESH@
bad "duration with unit"      sim --scenario hover --duration 10s --db @FRESH@
bad "huge duration"           sim --scenario hover --duration 1e9 --db @FRESH@
bad "rate zero"               sim --scenario hover --rate 0 --db @FRESH@
bad "rate too high"           sim --scenario hover --rate 1e6 --db @FRESH@
bad "rate not a number"       sim --scenario hover --rate fast --db @FRESH@
bad "negative seed"           sim --scenario hover --seed -1 --db @FRESH@
bad "unknown flag"            sim --scenario hover --bogus --db @FRESH@
bad "flag of run on sim"      sim --scenario hover --realtime --db @FRESH@
bad "missing value"           sim --scenario hover --db @FRESH@ --duration
bad "db and no-db"            sim --scenario hover --no-db --db @FRESH@
bad "empty airframe"          sim --scenario hover --airframe '' --db @FRESH@
bad "empty airframe (=)"      sim --scenario hover --airframe= --db @FRESH@
bad "empty scenario"          sim --scenario '' --db @FRESH@
bad "empty duration"          sim --scenario hover --duration '' --db @FRESH@
bad "empty rate"              sim --scenario hover --rate '' --db @FRESH@
bad "empty seed"              sim --scenario hover --seed '' --db @FRESH@
bad "empty --set"             sim --scenario hover --set '' --db @FRESH@
bad "empty db"                sim --scenario paper-fig4 --db '' --csv @CSV@
bad "empty csv"               sim --scenario paper-fig4 --db @FRESH@ --csv ''
bad "empty board"             run --board '' --scenario hover --db @FRESH@
bad "empty board (=)"         run --board= --scenario hover --db @FRESH@
bad "empty airframe on run"   run --board none --scenario hover --airframe '' --db @FRESH@
bad "list empty scenario"     list --scenario '' --db @DB@
bad "list empty db"           list --db ''
bad "show empty db"           show 1 --db ''
bad "export empty format"     export 1 --format '' --db @DB@
bad "airframe show empty"     airframe show ''
bad "board check empty"       board check ''
bad "csv file cannot be written" sim --scenario paper-fig4 --db @FRESH@ --csv /nonexistent/dir/out.csv
bad "csv unwritable, db in a new directory" sim --scenario paper-fig4 --db n/x.db --csv /nonexistent/x.csv
bad "csv unwritable, default db"  sim --scenario paper-fig4 --csv /nonexistent/x.csv
bad "csv is a directory"      sim --scenario paper-fig4 --db n2/x.db --csv .
bad "db in a new directory, not a database csv" sim --scenario paper-fig4 --db @NOTADB@ --csv new/dir.csv
bad "not a database, new csv" sim --scenario paper-fig4 --db @NOTADB@ --csv made.csv
bad "db is a directory"       sim --scenario paper-fig4 --db . --csv made.csv
bad "csv is the store"        sim --scenario paper-fig4 --db @DB@ --csv @DB@
bad "csv is a new store"      sim --scenario paper-fig4 --db same.db --csv ./same.db
bad "not a database (sim)"    sim --scenario paper-fig4 --db @NOTADB@ --csv @CSV@
# The files beside the store: writing the CSV into its WAL lost the last run's status
# and metrics. Three runs in a store of their own (which keeps its ballast file), each
# side file refused while it exists, and by its name before it exists (no -journal in
# WAL mode; the -reserve taken away); the runs read back the same after.
SIDE=$T/side/a.db
mkdir -p "$T/side"
for i in 1 2 3; do "$HB" sim --scenario step-roll --db "$SIDE" >/dev/null 2>&1; done
side_runs() { for i in 1 2 3; do "$HB" show "$i" --db "$SIDE" --json; done; }
side_runs >"$IO/side.before"
for f in wal shm reserve journal; do
  [ "$f" = journal ] || check "the store's -$f file is there to refuse" [ -e "$SIDE-$f" ]
  bad "csv is the store's -$f" sim --scenario hover --duration 1 --csv @T@/side/a.db-$f --db @T@/side/a.db
done
bad "csv is the store's -wal, by a relative name" sim --scenario hover --duration 1 --csv side/./a.db-wal --db @T@/side/a.db
mv "$SIDE-reserve" "$IO/reserve"
bad "csv is the store's -reserve, not made yet" sim --scenario hover --duration 1 --csv @T@/side/a.db-reserve --db @T@/side/a.db
bad "csv is a new store's -wal" sim --scenario hover --duration 1 --csv @T@/side/b.db-wal --db @T@/side/b.db
mv "$IO/reserve" "$SIDE-reserve"
side_runs >"$IO/side.after"
check "the three runs are intact after (status, metrics, samples)" cmp -s "$IO/side.before" "$IO/side.after"
check "and all done, with metrics" [ "$(grep -c '"status": "done"' "$IO/side.after")" -eq 3 ]
check "run 3 has its metrics" grep -q '"rms_error' <("$HB" show 3 --db "$SIDE" --json)
bad "not a database (list)"   list --db @NOTADB@
bad "not a database (show)"   show 1 --db @NOTADB@
bad "empty file (list)"       list --db @T@/empty.db
bad "empty file (show)"       show 1 --db @T@/empty.db
bad "empty file (export)"     export 1 --db @T@/empty.db
check "an empty file is no database" sh -c "'$HB' list --db '$T/empty.db' 2>&1 | grep -qx 'hilbench: no database at $T/empty.db (sim, run and serve create one; see --db)'"
check "and stays empty, alone" sh -c "[ ! -s '$T/empty.db' ] && [ -z \"\$(cd '$T' && ls -A | grep '^empty.db-')\" ]"
bad "unknown command"         fly --db @FRESH@
bad "no command"
bad "help on an unknown command" help nosuch
bad "run without board"       run --scenario hover --db @FRESH@
bad "unparsable board"        run --board bogus:xx --scenario hover --db @FRESH@
bad "serial board without --props-off" run --board serial:/dev/ttyACM0 --scenario hover --db @FRESH@
bad "tcp board without --props-off" run --board tcp:127.0.0.1:9 --scenario hover --db @FRESH@
bad "--lockstep and --realtime together" run --board none --scenario hover --lockstep --realtime --db @FRESH@
bad "board check none"       board check none
bad "show without id"         show --db @DB@
bad "show bad id"             show abc --db @DB@
bad "show unknown id"         show 999999 --db @DB@
bad "export unknown format"   export 1 --format xml --db @DB@
bad "export unknown id"       export 424242 --db @DB@
bad "list unknown filter"     list --colour red --db @DB@
bad "list bad status"         list --status flying --db @DB@
bad "list bad filter"         list --filter bogus=1 --db @DB@
bad "list filter without ="   list --filter max_rms_error --db @DB@
# Closed loop on board none needs ARM_MIN_FRAMES frames in the flight code's 100 ms
# arming window: 40 Hz for the default 5, 150.016 Hz for 16.
for r in 1 2.5 5 10 20 39.99; do
  bad "hover at $r Hz cannot arm" sim --scenario hover --rate "$r" --db @DB@ --csv @CSV@
done
bad "step-roll at 20 Hz cannot arm" sim --scenario step-roll --rate 20 --db @FRESH@
bad "ARM_MIN_FRAMES=16 needs 150 Hz" sim --scenario hover --rate 100 --set ARM_MIN_FRAMES=16 --db @DB@
check "the arming message names the minimum" sh -c "'$HB' sim --scenario hover --rate 20 --no-db 2>&1 | grep -q 'at least 40 Hz'"
check "and follows ARM_MIN_FRAMES" sh -c "'$HB' sim --scenario hover --rate 20 --set arm_min_frames=16 --no-db 2>&1 | grep -q 'at least 150.016 Hz'"
bad "seed above INT64_MAX"    sim --scenario paper-fig4 --seed 9223372036854775808 --db @DB@ --csv @CSV@
bad "seed above UINT64_MAX"   sim --scenario paper-fig4 --seed 18446744073709551616 --db @FRESH@
bad "step after the end"      sim --scenario step-roll --set step_time_s=100 --db @DB@ --csv @CSV@
bad "step at the end"         sim --scenario step-roll --set step_time_s=4 --db @DB@
bad "step at the end of a shorter run" sim --scenario step-alt --duration 0.5 --set step_time_s=0.5 --db @DB@
bad "motor step after the end" sim --scenario motor-step --set step_time_s=2 --duration 1 --db @DB@
bad "default step time after a short run" sim --scenario step-roll --duration 0.5 --db @DB@ --csv @CSV@
bad "default motor step time after a short run" sim --scenario motor-step --duration 0.2 --db @FRESH@
check "the default step time's error names both" sh -c "'$HB' sim --scenario step-roll --duration 0.5 --no-db 2>&1 | grep -q 'step_time_s=1 s (the default) is not before the end of the 0.5 s run'"
bad "zero roll step"          sim --scenario step-roll --set step_deg=0 --db @DB@
bad "zero yaw step"           sim --scenario step-yaw --set step_deg=0 --db @FRESH@
bad "zero altitude step"      sim --scenario step-alt --set step_m=0 --db @DB@
bad "motor step with no change" sim --scenario motor-step --set to_us=1300 --db @DB@
bad "motor step below the ESC range" sim --scenario motor-step --set from_us=900 --set to_us=1000 --db @FRESH@
bad "step-alt target below the ground" sim --scenario step-alt --set step_m=-5 --db @DB@ --csv @CSV@
bad "step-alt target below 0.2 m" sim --scenario step-alt --set alt_m=0.5 --set step_m=-0.4 --db @DB@
check "the step-alt error names the target" sh -c "'$HB' sim --scenario step-alt --set step_m=-5 --no-db 2>&1 | grep -q 'target alt_m + step_m = 1 + -5 = -4 m is below 0.2 m'"
bad "settle after the end"    sim --scenario hover --set settle_s=100 --db @DB@ --csv @CSV@
bad "hex --set value"         sim --scenario paper-fig4 --set rpm1=0x10 --db @DB@ --csv @CSV@
bad "hex float --set value"   sim --scenario paper-fig4 --set rpm1=0x1p4 --db @FRESH@
bad "inf --set value"         sim --scenario paper-fig4 --set rpm1=inf --db @FRESH@
bad "nan --set value"         sim --scenario paper-fig4 --set rpm1=nan --db @FRESH@
bad "--set value too large"   sim --scenario paper-fig4 --set rpm1=1e999 --db @FRESH@
bad "--set value rounds to 0" sim --scenario paper-fig4 --set rpm1=1e-400 --db @FRESH@
bad "--set value with blank"  sim --scenario paper-fig4 --set "rpm1= 5" --db @FRESH@
bad "hex duration"            sim --scenario paper-fig4 --duration 0x1 --db @FRESH@
bad "infinite duration"       sim --scenario paper-fig4 --duration inf --db @FRESH@
bad "hex rate"                sim --scenario paper-fig4 --rate 0x100 --db @FRESH@
bad "hex gain"                sim --scenario hover --set ATC_RAT_RLL_P=0x0 --db @FRESH@
check "1e-400 is called too small" sh -c "'$HB' sim --scenario paper-fig4 --set rpm1=1e-400 --no-db 2>&1 | grep -q 'too small'"
bad "list unknown metric filter" list --filter max_bogus=0.1 --db @DB@
bad "list unknown metric min"  list --filter min_rms_err=0 --db @DB@
bad "list unknown sort"        list --sort bogus --db @DB@
bad "list unknown metric sort" list --sort metrics.bogus --db @DB@
bad "list hex metric bound"    list --filter max_rms_error=0x1 --db @DB@
bad "list inf metric bound"    list --filter max_rms_error=inf --db @DB@
bad "list hex limit"           list --limit 0x5 --db @DB@
bad "list hex since"           list --since 0x10 --db @DB@
# x525 edited by a Python statement on `a` (the airframe's JSON), written to $T/NAME.json
# (before the listings, so it is part of the directory that must not change).
edited_airframe() {
  "$HB" airframe show x525 | python3 -c '
import json, sys
a = json.load(sys.stdin)
exec(sys.argv[1])
json.dump(a, sys.stdout)' "$2" >"$T/$1.json"
}
edited_airframe plus 'for m, (x, y) in zip(a["motors"], [(0.3, 0), (-0.3, 0), (0, -0.3), (0, 0.3)]): m["x_m"]["value"], m["y_m"]["value"] = x, y'
edited_airframe spins 'a["motors"][0]["spin"], a["motors"][2]["spin"] = "cw", "ccw"'
bad "closed loop on a plus frame" sim --scenario step-roll --airframe @T@/plus.json --db @DB@ --csv @CSV@
bad "hover on a plus frame"   sim --scenario hover --airframe @T@/plus.json --db @FRESH@
bad "closed loop with spins not quad X" sim --scenario step-yaw --airframe @T@/spins.json --db @DB@
# airframes RK4 cannot integrate at the physics step (1 ms at 250 Hz)
edited_airframe fastmotor 'a["motor_tau_s"]["value"] = 1e-9'
edited_airframe stiffdrag 'a["drag_rot_nms"]["value"] = 1e3; a["ixx_kgm2"]["value"] = a["iyy_kgm2"]["value"] = a["izz_kgm2"]["value"] = 1e-7'
edited_airframe lindrag 'a["drag_lin_nsm"]["value"] = 1e3; a["mass_kg"]["value"] = 0.01'
bad "motor lag too short for RK4" sim --scenario hover --airframe @T@/fastmotor.json --db @DB@ --csv @CSV@
bad "rotational drag too stiff"  sim --scenario hover --airframe @T@/stiffdrag.json --db @DB@
bad "linear drag too stiff"      sim --scenario motor-step --airframe @T@/lindrag.json --db @FRESH@
bad "motor lag too short on a board" run --board virtual --scenario hover --airframe @T@/fastmotor.json --db @DB@
check "the stiff airframe's error names the field and the bound" sh -c "'$HB' sim --scenario hover --airframe '$T/fastmotor.json' --no-db 2>&1 | grep -q 'motor_tau_s = 1e-09 s.*motor_tau_s >= 0.0004 s'"
check "the plus frame's error says why" sh -c "'$HB' sim --scenario hover --airframe '$T/plus.json' --no-db 2>&1 | grep -q 'not a quad X'"
check "open loop on a plus frame still runs" sh -c "'$HB' sim --scenario paper-fig4 --airframe '$T/plus.json' --duration 0.1 --no-db >/dev/null 2>&1"
bad "unknown airframe (show)" airframe show nope
bad "scenarios bad flag"      scenarios --all

# serve: bad input is refused like the other commands' (one line, exit 2), before it
# opens a store or listens (timeout: a serve that starts anyway is a failure, not a
# hang).
serve_bad() { local what=$1; shift; bad "serve: $what" serve --listen 127.0.0.1:1 "$@"; }
bad "serve: unknown option"   serve --bogus --db @FRESH@
bad "serve: unknown option (=)" serve --bogus=1 --db @FRESH@
serve_bad "an argument"       stray --db @FRESH@
serve_bad "not a database"    --db @NOTADB@
serve_bad "db is a directory" --db .
serve_bad "empty db"          --db ''
serve_bad "missing --db value" --db
serve_bad "empty board"       --db @FRESH@ --board ''
serve_bad "bad board"         --db @FRESH@ --board bogus:xx
serve_bad "board twice"       --db @FRESH@ --board virtual --board virtual
# Every valued option but --board and --host is given once, as for the other
# commands: the last one silently winning would serve another store or address.
serve_bad "db twice"          --db @FRESH@ --db @T@/second.db
serve_bad "listen twice"      --listen 127.0.0.1:2 --db @FRESH@
WEB=$(cd "$(dirname "$0")/../../web" && pwd)
printf 'k7Qd9f2LxP0aZs8WmR4tYv6B\n' >"$IO/token" && chmod 600 "$IO/token"
serve_bad "web twice"         --db @FRESH@ --web "$WEB" --web "$WEB"
serve_bad "token file twice"  --db @FRESH@ --token-file "$IO/token" --token-file "$IO/token"
serve_bad "host twice"        --db @FRESH@ --host bench.example.org --host BENCH.example.org
serve_bad "empty token file"  --db @FRESH@ --token-file ''
serve_bad "missing token file" --db @FRESH@ --token-file /nonexistent/token
bad "serve: bad listen"       serve --listen nowhere --db @FRESH@
bad "serve: empty listen"     serve --listen '' --db @FRESH@
bad "serve: port 0"           serve --listen 127.0.0.1:0 --db @FRESH@
bad "serve: other address without token" serve --listen 127.0.0.2:1 --db @FRESH@
"$HB" serve --bogus >"$IO/out" 2>"$IO/err"
check "serve --bogus says what and where" \
  grep -qx "hilbench: unknown option '--bogus' for serve (see hilbench --help)" "$IO/err"
(cd "$T" && exec timeout 20 "$HB" serve --db a.db --db b.db) >"$IO/out" 2>"$IO/err"
check "serve --db twice says both, as the other commands do" \
  grep -qx "hilbench: --db given twice ('a.db', then 'b.db'): give it once" "$IO/err"

# The gains' own bounds, as GET /api/gains lists them (the floats' shortest decimals),
# are taken: 0.1 is below 0.1f as doubles, and the flight code checks the float.
for kv in ATC_RATE_RP_MAX=0.1 ATC_RATE_Y_MAX=0.1 PSC_VELZ_MAX=0.1 INAV_TC_Z=0.2 \
          MOT_THST_HOVER=0.05 MOT_THST_HOVER=0.9 ARM_MIN_FRAMES=16; do
  "$HB" sim --scenario hover --duration 0.1 --no-db --set "$kv" >"$IO/out" 2>"$IO/err"
  rc=$?
  check "--set $kv (a listed bound) is taken: $(cat "$IO/err")" [ "$rc" -eq 0 ]
done

check "not-a-database file untouched" cmp -s "$T/notadb" "$T/notadb.orig"
check "nothing beside it either (no -wal, -shm, -reserve)" \
  [ -z "$(cd "$T" && ls -A | grep '^notadb-')" ]
rows_after=$("$HB" list --db "$DB" | wc -l)
check "no experiment added ($rows_before -> $rows_after rows)" [ "$rows_before" = "$rows_after" ]
summary
