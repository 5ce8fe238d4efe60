#!/usr/bin/env bash
# test_gs_cli.sh — `roughgas run --local` on theory jobs, end to end: JSON in, document out;
# a bad job exits 2 with a JSON error naming the field; --curves csv for gnuplot.
set -u
B="$1"
fail=0 checks=0
check() { checks=$((checks + 1)); if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }

out=$(echo '{"kind":"theory","alpha":0.9,"beta":0,"kappa":0.4}' | "$B/roughgas" run --local -)
rc=$?
check "exit 0" '[ $rc -eq 0 ]'
for k in theta_maxwell stationary eigenvalues relaxation tau_slowest N_r curves distributions phi_w; do
  check "document has $k" '[[ "$out" == *"\"$k\":"* ]]'
done
check "stationary theta of alpha 0.9 beta 0" '[[ "$out" == *"\"stationary\":{\"theta\":0.5484264713"* ]]'

err=$(echo '{"kind":"theory","alpha":2,"beta":0}' | "$B/roughgas" run --local - 2>&1 >/dev/null)
rc=$?
check "bad alpha exits 2" '[ $rc -eq 2 ]'
check "error names alpha" '[[ "$err" == *"\"field\":\"alpha\""* ]]'

out=$(echo '{"kind":"theory","alpha":0.9,"beta":-1}' | "$B/roughgas" run --local -)
rc=$?
check "smooth spheres succeed" '[ $rc -eq 0 ]'
check "smooth spheres: stationary theta null" '[[ "$out" == *"\"stationary\":{\"theta\":null,\"a20\":-0.01477553695"* ]]'
check "smooth spheres: a note" '[[ "$out" == *"\"note\":\"smooth spheres"* ]]'

csv=$("$B/roughgas" run --local --alpha 0.7 --beta -0.575 --samples 20 --curves csv)
check "csv header" '[[ "$(echo "$csv" | head -1)" == "N,tau,theta,a20,a02,a11,a00_1" ]]'
check "csv rows" '[ "$(echo "$csv" | wc -l)" -eq 21 ]'
# A test that checks nothing proves nothing.
[ "$checks" -gt 0 ] || { echo "FAIL: no check ran"; exit 1; }
exit $fail
