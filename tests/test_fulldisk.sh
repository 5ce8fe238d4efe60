#!/usr/bin/env bash
# test_fulldisk.sh — a daemon whose database's filesystem fills up: no job is left stuck.
#
# Mounts a small tmpfs (root only; exit 77 where it cannot be mounted) holding the database,
# starts BUILD/roughgasd on it with one worker, and runs a DSMC job long enough to fill the disk
# behind it with a filler file. Its result cannot be stored: the worker keeps it and retries, the
# job reads `running` (it is, the worker holds it), /healthz answers 503 "degraded" and /metrics
# roughgas_store_write_failing 1. Then the filler goes: without a restart the job ends
# succeeded with its result, /healthz is 200 again, a resubmission is a cache hit with the
# result, and no row is left `running`.
# Usage: test_fulldisk.sh BUILD_DIR
set -u
B=${1:?usage: test_fulldisk.sh BUILD_DIR}
D=$B/roughgasd
. "$(dirname "$0")/testlib.sh"
[ -x "$D" ] || { echo "FAIL: $D is not built" >&2; exit 1; }
for t in jq curl sqlite3; do
  command -v $t >/dev/null || { echo "FAIL: $t is needed (scripts/install-deps.sh installs it)" >&2; exit 1; }
done
W=$(mktemp -d /tmp/rg_test_fulldisk.XXXXXX)
FS=$W/fs
mkdir -p "$FS"
if ! mount -t tmpfs -o size=6m tmpfs "$FS" 2>/dev/null; then
  rmdir "$FS"; rm -rf "$W"
  echo "SKIP: cannot mount a tmpfs here (needs root)"
  exit 77
fi
DPID=
cleanup() {
  [ -n "$DPID" ] && { kill "$DPID" 2>/dev/null; wait "$DPID" 2>/dev/null; }
  umount "$FS" 2>/dev/null
  if [ "$failed" -eq 0 ]; then rm -rf "$W"; else echo "log and files kept in $W" >&2; fi
}
trap cleanup EXIT
DB=$FS/roughgas.db
LOG=$W/daemon.log
rg_start_daemon "$D" "$DB" "$LOG" --workers 1 || { bad "the daemon starts (log $LOG)"; rg_test_done test_fulldisk; exit; }
state() { curl -s "$URL/v1/jobs/$1" | jq -r .state; }
# A job of a few seconds whose document (curves of 400 samples) outgrows any write-ahead log
# left by the migrations.
JOB='{"kind":"dsmc","alpha":0.9,"beta":0,"particles":20000,"collisions":40,"samples":400,"seed":7}'
post() { curl -s -H 'Content-Type: application/json' -d "$1" "$URL/v1/jobs"; }
ID=$(post "$JOB" | jq -r .id)
[ "$ID" -gt 0 ] 2>/dev/null || { bad "the job was accepted ($ID)"; rg_test_done test_fulldisk; exit; }
for _ in $(seq 600); do [ "$(state "$ID")" = running ] && break; sleep 0.05; done
check "the job runs" test "$(state "$ID")" = running
# Fill the filesystem (dd stops at ENOSPC).
dd if=/dev/zero of="$FS/filler" bs=64k 2>/dev/null
check "the filesystem is full" test "$(df --output=avail -k "$FS" | tail -1 | tr -d ' ')" -lt 64
H=000
for _ in $(seq 300); do
  H=$(curl -s -o "$W/health.json" -w '%{http_code}' "$URL/healthz")
  [ "$H" = 503 ] && break
  sleep 0.1
done
check "/healthz answers 503 once the result cannot be stored ($H)" test "$H" = 503
check "/healthz says degraded" test "$(jq -r .status "$W/health.json")" = degraded
check "/healthz says the store is not writable" test "$(jq -r .store_writable "$W/health.json")" = false
check "/metrics shows the failing store" grep -q '^roughgas_store_write_failing 1$' <(curl -s "$URL/metrics")
check "the job still reads running while its worker holds the result" test "$(state "$ID")" = running
check "the worker keeps the result and retries (log)" grep -q "keeps it and retries" "$LOG"
# Space returns: the job ends succeeded without a restart.
rm -f "$FS/filler"
S=
for _ in $(seq 600); do S=$(state "$ID"); [ "$S" = succeeded ] && break; sleep 0.1; done
check "after space returns the job ends succeeded without a restart ($S)" test "$S" = succeeded
check "/healthz is 200 again" test "$(curl -s -o /dev/null -w '%{http_code}' "$URL/healthz")" = 200
check "/metrics: the store writes again" grep -q '^roughgas_store_write_failing 0$' <(curl -s "$URL/metrics")
R=$(post "$JOB")
check "a resubmission is a cache hit of the same job" test "$(jq -r '.cached, .id' <<<"$R" | tr '\n' ' ')" = "true $ID "
check "its result reads back" test "$(curl -s -o /dev/null -w '%{http_code}' "$URL/v1/jobs/$ID/result")" = 200
check "no job is left running" test "$(sqlite3 "$DB" "SELECT count(*) FROM jobs WHERE state='running'")" = 0
rg_test_done test_fulldisk
