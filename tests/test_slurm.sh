#!/usr/bin/env bash
# test_slurm.sh — the Slurm executor (roughgasd --executor slurm) against a single-host Slurm
# cluster that this test starts: munged, slurmctld and slurmd on localhost, in the foreground
# under a temp dir, with a generated slurm.conf whose plugins need no cgroups or accounting.
#
# It checks that a 20-point DSMC sweep run through Slurm stores results byte for byte equal to
# the local executor's (seeded, so only the timing fields wall_seconds and
# collisions_per_second may differ), while the daemon is killed (kill -9) and started again in
# the middle of the sweep: every point succeeds after one attempt, each ran in exactly one Slurm
# task, nothing was submitted twice. Then that a DELETE of a running job reaches scancel (the
# Slurm task ends CANCELLED, the job cancelled), and that a job whose Slurm task is killed from
# outside (scancel by someone else: an admin, a preemption), or whose processes are killed on
# the node, is retried with its attempt counted and fails after 3 attempts, and that a task
# that vanishes (slurmctld restarted with its state cleared) is retried. A job running in Slurm
# shows its progress and an ETA. Last, through a worker that tampers with its output (another
# engine version, other parameters, no nonce or another run's, a truncated file), each job
# fails naming why with nothing stored and the file kept in spool/rejected/, while an untouched
# job is stored; the worker's version mismatch is logged on the head node and the node; the
# spool is 0700/0600. A job whose task is killed on the node after its runner saved a checkpoint
# in spool/ckpt/ resumes from it and gives the uninterrupted run's document.
#
# The Slurm packages are installed by scripts/install-deps.sh slurm when missing (as root).
# Where they cannot be installed or slurmd cannot run, the test says why and exits 77 (SKIP).
# Usage: test_slurm.sh BUILD_DIR
set -u
B=${1:?usage: test_slurm.sh BUILD_DIR}
B=$(cd "$B" && pwd)
SRC=$(cd "$(dirname "$0")/.." && pwd)
R=$B/roughgas
D=$B/roughgasd
skip() { echo "SKIP: $*"; exit 77; }
[ -x "$D" ] || { echo "FAIL: $D is not built" >&2; exit 1; }
for t in jq sqlite3 curl; do
  command -v $t >/dev/null || { echo "FAIL: $t is needed (scripts/install-deps.sh installs it)" >&2; exit 1; }
done

# ---- Slurm and munge: installed if missing ----
need=(munged mungekey slurmctld slurmd sbatch squeue scancel sinfo)
have_all() { local c; for c in "${need[@]}"; do command -v "$c" >/dev/null || PATH=$PATH:/usr/sbin command -v "$c" >/dev/null || return 1; done; }
export PATH=$PATH:/usr/sbin
if ! have_all; then
  if [ "$(id -u)" -ne 0 ]; then
    skip "Slurm is not installed (slurmctld, slurmd, slurm-client, munge) and this is not root: run scripts/install-deps.sh slurm as root"
  fi
  echo "test_slurm: installing Slurm and munge (scripts/install-deps.sh slurm)"
  bash "$SRC/scripts/install-deps.sh" slurm >/dev/null 2>&1 ||
    skip "scripts/install-deps.sh slurm could not install slurmctld slurmd slurm-client munge"
  have_all || skip "after installing, some of ${need[*]} are still missing"
fi
[ "$(id -u)" -eq 0 ] || skip "the single-host cluster runs slurmd as root (SlurmdUser=root); this is not root"

tmp=$(mktemp -d /tmp/rg_test_slurm.XXXXXX)
chmod 755 "$tmp"
PIDS=() # everything this test started, ended by pid
DPID=
cleanup() {
  [ -n "$DPID" ] && kill -9 "$DPID" 2>/dev/null
  if [ -n "${SLURM_CONF:-}" ] && [ -n "${PREFIX:-}" ]; then
    for j in $(squeue --me --noheader --format='%F %j' 2>/dev/null | awk -v p="$PREFIX" 'index($2, p) == 1 {print $1}' | sort -u); do
      scancel "$j" 2>/dev/null
    done
  fi
  local p
  # (the cancelled tasks' processes end before slurmd does, so that none outlives the test)
  for _ in $(seq 50); do
    [ -z "$(squeue --me --noheader --states=running,completing --format=%j 2>/dev/null | grep "^${PREFIX:-none}")" ] && break
    sleep 0.2
  done
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  sleep 1
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
  if [ -n "${KEEP:-}" ]; then echo "test_slurm: kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT

. "$(dirname "$0")/testlib.sh"
not() { ! "$@"; }

# ---- munge ----
mkdir -m 700 "$tmp/munge"
if ! mungekey -c -k "$tmp/munge/munge.key" >/dev/null 2>&1; then
  dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 2>/dev/null
fi
chmod 400 "$tmp/munge/munge.key"
chmod 755 "$tmp/munge" # munge clients must reach the socket
MSOCK=$tmp/munge/munge.socket
munged -F -f --key-file="$tmp/munge/munge.key" --socket="$MSOCK" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed" >"$tmp/munge/out" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do [ -S "$MSOCK" ] && break; sleep 0.1; done
munge -S "$MSOCK" -n 2>/dev/null | unmunge -S "$MSOCK" >/dev/null 2>&1 ||
  skip "munged does not run here: $(tail -3 "$tmp/munge/out" | tr '\n' ' ')"

# ---- slurmctld and slurmd ----
CPORT=$(free_port) DPORT=$(free_port)
[ "$CPORT" != 0 ] && [ "$DPORT" != 0 ] && [ "$CPORT" != "$DPORT" ] || skip "no free loopback ports for slurmctld/slurmd"
CPUS=$(nproc)
mkdir -p "$tmp/slurm/state" "$tmp/slurm/spool" "$tmp/slurm/log"
export SLURM_CONF=$tmp/slurm/slurm.conf
cat >"$SLURM_CONF" <<EOF
# Generated by test_slurm.sh: one node, localhost, no cgroups, no accounting database.
ClusterName=rgtest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$CPORT
SlurmdPort=$DPORT
AuthType=auth/munge
AuthInfo=socket=$MSOCK
CredType=cred/munge
StateSaveLocation=$tmp/slurm/state
SlurmdSpoolDir=$tmp/slurm/spool
SlurmctldPidFile=$tmp/slurm/slurmctld.pid
SlurmdPidFile=$tmp/slurm/slurmd.pid
SlurmctldLogFile=$tmp/slurm/log/slurmctld.log
SlurmdLogFile=$tmp/slurm/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
MinJobAge=600
KillWait=2
Waittime=0
PlugStackConfig=/dev/null
NodeName=localhost NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=2000 State=UNKNOWN
PartitionName=rgtest Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$tmp/slurm/log/slurmctld.out" 2>&1 &
CTLD=$!
PIDS+=($CTLD)
for _ in $(seq 100); do sinfo -h >/dev/null 2>&1 && break; sleep 0.2; done
sinfo -h >/dev/null 2>&1 || skip "slurmctld does not start here: $(tail -3 "$tmp/slurm/log/slurmctld.log" "$tmp/slurm/log/slurmctld.out" 2>/dev/null | tr '\n' ' ')"
slurmd -D -N localhost -f "$SLURM_CONF" >"$tmp/slurm/log/slurmd.out" 2>&1 &
SLURMD=$!
PIDS+=($SLURMD)
for _ in $(seq 150); do
  st=$(sinfo -h -n localhost -o %t 2>/dev/null)
  case $st in idle*|mix*|alloc*) break ;; esac
  kill -0 $SLURMD 2>/dev/null || break
  sleep 0.2
done
case $st in idle*|mix*|alloc*) ;;
  *) skip "slurmd does not run here (node state '${st:-none}'): $(tail -3 "$tmp/slurm/log/slurmd.log" "$tmp/slurm/log/slurmd.out" 2>/dev/null | tr '\n' ' ')" ;;
esac
# One trivial job proves that slurmd can start tasks here.
probe=$(sbatch --parsable --wait -o "$tmp/slurm/probe.out" --wrap 'echo probe-ok' 2>&1)
grep -q probe-ok "$tmp/slurm/probe.out" 2>/dev/null || skip "slurmd cannot run a job here: $probe $(tail -3 "$tmp/slurm/log/slurmd.log" | tr '\n' ' ')"
echo "test_slurm: cluster up (slurmctld :$CPORT, slurmd :$DPORT, $CPUS CPUs)"

# ---- daemons ----
# start_daemon DB LOG ARGS…: starts roughgasd on a free port; sets DPID and URL.
start_daemon() {
  rg_start_daemon "$D" "$@" && return 0
  echo "FAIL: roughgasd does not start: $(tail -5 "$2")" >&2
  exit 1
}
stop_daemon() { [ -n "$DPID" ] && { kill "$DPID"; wait "$DPID" 2>/dev/null; DPID=; }; }

# wait_sweep ID SECONDS: 0 once every point is done or failed.
wait_sweep() {
  local i
  for i in $(seq $(($2 * 5))); do
    s=$(curl -s "$URL/v1/sweeps/$1")
    [ "$(printf '%s' "$s" | jq -r '.done + .failed == .points_total')" = true ] && return 0
    sleep 0.2
  done
  return 1
}
q() { sqlite3 -cmd '.timeout 5000' "$SDB" "$1"; }

# Seeded and small: 20 points of about a second each under ASan.
SWEEP='{"kind":"dsmc","particles":2000,"replicas":2,"collisions":20,"seed":11,"alpha":[0.6,0.7,0.8,0.9],"beta":{"from":0,"to":0.4,"step":0.1}}'
# Timing fields (the only ones that may differ between two runs of one seeded job) masked.
mask() { sed -E 's/"(wall_seconds|collisions_per_second)":[^,}]*/"\1":"-"/g'; }

# 1. The local executor's results: one job thread each, as the Slurm tasks get.
start_daemon "$tmp/local.db" "$tmp/local.log" --workers "$CPUS"
LID=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/sweeps" -d "$SWEEP" | jq -r .id)
check "the local sweep finishes" wait_sweep "$LID" 300
curl -s "$URL/v1/sweeps/$LID" | jq -r '.points[] | "\(.alpha) \(.beta) \(.job)"' >"$tmp/local.points"
mkdir "$tmp/local"
while read -r a b job; do curl -s "$URL/v1/jobs/$job/result" | mask >"$tmp/local/$a,$b"; done <"$tmp/local.points"
stop_daemon
check "the local sweep has 20 points" [ "$(wc -l <"$tmp/local.points")" -eq 20 ]

# 2. The same sweep through Slurm, the daemon killed and started again in the middle.
SDB=$tmp/slurm.db
SARGS=(--executor slurm --slurm-poll 1 --slurm-batch-seconds 2.5 --slurm-threads 1
       --slurm-partition rgtest --slurm-option --comment=roughgas-test)
start_daemon "$SDB" "$tmp/slurm.log" "${SARGS[@]}"
PREFIX=$(sed -n 's/.*job names \(rg-[0-9a-f]*-\).*/\1/p' "$tmp/slurm.log" | head -1)
check "the daemon names its Slurm jobs" [ -n "$PREFIX" ]
SID=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/sweeps" -d "$SWEEP" | jq -r .id)
mid=0
for _ in $(seq 1500); do
  done_=$(curl -s "$URL/v1/sweeps/$SID" | jq -r .done)
  if [ "${done_:-0}" -ge 2 ]; then mid=$done_; break; fi
  sleep 0.2
done
check "the sweep got going in Slurm (some points done, others in flight: $mid done)" [ "$mid" -ge 2 -a "$mid" -lt 20 ]
kill -9 "$DPID"; wait "$DPID" 2>/dev/null; DPID=
inflight=$(q "SELECT count(*) FROM jobs WHERE state='running'")
echo "test_slurm: daemon killed with $mid points done, $inflight in flight"
check "jobs were in flight when the daemon died ($inflight)" [ "$inflight" -gt 0 ]
subs_before=$(q "SELECT count(*) FROM slurm_submissions")
# As if it had died inside sbatch, before storing the answer: found again by its job name.
sweep_slurm_id=$(q "SELECT slurm_job_id FROM slurm_submissions WHERE id=1")
q "UPDATE slurm_submissions SET slurm_job_id=NULL WHERE id=1"
sleep 3 # tasks go on meanwhile, leaving results in the spool
start_daemon "$SDB" "$tmp/slurm.log" "${SARGS[@]}"
check "the restarted daemon re-attaches to the jobs in flight" grep -q "re-attached" "$tmp/slurm.log"
for _ in $(seq 100); do grep -q "found in Slurm as job" "$tmp/slurm.log" && break; sleep 0.1; done
check "a submission whose sbatch answer was lost is found by its name (Slurm job $sweep_slurm_id)" \
  grep -q "submission ${PREFIX}1 found in Slurm as job $sweep_slurm_id\$" "$tmp/slurm.log"
check "the Slurm sweep finishes after the restart" wait_sweep "$SID" 600
curl -s "$URL/v1/sweeps/$SID" >"$tmp/slurm.sweep"
check "every Slurm point succeeded" [ "$(jq '[.points[] | select(.state == "succeeded")] | length' "$tmp/slurm.sweep")" -eq 20 ]
check "every point took one attempt (nothing run again)" \
  [ "$(q "SELECT count(*) FROM jobs WHERE attempts != 1")" -eq 0 ]
check "nothing was submitted after the restart (the sweep's $subs_before submission(s) only)" \
  [ "$(q "SELECT count(*) FROM slurm_submissions")" -eq "$subs_before" ]
# Each job ran in exactly one task: the task scripts' lines "roughgas-task: job ID.ATTEMPT …".
cat "$SDB.slurm"/log/*.out >"$tmp/tasks.log" 2>/dev/null
runs=$(grep -c '^roughgas-task: job ' "$tmp/tasks.log")
uniq_runs=$(grep '^roughgas-task: job ' "$tmp/tasks.log" | awk '{print $3}' | cut -d. -f1 | sort -u | wc -l)
check "20 runs in the Slurm tasks, one per job (got $runs runs of $uniq_runs jobs)" [ "$runs" -eq 20 -a "$uniq_runs" -eq 20 ]
check "the points were batched into array tasks (fewer tasks than points)" \
  [ "$(q "SELECT count(DISTINCT submission || '_' || array_index) FROM slurm_jobs")" -lt 20 ]
# The request: 1 CPU (--slurm-threads), 256 MB + twice particles x replicas x 57 B and the
# samples (257 MB), the operator's --slurm-option passed through.
req=$(q "SELECT tasks || ' ' || cpus || ' ' || mem_mb FROM slurm_submissions WHERE id=1")
check "the sweep's array: 10 tasks of 1 CPU and 257 MB (got $req)" [ "$req" = "10 1 257" ]
comment=$(squeue --me --noheader --states=all --format=%k -j "$(q "SELECT slurm_job_id FROM slurm_submissions WHERE id=1")" | sort -u)
check "the --slurm-option reached sbatch (comment '$comment')" [ "$comment" = roughgas-test ]
same=0
while read -r a b job; do
  curl -s "$URL/v1/jobs/$job/result" | mask >"$tmp/slurm.result"
  if cmp -s "$tmp/local/$a,$b" "$tmp/slurm.result"; then same=$((same + 1)); else
    echo "  differs at alpha $a beta $b: $(cmp "$tmp/local/$a,$b" "$tmp/slurm.result")" >&2; fi
done < <(jq -r '.points[] | "\(.alpha) \(.beta) \(.job)"' "$tmp/slurm.sweep")
check "the 20 Slurm results are byte for byte the local ones but for the timings ($same equal)" [ "$same" -eq 20 ]
check "the stored rows came with them (curves of 20 jobs)" \
  [ "$(q "SELECT count(DISTINCT job_id) FROM curves")" -eq 20 ]

# A job long enough to be caught running in Slurm (it is cancelled long before its end).
long_job() { printf '{"kind":"dsmc","alpha":0.9,"beta":0.2,"particles":20000,"replicas":1,"collisions":20000,"seed":%d%s}' "$1" "${2:-}"; }
# wait_slurm_running JOB: 0 once its task is RUNNING in Slurm (as the daemon saw it).
wait_slurm_running() {
  for _ in $(seq 300); do
    [ "$(q "SELECT slurm_state FROM slurm_jobs WHERE job_id=$1")" = RUNNING ] && return 0
    sleep 0.2
  done
  return 1
}
wait_state() { # JOB STATE SECONDS
  for _ in $(seq $(($3 * 5))); do
    [ "$(curl -s "$URL/v1/jobs/$1" | jq -r .state)" = "$2" ] && return 0
    sleep 0.2
  done
  return 1
}
task_of() { q "SELECT b.slurm_job_id || '_' || s.array_index FROM slurm_jobs s JOIN slurm_submissions b ON b.id=s.submission WHERE s.job_id=$1"; }

# 3. A cancel reaches scancel.
CJ=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d "$(long_job 101)" | jq -r .id)
check "the long job runs in Slurm" wait_slurm_running "$CJ"
# Its progress comes back from the node through the spool (the runner's progress file), with an
# ETA once a second of progress is measured, as for a local job.
has_eta() { curl -s "$URL/v1/jobs/$1" | jq -e '.state == "running" and .progress > 0 and (.eta_seconds | type) == "number"' >/dev/null; }
for _ in $(seq 300); do has_eta "$CJ" && break; sleep 0.2; done
pe=$(curl -s "$URL/v1/jobs/$CJ" | jq -c '{progress, eta_seconds}')
check "the job running in Slurm shows its progress and an ETA ($pe)" has_eta "$CJ"
ctask=$(task_of "$CJ")
code=$(curl -s -o /dev/null -w '%{http_code}' -X DELETE "$URL/v1/jobs/$CJ")
check "DELETE of a job running in Slurm answers 202 (got $code)" [ "$code" = 202 ]
check "the cancelled job ends cancelled" wait_state "$CJ" cancelled 60
check "the daemon sent scancel $ctask" grep -q "scancel $ctask (status 0" "$tmp/slurm.log"
cst=$(squeue --me --noheader --array --states=all --format='%F_%K %T' | awk -v t="$ctask" '$1 == t {print $2}')
check "Slurm shows the task $ctask CANCELLED (got '$cst')" [ "$cst" = CANCELLED ]
cj=$(curl -s "$URL/v1/jobs/$CJ" | jq -c .slurm)
check "GET /v1/jobs/$CJ shows its Slurm task and state ($cj)" \
  [ "$(printf '%s' "$cj" | jq -r '"\(.job_id)_\(.array_index) \(.attempt) \(.state)"')" = "$ctask 1 CANCELLED" ]

# 3b. A job's own threads is its CPU request (at most one per replica), over --slurm-threads.
TJ=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d '{"kind":"dsmc","alpha":0.9,"beta":0.2,"particles":20000,"replicas":2,"threads":2,"collisions":20000,"seed":150}' | jq -r .id)
check "the two-thread job runs in Slurm" wait_slurm_running "$TJ"
req=$(q "SELECT b.cpus FROM slurm_jobs s JOIN slurm_submissions b ON b.id=s.submission WHERE s.job_id=$TJ")
check "its request is its own threads: 2 CPUs (got $req)" [ "$req" = 2 ]
curl -s -o /dev/null -X DELETE "$URL/v1/jobs/$TJ"
check "... and it is cancelled" wait_state "$TJ" cancelled 60

# 4. A Slurm task killed from outside: the job is retried, its attempt counted.
# (its own max_seconds is the time limit, 600 s + 120 s = 12 min; one replica: 1 CPU)
KJ=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d "$(long_job 202 ',"max_seconds":600')" | jq -r .id)
check "the second long job runs in Slurm" wait_slurm_running "$KJ"
req=$(q "SELECT b.cpus || ' ' || b.time_minutes FROM slurm_jobs s JOIN slurm_submissions b ON b.id=s.submission WHERE s.job_id=$KJ")
check "its request follows its max_seconds: 1 CPU, 12 min (got $req)" [ "$req" = "1 12" ]
ktask=$(task_of "$KJ")
scancel "$ktask"
requeued=0
for _ in $(seq 300); do
  a=$(q "SELECT attempts FROM jobs WHERE id=$KJ")
  t=$(task_of "$KJ")
  if [ "${a:-0}" -ge 2 ] && [ "$t" != "$ktask" ]; then requeued=1; break; fi
  sleep 0.2
done
check "the killed job was submitted again as attempt 2 (attempts ${a:-?}, task $ktask -> $t)" [ "$requeued" = 1 ]
check "the log says why" grep -q "job $KJ running -> queued (its Slurm task $ktask was cancelled outside roughgas" "$tmp/slurm.log"
# 5. The processes of its task killed on the node (kill -9, as the OOM killer or a node that
# dies would): the task FAILS, the job is retried, and past RG_MAX_ATTEMPTS (3) it fails.
# kill_task JOB: kill -9 of every process of the job's current task, from scontrol listpids.
kill_task() {
  local t=$(task_of "$1") pids
  for _ in $(seq 50); do
    pids=$(scontrol listpids "${t%_*}" 2>/dev/null | awk 'NR > 1 && $1 ~ /^[0-9]+$/ {print $1}')
    [ -n "$pids" ] && break
    sleep 0.2
  done
  [ -n "$pids" ] && kill -9 $pids
}
check "the killed job runs again in Slurm (attempt 2)" wait_slurm_running "$KJ"
check "its processes on the node can be found and killed" kill_task "$KJ"
for _ in $(seq 300); do [ "$(q "SELECT attempts FROM jobs WHERE id=$KJ")" -ge 3 ] && break; sleep 0.2; done
check "after its task FAILED the job was retried as attempt 3" [ "$(q "SELECT attempts FROM jobs WHERE id=$KJ")" -eq 3 ]
check "the log says the task ended FAILED" grep -q "job $KJ running -> queued (its Slurm task .* ended FAILED" "$tmp/slurm.log"
check "attempt 3 runs in Slurm" wait_slurm_running "$KJ"
check "its processes are killed again" kill_task "$KJ"
check "after its third attempt the job fails" wait_state "$KJ" failed 60
msg=$(curl -s "$URL/v1/jobs/$KJ" | jq -r .error.message)
check "its error says why ($msg)" grep -q "ended FAILED without its result, in each of its 3 attempts" <<<"$msg"

# 6. A task that vanishes: slurmctld started again with its state cleared (-c) forgets the
# job, and slurmd kills the orphan. The job is retried (attempt counted) in a new submission.
VJ=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d "$(long_job 303)" | jq -r .id)
check "the third long job runs in Slurm" wait_slurm_running "$VJ"
vtask=$(task_of "$VJ")
kill "$CTLD"; wait "$CTLD" 2>/dev/null
slurmctld -D -c -i -f "$SLURM_CONF" >>"$tmp/slurm/log/slurmctld.out" 2>&1 &
CTLD=$!
PIDS+=($CTLD)
for _ in $(seq 300); do
  [ "$(q "SELECT attempts FROM jobs WHERE id=$VJ")" -ge 2 ] && break
  sleep 0.2
done
check "the job whose task vanished was retried as attempt 2" [ "$(q "SELECT attempts FROM jobs WHERE id=$VJ")" -eq 2 ]
check "the log says its task $vtask vanished" grep -q "job $VJ running -> queued (its Slurm task $vtask vanished" "$tmp/slurm.log"
check "it runs again in the new Slurm" wait_slurm_running "$VJ"
curl -s -o /dev/null -X DELETE "$URL/v1/jobs/$VJ"
check "and can be cancelled there" wait_state "$VJ" cancelled 60

# 7. Results are checked before they are trusted. A worker (the --slurm-worker the task script
# calls) that tampers with its output by the job's seed: another engine version, other
# parameters, no nonce, another run's nonce, a truncated file; each job fails naming why,
# nothing is stored, the file is kept in rejected/; an untouched job through the same worker is
# stored. Its `version` answers another engine: logged loudly on the head node and the node.
stop_daemon
FAKE=$tmp/fake-roughgas
cat >"$FAKE" <<EOF
#!/bin/sh
# A tampering worker (test_slurm.sh, section 7).
if [ "\$1" = version ]; then "$R" version | sed 's/"dsmc-[0-9]*"/"dsmc-0"/'; exit 0; fi
in=\$(cat)
case \$(printf '%s' "\$in" | jq -r .seed) in
  901) printf '%s' "\$in" | "$R" "\$@" | sed 's/"engine_version":"dsmc-[0-9]*"/"engine_version":"dsmc-4"/' ;;
  902) printf '%s' "\$in" | "$R" "\$@" | jq -c '.params.alpha = 0.5' ;;
  903) printf '%s' "\$in" | "$R" "\$@" | jq -c 'del(.executor_nonce)' ;;
  906) printf '%s' "\$in" | "$R" "\$@" | jq -c '.executor_nonce = "0123456789abcdef0123456789abcdef"' ;;
  904) printf '%s' "\$in" | "$R" "\$@" | head -c 300 ;;
  *) printf '%s' "\$in" | exec "$R" "\$@" ;;
esac
EOF
chmod 700 "$FAKE"
start_daemon "$SDB" "$tmp/slurm.log" "${SARGS[@]}" --slurm-worker "$FAKE"
check "the head node's worker version mismatch is logged loudly" \
  grep -q "VERSION MISMATCH: the worker on the head node is roughgas .* engines .*dsmc-0" "$tmp/slurm.log"
small() { printf '{"kind":"dsmc","alpha":0.9,"beta":0.2,"particles":2000,"replicas":1,"collisions":20,"seed":%d}' "$1"; }
declare -A TJOB
for seed in 901 902 903 904 905 906; do
  TJOB[$seed]=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d "$(small $seed)" | jq -r .id)
done
check "the untouched job through the tampering worker succeeds" wait_state "${TJOB[905]}" succeeded 120
check "... and its result is stored" [ "$(q "SELECT count(*) FROM results WHERE job_id=${TJOB[905]}")" -eq 1 ]
expect_rejected() { # SEED WHY
  local j=${TJOB[$1]} msg
  wait_state "$j" failed 60 || { echo "  job $j is $(curl -s "$URL/v1/jobs/$j" | jq -r .state)" >&2; return 1; }
  msg=$(curl -s "$URL/v1/jobs/$j" | jq -r .error.message)
  echo "  job $j: $msg"
  grep -qF -- "$2" <<<"$msg" && [ "$(q "SELECT count(*) FROM results WHERE job_id=$j")" -eq 0 ] &&
    [ -s "$SDB.slurm/rejected/$j.1.json" ]
}
check "another engine version is rejected, named, kept aside" expect_rejected 901 "the node's engine is dsmc-4, this daemon's is dsmc-5"
check "other parameters are rejected, named, kept aside" expect_rejected 902 "parameters differ: alpha is 0.5 in the node's document"
check "a document without the nonce is rejected, kept aside" expect_rejected 903 "not this job's result"
check "a truncated document is rejected, kept aside" expect_rejected 904 "not complete JSON"
check "a document of another run (a stale or foreign file) is rejected, kept aside" expect_rejected 906 "not this job's result (it carries another run's nonce)"
for _ in $(seq 50); do grep -q "VERSION MISMATCH: the worker on node" "$tmp/slurm.log" && break; sleep 0.2; done
check "the node's worker version mismatch is logged loudly" grep -q "VERSION MISMATCH: the worker on node" "$tmp/slurm.log"
# The spool is private to the daemon's user: 0700 directories, 0600 files.
modes=$(stat -c %a "$SDB.slurm" "$SDB.slurm/in" "$SDB.slurm/out" "$SDB.slurm/rejected" "$SDB.slurm/sub/1/0" "$SDB.slurm/rejected/${TJOB[901]}.1.json" | tr '\n' ' ')
check "the spool is private: 0700 directories, 0600 files (got $modes)" [ "$modes" = "700 700 700 700 600 600 " ]

# 8. Checkpoints through the spool: a job whose task is killed on the node (kill -9, after its
# runner saved a checkpoint in spool/ckpt/) is retried and resumes from that checkpoint, and its
# document equals an uninterrupted run's (roughgas run --local) but for the timings.
stop_daemon
start_daemon "$SDB" "$tmp/slurm.log" "${SARGS[@]}" --checkpoint-seconds 0.5
CKJOB='{"kind":"dsmc","alpha":0.9,"beta":0.2,"particles":20000,"replicas":1,"collisions":400,"seed":404}'
PJ=$(curl -s -X POST -H "Content-Type: application/json" "$URL/v1/jobs" -d "$CKJOB" | jq -r .id)
check "the checkpointed job runs in Slurm" wait_slurm_running "$PJ"
ck=$SDB.slurm/ckpt/$PJ.ckpt
for _ in $(seq 600); do [ -s "$ck" ] && break; sleep 0.1; done
check "its runner saved a checkpoint in the spool ($ck)" [ -s "$ck" ]
# (the kill comes in the middle of the run, a few saves later)
for _ in $(seq 600); do
  pk=$(curl -s "$URL/v1/jobs/$PJ" | jq -r .progress)
  awk -v p="$pk" 'BEGIN {exit !(p >= 0.2)}' && break
  sleep 0.1
done
check "its processes on the node are killed at progress $pk" kill_task "$PJ"
echo "test_slurm: checkpointed job $PJ killed on the node at progress $pk"
check "the killed job ends succeeded" wait_state "$PJ" succeeded 300
check "... after a second attempt" [ "$(q "SELECT attempts FROM jobs WHERE id=$PJ")" -eq 2 ]
cat "$SDB.slurm"/log/*.out >"$tmp/tasks.log" 2>/dev/null
check "the second attempt resumed from the spool's checkpoint" grep -q "resuming from the checkpoint $ck" "$tmp/tasks.log"
check "the checkpoint is removed once the job is stored" not test -e "$ck"
mask3() { mask | sed -E 's/"threads_used":[^,}]*/"threads_used":"-"/g' | tr -d '\n'; }
printf '%s' "$CKJOB" | jq -c '.threads = 1' | "$R" run --local - 2>/dev/null | mask3 >"$tmp/ck.local"
curl -s "$URL/v1/jobs/$PJ/result" | mask3 >"$tmp/ck.slurm"
check "the resumed job's document equals an uninterrupted run's but for the timings" cmp -s "$tmp/ck.local" "$tmp/ck.slurm"

stop_daemon
# (under ASan/UBSan/TSan builds: no report from the daemon or from the runs in the tasks)
cat "$SDB.slurm"/log/*.out >"$tmp/tasks.log" 2>/dev/null
check "no sanitizer report in the daemon's or the tasks' logs" \
  not grep -qE "ERROR: (Address|Leak)Sanitizer|runtime error:|WARNING: ThreadSanitizer" "$tmp/slurm.log" "$tmp/local.log" "$tmp/tasks.log"
if [ "$failed" -ne 0 ]; then
  echo "--- daemon log (tail)" >&2; tail -40 "$tmp/slurm.log" >&2
fi
rg_test_done test_slurm
