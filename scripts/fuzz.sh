#!/usr/bin/env bash
# fuzz.sh — builds the libFuzzer targets of tests/fuzz with clang in BUILD (default build/fuzz)
# and runs each for SECONDS (default 120) from a seed corpus made of the API's own examples (the
# JSON bodies, request lines, query strings and headers of docs/API.md and README.md), kept and
# grown in BUILD/corpus/TARGET. Prints each target's executions and coverage; a crash leaves its
# input in BUILD/crash-* and the exit status 1. Exit 77 when clang or libFuzzer is missing.
# FUZZ_TARGETS="fuzz_query fuzz_head" runs only those.
# Usage: fuzz.sh [SECONDS] [BUILD]
set -u
SECS=${1:-120}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=${2:-$ROOT/build/fuzz}
CLANG=$(command -v clang || command -v clang-14 || true)
if [ -z "$CLANG" ]; then
  echo "SKIP: clang is needed (Debian: clang; scripts/install-deps.sh installs it where it can)"
  exit 77
fi
probe=$(mktemp -d)
echo 'int LLVMFuzzerTestOneInput(const char *d, unsigned long n) { (void)d; (void)n; return 0; }' >"$probe/p.c"
if ! "$CLANG" -fsanitize=fuzzer "$probe/p.c" -o "$probe/p" 2>/dev/null; then
  rm -rf "$probe"
  echo "SKIP: clang has no libFuzzer here (Debian: libclang-rt-14-dev)"
  exit 77
fi
rm -rf "$probe"
mkdir -p "$B"
cmake -S "$ROOT" -B "$B" -DCMAKE_C_COMPILER="$CLANG" -DCMAKE_BUILD_TYPE=Debug -DRG_FUZZ=ON >"$B/configure.log" 2>&1 ||
  { cat "$B/configure.log" >&2; exit 1; }
TARGETS=${FUZZ_TARGETS:-$(cd "$ROOT/tests/fuzz" && ls fuzz_*.c | sed 's/\.c$//')}
# shellcheck disable=SC2086
cmake --build "$B" -j 2 --target $TARGETS >"$B/build.log" 2>&1 || { grep -E 'error' "$B/build.log" >&2; exit 1; }

# Seeds from the docs: every '{…}' body (the job and sweep bodies), every "METHOD /path" (the
# router; as a head with the headers the client sends, and the framings and names the daemon
# refuses), every "?query" and every Authorization value.
TOKEN=rg_$(printf '0123456789abcdef%.0s' 1 2 3 4)
doc_lines() { grep -ohE "$1" "$ROOT/docs/API.md" "$ROOT/README.md" | sort -u; }
seeds() {
  local name=$1 dir=$B/corpus/$1 i=0
  mkdir -p "$dir"
  case $name in
  fuzz_route)
    doc_lines '(GET|POST|DELETE|PUT) /[^ `|)]*' |
      while read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  fuzz_head)
    doc_lines '(GET|POST|DELETE|PUT) /[^ `|)]*' |
      while read -r method path; do
        i=$((i + 1))
        printf '%s %s HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nAuthorization: Bearer %s\r\nContent-Type: application/json\r\nContent-Length: 42\r\n\r\n' \
          "$method" "$path" "$TOKEN" >"$dir/seed-$i"
      done
    printf 'POST /v1/jobs HTTP/1.1\r\nHost: localhost\r\nContent-Length: 42\r\nContent-Length: 5\r\n\r\n' >"$dir/seed-cl2"
    printf 'POST /v1/jobs HTTP/1.1\r\nHost: [::1]:8080\r\nTransfer-Encoding: chunked\r\nContent-Length: 42\r\n\r\n' >"$dir/seed-te"
    printf 'GET /v1/jobs HTTP/1.1\r\nHost: gas.example.org\r\nOrigin: http://gas.example.org\r\n\r\n' >"$dir/seed-origin"
    printf 'GET /v1/jobs%%2F1?x=%%00 HTTP/1.1\r\nHost: evil.example\r\n\r\n' >"$dir/seed-uri" ;;
  fuzz_query)
    doc_lines '\?[A-Za-z_]+=[^ `"'"'"')]*' | sed 's/^?//; s/\\|/|/g; s/\]$//' |
      while read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  fuzz_auth)
    { doc_lines 'Authorization: [^`"'"'"']*' | sed 's/^Authorization: //'
      printf 'Bearer %s\nbearer \t%s \nBasic dXNlcjpwYXNz\n' "$TOKEN" "$TOKEN"; } |
      while IFS= read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  *)
    doc_lines "\{\"[^']*\}" |
      while read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  esac
  # and every finding so far (tests/fuzz/findings/TARGET-what), so that each run checks it again
  for f in "$ROOT/tests/fuzz/findings/$name"-*; do
    [ -e "$f" ] && cp "$f" "$dir/"
  done
}
status=0
for t in $TARGETS; do
  seeds "$t"
  log=$B/$t.log
  (cd "$B" && ASAN_OPTIONS=detect_leaks=1 "./$t" "corpus/$t" -max_total_time="$SECS" \
     -max_len=4096 -rss_limit_mb=2048 -print_final_stats=1 -error_exitcode=1 -artifact_prefix="$B/crash-$t-" >"$log" 2>&1)
  rc=$?
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$')
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1)
  units=$(ls "$B/corpus/$t" | wc -l)
  echo "$t: ${execs:-?} executions, ${cov:-no coverage line}, corpus $units inputs, exit $rc"
  if [ $rc -ne 0 ]; then
    status=1
    grep -B3 -m1 -E '==[0-9]+== ?ERROR|runtime error' "$log" >&2
  fi
done
exit $status
