#!/usr/bin/env bash
# test_client_net.sh — how a lab reaches roughgasd, and its listings.
#
# Listening: two --listen addresses both answer, each logged; one --listen [::]:PORT answers
# over 127.0.0.1 and ::1 (dual stack; the IPv6 part is skipped, said, on a machine without an
# IPv6 loopback) and --listen-v6only refuses IPv4. Accounts: "bearer" in any case is accepted; a
# wrong scheme and a malformed token get different messages. TLS: a daemon with a certificate of
# a private CA made here with openssl: the client without --cacert fails with a TLS message (not
# "is the daemon running?"), with --cacert or CURL_CA_BUNDLE it works, --insecure works and
# warns. Listings: list and sweeps newest first (--oldest the other way), the kind, state, label,
# user, alpha, beta and since filters, the table, JSON and CSV formats (CSV parsed back equal to
# the JSON), and find --format csv parsed back equal to find's JSON.
# Usage: test_client_net.sh BUILD_DIR
set -u
B=${1:?usage: test_client_net.sh BUILD_DIR}
R=$B/roughgas
D=$B/roughgasd
for t in jq curl openssl python3; do
  command -v $t >/dev/null || { echo "SKIP: $t is not installed"; exit 77; }
done

. "$(dirname "$0")/testlib.sh"
rg_test_tmpdir /tmp/rg_client_net_XXXXXX

# start URL ARGS… : roughgasd with ARGS (its --listen among them); 0 once URL/healthz answers.
start() {
  local url=$1
  shift
  "$D" "$@" >>"$tmp/daemon.log" 2>&1 &
  DPID=$!
  rg_wait_daemon "$url" 300
}
stop() { kill "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; DPID=; }
# rg ARGS… : the client; sets $out, $err, $rc.
rg() { out=$("$R" "$@" 2>"$tmp/err"); rc=$?; err=$(cat "$tmp/err"); }
code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }

# --- two --listen addresses -------------------------------------------------------------------
P1=$(free_port) P2=$(free_port)
while [ "$P2" = "$P1" ]; do P2=$(free_port); done
check "roughgasd starts with two --listen addresses" \
  start "http://127.0.0.1:$P1" --db "$tmp/a.db" --listen "127.0.0.1:$P1" --listen "127.0.0.1:$P2" --workers 2
check "the first address answers" [ "$(code "http://127.0.0.1:$P1/healthz")" = 200 ]
check "the second address answers" [ "$(code "http://127.0.0.1:$P2/healthz")" = 200 ]
check "each address is logged ($(grep -c 'listening on' "$tmp/daemon.log"))" \
  bash -c 'grep -q "listening on http://127.0.0.1:$1 " "$3" && grep -q "listening on http://127.0.0.1:$2 " "$3"' _ "$P1" "$P2" "$tmp/daemon.log"
U=http://127.0.0.1:$P1

# --- listings ---------------------------------------------------------------------------------
for a in 0.8 0.85 0.9; do
  rg submit --server "$U" --kind theory --alpha $a --beta 0.3 --collisions 20 --samples 11 --label "run, one"
done
rg submit --server "$U" --kind theory --alpha 0.8 --beta 0.6 --collisions 20 --samples 11 --label other
rg sweep --server "$U" --wait --kind theory --alpha 0.7,0.75 --beta 0 --collisions 20 --samples 11 --label sw
check "the sweep ran (rc=$rc, $err)" [ "$rc" -eq 0 ]
rg sweep --server "$U" --wait --kind theory --alpha 0.6 --beta 0.1 --collisions 20 --samples 11
for i in $(seq 100); do
  [ "$(curl -s "$U/v1/jobs?status=succeeded" | jq '.jobs | length')" = 7 ] && break
  sleep 0.1
done
ALL=$(curl -s "$U/v1/jobs?limit=1000" | jq -c '[.jobs[].id]')
rg list --server "$U"
check "list off a terminal is JSON, newest first ($(jq -c '[.jobs[].id]' <<<"$out"))" \
  [ "$(jq -c '[.jobs[].id]' <<<"$out")" = "$(jq -c 'reverse' <<<"$ALL")" ]
rg list --server "$U" --oldest
check "list --oldest is in id order" [ "$(jq -c '[.jobs[].id]' <<<"$out")" = "$ALL" ]
rg list --server "$U" --kind theory --alpha 0.8 --format json
check "list --alpha 0.8 has the two jobs at 0.8" [ "$(jq -c '[.jobs[].params.alpha] | unique' <<<"$out")" = '[0.8]' -a "$(jq '.jobs | length' <<<"$out")" = 2 ]
rg list --server "$U" --label "run, one" --beta 0.3 --format json
check "list --label --beta finds the three labelled jobs" [ "$(jq '.jobs | length' <<<"$out")" = 3 ]
rg list --server "$U" --state succeeded --since 1h --format json
check "list --state succeeded --since 1h has all 7" [ "$(jq '.jobs | length' <<<"$out")" = 7 ]
rg list --server "$U" --since 2000-01-01 --format json
check "list --since 2000-01-01 has all 7" [ "$(jq '.jobs | length' <<<"$out")" = 7 ]
rg list --server "$U" --since "$(( $(date +%s) + 3600 ))" --format json
check "list --since an hour ahead has none" [ "$(jq '.jobs | length' <<<"$out")" = 0 ]
rg list --server "$U" --user nobody --format json
check "list --user nobody has none" [ "$(jq '.jobs | length' <<<"$out")" = 0 ]
rg list --server "$U" --since yesterday
check "a bad --since is a usage error naming since ($rc)" [ "$rc" -eq 2 -a "$(jq -r .error.field <<<"$err")" = since ]
check "GET /v1/jobs?order=sideways is 400" [ "$(code "$U/v1/jobs?order=sideways")" = 400 ]
check "GET /v1/jobs?since=soon is 400" [ "$(code "$U/v1/jobs?since=soon")" = 400 ]

# CSV parsed back: the same ids, states, alphas and labels as the JSON, in the same order.
"$R" list --server "$U" --format json >"$tmp/list.json"
"$R" list --server "$U" --format csv >"$tmp/list.csv"
cmp_csv='
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
items = json.load(open(sys.argv[2]))[sys.argv[3]]
assert len(rows) == len(items), (len(rows), len(items))
for r, j in zip(rows, items):
    assert int(r["id"]) == j["id"], (r, j)
    assert r["kind"] == j["kind"] and r["label"] == (j.get("label") or ""), (r, j)
    assert r["user"] == (j.get("user") or "")
    assert abs(float(r["created"]) - j["created_at"]) < 1, (r, j)
    if "state" in j:
        assert r["state"] == j["state"] and float(r["alpha"]) == j["params"]["alpha"], (r, j)
    else:
        assert int(r["points"]) == j["points"], (r, j)
print(len(rows))
'
check "list --format csv parses back to the JSON's rows ($(python3 -c "$cmp_csv" "$tmp/list.csv" "$tmp/list.json" jobs 2>&1 | tail -n 1))" \
  python3 -c "$cmp_csv" "$tmp/list.csv" "$tmp/list.json" jobs
check "the CSV quotes the label with a comma" grep -q ',"run, one",' "$tmp/list.csv"
rg list --server "$U" --format table --limit 3
check "list --format table: a header and 3 rows, newest first ($(head -n 2 <<<"$out" | tr '\n' '|'))" \
  [ "$(wc -l <<<"$out")" = 4 -a "$(head -n 1 <<<"$out" | awk '{print $1, $2, $3}')" = "id kind state" \
    -a "$(sed -n 2p <<<"$out" | awk '{print $1}')" = "$(jq -r 'last' <<<"$ALL")" ]
check "… and says where the next page is ($err)" bash -c '[[ "$1" == *"--after"* ]]' _ "$err"

rg sweeps --server "$U"
check "sweeps off a terminal is JSON, newest first ($(jq -c '[.sweeps[].id]' <<<"$out"))" [ "$(jq -c '[.sweeps[].id]' <<<"$out")" = '[2,1]' ]
rg sweeps --server "$U" --alpha 0.75 --format json
check "sweeps --alpha 0.75 is the sweep with a point there" [ "$(jq -c '[.sweeps[].id]' <<<"$out")" = '[1]' ]
rg sweeps --server "$U" --beta 0.1 --label sw --format json
check "sweeps --beta 0.1 --label sw has none" [ "$(jq '.sweeps | length' <<<"$out")" = 0 ]
rg sweeps --server "$U" --since 1d --oldest --format json
check "sweeps --since 1d --oldest has both in id order" [ "$(jq -c '[.sweeps[].id]' <<<"$out")" = '[1,2]' ]
"$R" sweeps --server "$U" --format json >"$tmp/sweeps.json"
"$R" sweeps --server "$U" --format csv >"$tmp/sweeps.csv"
check "sweeps --format csv parses back to the JSON's rows" python3 -c "$cmp_csv" "$tmp/sweeps.csv" "$tmp/sweeps.json" sweeps
rg sweeps --server "$U" --format table
check "sweeps --format table: a header and 2 rows" [ "$(wc -l <<<"$out")" = 3 -a "$(head -n 1 <<<"$out" | awk '{print $1, $3}')" = "id points" ]

# find --format csv: one block per job, parsed back equal to find's JSON.
"$R" find --server "$U" --kind theory --alpha 0.8 --quantity theta,a02 >"$tmp/find.json"
"$R" find --server "$U" --kind theory --alpha 0.8 --quantity theta,a02 --format csv >"$tmp/find.csv"
cmp_find='
import json, sys
blocks = open(sys.argv[1]).read().rstrip("\n").split("\n\n\n")
found = json.load(open(sys.argv[2]))["curves"]
assert len(blocks) == len(found) == 2, (len(blocks), len(found))
for b, j in zip(blocks, found):
    lines = b.split("\n")
    head = lines[0].split(" ", 3)
    assert head[:2] == ["#", "job"] and int(head[2]) == j["job"], lines[0]
    params = json.loads(head[3])
    for k in ("kind", "alpha", "beta", "kappa", "samples"):
        assert params[k] == j["params"][k], (k, params, j["params"])
    cols = lines[1].split(",")
    assert cols == list(j["curves"].keys()), (cols, list(j["curves"].keys()))
    rows = [l.split(",") for l in lines[2:]]
    assert len(rows) == len(j["curves"]["N"]), (len(rows), len(j["curves"]["N"]))
    for i, r in enumerate(rows):
        for c, v in zip(cols, r):
            w = j["curves"][c][i]
            assert abs(float(v) - w) <= 1e-12 * max(1.0, abs(w)), (c, i, v, w)
print(len(blocks))
'
check "find --format csv parses back equal to the JSON ($(python3 -c "$cmp_find" "$tmp/find.csv" "$tmp/find.json" 2>&1 | tail -n 1))" \
  python3 -c "$cmp_find" "$tmp/find.csv" "$tmp/find.json"
stop

# --- accounts: the scheme in any case; dual stack on [::] -------------------------------------
TOKEN=$("$D" user add ada --role admin --db "$tmp/b.db" 2>/dev/null)
check "user add prints a token on stdout" bash -c '[[ "$1" == rg_* ]]' _ "$TOKEN"
v6=0
grep -qi '^0\{31\}1 ' /proc/net/if_inet6 2>/dev/null && v6=1
P3=$(free_port)
if [ "$v6" = 1 ]; then
  check "roughgasd starts on [::]:$P3" start "http://127.0.0.1:$P3" --db "$tmp/b.db" --listen "[::]:$P3" --workers 1
  check "[::] answers over IPv4, 127.0.0.1" [ "$(code -H "Authorization: Bearer $TOKEN" "http://127.0.0.1:$P3/v1/jobs")" = 200 ]
  check "[::] answers over IPv6, ::1" [ "$(code -H "Authorization: Bearer $TOKEN" "http://[::1]:$P3/v1/jobs")" = 200 ]
  check "the log says both families" grep -q "listening on http://\[::\]:$P3 (IPv6 and IPv4)" "$tmp/daemon.log"
else
  echo "SKIP: no IPv6 loopback here: the dual-stack checks do not run"
  check "roughgasd starts on 127.0.0.1:$P3" start "http://127.0.0.1:$P3" --db "$tmp/b.db" --listen "127.0.0.1:$P3" --workers 1
fi
A=http://127.0.0.1:$P3
check "Authorization: bearer (lower case) is accepted" [ "$(code -H "Authorization: bearer $TOKEN" "$A/v1/jobs")" = 200 ]
check "Authorization: BEARER is accepted" [ "$(code -H "Authorization: BEARER $TOKEN" "$A/v1/jobs")" = 200 ]
scheme=$(curl -s -H "Authorization: Basic $TOKEN" "$A/v1/jobs" | jq -r .error.message)
malformed=$(curl -s -H "Authorization: bearer rg_short" "$A/v1/jobs" | jq -r .error.message)
check "a wrong scheme is said so ($scheme)" bash -c '[[ "$1" == *scheme* ]]' _ "$scheme"
check "a malformed token is said so, differently ($malformed)" \
  bash -c '[[ "$1" == *malformed* && "$1" != "$2" ]]' _ "$malformed" "$scheme"
rg --server "$A" --token "$TOKEN" list --format json
check "the client with --token lists (rc=$rc)" [ "$rc" -eq 0 ]
stop
if [ "$v6" = 1 ]; then
  P4=$(free_port)
  check "roughgasd starts on [::]:$P4 --listen-v6only" \
    start "http://[::1]:$P4" --db "$tmp/b.db" --listen "[::]:$P4" --listen-v6only --workers 1
  check "--listen-v6only: ::1 answers" [ "$(code "http://[::1]:$P4/healthz")" = 200 ]
  check "--listen-v6only: 127.0.0.1 is refused" [ "$(code "http://127.0.0.1:$P4/healthz")" = 000 ]
  stop
fi

# --- TLS with a private CA --------------------------------------------------------------------
(
  cd "$tmp" &&
  openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 -subj "/CN=roughgas test CA" &&
  openssl req -newkey rsa:2048 -nodes -keyout srv.key -out srv.csr -subj "/CN=localhost" &&
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' >ext.cnf &&
  openssl x509 -req -in srv.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out srv.pem -days 2 -extfile ext.cnf
) >"$tmp/openssl.log" 2>&1
check "openssl made a CA and a certificate ($(tail -n 1 "$tmp/openssl.log"))" [ -s "$tmp/srv.pem" ]
P5=$(free_port)
check "roughgasd starts with TLS" start "https://127.0.0.1:$P5" --db "$tmp/c.db" --listen "127.0.0.1:$P5" \
  --tls-cert "$tmp/srv.pem" --tls-key "$tmp/srv.key" --workers 1
S=https://127.0.0.1:$P5
unset CURL_CA_BUNDLE SSL_CERT_FILE # (a machine's own may point at its system bundle)
rg --server "$S" health
check "without the CA the client fails (rc=$rc)" [ "$rc" -eq 1 ]
check "… with a TLS message ($(jq -r .error.message <<<"$err" | cut -c1-120))" \
  bash -c '[[ "$(jq -r .error.code <<<"$1")" == tls_failed && "$1" == *certificate* && "$1" != *"is the daemon running"* ]]' _ "$err"
rg --server "$S" --cacert "$tmp/ca.pem" health
check "--cacert FILE works ($rc, $err)" [ "$rc" -eq 0 -a "$(jq -r .status <<<"$out")" = ok ]
out=$(CURL_CA_BUNDLE=$tmp/ca.pem "$R" --server "$S" health 2>"$tmp/err"); rc=$?
check "CURL_CA_BUNDLE works ($rc)" [ "$rc" -eq 0 ]
out=$(SSL_CERT_FILE=$tmp/ca.pem "$R" --server "$S" health 2>"$tmp/err"); rc=$?
check "SSL_CERT_FILE works ($rc)" [ "$rc" -eq 0 ]
rg health --server "$S" --insecure
check "--insecure (after the command) works ($rc)" [ "$rc" -eq 0 ]
check "… and warns on stderr ($err)" bash -c '[[ "$1" == *warning*insecure* ]]' _ "$err"
stop

rg_test_done test_client_net
