#!/usr/bin/env bash
# test_cli_help.sh — the command table of `roughgas` (client/main.c): `roughgas help` lists every
# command; each answers `roughgas help CMD` and `--help` (the same text, after every flag its
# help lists: the parser takes them all) on stdout with exit 0; an unknown command or flag is exit 2 with a
# JSON error naming it; and README.md's copy of `roughgas help` is the binary's. No daemon.
# Usage: test_cli_help.sh BUILD_DIR
set -u
B=${1:?usage: test_cli_help.sh BUILD_DIR}
R=$B/roughgas
README=$(dirname "$0")/../README.md
pass=0 fail=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
T=$(mktemp -d /tmp/rg_cli_help.XXXXXX)
trap 'rm -rf "$T"' EXIT

"$R" help > "$T/help" 2> "$T/err"; rc=$?
check "roughgas help exits 0 ($rc)" '[ $rc -eq 0 ]'
check "… on stdout, nothing on stderr" '[ -s "$T/help" ] && [ ! -s "$T/err" ]'
cmds=$(awk '/^commands:/ { f = 1; next } /^[^ ]/ { f = 0 } f { print $1 }' "$T/help")
check "… lists the commands ($(echo $cmds))" '[ "$(echo "$cmds" | wc -l)" -ge 10 ]'
for want in run submit status wait cancel result curves distributions sweep list find health metrics figure help; do
  check "… with $want" 'echo "$cmds" | grep -qx "$want"'
done
"$R" --help > "$T/help2"; check "roughgas --help is roughgas help" 'cmp -s "$T/help" "$T/help2"'

for c in $cmds; do
  "$R" help "$c" > "$T/h_$c" 2> "$T/e_$c"; rc=$?
  check "help $c exits 0 ($rc: $(head -c 200 "$T/e_$c"))" '[ $rc -eq 0 ] && [ ! -s "$T/e_$c" ]'
  check "help $c starts with its usage line" '[ "$(head -n1 "$T/h_$c" | cut -d" " -f1-3)" = "usage: roughgas $c" ]'
  # Every flag under "flags:" is one the parser knows: all of them given (with a value where
  # one is taken: a choice's first, else a number), then --help, the command still answers
  # with its help, the same as `help CMD`, exit 0.
  flags=()
  while read -r flag arg; do
    flags+=("$flag")
    case "$arg" in
      "") ;;
      *"|"*) flags+=("${arg%%|*}") ;;
      *) flags+=(1000) ;;
    esac
  done < <(awk '/^flags:/ { f = 1; next } /^[^ ]/ { f = 0 } f && $1 ~ /^--/ { a = ($2 ~ /^[A-Z]|\|/) ? $2 : ""; print $1, a }' "$T/h_$c")
  "$R" "$c" "${flags[@]}" --help > "$T/hh_$c" 2> "$T/e_$c"; rc=$?
  check "$c ${flags[*]} --help exits 0 ($rc: $(head -c 200 "$T/e_$c"))" '[ $rc -eq 0 ] && [ ! -s "$T/e_$c" ]'
  check "… and prints what help $c prints" 'cmp -s "$T/h_$c" "$T/hh_$c"'
done

# What the help promises for the job commands: every kind, the label, the job parameters.
check "submit --help lists the kinds theory, dsmc and md" 'grep -q "\"theory\", \"dsmc\" or \"md\"" "$T/h_submit"'
check "submit and sweep --help list --label" 'grep -q "^  --label TEXT" "$T/h_submit" && grep -q "^  --label TEXT" "$T/h_sweep"'
check "run --help lists the job parameters (packing_fraction among them)" 'grep -q "^  --packing_fraction" "$T/h_run"'
check "figure --help lists the four figures and the map" '[ "$(awk "/^the figures/ { f = 1; next } /^[^ ]/ { f = 0 } f" "$T/h_figure" | wc -l)" -eq 5 ] && grep -q "^  map " "$T/h_figure"'

# Errors: exit 2, a JSON error naming what is wrong.
"$R" frobnicate > /dev/null 2> "$T/err"; rc=$?
check "an unknown command exits 2 ($rc)" '[ $rc -eq 2 ] && grep -q "\"field\":\"command\"" "$T/err" && grep -q frobnicate "$T/err"'
"$R" list --bogus 1 > /dev/null 2> "$T/err"; rc=$?
check "an unknown flag exits 2 naming it ($rc: $(cat "$T/err"))" '[ $rc -eq 2 ] && grep -q "\"field\":\"bogus\"" "$T/err"'
"$R" figure 1 --colour red > /dev/null 2> "$T/err"; rc=$?
check "figure refuses an unknown flag by name ($rc)" '[ $rc -eq 2 ] && grep -q "\"field\":\"colour\"" "$T/err"'
"$R" curves 1 --format xml > /dev/null 2> "$T/err"; rc=$?
check "a bad choice exits 2 naming the flag ($rc)" '[ $rc -eq 2 ] && grep -q "\"field\":\"format\"" "$T/err"'
"$R" wait 1 --timeout soon > /dev/null 2> "$T/err"; rc=$?
check "seconds that are no number exit 2 naming the flag ($rc)" '[ $rc -eq 2 ] && grep -q "\"field\":\"timeout\"" "$T/err"'
"$R" help frobnicate > /dev/null 2>&1; rc=$?
check "help of an unknown command exits 2 ($rc)" '[ $rc -eq 2 ]'
"$R" > /dev/null 2>&1; rc=$?
check "no command at all exits 2 ($rc)" '[ $rc -eq 2 ]'

# README.md's client section shows `roughgas help`: it must be the binary's, line for line.
awk '/^\$ build\/roughgas help$/ { f = 1; next } f && /^```/ { exit } f' "$README" > "$T/readme_help"
check "README.md has the output of \`build/roughgas help\`" '[ -s "$T/readme_help" ]'
check "… and it is what roughgas help prints ($(diff "$T/readme_help" "$T/help" | head -c 300))" 'cmp -s "$T/readme_help" "$T/help"'

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
