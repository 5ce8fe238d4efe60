#!/usr/bin/env bash
# test_client.sh — the `roughgas` HTTP client against a live roughgasd.
#
# Starts BUILD/roughgasd on a free loopback port with a fresh database in a temp dir, then
# drives BUILD/roughgas: submit (new, cache hit, stdin body), status, wait (exit codes, silent
# off a terminal, --timeout), result (equal to `roughgas run --local` for the same theory job),
# curves as CSV and JSON, a label (submit --label, list --label), the global options (--server, --token before or after the command)
# and the headers sent (Content-Type on a POST, the bearer token on every request), cancel of a
# running DSMC job, a wait that survives kill -9 and a
# restart of the daemon, sweeps (flags with a list and a range,
# stdin body, overlap reuses the points, CSV table), list (--all follows the cursor), find
# (stored curves by parameters), and the error exit codes: 2 and the
# server's JSON error for 4xx, 1 and a message naming the URL when the server is unreachable.
# Usage: test_client.sh BUILD_DIR
set -u
B=${1:?usage: test_client.sh BUILD_DIR}
R=$B/roughgas
D=$B/roughgasd
if [ ! -x "$D" ]; then
  echo "FAIL: $D is not built (the server branch is not merged); nothing to test against" >&2
  exit 1
fi
command -v jq >/dev/null || { echo "FAIL: jq is needed (scripts/install-deps.sh installs it)" >&2; exit 1; }

. "$(dirname "$0")/testlib.sh"
rg_test_tmpdir /tmp/rg_client_XXXXXX

# rg ARGS… : runs the client against the daemon; sets $out, $err, $rc.
rg() { out=$("$R" "$@" --server "$URL" 2>"$tmp/err"); rc=$?; err=$(cat "$tmp/err"); }
# rg_in INPUT ARGS… : the same with INPUT on stdin.
rg_in() { local in=$1; shift; out=$(printf '%s' "$in" | "$R" "$@" --server "$URL" 2>"$tmp/err"); rc=$?; err=$(cat "$tmp/err"); }
jqo() { printf '%s' "$out" | jq -r "$@"; }
jqe() { printf '%s' "$err" | jq -r "$@"; }

# start_on PORT: starts the daemon on the database of this test; 0 when /healthz answers.
start_on() {
  local i
  PORT=$1 URL=http://127.0.0.1:$1
  "$D" --db "$tmp/rg.db" --listen "127.0.0.1:$PORT" --workers 2 >>"$tmp/daemon.log" 2>&1 &
  DPID=$!
  for i in $(seq 200); do
    kill -0 "$DPID" 2>/dev/null || break
    if "$R" health --server "$URL" >/dev/null 2>&1; then return 0; fi
    sleep 0.05
  done
  kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; DPID=
  return 1
}
start_daemon() {
  local try
  for try in 1 2 3 4 5; do
    start_on $((20000 + RANDOM % 40000)) && return 0
  done
  return 1
}
if ! start_daemon; then
  echo "FAIL: roughgasd did not start; its log:" >&2
  tail -n 30 "$tmp/daemon.log" >&2
  exit 1
fi

THEORY='{"kind":"theory","alpha":0.9,"beta":0.2,"kappa":0.4,"collisions":50,"samples":21}'

# --- submit: new, then a cache hit with the same id -----------------------------------------
rg_in "$THEORY" submit -
check "submit exits 0 (rc=$rc, $err)" [ "$rc" -eq 0 ]
ID=$(jqo .id)
check "submit answers an id and cached=false ($out)" [ -n "$ID" -a "$ID" != null -a "$(jqo .cached)" = false ]
rg submit --kind theory --alpha 0.9 --beta 0.2 --kappa 0.4 --collisions 50 --samples 21
check "the same job by flags is a cache hit with the same id ($out)" \
  [ "$rc" -eq 0 -a "$(jqo .id)" = "$ID" -a "$(jqo .cached)" = true ]

# --- a label: always text, not part of the cache key; list finds it ------------------------------
rg submit --kind theory --alpha 0.9 --beta 0.3 --collisions 20 --samples 5 --label 1234
LID=$(jqo .id)
check "submit --label 1234 sends the label as text ($out)" [ "$rc" -eq 0 -a "$(jqo '.label | type')" = string -a "$(jqo .label)" = 1234 ]
rg list --label 1234
check "list --label 1234 finds that job alone ($out)" [ "$rc" -eq 0 -a "$(jqo '[.jobs[].id] | map(tostring) | join(",")')" = "$LID" ]

# --- wait / status ---------------------------------------------------------------------------
rg wait "$ID" --timeout 120
check "wait exits 0 for a succeeded job (rc=$rc, $err)" [ "$rc" -eq 0 ]
check "wait prints the final job ($out)" [ "$(jqo .state)" = succeeded ]
check "wait is silent on stderr off a terminal ($err)" [ -z "$err" ]
rg status "$ID"
check "status answers the job ($out)" [ "$rc" -eq 0 -a "$(jqo .id)" = "$ID" -a "$(jqo .state)" = succeeded ]

# --- result equals the local run --------------------------------------------------------------
rg result "$ID"
check "result exits 0 (rc=$rc, $err)" [ "$rc" -eq 0 ]
local_doc=$(printf '%s' "$THEORY" | "$R" run --local -)
check "result over HTTP equals \`roughgas run --local\` for the same job" \
  [ "$(printf '%s' "$out" | jq -S .)" = "$(printf '%s' "$local_doc" | jq -S .)" ]

# --- curves ----------------------------------------------------------------------------------
rg curves "$ID" --format csv
check "curves --format csv: a header with N and 21 rows" \
  [ "$rc" -eq 0 -a "$(printf '%s\n' "$out" | head -n1 | cut -d, -f1)" = N -a "$(printf '%s\n' "$out" | wc -l)" -eq 22 ]
check "curves csv has the theta and a02 columns" \
  bash -c '[[ ",$1," == *,theta,* && ",$1," == *,a02,* ]]' _ "$(printf '%s\n' "$out" | head -n1)"
rg curves "$ID" --format csv --quantity a02
check "curves --quantity a02 keeps N and a02 ($(printf '%s\n' "$out" | head -n1))" \
  [ "$rc" -eq 0 -a "$(printf '%s\n' "$out" | head -n1 | cut -d, -f1-2)" = N,a02 -a "$(printf '%s\n' "$out" | head -n1 | grep -c theta)" -eq 0 ]
rg curves "$ID"
check "curves as JSON: 21 values of N and of a02" \
  [ "$rc" -eq 0 -a "$(jqo '(.curves // .) | [(.N|length), (.a02|length)] | map(tostring) | join(" ")')" = "21 21" ]
csv_a02=$("$R" curves "$ID" --format csv --quantity a02 --server "$URL" | sed -n 6p | cut -d, -f2)
json_a02=$(jqo '(.curves // .).a02[4]')
check "csv and JSON curves agree ($csv_a02 vs $json_a02)" \
  awk -v a="$csv_a02" -v b="$json_a02" 'BEGIN { d = a - b; exit !(d < 1e-12 && d > -1e-12 && a != "") }'

# --- errors ----------------------------------------------------------------------------------
rg status 987654321
check "status of an unknown id exits 2 (rc=$rc)" [ "$rc" -eq 2 ]
check "… and prints the server's JSON error on stderr ($err)" [ "$(jqe '.error.code | type')" = string ]
rg submit --kind theory --alpha 1.5 --beta 0
check "an out-of-range alpha exits 2 (rc=$rc)" [ "$rc" -eq 2 ]
check "… with the field named ($err)" [ "$(jqe .error.field)" = alpha ]
rg_in '{"kind":"theory","alpha":0.9,"beta":0,"particles":"many"}' submit -
check "a wrong type from stdin exits 2 naming the field ($err)" [ "$rc" -eq 2 -a "$(jqe .error.field)" = particles ]
rg status
check "status without an id is a usage error (exit 2)" [ "$rc" -eq 2 ]
dead=http://127.0.0.1:$((PORT == 65535 ? 65534 : PORT + 1))
out=$("$R" status "$ID" --server "$dead" 2>"$tmp/err"); rc=$?; err=$(cat "$tmp/err")
check "an unreachable server exits 1 (rc=$rc)" [ "$rc" -eq 1 ]
check "… with a message naming the URL ($err)" bash -c '[[ "$1" == *"$2"* ]]' _ "$err" "$dead/v1/jobs/$ID"
out=$(ROUGHGAS_SERVER=$URL "$R" status "$ID" 2>/dev/null); rc=$?
check "ROUGHGAS_SERVER picks the server" [ "$rc" -eq 0 -a "$(jqo .id)" = "$ID" ]

# --- global options before or after the command; the headers every request sends -------------
out=$("$R" --server "$URL" status "$ID" 2>/dev/null); rc=$?
check "--server before the command works" [ "$rc" -eq 0 -a "$(jqo .id)" = "$ID" ]
out=$("$R" --server "$dead" status "$ID" --server "$URL" 2>/dev/null); rc=$?
check "--server after the command wins over the one before" [ "$rc" -eq 0 -a "$(jqo .id)" = "$ID" ]
# What the client sent, from libcurl's trace (--verbose): "METHOD: header" for each header line
# after a "> METHOD path" line.
sent() { tr -d '\r' < "$tmp/trace" | awk '/^> / { m = $2; next } /^$/ { m = "" } m != "" { print m ": " $0 }'; }
"$R" --token T0k-en.1 --verbose submit --server "$URL" --kind theory --alpha 0.9 --beta 0.2 \
  --kappa 0.4 --collisions 50 --samples 21 >/dev/null 2>"$tmp/trace"; rc=$?
check "submit with a global --token and --verbose exits 0 ($rc)" [ "$rc" -eq 0 ]
check "a POST says Content-Type: application/json ($(sent | grep -c POST) header lines)" \
  [ "$(sent | grep -cx 'POST: Content-Type: application/json')" -eq 1 ]
check "… and sends the token" [ "$(sent | grep -cx 'POST: Authorization: Bearer T0k-en.1')" -eq 1 ]
ROUGHGAS_TOKEN=envtok "$R" status "$ID" --server "$URL" --verbose >/dev/null 2>"$tmp/trace"
check "a GET sends the token of ROUGHGAS_TOKEN" [ "$(sent | grep -cx 'GET: Authorization: Bearer envtok')" -eq 1 ]
check "… and no Content-Type (it has no body)" [ "$(sent | grep -c '^GET: Content-Type')" -eq 0 ]
ROUGHGAS_TOKEN=envtok "$R" status "$ID" --server "$URL" --token flagtok --verbose >/dev/null 2>"$tmp/trace"
check "--token wins over ROUGHGAS_TOKEN" [ "$(sent | grep -c 'Authorization: Bearer')" -eq 1 -a "$(sent | grep -cx 'GET: Authorization: Bearer flagtok')" -eq 1 ]
"$R" status "$ID" --server "$URL" --verbose >/dev/null 2>"$tmp/trace"
check "without a token no Authorization header is sent" [ "$(sent | grep -c Authorization)" -eq 0 -a "$(sent | grep -c '^GET: Host')" -eq 1 ]
rg status "$ID" --token 'two words'
check "a token with a space is a usage error naming the token ($err)" [ "$rc" -eq 2 -a "$(jqe .error.field)" = token ]

# --- cancel a running DSMC job ----------------------------------------------------------------
DSMC='{"kind":"dsmc","alpha":0.8,"beta":0.5,"particles":200000,"replicas":1,"collisions":5000,"seed":'$RANDOM'}'
rg_in "$DSMC" submit -
DID=$(jqo .id)
check "a DSMC job is accepted (rc=$rc, $err)" [ "$rc" -eq 0 -a -n "$DID" ]
rg wait "$DID" --timeout 0.5
check "wait --timeout gives up with exit 1 and code timeout ($err)" [ "$rc" -eq 1 -a "$(jqe .error.code)" = timeout ]
# On a terminal (script(1) gives it a pseudo-terminal) wait draws a progress bar with an ETA.
tty_out=$(script -qec "$R wait $DID --timeout 0.6 --server $URL" /dev/null 2>&1 | tr '\r' '\n')
check "wait draws a progress bar with an ETA on a terminal ($(printf '%s' "$tty_out" | grep -m1 eta))" \
  bash -c '[[ "$1" == *"job $2 ["*"%"*"running"*"eta"* ]]' _ "$tty_out" "$DID"
rg cancel "$DID"
check "cancel exits 0 (rc=$rc, $err)" [ "$rc" -eq 0 ]
rg wait "$DID" --timeout 30
check "wait on a cancelled job exits 1 ($rc)" [ "$rc" -eq 1 ]
check "… its final state is cancelled ($out)" [ "$(jqo .state)" = cancelled ]
check "… and stderr says so ($err)" [ "$(jqe .error.code)" = job_cancelled ]

# --- sweeps ----------------------------------------------------------------------------------
rg sweep --kind theory --kappa 0.4 --alpha 0.7,0.9 --beta 0:1:0.25 --collisions 20 --samples 11 --wait --format csv --timeout 300
check "sweep --wait exits 0 (rc=$rc, $err)" [ "$rc" -eq 0 ]
# The table: two comment lines (the shared parameters), the header, a block per alpha with two
# blank lines between blocks (gnuplot's index).
csv_header() { printf '%s\n' "$out" | grep -v '^#' | head -n1; }
csv_rows() { printf '%s\n' "$out" | grep -v '^#' | tail -n +2 | grep -v '^$'; }
check "the sweep table has 2 comments, a header, 2 x 5 rows and 2 blank lines" [ "$(printf '%s\n' "$out" | wc -l)" -eq 15 ]
check "… its comment has the other parameters ($(printf '%s\n' "$out" | head -n1))" \
  [ "$(printf '%s\n' "$out" | head -n1 | cut -d' ' -f4-)" = "kind=theory kappa=0.4 theta0=1 collisions=20 samples=11 spacing=log" ]
check "… its header starts alpha,beta,job,state ($(csv_header))" \
  [ "$(csv_header | cut -d, -f1-4)" = alpha,beta,job,state ]
check "… the blocks are alpha 0.7, then 0.9 after two blank lines" \
  [ "$(printf '%s\n' "$out" | awk -F, '!/^#/ && NF > 1 && $1 != "alpha" { if ($1 != last) printf "%s:%d ", $1, blank; last = $1; blank = 0 } NF <= 1 && !/^#/ { blank++ }')" = "0.7:0 0.9:2 " ]
check "… every row succeeded" [ "$(csv_rows | cut -d, -f4 | sort -u)" = succeeded ]
check "… and has a stationary theta column" bash -c '[[ "$1" == *theta* ]]' _ "$(csv_header)"
job_07_05=$(printf '%s\n' "$out" | awk -F, '$1 == 0.7 && $2 == 0.5 { print $3 }')
rg_in '{"kind":"theory","kappa":0.4,"alpha":[0.7],"beta":[0.5,0.6],"collisions":20,"samples":11}' sweep - --wait
check "an overlapping sweep from stdin exits 0 (rc=$rc, $err)" [ "$rc" -eq 0 ]
check "… it has 2 points" [ "$(jqo '.points | length')" = 2 ]
check "… and reuses the cached job of (0.7, 0.5) ($job_07_05)" \
  [ -n "$job_07_05" -a "$(jqo '.points[] | select(.beta == 0.5) | .job')" = "$job_07_05" ]
SID=$(jqo .id)
rg sweep "$SID" --format csv
check "sweep ID --format csv shows the stored sweep: one block of 2 rows" \
  [ "$rc" -eq 0 -a "$(printf '%s\n' "$out" | wc -l)" -eq 5 -a "$(csv_rows | wc -l)" -eq 2 ]
rg sweep --kind theory --alpha 0.7,0.9 --beta 2 --wait
check "a sweep with an out-of-range beta exits 2 naming beta ($err)" [ "$rc" -eq 2 -a "$(jqe .error.field)" = beta ]

# --- list ------------------------------------------------------------------------------------
rg list --kind theory --limit 3
check "list --limit 3 answers at most 3 theory jobs" \
  [ "$rc" -eq 0 -a "$(jqo '.jobs | length')" -le 3 -a "$(jqo '[.jobs[].kind] | unique | join(",")')" = theory ]
rg list --status cancelled
check "list --status cancelled finds the DSMC job" [ "$rc" -eq 0 -a "$(jqo "[.jobs[].id] | index($DID) != null")" = true ]

rg list --limit 1000
total=$(jqo '.jobs | length')
rg list --all --limit 2
check "list --all --limit 2 follows the cursor to all $total jobs ($(jqo '.jobs | length'))" \
  [ "$rc" -eq 0 -a "$(jqo '.jobs | length')" = "$total" -a "$(jqo '[.jobs[].id] | unique | length')" = "$total" ]
rg find --kind theory --alpha 0.9 --beta 0.2 --kappa 0.4 --quantity a02
check "find by parameters returns the stored a02 curve of job $ID" \
  [ "$rc" -eq 0 -a "$(jqo '[.curves[] | select(.job == '"$ID"') | .curves.a02 | length] | .[0]')" = 21 ]

# --- wait survives a daemon killed with -9 and restarted (the running job is requeued) ---------
rg_in '{"kind":"dsmc","alpha":0.8,"beta":0.5,"particles":20000,"replicas":1,"collisions":300,"seed":'$RANDOM'}' submit -
KID=$(jqo .id)
"$R" wait "$KID" --timeout 300 --server "$URL" >"$tmp/kw.out" 2>"$tmp/kw.err" &
WPID=$!
for i in $(seq 600); do
  rg status "$KID"
  [ "$(jqo .state)" = running ] && break
  sleep 0.05
done
check "the DSMC job to kill under is running ($(jqo .state))" [ "$(jqo .state)" = running ]
kill -9 "$DPID"; wait "$DPID" 2>/dev/null; DPID=
sleep 0.5
restarted=0
for i in 1 2 3 4 5 6; do start_on "$PORT" && { restarted=1; break; }; sleep 0.5; done
check "roughgasd restarts on the same port and database" [ "$restarted" -eq 1 ]
wait "$WPID"; wrc=$?
out=$(cat "$tmp/kw.out"); err=$(cat "$tmp/kw.err")
check "wait rode out the restart and exits 0 (rc=$wrc, $err)" [ "$wrc" -eq 0 -a "$(jqo .state)" = succeeded ]
check "… the job ran a second attempt ($(jqo .attempts))" [ "$(jqo .attempts)" = 2 ]
rg result "$ID"
check "the earlier theory result is intact after kill -9" \
  [ "$rc" -eq 0 -a "$(printf '%s' "$out" | jq -S .)" = "$(printf '%s' "$local_doc" | jq -S .)" ]

# --- a graceful stop -------------------------------------------------------------------------
kill -TERM "$DPID"; wait "$DPID"; drc=$?; DPID=
check "roughgasd exits 0 on SIGTERM (rc=$drc)" [ "$drc" -eq 0 ]

if ! rg_test_done; then
  echo "--- daemon log (tail)" >&2
  tail -n 30 "$tmp/daemon.log" >&2
  exit 1
fi
