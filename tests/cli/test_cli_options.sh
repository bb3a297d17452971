#!/usr/bin/env bash
# test_cli_options.sh — options given where they do not belong or twice: `sim
# --board` says that sim always uses board none (it named the board's value as an
# unknown option), run's flags on sim say they are run's, and a repeated option
# (--scenario a --scenario b, --set k=1 --set k=2, --db twice, a list filter given as
# --KEY and as --filter KEY=, --format twice) is refused rather than the last one
# silently winning. Each: exit 2, one line on stderr that says it, nothing stored.
# Different --set keys, and a metric's min and max filters, still go together.
# Parameter names are case-insensitive, one rule for scenario parameters and flight
# gains: STEP_DEG=6 sets step_deg (stored so), and step_deg with STEP_DEG is a repeat.
. "$(dirname "$0")/lib.sh"

DB=$T/opt.db
"$HB" sim --scenario paper-fig4 --duration 0.1 --db "$DB" >/dev/null 2>&1
rows=$("$HB" list --db "$DB" | wc -l)

# refused WHAT PATTERN ARGS...: exit 2, one stderr line matching PATTERN, no new run.
refused() {
  local what=$1 pattern=$2
  shift 2
  "$HB" "$@" >"$T/out" 2>"$T/err"
  local rc=$?
  check "$what: exit 2 (got $rc)" [ "$rc" -eq 2 ]
  check "$what: one line on stderr ($(wc -l <"$T/err"))" [ "$(wc -l <"$T/err")" -eq 1 ]
  check "$what: it says '$pattern' ($(cat "$T/err"))" grep -q -- "$pattern" "$T/err"
  check "$what: nothing on stdout" [ ! -s "$T/out" ]
  check "$what: nothing stored" [ "$("$HB" list --db "$DB" | wc -l)" -eq "$rows" ]
}

refused "sim --board virtual" "'--board' is not an option of sim (sim always uses board none; see run --board)" \
  sim --board virtual --scenario hover --db "$DB"
refused "sim --board=none" "'--board' is not an option of sim" sim --board=none --scenario hover --db "$DB"
refused "sim --realtime" "'--realtime' is not an option of sim" sim --realtime --scenario hover --db "$DB"
refused "sim --props-off" "'--props-off' is not an option of sim" sim --scenario hover --props-off --db "$DB"
refused "--scenario twice" "--scenario given twice ('hover', then 'step-roll'): give it once" \
  sim --scenario hover --scenario step-roll --db "$DB"
refused "--scenario= twice" "--scenario given twice" sim --scenario=hover --scenario=hover --db "$DB"
refused "--set of one key twice" "--set rpm1 given twice ('3000', then '3100'): give it once" \
  sim --scenario paper-fig4 --set rpm1=3000 --set rpm1=3100 --db "$DB"
refused "--set of one gain twice, in two cases" "--set ATC_RAT_RLL_P given twice ('0.1', then '0.2'): give it once" \
  sim --scenario hover --set atc_rat_rll_p=0.1 --set ATC_RAT_RLL_P=0.2 --db "$DB"
refused "--set of one scenario parameter twice, in two cases" \
  "--set STEP_DEG given twice ('5', then '6'): give it once" \
  sim --scenario step-roll --set step_deg=5 --set STEP_DEG=6 --db "$DB"
refused "--duration twice" "--duration given twice" sim --scenario hover --duration 1 --duration 2 --db "$DB"
refused "--db twice" "--db given twice" sim --scenario hover --db "$DB" --db "$T/other.db"
check "--db twice: the other store not made" [ ! -e "$T/other.db" ]
refused "run --board twice" "--board given twice ('none', then 'virtual')" \
  run --board none --board virtual --scenario hover --db "$DB"
refused "run --seed twice" "--seed given twice" run --board none --scenario hover --seed 1 --seed 2 --db "$DB"
refused "list --db twice" "--db given twice" list --db "$DB" --db "$DB"
refused "list --scenario and --filter scenario=" "the scenario filter given twice ('hover', then 'step-roll')" \
  list --db "$DB" --scenario hover --filter scenario=step-roll
refused "list a metric bound twice" "the max_rms_error filter given twice" \
  list --db "$DB" --filter max_rms_error=1 --filter max_rms_error=2
refused "list --limit twice" "the limit filter given twice" list --db "$DB" --limit 1 --limit 2
refused "show --db twice" "--db given twice" show 1 --db "$DB" --db "$DB"
refused "export --format twice" "--format given twice ('csv', then 'json')" export 1 --db "$DB" --format csv --format json

# Not repeats: these still work.
id=$("$HB" sim --scenario paper-fig4 --duration 0.1 --set rpm1=3000 --set rpm2=3100 --db "$DB" 2>/dev/null)
check "two different --set keys: run stored ($id)" [ -n "$id" ]
check "both kept" sh -c "'$HB' show $id --db '$DB' --json | tr -d ' \n' | grep -q '\"rpm1\":3000.*\"rpm2\":3100'"
id=$("$HB" sim --scenario step-roll --duration 2 --set STEP_DEG=6 --set Step_Time_S=0.5 \
  --set atc_rat_rll_p=0.05 --db "$DB" 2>"$T/err")
check "scenario parameters in upper case: run stored ($id; $(cat "$T/err"))" [ -n "$id" ]
"$HB" show "$id" --db "$DB" --json | tr -d ' \n' >"$T/case.json"
check "stored under the table's spelling (step_deg 6, step_time_s 0.5, ATC_RAT_RLL_P)" \
  grep -q '"params":{[^}]*"step_deg":6' "$T/case.json"
check "  step_time_s" grep -q '"params":{[^}]*"step_time_s":0.5' "$T/case.json"
check "  ATC_RAT_RLL_P" grep -q '"params":{[^}]*"ATC_RAT_RLL_P":0.05' "$T/case.json"
check "a metric's min and max together" sh -c \
  "'$HB' list --db '$DB' --filter min_rms_error=0 --filter max_rms_error=1e9 >/dev/null"
# a flag is an option too: given once (README: "Each option is given once")
rows=$("$HB" list --db "$DB" | wc -l)
refused "--lockstep twice" "--lockstep given twice: give it once" \
  run --board none --lockstep --lockstep --scenario paper-fig4 --duration 0.1 --db "$DB"
refused "--no-db twice" "--no-db given twice: give it once" sim --scenario hover --no-db --no-db
refused "--no-noise twice" "--no-noise given twice" sim --scenario hover --no-noise --no-noise --db "$DB"
refused "list --json twice" "--json given twice" list --json --json --db "$DB"
refused "show --json twice" "--json given twice" show 1 --json --json --db "$DB"
refused "scenarios --json twice" "--json given twice" scenarios --json --json
# list by a scenario no build knows: a note on stderr (a misspelling?), exit 0
"$HB" list --db "$DB" --scenario step_roll >"$T/out" 2>"$T/err"
check "list --scenario step_roll: exit 0" [ $? -eq 0 ]
check "list --scenario step_roll: a note names it" grep -q "note: no scenario is named 'step_roll'" "$T/err"
"$HB" list --db "$DB" --scenario step-yaw >"$T/out" 2>"$T/err"
check "list --scenario step-yaw (known, none stored): no note" [ ! -s "$T/err" ]
# the scenarios list shows each parameter's range, as --set checks it
"$HB" scenarios >"$T/sc.txt"
check "scenarios: step-roll's step_deg with its range" grep -q "step_deg .*step size (-45..45)" "$T/sc.txt"
check "scenarios: motor-step's motor is whole" grep -q "motor .*(1..4, whole)" "$T/sc.txt"
check "scenarios: step-yaw's step is short of a half turn" grep -q "(-179.9..179.9)" "$T/sc.txt"
summary
