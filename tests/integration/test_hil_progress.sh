#!/usr/bin/env bash
# test_hil_progress.sh — `hilbench run` draws its progress bar on stderr only when
# stderr is a terminal: under a pty (script(1)) the bar's redraws ("\r[###   ]  42%")
# appear, every percentage from the first to 100 in order with the bar's fill
# matching; with stderr to a file or a pipe, none of it does; and with the samples as
# CSV on the same terminal (--csv -) the bar stays out of them. The board is the test
# peer (tcp:), in lockstep.
. "$(dirname "$0")/hil_lib.sh"

DB=$T/progress.db
export HILBENCH_PRIME_S=1
# on_pty CMD: CMD (a shell command line) under a pseudo-terminal; what it wrote to the
# terminal (stdout and stderr unless CMD redirects them) in $T/tty.out, CRs kept.
on_pty() { script -qec "$1" /dev/null </dev/null >"$T/tty.out"; }
# bar_report FILE: "redraws N" (\r-started bar draws), "percents N" (distinct), "ordered
# 0|1" (percentages never go down), "last P", "fill_ok 0|1" (each bar 40 wide, its #
# count the percentage's share of 40, within one).
bar_report() {
  tr '\r' '\n' <"$1" | awk '
    match($0, /^\[[# ]*\] *[0-9]+%/) { s = substr($0, RSTART, RLENGTH); n++
      inner = s; sub(/^\[/, "", inner); sub(/\].*$/, "", inner)
      p = s; sub(/^.*\] */, "", p); sub(/%$/, "", p); p += 0
      hashes = inner; gsub(/[^#]/, "", hashes)
      d = length(hashes) - p * 40 / 100 # the fill and the figure round apart
      if (length(inner) != 40 || d > 1 || d < -1) bad++
      if (p < last) down++
      if (!(p in seen)) { seen[p] = 1; distinct++ }
      last = p }
    END { printf "redraws %d\npercents %d\nordered %d\nlast %d\nfill_ok %d\n", n, distinct, !down, last, n && !bad }'
}
no_bar() { ! grep -qE '\[#* *\] *[0-9]+%' "$1"; }
no_cr() { ! grep -q $'\r' "$1"; }

spec() { start_peer; echo "tcp:127.0.0.1:$PEER_PORT"; }
run_args="--db $DB --props-off --scenario hover --lockstep --duration 2"

# On a terminal: the bar, on stderr; stdout (to a file) only the id.
board=$(spec)
on_pty "'$HB' run $run_args --board $board >'$T/id.out'"
check "on a pty: run exits 0" [ $? -eq 0 ]
r=$(bar_report "$T/tty.out")
echo "on a pty: $(tr '\n' ' ' <<<"$r")"
check "on a pty: the bar is redrawn ($(report_value "$r" redraws) times)" ge "$(report_value "$r" redraws)" 50
check "on a pty: most percentages shown ($(report_value "$r" percents))" ge "$(report_value "$r" percents)" 90
check "on a pty: percentages in order" eq "$(report_value "$r" ordered)" 1
check "on a pty: it ends at 100 %" eq "$(report_value "$r" last)" 100
check "on a pty: each bar 40 wide, filled as its percentage" eq "$(report_value "$r" fill_ok)" 1
check "on a pty: the full bar drawn" grep -qF "[########################################] 100%" "$T/tty.out"
check "on a pty: stdout has only the id" grep -qxE '[0-9]+' "$T/id.out"
check "on a pty: the run done" eq "$(field "$DB" "$(cat "$T/id.out")" status)" done
# The check itself on a doctored terminal log: a bar stuck at 40 % is caught.
tr '\r' '\n' <"$T/tty.out" | awk '/ 4[1-9]%|[5-9][0-9]%|100%/ { next } { printf "%s\r", $0 }' >"$T/bad.out"
check "the check catches a bar that stops at 40 %" [ "$(report_value "$(bar_report "$T/bad.out")" last)" -lt 100 ]

# stderr to a file, then to a pipe: no bar, only the one-line report.
board=$(spec)
"$HB" run $run_args --board "$board" >"$T/id.out" 2>"$T/err.file"
check "stderr to a file: run exits 0" [ $? -eq 0 ]
check "stderr to a file: no bar" no_bar "$T/err.file"
check "stderr to a file: no redraws (CR)" no_cr "$T/err.file"
check "stderr to a file: the report says done" grep -q "hover done" "$T/err.file"
board=$(spec)
"$HB" run $run_args --board "$board" 2>&1 >"$T/id.out" | cat >"$T/err.pipe"
check "stderr to a pipe: no bar" no_bar "$T/err.pipe"
check "stderr to a pipe: no redraws (CR)" no_cr "$T/err.pipe"
check "stderr to a pipe: the report says done" grep -q "hover done" "$T/err.pipe"
# stdout on the terminal with stderr to a file (under the pty): still no bar.
board=$(spec)
on_pty "'$HB' run $run_args --board $board 2>'$T/err.file'"
check "stdout on a pty, stderr to a file: no bar anywhere" no_bar "$T/err.file"
check "stdout on a pty, stderr to a file: none on the terminal" no_bar "$T/tty.out"

# The samples as CSV on the terminal: no bar mixed into them; the CSV to a file: the
# bar again.
board=$(spec)
on_pty "'$HB' run $run_args --board $board --csv -"
check "--csv - on a pty: the samples there" grep -q "^t_s," "$T/tty.out"
check "--csv - on a pty: no bar among them" eq "$(report_value "$(bar_report "$T/tty.out")" redraws)" 0
board=$(spec)
on_pty "'$HB' run $run_args --board $board --csv '$T/s.csv' >/dev/null"
check "--csv FILE on a pty: the bar" eq "$(report_value "$(bar_report "$T/tty.out")" last)" 100
check "--csv FILE on a pty: the file has the rows" eq "$(wc -l <"$T/s.csv")" 201

summary
