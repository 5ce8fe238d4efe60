#!/usr/bin/env bash
# test_web.sh — the web page of roughgasd in a real browser (Debian's headless chromium, driven
# over WebDriver by chromium-driver with curl and jq).
#
# Starts BUILD/roughgasd on a free loopback port with a fresh database, submits two theory jobs,
# a small DSMC job and a small DSMC sweep, and waits for them. Without a browser: `/` is HTML
# whose job table has one row per job (readable without JavaScript), a filter value comes back
# escaped, the static files have their Content-Type. In the browser: every page loads without a
# console error; the job table has exactly the jobs of the API, and the kind filter narrows it; a
# DSMC job's page draws its curve charts (canvas pixels painted) and its stationary table; the
# sweep's page draws its charts with the GS lines; the form submits a valid job (one more job in
# the API) and, for alpha = 1.5, shows the daemon's message next to the alpha field without
# creating a job; a 401 asks for a token and the retry sends it; a running job's page follows its
# progress and shows its end. Screenshots go to BUILD/test_web/ (printed at the end).
# Exit 77 (skipped) when chromium or chromedriver is missing or cannot start.
# Usage: test_web.sh BUILD_DIR
set -u
B=${1:?usage: test_web.sh BUILD_DIR}
D=$B/roughgasd
[ -x "$D" ] || { echo "FAIL: $D is not built" >&2; exit 1; }
for t in jq curl; do
  command -v $t >/dev/null || { echo "FAIL: $t is needed (scripts/install-deps.sh installs it)" >&2; exit 1; }
done
CHROMIUM=$(command -v chromium || true)
DRIVER=$(command -v chromedriver || true)
if [ -z "$CHROMIUM" ] || [ -z "$DRIVER" ]; then
  echo "SKIP: chromium and chromedriver are needed (Debian: chromium chromium-driver; scripts/install-deps.sh)"
  exit 77
fi

SHOTS=$B/test_web
mkdir -p "$SHOTS"
tmp=$(mktemp -d /tmp/rg_web_XXXXXX)
DPID= CPID= SESSION=
cleanup() {
  [ -n "$SESSION" ] && curl -s -X DELETE "$WD/session/$SESSION" >/dev/null 2>&1
  [ -n "$CPID" ] && { kill "$CPID" 2>/dev/null; wait "$CPID" 2>/dev/null; }
  [ -n "$DPID" ] && { kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; }
  rm -rf "$tmp"
}
trap cleanup EXIT

. "$(dirname "$0")/testlib.sh"

# --- the daemon, with a few jobs and a sweep --------------------------------------------------
rg_start_daemon "$D" "$tmp/rg.db" "$tmp/daemon.log" --workers 2 || { echo "FAIL: roughgasd did not start:" >&2; tail -n 20 "$tmp/daemon.log" >&2; exit 1; }

post() { curl -s -X POST -H 'Content-Type: application/json' "$URL$1" -d "$2"; }
SMALL='"particles":2000,"replicas":2,"collisions":20,"samples":20'
post /v1/jobs '{"kind":"theory","alpha":0.9,"beta":0.2}' >/dev/null
post /v1/jobs '{"kind":"theory","alpha":0.7,"beta":0.5,"kappa":0.5}' >/dev/null
DSMC_ID=$(post /v1/jobs "{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0.5,$SMALL}" | jq -r .id)
SWEEP_ID=$(post /v1/sweeps "{\"kind\":\"dsmc\",\"alpha\":[0.7,0.9],\"beta\":[-0.5,0,0.5,0.9],$SMALL}" | jq -r .id)
check "the DSMC job and the sweep were created ($DSMC_ID, $SWEEP_ID)" \
  [ "$DSMC_ID" != null -a -n "$DSMC_ID" -a "$SWEEP_ID" != null -a -n "$SWEEP_ID" ]
# api_ids: the ids of every job, newest first (as the page lists them), from the API.
api_ids() { curl -s "$URL/v1/jobs?limit=1000&order=newest" | jq -r '[.jobs[].id] | join(",")'; }
for i in $(seq 600); do
  left=$(curl -s "$URL/v1/jobs?limit=1000" | jq '[.jobs[] | select(.state == "queued" or .state == "running")] | length')
  [ "$left" = 0 ] && break
  sleep 0.2
done
check "every job finished (still open: $left)" [ "$left" = 0 ]
IDS=$(api_ids)
NJOBS=$(echo "$IDS" | tr ',' '\n' | grep -c .)
NDSMC=$(curl -s "$URL/v1/jobs?kind=dsmc&limit=1000" | jq '.jobs | length')

# --- without a browser: HTML tables, escaping, static files -----------------------------------
html=$(curl -s "$URL/")
rows=$(printf '%s' "$html" | grep -o '<tr data-id="[0-9]*" data-state=' | wc -l)
check "/ lists the $NJOBS jobs as HTML rows (got $rows)" [ "$rows" -eq "$NJOBS" ]
check "/ lists the sweep" grep -q "href=\"/sweeps/$SWEEP_ID\"" <<<"$html"
rows_of() { curl -s "$URL$1" | grep -o '<tr data-id="[0-9]*" data-state=' | wc -l; }
n07=$(curl -s "$URL/v1/jobs?limit=1000" | jq '[.jobs[] | select(.params.alpha == 0.7 and .params.kind == "dsmc")] | length')
check "/?kind=dsmc lists the $NDSMC DSMC jobs ($(rows_of '/?kind=dsmc'))" [ "$(rows_of '/?kind=dsmc')" -eq "$NDSMC" ]
check "/?kind=dsmc&alpha=0.7 lists the $n07 DSMC jobs at alpha 0.7 ($(rows_of '/?kind=dsmc&alpha=0.7'))" \
  [ "$(rows_of '/?kind=dsmc&alpha=0.7')" -eq "$n07" -a "$n07" -gt 0 ]
check "/?status=failed lists no job" [ "$(rows_of '/?status=failed')" -eq 0 ]
check "a bad filter is 400 ($(curl -s -o /dev/null -w '%{http_code}' "$URL/?alpha=x"))" \
  [ "$(curl -s -o /dev/null -w '%{http_code}' "$URL/?alpha=x")" = 400 ]
check "/ has the form's alpha field and its error place" grep -q 'id="err-alpha"' <<<"$html"
esc=$(curl -s "$URL/?label=%3Cscript%3Ex%3C%2Fscript%3E")
check "a filter value comes back escaped" grep -q 'value="&lt;script&gt;x&lt;/script&gt;"' <<<"$esc"
check "a filter value is never echoed raw" bash -c '! grep -q "<script>x" <<<"$1"' _ "$esc"
check "a job's page has its stationary table without JavaScript" \
  grep -q '<tr data-quantity="a02">' <<<"$(curl -s "$URL/jobs/$DSMC_ID")"
ctype() { curl -s -o /dev/null -w '%{http_code} %{content_type}' "$URL$1"; }
check "/ is text/html ($(ctype /))" [ "$(ctype /)" = "200 text/html; charset=utf-8" ]
check "app.js is JavaScript ($(ctype /static/app.js))" [ "$(ctype /static/app.js)" = "200 text/javascript; charset=utf-8" ]
check "dygraphs is embedded ($(ctype /static/dygraph.min.js))" [ "$(ctype /static/dygraph.min.js)" = "200 text/javascript; charset=utf-8" ]
check "style.css is CSS ($(ctype /static/style.css))" [ "$(ctype /static/style.css)" = "200 text/css; charset=utf-8" ]
check "an unknown static file is 404 ($(ctype /static/nope.js))" [ "$(ctype /static/nope.js | cut -c1-3)" = 404 ]
check "an unknown job's page is 404 ($(ctype /jobs/999999))" [ "$(ctype /jobs/999999 | cut -c1-3)" = 404 ]

# --- the browser -------------------------------------------------------------------------------
for try in 1 2 3 4 5; do
  CPORT=$((20000 + RANDOM % 40000)) WD=http://127.0.0.1:$CPORT
  "$DRIVER" --port="$CPORT" >"$tmp/chromedriver.log" 2>&1 &
  CPID=$!
  for i in $(seq 100); do
    curl -sf "$WD/status" >/dev/null 2>&1 && break 2
    kill -0 "$CPID" 2>/dev/null || break
    sleep 0.1
  done
  kill "$CPID" 2>/dev/null; wait "$CPID" 2>/dev/null; CPID=
done
if [ -z "$CPID" ]; then
  echo "SKIP: chromedriver does not start: $(tail -n 3 "$tmp/chromedriver.log")"
  exit 77
fi
caps=$(jq -n --arg bin "$CHROMIUM" --arg ud "$tmp/profile" '{capabilities: {alwaysMatch: {
  browserName: "chrome", "goog:loggingPrefs": {browser: "ALL"},
  "goog:chromeOptions": {binary: $bin, args: ["--headless", "--no-sandbox", "--disable-gpu",
    "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
    ("--user-data-dir=" + $ud), "--window-size=1400,1000"]}}}}')
SESSION=$(curl -s -X POST "$WD/session" -H 'Content-Type: application/json' -d "$caps" | tee "$tmp/session.json" | jq -r '.value.sessionId // empty')
if [ -z "$SESSION" ]; then
  echo "SKIP: chromium does not start under chromedriver: $(jq -c .value.message "$tmp/session.json" 2>/dev/null | cut -c1-300)"
  exit 77
fi
S=$WD/session/$SESSION
EKEY=element-6066-11e4-a52e-4f735466cecf
wd() { curl -s -X "$1" "$S$2" -H 'Content-Type: application/json' ${3:+-d "$3"}; }
# js SCRIPT: runs SCRIPT in the page (a function body) and prints its value as compact JSON.
js() { wd POST /execute/sync "$(jq -n --arg s "$1" '{script: $s, args: []}')" | jq -c .value; }
# wait_for EXPR [SECONDS]: 0 once the page's EXPR is true.
wait_for() {
  local i n=$((${2:-20} * 10))
  for i in $(seq $n); do
    [ "$(js "return !!($1)")" = true ] && return 0
    sleep 0.1
  done
  return 1
}
go() { wd POST /url "$(jq -n --arg u "$URL$1" '{url: $u}')" >/dev/null; wait_for 'document.readyState === "complete"' 20; }
# height H: the window's height, so that a screenshot shows the whole page.
height() { wd POST /window/rect "{\"width\":1400,\"height\":$1}" >/dev/null; }
shot() { wd GET /screenshot | jq -r .value | base64 -d >"$SHOTS/$1"; }
# console_errors [ALLOW_REGEX]: the SEVERE browser log entries since the last call (minus the allowed).
console_errors() {
  wd POST /se/log '{"type":"browser"}' | jq -r '.value[] | select(.level == "SEVERE") | .message' |
    { if [ -n "${1:-}" ]; then grep -Ev "$1"; else cat; fi; } || true
}
element() { wd POST /element "$(jq -n --arg c "$1" '{using: "css selector", value: $c}')" | jq -r ".value[\"$EKEY\"] // empty"; }
type_into() { local e; e=$(element "$1"); wd POST "/element/$e/clear" '{}' >/dev/null; wd POST "/element/$e/value" "$(jq -n --arg t "$2" '{text: $t}')" >/dev/null; }
click() { wd POST "/element/$(element "$1")/click" '{}' >/dev/null; }

# The front page: the job table equals the API's jobs.
height 1000
go /
check "the front page's script ran (the form shows the theory fields only)" \
  wait_for 'document.querySelector("[data-field=particles]").hidden === true' 10
page_ids=$(js 'return [...document.querySelectorAll("#job-table tbody tr")].map(r => r.dataset.id).join(",")' | jq -r .)
check "the job table has the API's $NJOBS jobs ($page_ids vs $IDS)" [ "$page_ids" = "$IDS" ]
js 'const s = document.getElementById("filter-kind"); s.value = "dsmc"; s.dispatchEvent(new Event("change", {bubbles: true})); return 1' >/dev/null
check "the kind filter shows the $NDSMC DSMC jobs" \
  wait_for "[...document.querySelectorAll('#job-table tbody tr')].length === $NDSMC && location.search === '?kind=dsmc'" 10
js 'const s = document.getElementById("filter-kind"); s.value = ""; s.dispatchEvent(new Event("change", {bubbles: true})); return 1' >/dev/null
wait_for "document.querySelectorAll('#job-table tbody tr').length === $NJOBS" 10
shot index.png
errs=$(console_errors)
check "the front page logs no console error: $errs" [ -z "$errs" ]

# A DSMC job: curves with error bands on a log N axis, distributions, stationary values.
height 2100
go "/jobs/$DSMC_ID"
check "the job's curve charts are drawn" wait_for 'document.querySelectorAll("#curve-charts canvas").length > 0' 20
painted='(() => { for (const c of document.querySelectorAll("#chart-curve-cumulants canvas")) {
  const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  for (let i = 3; i < d.length; i += 4) if (d[i] > 0) return true; } return false; })()'
check "the cumulant chart has painted pixels" wait_for "$painted" 10
check "the job's distribution charts are drawn" wait_for 'document.querySelectorAll("#dist-charts canvas").length > 0' 20
check "the error bands come from the _se twins" \
  [ "$(js 'return document.querySelector("#box-curve-cumulants .chart-note").textContent')" = '"bands: ± one standard error across replicas"' ]
check "the stationary table has the 5 quantities" [ "$(js 'return document.querySelectorAll("#stationary tbody tr").length')" = 5 ]
sleep 0.5
shot job.png
errs=$(console_errors)
check "the job's page logs no console error: $errs" [ -z "$errs" ]

# The sweep: stationary values vs beta, simulation points beside the GS lines.
height 2000
go "/sweeps/$SWEEP_ID"
check "the sweep's charts are drawn with the GS lines" \
  wait_for 'document.querySelectorAll("#sweep-charts canvas").length > 0 && document.getElementById("gs-note")' 60
check "the sweep's a02 chart has a GS and a DSMC series per alpha" \
  [ "$(js 'return document.querySelector("#box-sweep-a02 .chart-legend").textContent.match(/α=/g).length')" = 4 ]
nsweeps=$(curl -s "$URL/" | grep -c '<tr data-id="[0-9]*"><td><a href="/sweeps/')
check "viewing the sweep created no sweep (the front page lists $nsweeps)" [ "$nsweeps" -eq 1 ]
sleep 0.5
shot sweep.png
errs=$(console_errors)
check "the sweep's page logs no console error: $errs" [ -z "$errs" ]

# The form: a valid job is created; alpha = 1.5 is refused next to its field.
height 1000
go /
wait_for 'document.querySelector("[data-field=particles]").hidden === true' 10
n0=$(curl -s "$URL/v1/jobs?limit=1000" | jq '.jobs | length')
type_into '#f-alpha' 0.8
type_into '#f-beta' 0.3
type_into '#f-collisions' 100
click '#submit-button'
check "the form reports the new job" wait_for 'document.getElementById("submitted")' 20
n1=$(curl -s "$URL/v1/jobs?limit=1000" | jq '.jobs | length')
check "the form created one job ($n0 -> $n1)" [ "$n1" -eq $((n0 + 1)) ]
new=$(js 'return document.getElementById("submitted").textContent' | jq -r .)
newid=${new#job }
check "the new job is the theory job submitted ($new)" \
  [ "$(curl -s "$URL/v1/jobs/$newid" | jq -c '[.params.kind, .params.alpha, .params.beta, .params.collisions]')" = '["theory",0.8,0.3,100]' ]
check "the table shows the new job" wait_for "document.querySelector('#job-table tr[data-id=\"$newid\"]')" 10
type_into '#f-alpha' 1.5
click '#submit-button'
check "alpha = 1.5 shows the daemon's message next to the alpha field" \
  wait_for 'document.querySelector("[data-field=alpha] .field-error").textContent.includes("alpha must be in [0, 1], got 1.5")' 20
check "the alpha field is marked" [ "$(js 'return document.querySelector("[data-field=alpha]").classList.contains("has-error")')" = true ]
check "no other field shows an error" \
  [ "$(js 'return [...document.querySelectorAll(".field-error")].filter(e => e.textContent).length')" = 1 ]
n2=$(curl -s "$URL/v1/jobs?limit=1000" | jq '.jobs | length')
check "the refused job created nothing ($n1 -> $n2)" [ "$n2" -eq "$n1" ]
js 'document.getElementById("submit").scrollIntoView(); return 1' >/dev/null
sleep 0.3
wd GET "/element/$(element '#submit')/screenshot" | jq -r .value | base64 -d >"$SHOTS/form.png"
# A sweep from the form: beta as a range; a bad range is refused next to beta.
click 'input[name=what][value=sweep]'
type_into '#f-alpha' '0.8, 0.85'
type_into '#f-beta' '0:0.2:0'
click '#submit-button'
check "a range with step 0 shows its error next to beta" \
  wait_for 'document.querySelector("[data-field=beta] .field-error").textContent.includes("step") && !document.querySelector("[data-field=alpha] .field-error").textContent' 20
type_into '#f-beta' '0:0.2:0.1'
click '#submit-button'
check "the form creates the sweep" wait_for '/^sweep \d+$/.test((document.getElementById("submitted") || {}).textContent || "")' 20
sid=$(js 'return document.getElementById("submitted").textContent' | jq -r . | sed 's/^sweep //')
check "the form's sweep has 2 x 3 points ($sid)" [ "$(curl -s "$URL/v1/sweeps/$sid" | jq .points_total)" = 6 ]
# The 400s of the refused job and sweep is the one error the browser may log (as a failed resource).
errs=$(console_errors '/v1/(jobs|sweeps) - Failed to load resource: the server responded with a status of 400')
check "the form logs no other console error: $errs" [ -z "$errs" ]

# Accounts: a 401 asks for a token, and the retry and every request after it carry it (the
# daemon has no accounts yet, so the page's fetch answers 401 to a request without one).
js 'window.rgSeen = []; const real = window.fetch;
  window.fetch = (url, o) => { const a = (o && o.headers && o.headers.Authorization) || "";
    window.rgSeen.push(a);
    return a ? real(url, o) : Promise.resolve(new Response(JSON.stringify({error: {code: "unauthorized",
      message: "a token is needed", field: "token"}}), {status: 401, headers: {"Content-Type": "application/json"}})); };
  document.getElementById("filter-kind").dispatchEvent(new Event("change", {bubbles: true})); return 1' >/dev/null
check "a 401 shows the token field" wait_for '!document.getElementById("token-box").hidden' 10
type_into '#token-input' 'test-token'
click '#token-form button'
check "the retry sends the token as a bearer"   wait_for 'window.rgSeen.includes("Bearer test-token") && document.getElementById("token-box").hidden' 10
check "the token is kept for the next requests" [ "$(js 'return localStorage.getItem("roughgas.token")')" = '"test-token"' ]
js 'localStorage.removeItem("roughgas.token"); return 1' >/dev/null

# Live progress: a running job's page follows it, and shows its end (here a cancel).
LONG=$(post /v1/jobs '{"kind":"dsmc","alpha":0.9,"beta":0,"particles":200000,"replicas":2,"collisions":200,"samples":50}' | jq -r .id)
for i in $(seq 300); do
  [ "$(curl -s "$URL/v1/jobs/$LONG" | jq -r .state)" = running ] && break
  sleep 0.1
done
go "/jobs/$LONG"
check "a running job's page shows its progress bar" wait_for 'document.querySelector("#job-state td.s-running progress")' 20
p1=$(js 'return Number(document.querySelector("#job-state progress").value)')
check "the progress moves without a reload ($p1 -> ...)"   wait_for "document.querySelector('#job-state progress') && Number(document.querySelector('#job-state progress').value) > $p1" 60
curl -s -X DELETE "$URL/v1/jobs/$LONG" >/dev/null
check "the page shows the job's end (cancelled)" wait_for 'document.querySelector("#job-state td.s-cancelled")' 20
errs=$(console_errors)
check "the live page logs no console error: $errs" [ -z "$errs" ]

# One state word: a cancelled job's row says "cancelled" once (its error code is its state).
for i in $(seq 100); do
  [ "$(curl -s "$URL/v1/jobs/$LONG" | jq -r .state)" = cancelled ] && break
  sleep 0.1
done
crow=$(curl -s "$URL/?status=cancelled" | grep -o "<tr data-id=\"$LONG\".*</tr>" | head -n 1)
check "a cancelled job's row says cancelled once ($(grep -o cancelled <<<"$crow" | wc -l) in its state cell)" \
  bash -c '[[ "$1" == *"s-cancelled\">cancelled</td>"* ]]' _ "$crow"

# Pages: newest first, 50 a page, next and previous keep the filter.
for i in $(seq 55); do
  post /v1/jobs "{\"kind\":\"theory\",\"alpha\":0.$((500 + i)),\"beta\":0,\"collisions\":10,\"samples\":5,\"label\":\"pg\"}" >/dev/null
done
PG=$(curl -s "$URL/v1/jobs?label=pg&order=newest&limit=1000" | jq -r '[.jobs[].id] | join(",")')
ids_of() { curl -s "$URL$1" | grep -o '<tr data-id="[0-9]*" data-state=' | grep -o '[0-9]*' | paste -sd, -; }
p1=$(ids_of '/?label=pg')
check "the first page has the 50 newest, newest first" [ "$p1" = "$(cut -d, -f1-50 <<<"$PG")" ]
nexturl=$(curl -s "$URL/?label=pg" | grep -o 'id="next-page" href="[^"]*"' | sed 's/.*href="//; s/"$//; s/&amp;/\&/g')
check "the first page links the next one with the filter ($nexturl)" \
  [ "$nexturl" = "/?label=pg&after=$(cut -d, -f50 <<<"$PG")" ]
check "the first page has no previous link" bash -c '! curl -s "$1" | grep -q prev-page' _ "$URL/?label=pg"
p2=$(ids_of "$nexturl")
check "the next page has the 5 older ones ($p2)" [ "$p2" = "$(cut -d, -f51-55 <<<"$PG")" ]
prevurl=$(curl -s "$URL$nexturl" | grep -o 'id="prev-page" href="[^"]*"' | sed 's/.*href="//; s/"$//; s/&amp;/\&/g')
check "previous from there is the first page again ($prevurl)" [ "$(ids_of "$prevurl")" = "$p1" ]
check "the last page has no next link" bash -c '! curl -s "$1" | grep -q next-page' _ "$URL$nexturl"

for f in index job sweep form; do
  check "screenshot $f.png is a PNG" [ "$(head -c 4 "$SHOTS/$f.png" | od -An -c | tr -d ' ')" = '211PNG' ]
done
echo "screenshots: $SHOTS/{index,job,sweep,form}.png"
rg_test_done test_web
