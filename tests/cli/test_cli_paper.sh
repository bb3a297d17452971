#!/usr/bin/env bash
# test_cli_paper.sh — the paper's figures as a user runs them (`hilbench sim --csv -`)
# against their closed forms (DESIGN.md): Fig. 4 altitude 1/2 (k sum w^2/m - g) t^2 and
# yaw 1/2 (Lk (w1^2 + w2^2 - w3^2 - w4^2)/Iz) t^2 to a relative 1e-9 for t <= 2 s;
# Figs. 5 and 6 pitch and roll 1/2 (Lk 2 (w2010^2 - w2000^2)/I) t^2 for t <= 0.6 s with
# altitude growing and the other two angles below 1e-12 rad.
. "$(dirname "$0")/lib.sh"

"$HB" airframe show paper >"$T/paper.json"
num() { # the value of "key": {"value": N ...} or "key": N in the airframe JSON
  tr -d '\n ' <"$T/paper.json" | grep -o "\"$1\":{\"value\":[-0-9.e+]*\|\"$1\":[-0-9.e+]*" |
    head -n 1 | grep -o '[-0-9.e+]*$'
}
m=$(num mass_kg) g=$(num g_ms2) k=$(num k_thrust) ky=$(num k_yaw) ix=$(num ixx_kgm2) iy=$(num iyy_kgm2) iz=$(num izz_kgm2)
for v in m g k ky ix iy iz; do check "paper airframe number $v read (${!v})" [ -n "${!v}" ]; done

cols() { head -n 1 "$1" | tr , '\n' | grep -n "^$2\$" | cut -d: -f1; }

"$HB" sim --scenario paper-fig4 --duration 2 --no-db --csv - >"$T/fig4.csv" 2>/dev/null
check "fig4: 500 rows" [ "$(wc -l <"$T/fig4.csv")" -eq 501 ]
check "fig4: altitude and yaw match the closed form to 1e-9" awk -F, \
  -v m="$m" -v g="$g" -v k="$k" -v ky="$ky" -v iz="$iz" \
  -v ct="$(cols "$T/fig4.csv" t_s)" -v ca="$(cols "$T/fig4.csv" alt_m)" \
  -v cy="$(cols "$T/fig4.csv" yaw_rad)" -v cr="$(cols "$T/fig4.csv" roll_rad)" \
  -v cp="$(cols "$T/fig4.csv" pitch_rad)" '
  BEGIN { pi = atan2(0, -1); w0 = 2000 * pi / 30; w1 = 2010 * pi / 30
          acc = k * (2 * w1 * w1 + 2 * w0 * w0) / m - g
          yacc = ky * (2 * w1 * w1 - 2 * w0 * w0) / iz; worst = 0 }
  NR > 1 && $ct > 0 { t = $ct; a = 0.5 * acc * t * t; y = 0.5 * yacc * t * t
    ea = ($ca - a) / a; ey = ($cy - y) / y; if (ea < 0) ea = -ea; if (ey < 0) ey = -ey
    if (ea > worst) worst = ea; if (ey > worst) worst = ey
    if ($cr > 1e-12 || $cr < -1e-12 || $cp > 1e-12 || $cp < -1e-12) bad = 1 }
  END { printf "fig4 worst relative error %.3g\n", worst; exit !(worst < 1e-9 && !bad && NR > 400) }' "$T/fig4.csv"

for fig in 5 6; do
  "$HB" sim --scenario paper-fig$fig --duration 0.6 --no-db --csv - >"$T/fig$fig.csv" 2>/dev/null
  if [ $fig = 5 ]; then angle=pitch_rad inertia=$iy o1=roll_rad; else angle=roll_rad inertia=$ix o1=pitch_rad; fi
  check "fig$fig: $angle matches the closed form to 1e-9, altitude grows, others < 1e-12" awk -F, \
    -v ky="$ky" -v inr="$inertia" \
    -v ct="$(cols "$T/fig$fig.csv" t_s)" -v cang="$(cols "$T/fig$fig.csv" $angle)" \
    -v ca="$(cols "$T/fig$fig.csv" alt_m)" -v co="$(cols "$T/fig$fig.csv" $o1)" \
    -v cy="$(cols "$T/fig$fig.csv" yaw_rad)" '
    BEGIN { pi = atan2(0, -1); w0 = 2000 * pi / 30; w1 = 2010 * pi / 30
            acc = ky * 2 * (w1 * w1 - w0 * w0) / inr; worst = 0; prev = -1 }
    NR > 1 && $ct > 0 { t = $ct; x = 0.5 * acc * t * t; e = ($cang - x) / x
      if (e < 0) e = -e; if (e > worst) worst = e
      if ($ca <= prev) bad = 1; prev = $ca
      if ($co > 1e-12 || $co < -1e-12 || $cy > 1e-12 || $cy < -1e-12) bad = 2 }
    END { printf "worst relative error %.3g (bad %d)\n", worst, bad; exit !(worst < 1e-9 && !bad && NR > 100) }' "$T/fig$fig.csv"
done
summary
