#!/usr/bin/env bash
# test_fuzz.sh — the libFuzzer targets of tests/fuzz (the job body, the sweep body, the router, a
# request's head, its query string, its Authorization header), each run 6 s from the docs'
# examples and the findings so far through scripts/fuzz.sh in BUILD/fuzz (built with clang the
# first time: slow once). A crash or a broken property fails; exit 77 (skipped) without
# clang or libFuzzer. `make fuzz` runs them for minutes.
# Usage: test_fuzz.sh BUILD_DIR
set -u
B=${1:?usage: test_fuzz.sh BUILD_DIR}
bash "$(dirname "$0")/../scripts/fuzz.sh" 6 "$B/fuzz"
