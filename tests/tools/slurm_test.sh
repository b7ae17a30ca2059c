#!/usr/bin/env bash
# deploy/slurm/dehp.sbatch on a real one-node Slurm cluster that this test
# starts itself (munged + slurmctld + slurmd, all state under a temp dir, own
# ports and munge socket, so a system Slurm or munge is left alone).
# Checks: the job runs a learner step and two actor steps and trains
# (`dehp status` shows the version rising and both actors); `scontrol
# requeue` restarts the job, which resumes from the newest checkpoint; the
# time-limit warning (USR1 to the batch shell) makes the job drain and
# requeue itself; scancel drains the learner (final checkpoint); a resubmission with the same
# run dir resumes at that version and trains to the end, exiting 0.
# Skips (exit 0, "SKIPPED: ...") without root or without slurm/munge.
#
#   slurm_test.sh DEHP DEHP_LEARNER DEHP_ACTOR     (from the repository root)
set -euo pipefail
dehp=$1 learner=$2 actor=$3
skip() { echo "SKIPPED: $*"; exit 0; }
[[ $(id -u) -eq 0 ]] || skip "needs root to run slurmd/slurmctld and munged as user munge"
for b in munged slurmctld slurmd sbatch squeue scontrol scancel srun; do
  command -v "$b" > /dev/null 2>&1 || skip "$b not installed (tools/setup.sh installs slurm-wlm munge)"
done
id munge > /dev/null 2>&1 || skip "no munge user (package munge not set up)"

work=$(mktemp -d /tmp/dehp-slurm.XXXXXX)
chmod 755 "$work"
export SLURM_CONF=$work/etc/slurm.conf
daemon_pidfiles=()
cleanup() {
  # scancel first so slurmd does not leave job processes behind
  if [[ -s $work/etc/slurm.conf ]]; then scancel --quiet --user=root 2> /dev/null || true; fi
  for f in "${daemon_pidfiles[@]}"; do
    [[ -s $f ]] && kill "$(< "$f")" 2> /dev/null || true
  done
  sleep 1
  for f in "${daemon_pidfiles[@]}"; do
    [[ -s $f ]] && kill -9 "$(< "$f")" 2> /dev/null || true
  done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  scontrol show job 2> /dev/null | grep -E 'JobId|JobState|Reason|Restarts|BeginTime' || true
  for f in "$work"/log/*.log "$work"/run/logs/*.log "$work"/*.out; do
    [[ -e $f ]] && { echo "== $f"; tail -n 25 "$f"; }
  done
  exit 1
}
source "$(dirname "$0")/lib.sh"  # wait_for, free_port

# --- munge: its own daemon, key and socket (lib.sh) ---
mkdir -p "$work"/etc "$work"/log "$work"/state "$work"/spool
start_munge "$work"

# --- slurm: one node named like this host, 2 CPUs, no cgroups ------------
host=$(hostname -s)
mkdir -p "$work/spool/$host"
cat > "$SLURM_CONF" << CONF
ClusterName=dehptest
SlurmctldHost=$host
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# A requeued job is held back cred_expire + 1 s (default 120 s) so that its
# old, revoked job credential has expired on the node; 10 s keeps the test short.
AuthInfo=socket=$munge_sock,cred_expire=10
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool/%n
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
# time for the learner to finish its iteration and checkpoint after SIGTERM
KillWait=30
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
daemon_pidfiles+=("$work/slurmctld.pid" "$work/slurmd.pid")
slurmctld -f "$SLURM_CONF" -i || fail "slurmctld did not start"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start"
node_idle() { sinfo -h -N -o %t | grep -qx idle; }
wait_for 30 node_idle || fail "node never became idle: $(sinfo -N 2>&1)"

# --- a tiny base policy and a run long enough to interrupt twice ---------
"$dehp" collect --task=point_insert --episodes=20 --out="$work/demos.h5" > /dev/null
"$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/demos.h5" --out="$work/policy.ckpt" --threads=1 > /dev/null
iterations=30
sed "s/^iterations: .*/iterations: $iterations/" tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
run=$work/run

submit() {
  # the job's environment (exported by sbatch) points at the binaries under test
  sbatch --parsable --ntasks=2 --output="$work/dehp-%j.out" \
      --export=ALL,DEHP_RUN_DIR="$run",DEHP_POLICY="$work/policy.ckpt",DEHP_CONFIG="$work/train.textproto",DEHP_ACTORS=2,DEHP_OVERLAP=1,DEHP_ACTOR_THREADS=1,DEHP_LEARNER_BIN="$learner",DEHP_ACTOR_BIN="$actor" \
      deploy/slurm/dehp.sbatch
}
status_field() {
  "$dehp" status --learner="$(< "$run/learner.addr")" --token_file="$run/token" |
    sed -n "s/^$1: //p"
}
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }
job_state() { squeue -h -j "$1" -o %T 2> /dev/null; }
job_gone() { [[ -z $(job_state "$1") ]]; }
restart_count() { scontrol show job "$1" | sed -n 's/.*Restarts=\([0-9]*\).*/\1/p'; }

job=$(submit) || fail "sbatch failed"
echo "submitted job $job"
wait_for 60 test -s "$run/learner.addr" || fail "learner.addr never written"
wait_for 90 version_at_least 3 || fail "version did not reach 3"
"$dehp" status --learner="$(< "$run/learner.addr")" --token_file="$run/token" |
  tee "$work/status1.txt"
# the learner listens on the node's address, so calls without the token fail
if "$dehp" status --learner="$(< "$run/learner.addr")" > /dev/null 2>&1; then
  fail "status answered without the run's token"
fi
grep -q "^actor a0: " "$work/status1.txt" || fail "actor a0 missing from status"
grep -q "^actor a1: " "$work/status1.txt" || fail "actor a1 missing from status"
squeue -s -h -j "$job" -o '%i %j' | tee "$work/steps.txt"
[[ $(grep -c 'dehp-' "$work/steps.txt") -eq 3 ]] || fail "expected 1 learner + 2 actor steps"

# requeue (what preemption with PreemptMode=REQUEUE does): same job id, restarts, resumes
scontrol requeue "$job" || fail "scontrol requeue refused"
restarted() { [[ $(restart_count "$job") -ge 1 && -s $run/learner.addr && $(job_state "$job") == RUNNING ]]; }
wait_for 90 restarted || fail "job did not restart after requeue ($(job_state "$job"))"
log1=$run/logs/learner-$job-r1.log
wait_for 30 grep -q "listening on .*port" "$log1" || fail "requeued learner did not start"
grep -q "draining (SIGTERM)" "$run/logs/learner-$job-r0.log" || fail "requeue did not drain"
resumed=$(sed -n 's/^.*dehp-learner: resumed from .* at version \([0-9]*\)$/\1/p' "$log1")
[[ -n $resumed && $resumed -ge 3 ]] || fail "requeued learner did not resume from a checkpoint"
echo "requeued job $job resumed at version $resumed"
wait_for 60 version_at_least $((resumed + 1)) || fail "no training after the requeue"

# the time-limit warning (--signal=B:USR1@120), sent now: the batch script
# drains the learner and requeues its own job
scancel --batch --signal=USR1 "$job" || fail "could not signal the batch shell"
restarted_twice() { [[ $(restart_count "$job") -ge 2 && $(job_state "$job") == RUNNING ]]; }
wait_for 90 restarted_twice || fail "job did not requeue itself on USR1 ($(job_state "$job"))"
grep -q "time limit: draining the learner" "$work/dehp-$job.out" || fail "USR1 trap did not run"
grep -q "draining (SIGTERM)" "$log1" || fail "USR1 did not drain the learner"
log2=$run/logs/learner-$job-r2.log
wait_for 30 grep -q "listening on .*port" "$log2" || fail "self-requeued learner did not start"
resumed2=$(sed -n 's/^.*dehp-learner: resumed from .* at version \([0-9]*\)$/\1/p' "$log2")
[[ -n $resumed2 && $resumed2 -gt $resumed ]] || fail "self-requeued learner did not resume"
echo "self-requeued job $job (time-limit signal) resumed at version $resumed2"
wait_for 60 version_at_least $((resumed2 + 1)) || fail "no training after the self-requeue"

# scancel: the learner drains and checkpoints before Slurm kills the job
scancel "$job"
wait_for 60 job_gone "$job" || fail "job $job did not end after scancel"
grep -q "draining (SIGTERM)" "$log2" || fail "scancel did not drain the learner"
stopped=$(sed -n 's/^.*dehp-learner: stopped at version //p' "$log2")
[[ -n $stopped && $stopped -gt $resumed2 ]] || fail "no clean stop after scancel"
[[ -e $run/$(printf 'ckpt-%06d.ckpt' "$stopped") ]] || fail "no checkpoint for v$stopped"
echo "scancel drained job $job at version $stopped"

# a new job with the same run dir continues at that version and finishes
job2=$(submit) || fail "second sbatch failed"
echo "resubmitted as job $job2"
wait_for 90 job_gone "$job2" || fail "job $job2 did not finish"
log3=$run/logs/learner-$job2-r0.log
grep -q "resumed from .*ckpt-$(printf %06d "$stopped").ckpt at version $stopped" "$log3" ||
  fail "job $job2 did not resume at version $stopped"
grep -q "dehp-learner: stopped at version $iterations$" "$log3" || fail "job $job2 did not finish"
grep -q "learner exited with 0" "$work/dehp-$job2.out" || fail "job $job2 learner exit code"
for i in 0 1; do
  grep -q "training done at version $iterations" "$run/logs/actor-$i-$job2-r0.log" ||
    fail "actor $i of job $job2 did not finish"
done
[[ $(grep -c "\"version\": $iterations," "$run/metrics.jsonl") -eq 1 ]] || fail "metrics lack v$iterations"
tail -n 2 "$log3"
echo "slurm test passed"
