#!/usr/bin/env bash
# test_cli_help.sh — `hilbench COMMAND --help` (and -h) prints that command's usage on
# stdout, nothing on stderr, and exits 0, without touching a store; `hilbench --help`
# still prints every command's, serve's with --host; a synopsis and the description
# beside it in --help's table are two lines under `COMMAND --help`'s "usage:"; `airframe list` lists the
# built-in airframes (each one `airframe show` takes).
. "$(dirname "$0")/lib.sh"

# COMMAND [ARGS...]: the words a usage line of that command starts with.
help_ok() {
  local want=$1; shift
  (cd "$T" && exec timeout 10 "$HB" "$@") >"$T/out" 2>"$T/err"
  local rc=$?
  check "$*: exits 0 (got $rc: $(head -c 200 "$T/err"))" [ "$rc" -eq 0 ]
  check "$*: nothing on stderr" [ ! -s "$T/err" ]
  check "$*: the usage of $want ($(head -n 1 "$T/out"))" grep -q "^usage: hilbench $want" "$T/out"
}

for cmd in sim run list show export scenarios airframe board serve; do
  help_ok "$cmd" "$cmd" --help
  help_ok "$cmd" "$cmd" -h
done
# --help wherever an option may stand, and after a subcommand.
help_ok sim sim --scenario hover --help
help_ok run run --board virtual --help
help_ok list list --json --help
help_ok show show 3 --help
help_ok export export 3 --format json --help
help_ok airframe airframe show --help
help_ok board board check --help
help_ok serve serve --listen 127.0.0.1:1 --help
help_ok "sim" help sim
check "sim --help names its options" grep -q -- "--scenario NAME" <(cd "$T" && "$HB" sim --help)
(cd "$T" && "$HB" run --help) >"$T/run.help"
check "run --help names --board" grep -q -- "--board SPEC" "$T/run.help"
check "and --props-off" grep -q -- "--props-off" "$T/run.help"
# A synopsis and its description are not run together under the longer "usage:" prefix.
(cd "$T" && "$HB" airframe --help) >"$T/af.help"
check "airframe --help: the usage line is its synopsis alone ($(head -n 1 "$T/af.help"))" \
  eq "$(head -n 1 "$T/af.help")" "usage: hilbench airframe list"
check "and its second command a synopsis of its own" grep -qx "       hilbench airframe show NAME|FILE" "$T/af.help"
check "each description on a line of its own" \
  eq "$(grep -c '^ \{20,\}[a-z]' "$T/af.help")" 2
check "scenarios --help: the same" eq "$(cd "$T" && "$HB" scenarios --help | head -n 1)" "usage: hilbench scenarios [--json]"
check "serve --help describes --token-file" grep -q -- "--token-file" <(cd "$T" && "$HB" serve --help)
check "no store made by any --help" [ ! -e "$T/var" ]

"$HB" --help >"$T/out" 2>"$T/err"
check "hilbench --help exits 0" [ $? -eq 0 ]
for cmd in sim run list show export scenarios airframe board serve; do
  check "hilbench --help lists $cmd" grep -qE "^  $cmd( |$)" "$T/out"
done
check "hilbench --help shows serve --host" grep -q -- "--host NAME" "$T/out"
check "hilbench --help shows airframe list" grep -qE "^  airframe list " "$T/out"
"$HB" airframe list >"$T/af" 2>"$T/err"
rc=$?
check "airframe list exits 0 ($rc: $(cat "$T/err"))" [ $rc -eq 0 ]
check "airframe list: one line each for paper and x525 ($(awk '{print $1}' "$T/af" | tr '\n' ' '))" \
  [ "$(awk '{print $1}' "$T/af" | tr '\n' ' ')" = "paper x525 " ]
for af in $(awk '{print $1}' "$T/af"); do
  check "airframe show $af (as listed)" sh -c "'$HB' airframe show $af | grep -q '\"name\"'"
done
"$HB" airframe list extra >/dev/null 2>"$T/err"
check "airframe list extra: exit 2, says so" sh -c "[ $? -eq 2 ] && grep -q 'takes no argument' '$T/err'"
# A value that happens to be --help is still a value, where an option takes one.
"$HB" sim --scenario hover --db --help --no-db >"$T/out" 2>"$T/err"
check "--db --help --no-db is the --db/--no-db conflict, not help (exit $?)" \
  grep -q "exclude each other" "$T/err"
summary
