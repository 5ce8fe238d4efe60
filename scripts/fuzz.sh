#!/usr/bin/env bash
# fuzz.sh — builds the libFuzzer targets of tests/fuzz with clang in BUILD (default build/fuzz)
# and runs each for SECONDS (default 120) from a seed corpus made of the API's own examples
# (the JSON bodies and request lines of docs/API.md and README.md), kept and grown in
# BUILD/corpus/TARGET. Prints each target's executions and coverage; a crash leaves its input in
# BUILD/crash-* and the exit status 1. Exit 77 when clang or libFuzzer is missing.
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
TARGETS=$(cd "$ROOT/tests/fuzz" && ls fuzz_*.c | sed 's/\.c$//')
# shellcheck disable=SC2086
cmake --build "$B" -j 2 --target $TARGETS >"$B/build.log" 2>&1 || { grep -E 'error' "$B/build.log" >&2; exit 1; }

# Seeds: every '{…}' body and every "METHOD /path" of the docs.
seeds() {
  local name=$1 dir=$B/corpus/$1 i=0
  mkdir -p "$dir"
  case $name in
  fuzz_route)
    grep -ohE '(GET|POST|DELETE|PUT) /[^ `|)]*' "$ROOT/docs/API.md" "$ROOT/README.md" | sort -u |
      while read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  *)
    grep -ohE "\{\"[^']*\}" "$ROOT/docs/API.md" "$ROOT/README.md" | sort -u |
      while read -r line; do i=$((i + 1)); printf '%s' "$line" >"$dir/seed-$i"; done ;;
  esac
}
status=0
for t in $TARGETS; do
  seeds "$t"
  log=$B/$t.log
  (cd "$B" && ASAN_OPTIONS=detect_leaks=1 "./$t" "corpus/$t" -max_total_time="$SECS" \
     -max_len=4096 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$B/crash-$t-" >"$log" 2>&1)
  rc=$?
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$')
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1)
  units=$(ls "$B/corpus/$t" | wc -l)
  echo "$t: ${execs:-?} executions, ${cov:-no coverage line}, corpus $units inputs, exit $rc"
  if [ $rc -ne 0 ]; then
    status=1
    grep -E 'ERROR|SUMMARY|abort|shown' "$log" | head -5 >&2
  fi
done
exit $status
