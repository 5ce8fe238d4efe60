#!/usr/bin/env bash
# test_figure.sh — `roughgas figure all`: four images, each with its gnuplot script and data
# files beside it, the data being the theory's numbers. SKIP (77) where gnuplot is missing.
set -u
B="$1"
R="$B/roughgas"
command -v gnuplot >/dev/null || { echo "SKIP: gnuplot is not installed (apt-get install gnuplot-nox)"; exit 77; }
T=$(mktemp -d /tmp/rg_test_figure.XXXXXX)
pass=0 fail=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$R" figure all --out "$T" --format png > "$T/out.txt" 2> "$T/err.txt"
check "figure all exits 0 ($(cat "$T/err.txt"))" '[ $? -eq 0 ]'
for k in 1 2 3 4; do
  check "fig$k.png is a PNG" '[ "$(head -c 8 "$T/fig$k.png" | od -An -tx1 | tr -d " \n")" = "89504e470d0a1a0a" ]'
  check "fig$k.gp and fig$k.dat beside it" '[ -s "$T/fig$k.gp" ] && [ -s "$T/fig$k.dat" ]'
  check "fig$k.gp plots again by itself" '(cd "$T" && rm -f fig$k.png && gnuplot fig$k.gp && [ -s fig$k.png ])'
done
check "the command prints the four image paths" '[ "$(wc -l < "$T/out.txt")" -eq 4 ]'
# The data are the theory's: a02 at (0.9, -0.75) in fig4.dat's header, and the stationary theta
# at (0.9, beta of the first row) in fig3.dat, against a theory job run here.
a02=$(echo '{"kind":"theory","alpha":0.9,"beta":-0.75,"collisions":10,"samples":2}' | "$R" run --local - | jq -r '.stationary.a02')
check "fig4.dat carries the stationary a02 ($a02)" 'grep -q "a02 = $(printf %g "$a02")" "$T/fig4.dat"'
row=$(grep -v '^#' "$T/fig3.dat" | head -1)
b=$(echo "$row" | awk '{print $1}'); th=$(echo "$row" | awk '{print $2}')
th2=$(echo "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":$b,\"collisions\":10,\"samples\":2}" | "$R" run --local - | jq -r '.stationary.theta')
check "fig3.dat theta at beta $b ($th) is the theory's ($th2)" "awk -v a=$th -v b=$th2 'BEGIN{exit !(a/b-1 < 1e-8 && b/a-1 < 1e-8)}'"
"$R" figure 5 --out "$T" > /dev/null 2>&1; rc=$?
check "figure 5 is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'
"$R" figure 1 --out "$T" --format gif > /dev/null 2>&1; rc=$?
check "an unknown format is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ] && rm -rf "$T"
[ $fail -eq 0 ]
