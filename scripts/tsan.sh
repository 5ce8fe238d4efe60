#!/usr/bin/env bash
# make tsan: a ThreadSanitizer build in build/tsan (RG_TSAN=ON), then the tests labelled
# `concurrency` through ctest. Every process's reports (the tests' and the daemons' they start)
# go to build/tsan/tsan-reports/TEST.PID; any report fails the run and is printed.
#
# GCC 12's libtsan maps its shadow memory at fixed addresses; a kernel that randomizes mmap
# with more entropy than it expects (vm.mmap_rnd_bits > 28 on x86-64) makes every TSan binary
# die with "FATAL: ThreadSanitizer: unexpected memory mapping". Then the tests run under
# `setarch -R` (no ASLR for ctest and everything it starts); if that is not allowed either,
# this script says so and fails.
set -uo pipefail
cd "$(dirname "$0")/.."
JOBS=${1:-2}
B=build/tsan

cmake -S . -B "$B" -DCMAKE_BUILD_TYPE=Debug -DRG_TSAN=ON >/dev/null || exit 1
cmake --build "$B" -j "$JOBS" || exit 1

# Can a TSan binary run here at all, and with or without ASLR?
cc=$(sed -n 's/^CMAKE_C_COMPILER:[A-Z]*=//p' "$B/CMakeCache.txt")
probe=$B/tsan-probe
printf '%s\n' '#include <pthread.h>' 'static void *f(void *a) { return a; }' \
  'int main(void) { pthread_t t; pthread_create(&t, 0, f, 0); return pthread_join(t, 0); }' |
  "${cc:-cc}" -fsanitize=thread -x c - -o "$probe" -lpthread || { echo "tsan: cannot build a -fsanitize=thread program with ${cc:-cc}" >&2; exit 1; }
RUN=()
if ! out=$("$probe" 2>&1); then
  arch=$(uname -m)
  if setarch "$arch" -R "$probe" >/dev/null 2>&1; then
    echo "tsan: TSan binaries fail here with ASLR ($(printf '%s' "$out" | head -1)); running under setarch $arch -R"
    RUN=(setarch "$arch" -R)
  else
    echo "tsan: ThreadSanitizer cannot run on this machine:" >&2
    printf '  %s\n' "$out" | head -5 >&2
    echo "  and under setarch $arch -R (ASLR off): $(setarch "$arch" -R "$probe" 2>&1 | head -1)" >&2
    echo "  (kernel $(uname -r), vm.mmap_rnd_bits=$(cat /proc/sys/vm/mmap_rnd_bits 2>/dev/null || echo ?));" \
         "as root, sysctl vm.mmap_rnd_bits=28 lets GCC 12's libtsan run" >&2
    exit 1
  fi
fi

# One test at a time: TSan slows the engines ~10x, and test_api's timed checks (a long DSMC job
# must pass 1 % within 120 s) have no margin left when another test shares the cores.
rm -rf "$B/tsan-reports" && mkdir -p "$B/tsan-reports"
echo "tsan: ctest -L concurrency in $B (serially)"
( cd "$B" && "${RUN[@]}" ctest -L concurrency --output-on-failure -j 1 )
rc=$?
shopt -s nullglob
reports=("$B"/tsan-reports/*)
if [ ${#reports[@]} -gt 0 ]; then
  echo "tsan: ${#reports[@]} process(es) reported (files in $B/tsan-reports):" >&2
  for f in "${reports[@]}"; do
    echo "==== $f" >&2
    cat "$f" >&2
  done
  exit 1
fi
[ $rc -eq 0 ] && echo "tsan: no ThreadSanitizer reports"
exit $rc
