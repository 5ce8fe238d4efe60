#!/usr/bin/env bash
# test_figure.sh — `roughgas figure`: theory-only without a daemon (four images, each with its
# gnuplot script and data files beside it, the data being the theory's numbers), then with a
# daemon and tiny simulation sizes: four images with the DSMC points, the numbers of the
# FIG_dsmc.dat files equal to the stored results, and a second run that submits nothing new
# (the daemon's job count is unchanged). SKIP (77) where gnuplot is missing.
set -u
B="$1"
R="$B/roughgas"
D="$B/roughgasd"
command -v gnuplot >/dev/null || { echo "SKIP: gnuplot is not installed (apt-get install gnuplot-nox)"; exit 77; }
command -v jq >/dev/null || { echo "FAIL: jq is needed (scripts/install-deps.sh installs it)"; exit 1; }
unset ROUGHGAS_SERVER ROUGHGAS_TOKEN # theory-only means: no daemon anywhere
T=$(mktemp -d /tmp/rg_test_figure.XXXXXX)
DPID=
cleanup() { if [ -n "$DPID" ]; then kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; fi; }
trap cleanup EXIT
pass=0 fail=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
is_png() { [ "$(head -c 8 "$1" | od -An -tx1 | tr -d " \n")" = "89504e470d0a1a0a" ]; }

# left_out DIR: the Fig. 2 rows a log axis cannot draw (N_r 0 or NaN) in DIR's data files.
left_out() { cat <(grep -hv '^#' "$1/fig2.dat" | awk 'NF { print $7 }') \
                 <(grep -hv '^#' "$1/fig2_inset.dat" | awk 'NF { print $2 }') \
                 <(cat "$1"/fig2_dsmc.dat "$1"/fig2_inset_dsmc.dat 2>/dev/null | grep -v '^#' | awk 'NF { print $2 }') |
             awk '$1 == "NaN" || $1 == "nan" || !($1 + 0 > 0) { n++ } END { print n + 0 }'; }
# note_ok DIR: fig2.gp says "not drawn: N point(s)" exactly when N > 0 rows are left out.
note_ok() { local n; n=$(left_out "$1")
  if [ "$n" -gt 0 ]; then grep -q "not drawn: $n point" "$1/fig2.gp"; else ! grep -q "not drawn" "$1/fig2.gp"; fi; }
# Fig. 3 (a), (b): the key sits in headroom above the curves, not over them.
keys_clear() { grep -q "set offsets 0, 0, graph 0.3, 0" "$1/fig3.gp" && grep -q "set key inside top center horizontal" "$1/fig3.gp" && ! grep -q "key bottom" "$1/fig3.gp"; }

# --- theory only ------------------------------------------------------------------------------
"$R" figure all --out "$T" --format png > "$T/out.txt" 2> "$T/err.txt"
check "figure all exits 0 ($(cat "$T/err.txt"))" '[ $? -eq 0 ]'
for k in 1 2 3 4; do
  check "fig$k.png is a PNG" 'is_png "$T/fig$k.png"'
  check "fig$k.gp and fig$k.dat beside it" '[ -s "$T/fig$k.gp" ] && [ -s "$T/fig$k.dat" ]'
  check "fig$k.gp plots again by itself" '(cd "$T" && rm -f fig$k.png && gnuplot fig$k.gp && [ -s fig$k.png ])'
done
check "the command prints the four image paths" '[ "$(wc -l < "$T/out.txt")" -eq 4 ]'
check "fig2.gp notes the N_r 0/NaN rows it cannot draw ($(left_out "$T"))" 'note_ok "$T"'
check "fig3.gp keeps the keys of (a), (b) above the curves" 'keys_clear "$T"'
check "without a daemon there are no simulation files" '[ -z "$(ls "$T" | grep _dsmc)" ]'
# The data are the theory's: a02 at (0.9, -0.75) in fig4.dat's header, and the stationary theta
# at (0.9, beta of the first row) in fig3.dat, against a theory job run here.
a02=$(echo '{"kind":"theory","alpha":0.9,"beta":-0.75,"collisions":10,"samples":2}' | "$R" run --local - | jq -r '.stationary.a02')
check "fig4.dat carries the stationary a02 ($a02)" 'grep -q "a02 = $(printf %g "$a02")" "$T/fig4.dat"'
row=$(grep -v '^#' "$T/fig3.dat" | head -1)
b=$(echo "$row" | awk '{print $1}'); th=$(echo "$row" | awk '{print $2}')
th2=$(echo "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":$b,\"collisions\":10,\"samples\":2}" | "$R" run --local - | jq -r '.stationary.theta')
check "fig3.dat theta at beta $b ($th) is the theory's ($th2)" "awk -v a=$th -v b=$th2 'BEGIN{exit !(a/b-1 < 1e-8 && b/a-1 < 1e-8)}'"
# The (alpha, beta) maps at a small grid: not part of `figure all`, a PNG with its files, the
# theory's numbers, beta_max(alpha) the beta of the largest a02 of each alpha's block.
check "figure all does not draw the map" '[ ! -e "$T/map.png" ]'
"$R" figure map --grid 5 --out "$T/map" > "$T/map.out" 2> "$T/map.err"
check "figure map exits 0 ($(cat "$T/map.err"))" '[ $? -eq 0 ]'
check "map.png is a PNG, map.gp plots again by itself" 'is_png "$T/map/map.png" && (cd "$T/map" && rm -f map.png && gnuplot map.gp && is_png map.png)'
check "map.dat has the 5 x 5 points" '[ "$(grep -v "^#" "$T/map/map.dat" | grep -c .)" -eq 25 ]'
row=$(grep -v '^#' "$T/map/map.dat" | sed -n 7p)
ma=$(echo "$row" | awk '{print $1}'); mb=$(echo "$row" | awk '{print $2}')
want=$(echo "{\"kind\":\"theory\",\"alpha\":$ma,\"beta\":$mb,\"collisions\":10,\"samples\":2}" | "$R" run --local - |
  jq -r '[.stationary.a02, .stationary.theta, .relaxation.N_r.max] | map(if . == null then "NaN" else tostring end) | join(" ")')
check "map.dat at ($ma, $mb) is the theory's a02, theta, N_r ($want)" "awk -v r=\"$(echo "$row" | cut -d' ' -f3-)\" -v w=\"$want\" 'BEGIN { n = split(r, x, \" \"); split(w, y, \" \"); for (i = 1; i <= 3; i++) if (x[i] == \"NaN\" || y[i] == \"NaN\") { if (x[i] != y[i]) exit 1 } else if (x[i] / y[i] - 1 > 1e-12 || y[i] / x[i] - 1 > 1e-12) exit 1; exit n != 3 }'"
want_bm=$(awk '/^#/ { next } NF == 0 { if (n) print a, b; n = 0; next } { if (!n || $3 > best) { best = $3; b = $2 }; a = $1; n = 1 }' "$T/map/map.dat" | awk '$1 < 1' | tr '\n' ' ')
got_bm=$(grep -v '^#' "$T/map/map_betamax.dat" | awk '{print $1, $2}' | tr '\n' ' ')
check "map_betamax.dat is each alpha's beta of the largest a02 ($got_bm)" '[ -n "$got_bm" ] && [ "$got_bm" = "$want_bm" ]'
"$R" figure map --grid 1 --out "$T/map" > /dev/null 2>&1; rc=$?
check "figure map --grid 1 is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'
"$R" figure 5 --out "$T" > /dev/null 2>&1; rc=$?
check "figure 5 is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'
"$R" figure 1 --out "$T" --format gif > /dev/null 2>&1; rc=$?
check "an unknown format is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'
"$R" figure 1 --out "$T" --md > /dev/null 2>&1; rc=$?
check "--md without a daemon is a usage error (exit 2, got $rc)" '[ $rc -eq 2 ]'

# --- with a daemon: the DSMC points ---------------------------------------------------------------
if [ ! -x "$D" ]; then
  echo "FAIL: $D is not built; the simulation half of the test needs it"; exit 1
fi
start_daemon() {
  local try i
  for try in 1 2 3 4 5; do
    PORT=$((20000 + RANDOM % 40000)) URL=http://127.0.0.1:$PORT
    "$D" --db "$T/rg.db" --listen "127.0.0.1:$PORT" --workers 2 >>"$T/daemon.log" 2>&1 &
    DPID=$!
    for i in $(seq 200); do
      kill -0 "$DPID" 2>/dev/null || break
      "$R" health --server "$URL" >/dev/null 2>&1 && return 0
      sleep 0.05
    done
    kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; DPID=
  done
  return 1
}
start_daemon || { echo "FAIL: roughgasd did not start"; tail -n 20 "$T/daemon.log"; exit 1; }
S="$T/sim"
SIZES=(--particles 200 --replicas 2 --collisions 5)
"$R" figure all --format png --out "$S" --server "$URL" "${SIZES[@]}" > "$S.out" 2> "$S.err"
check "figure all against the daemon exits 0 ($(head -c 300 "$S.err"))" '[ $? -eq 0 ]'
for k in 1 2 3 4; do
  check "fig$k.png with the DSMC points is a non-empty PNG" 'is_png "$S/fig$k.png" && [ -s "$S/fig$k.png" ]'
  check "fig${k}_dsmc.dat has data rows" '[ "$(grep -v "^#" "$S/fig${k}_dsmc.dat" | grep -c .)" -gt 0 ]'
  check "fig$k.gp plots the DSMC file" 'grep -q "fig${k}_dsmc.dat" "$S/fig$k.gp"'
done
check "fig2_inset_dsmc.dat has the 5 alphas" '[ "$(grep -v "^#" "$S/fig2_inset_dsmc.dat" | grep -c .)" -eq 5 ]'
check "fig1.gp plots again by itself with the points" '(cd "$S" && rm -f fig1.png && gnuplot fig1.gp && [ -s fig1.png ])'
jobs_after_first=$("$R" list --all --server "$URL" | jq '.jobs | length')
check "the figures' jobs are in the daemon (24 distinct: the sweeps share points; $jobs_after_first)" '[ "$jobs_after_first" -eq 24 ]'

# same X Y: 0 when two lists of numbers are equal one by one (NaN stands for a null).
same() { awk -v a="$1" -v b="$2" 'BEGIN { n = split(a, x, " "); m = split(b, y, " "); if (n != m || n == 0) exit 1;
  for (i = 1; i <= n; i++) { if (x[i] == "NaN" || y[i] == "NaN") { if (x[i] != y[i]) exit 1 } else if (x[i] + 0 != y[i] + 0) exit 1 } }'; }
result() { "$R" result "$1" --server "$URL"; }
# Fig. 3: every row's stationary values and errors are the job's stored ones.
bad3=0 rows3=0
while read -r line; do
  set -- $line
  job=${!#}
  want=$(result "$job" | jq -r '[.params.beta, (["theta","a20","a02","a11","a00_1"][] as $q | .stationary[$q], .stationary_se[$q])] | map(if . == null then "NaN" else tostring end) | join(" ")')
  got=$(echo "$line" | awk '{ $NF = ""; print }')
  same "$got" "$want" || { bad3=$((bad3 + 1)); echo "  fig3 job $job: $got vs $want"; }
  rows3=$((rows3 + 1))
done < <(grep -v '^#' "$S/fig3_dsmc.dat" | grep .)
check "fig3_dsmc.dat: the $rows3 rows equal the stored stationary values ($bad3 differ)" '[ $rows3 -eq 20 -a $bad3 -eq 0 ]'
# Fig. 2: the N_r of every row are the job's relaxation.N_r.max_resolved and max.
bad2=0 rows2=0
while read -r line; do
  set -- $line
  want=$(result "$4" | jq -r '[.params.beta, .relaxation.N_r.max_resolved, .relaxation.N_r.max] | map(if . == null then "NaN" else tostring end) | join(" ")')
  same "$1 $2 $3" "$want" || { bad2=$((bad2 + 1)); echo "  fig2 job $4: $line vs $want"; }
  rows2=$((rows2 + 1))
done < <(grep -v '^#' "$S/fig2_dsmc.dat" | grep .)
check "fig2_dsmc.dat: the $rows2 rows equal the stored N_r ($bad2 differ)" '[ $rows2 -eq 20 -a $bad2 -eq 0 ]'
check "with the DSMC points, fig2.gp notes the $(left_out "$S") rows it cannot draw" 'note_ok "$S"'
# Fig. 1: the 10th row is the stored curves' point at that N.
j1=$(sed -n 's/^# Fig. 1: DSMC job \([0-9]*\) .*/\1/p' "$S/fig1_dsmc.dat")
row=$(grep -v '^#' "$S/fig1_dsmc.dat" | sed -n 10p)
n1=$(echo "$row" | awk '{print $1}')
want=$("$R" curves "$j1" --server "$URL" | jq -r --argjson n "$n1" '(.curves // .) as $c | ($c.N | index($n)) as $i |
  [$c.N[$i], (["theta","a20","a02","a11","a00_1"][] as $q | $c[$q][$i], $c[$q + "_se"][$i])] | map(if . == null then "NaN" else tostring end) | join(" ")')
check "fig1_dsmc.dat row 10 (N = $n1) equals job $j1's stored curves" 'same "$row" "$want"'
# Fig. 4: the histograms are the stored ones, both blocks.
j4=$(sed -n 's/^# Fig. 4: DSMC job \([0-9]*\) .*/\1/p' "$S/fig4_dsmc.dat")
dist=$("$R" distributions "$j4" --server "$URL")
want_c=$(echo "$dist" | jq -r '.histograms | [range(0; .c | length) as $i | .c[$i], .phi_c[$i], .phi_c_se[$i]] | map(tostring) | join(" ")')
want_w=$(echo "$dist" | jq -r '.histograms | [range(0; .w | length) as $i | .w[$i], .phi_w[$i], .phi_w_se[$i]] | map(tostring) | join(" ")')
got_c=$(awk '/^#/ { next } /^$/ { b++; next } b == 0' "$S/fig4_dsmc.dat" | tr '\n' ' ')
got_w=$(awk '/^#/ { next } /^$/ { b++; next } b == 2' "$S/fig4_dsmc.dat" | tr '\n' ' ')
check "fig4_dsmc.dat index 0 is job $j4's stored phi_c histogram" 'same "$got_c" "$want_c"'
check "fig4_dsmc.dat index 1 is job $j4's stored phi_w histogram" 'same "$got_w" "$want_w"'

# A second run computes nothing new: the same job count, the same numbers.
cp -r "$S" "$T/first"
"$R" --server "$URL" figure all --format png --out "$S" "${SIZES[@]}" > /dev/null 2> "$S.err2"
check "a second run (global --server before the command) exits 0 ($(head -c 300 "$S.err2"))" '[ $? -eq 0 ]'
jobs_after_second=$("$R" list --all --server "$URL" | jq '.jobs | length')
check "… submits nothing new: $jobs_after_first jobs before, $jobs_after_second after" '[ "$jobs_after_second" -eq "$jobs_after_first" ]'
check "… and writes the same data rows" '(for f in "$T"/first/*.dat; do cmp <(grep -v "^#" "$f") <(grep -v "^#" "$S/$(basename "$f")") || exit 1; done)'
check "… no job ran twice (every job has 1 attempt)" '[ "$("$R" list --all --server "$URL" | jq "[.jobs[].attempts] | unique | join(\",\")" -r)" = 1 ]'
# The maps through the daemon: one theory sweep, the same numbers as the theory run here.
"$R" figure map --grid 5 --out "$T/map_d" --server "$URL" > /dev/null 2> "$T/map_d.err"
check "figure map against the daemon exits 0 ($(head -c 300 "$T/map_d.err"))" '[ $? -eq 0 ]'
check "… its map.dat holds the in-process numbers" 'cmp <(grep -v "^#" "$T/map/map.dat") <(grep -v "^#" "$T/map_d/map.dat")'
check "… and names the stored sweep" 'grep -q "^# GS maps: theory sweep [0-9]" "$T/map_d/map.dat"'
# --md adds the MD points (one figure, the smallest sizes).
"$R" figure 4 --md --out "$T/md" --server "$URL" --particles 200 --replicas 2 --collisions 2 > /dev/null 2> "$T/md.err"
check "figure 4 --md exits 0 ($(head -c 300 "$T/md.err"))" '[ $? -eq 0 ]'
check "… with fig4_md.dat plotted beside the DSMC" '[ -s "$T/md/fig4_md.dat" ] && grep -q fig4_md.dat "$T/md/fig4.gp" && is_png "$T/md/fig4.png"'

echo "$pass passed, $fail failed"
if [ $fail -eq 0 ]; then rm -rf "$T"; else echo "kept $T"; tail -n 20 "$T/daemon.log"; fi
[ $fail -eq 0 ]
