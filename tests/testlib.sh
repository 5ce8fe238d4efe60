# testlib.sh — what the shell tests share (sourced; not a test itself): the assertion counters
# and check, a free loopback port, and a roughgasd started on one.

passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*" >&2; }
# check DESCRIPTION COMMAND… : one assertion.
check() { local d=$1; shift; if "$@"; then ok; else bad "$d"; fi; }
# rg_test_done [NAME] : prints "[NAME: ]N passed, M failed" and returns the test's status: 1 when a
# check failed, and 1 when none ran (a test that checks nothing proves nothing; one that cannot
# run exits 77 before this).
rg_test_done() {
  echo "${1:+$1: }$passed passed, $failed failed"
  if [ "$passed" -eq 0 ] && [ "$failed" -eq 0 ]; then
    echo "FAIL: no check ran" >&2
    return 1
  fi
  [ "$failed" -eq 0 ]
}

# A free loopback TCP port (nothing answers on it).
free_port() {
  local p
  for _ in $(seq 50); do
    p=$((20000 + RANDOM % 30000))
    (echo >/dev/tcp/127.0.0.1/$p) 2>/dev/null || { echo $p; return; }
  done
  echo 0
}

# rg_test_tmpdir TEMPLATE : makes the test's directory $tmp (mktemp -d TEMPLATE) and, at exit,
# kills the daemon $DPID when one runs and removes $tmp.
rg_test_tmpdir() {
  tmp=$(mktemp -d "$1")
  DPID=
  trap rg_test_cleanup EXIT
}
rg_test_cleanup() {
  if [ -n "$DPID" ]; then kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; fi
  rm -rf "$tmp"
}

# rg_wait_daemon URL TRIES : polls URL/healthz (TLS unchecked) every 50 ms, at most TRIES
# times, while the daemon $DPID runs. 0 once it answers; else kills it, clears DPID and returns 1.
rg_wait_daemon() {
  local url=$1 n=$2
  for _ in $(seq "$n"); do
    kill -0 "$DPID" 2>/dev/null || break
    curl -skf "$url/healthz" >/dev/null 2>&1 && return 0
    sleep 0.05
  done
  kill -9 "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; DPID=
  return 1
}

# rg_start_daemon BIN DB LOG ARGS… : starts roughgasd on a free loopback port and waits for
# /healthz; sets DPID and URL. Returns 1 when five tries fail (LOG says why).
rg_start_daemon() {
  local bin=$1 db=$2 log=$3 port
  shift 3
  for _ in 1 2 3 4 5; do
    port=$(free_port)
    "$bin" --db "$db" --listen "127.0.0.1:$port" "$@" >>"$log" 2>&1 &
    DPID=$!
    URL=http://127.0.0.1:$port
    rg_wait_daemon "$URL" 200 && return 0
  done
  return 1
}
