#!/usr/bin/env bash
# deploy/slurm/dehp.sbatch on a Slurm cluster of four nodes (issue 16, item 5): slurmctld
# and four slurmd daemons, each in its own network namespace with its own address on one
# bridge, each a separate NodeName (slurmd -N). The job takes three nodes: the learner on
# the first, one actor on each of the others, so every transition crosses the bridge.
# Then one actor node dies: its slurmd and every process in its namespace get SIGKILL.
# Checks: the learner and the actors run on three different nodes; after the node
# failure Slurm requeues the job (--requeue), which runs again on the nodes left (the
# spare one among them), and the learner resumes from its checkpoint; training continues
# to the end; and nothing is double-counted: metrics.jsonl has each version once, in
# order, with env steps that only grow, and the iterations the killed job had learned
# after its last checkpoint are not in it twice.
# Skips (exit 0, "SKIPPED: ...") without root, slurm/munge or network namespaces.
#
#   slurm_multinode_test.sh DEHP DEHP_LEARNER DEHP_ACTOR     (from the repository root)
set -euo pipefail
dehp=$1 learner=$2 actor=$3
skip() { echo "SKIPPED: $*"; exit 0; }
[[ $(id -u) -eq 0 ]] || skip "needs root (network namespaces, slurmd, munged)"
for b in munged slurmctld slurmd sbatch squeue scontrol scancel srun ip nsenter; do
  command -v "$b" > /dev/null 2>&1 || skip "$b not installed (tools/setup.sh installs slurm-wlm munge iproute2)"
done
id munge > /dev/null 2>&1 || skip "no munge user (package munge not set up)"

tag=$$
nodes=(n1 n2 n3 n4)
net=10.215.$((tag % 200 + 10))
ns_sw=dehp-ssw-$tag ns_ctl=dehp-sctl-$tag
work=$(mktemp -d /tmp/dehp-slurm-mn.XXXXXX)
chmod 755 "$work"
export SLURM_CONF=$work/etc/slurm.conf
namespaces=()
daemon_pidfiles=()
ns_of() { echo "dehp-s$1-$tag"; }
# nsenter --net enters only the network namespace: `ip netns exec` would also remount
# /sys without the cgroup file system, which slurmd's cgroup plugin insists on.
in_ns() { local n=$1; shift; nsenter --net="/run/netns/$n" "$@"; }
in_ctl() { in_ns "$ns_ctl" "$@"; }
cleanup() {
  if [[ -s $SLURM_CONF ]]; then in_ctl scancel --quiet --user=root 2> /dev/null || true; fi
  for f in "${daemon_pidfiles[@]}"; do [[ -s $f ]] && kill "$(< "$f")" 2> /dev/null || true; done
  sleep 1
  for n in "${namespaces[@]}"; do
    for p in $(ip netns pids "$n" 2> /dev/null); do kill -9 "$p" 2> /dev/null || true; done
  done
  for f in "${daemon_pidfiles[@]}"; do [[ -s $f ]] && kill -9 "$(< "$f")" 2> /dev/null || true; done
  for n in "${namespaces[@]}"; do ip netns del "$n" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  in_ctl scontrol show job 2> /dev/null | grep -E 'JobId|JobState|Reason|Restarts|NodeList' || true
  in_ctl sinfo -N 2> /dev/null || true
  for f in "$work"/log/*.log "$work"/run/logs/*.log "$work"/*.out; do
    [[ -e $f ]] && { echo "== $f"; tail -n 25 "$f"; }
  done
  exit 1
}
source "$(dirname "$0")/lib.sh"  # wait_for

# --- the network: a bridge in a switch namespace; slurmctld at .1, node k at .1k --
if ! err=$(ip netns add "$ns_sw" 2>&1); then
  skip "cannot create network namespaces ($(echo "$err" | head -n 1))"
fi
namespaces+=("$ns_sw")
# namespaces and daemons an earlier, killed run left behind (its pid is gone)
for n in $(ip netns list | sed -n 's/^\(dehp-s[a-z0-9]*-[0-9][0-9]*\)\( .*\)\?$/\1/p'); do
  kill -0 "${n##*-}" 2> /dev/null && continue
  for p in $(ip netns pids "$n" 2> /dev/null); do kill -9 "$p" 2> /dev/null || true; done
  ip netns del "$n" 2> /dev/null || true
done
ip -n "$ns_sw" link add br0 type bridge || fail "cannot create a bridge"
ip -n "$ns_sw" link set br0 up
attach() {  # attach NAMESPACE ADDRESS PORTNAME
  ip netns add "$1" || fail "ip netns add $1"
  namespaces+=("$1")
  ip link add eth0 netns "$1" type veth peer name "$3" netns "$ns_sw" || fail "veth for $1"
  ip -n "$ns_sw" link set "$3" master br0 up
  ip -n "$1" addr add "$2/24" dev eth0
  ip -n "$1" link set eth0 up
  ip -n "$1" link set lo up
}
attach "$ns_ctl" "$net.1" p-ctl
k=0
for n in "${nodes[@]}"; do
  k=$((k + 1))
  attach "$(ns_of "$n")" "$net.1$k" "p-$n"
done

# --- munge: its own daemon, key and socket (lib.sh) ---
mkdir -p "$work"/etc "$work"/log "$work"/state "$work"/spool
start_munge "$work"

# --- slurm: four nodes of 2 CPUs, each its own NodeName and NodeAddr --------------
node_lines=""
k=0
for n in "${nodes[@]}"; do
  k=$((k + 1))
  node_lines+="NodeName=$n NodeAddr=$net.1$k NodeHostname=$n CPUs=2 State=UNKNOWN"$'\n'
  mkdir -p "$work/spool/$n"
done
cat > "$SLURM_CONF" << CONF
ClusterName=dehpmn
SlurmctldHost=$(hostname -s)($net.1)
SlurmctldPort=6817
SlurmdPort=6818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$munge_sock,cred_expire=10
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool/%n
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd-%n.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd-%n.log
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
KillWait=30
# a node that stops answering is DOWN after 10 s; its job is requeued
SlurmdTimeout=10
SlurmctldTimeout=10
MessageTimeout=5
$node_lines
PartitionName=debug Nodes=$(IFS=,; echo "${nodes[*]}") Default=YES MaxTime=INFINITE State=UP
CONF
daemon_pidfiles+=("$work/slurmctld.pid")
in_ctl slurmctld -f "$SLURM_CONF" -i || fail "slurmctld did not start"
for n in "${nodes[@]}"; do
  daemon_pidfiles+=("$work/slurmd-$n.pid")
  in_ns "$(ns_of "$n")" slurmd -f "$SLURM_CONF" -N "$n" || fail "slurmd $n did not start"
done
all_idle() { [[ $(in_ctl sinfo -h -N -o '%N %t' | grep -c ' idle$') -eq ${#nodes[@]} ]]; }
wait_for 60 all_idle || fail "nodes never all became idle: $(in_ctl sinfo -N 2>&1)"
echo "cluster up: slurmctld at $net.1, nodes ${nodes[*]} at $net.11-$net.1${#nodes[@]}"

# --- a tiny base policy and a run long enough to kill a node in ----------------
make_tiny_policy "$work" || fail "no test policy"
iterations=40
sed "s/^iterations: .*/iterations: $iterations/" tests/data/point_insert_tiny_train.textproto \
  > "$work/train.textproto"
run=$work/run
job=$(in_ctl sbatch --parsable --nodes=3 --ntasks-per-node=1 --cpus-per-task=2 \
  --output="$work/dehp-%j.out" \
  --export=ALL,DEHP_RUN_DIR="$run",DEHP_POLICY="$work/policy.ckpt",DEHP_CONFIG="$work/train.textproto",DEHP_ACTORS=2,DEHP_ACTOR_THREADS=1,DEHP_LEARNER_BIN="$learner",DEHP_ACTOR_BIN="$actor" \
  deploy/slurm/dehp.sbatch) || fail "sbatch failed"
echo "submitted job $job"
# status from the controller's namespace, across the bridge
st() { in_ctl "$dehp" status --learner="$(< "$run/learner.addr")" --token_file="$run/token"; }
field() { sed -n "s/^$1: //p"; }
version_at_least() { local v; v=$(st | field version) && [[ -n $v && $v -ge $1 ]]; }
wait_for 90 test -s "$run/learner.addr" || fail "learner.addr never written"
wait_for 120 version_at_least 4 || fail "version did not reach 4"
st | tee "$work/status1.txt"

# where each step runs: learner and the two actors on three different nodes
in_ctl squeue -s -h -j "$job" -o '%j %N' | tee "$work/steps.txt"
learner_node=$(awk '$1 == "dehp-learner" { print $2 }' "$work/steps.txt")
actor_nodes=$(awk '$1 ~ /^dehp-actor-/ { print $2 }' "$work/steps.txt" | sort)
[[ -n $learner_node && $(echo "$actor_nodes" | wc -l) -eq 2 ]] || fail "want 1 learner and 2 actor steps"
[[ $(printf '%s\n' "$learner_node" $actor_nodes | sort -u | wc -l) -eq 3 ]] ||
  fail "learner ($learner_node) and actors ($actor_nodes) are not on three nodes"
learner_addr=$(in_ctl scontrol show node "$learner_node" -o | sed -n 's/.* NodeAddr=\([^ ]*\).*/\1/p')
[[ $(cut -d: -f1 "$run/learner.addr") == "$learner_addr" ]] ||
  fail "learner.addr $(< "$run/learner.addr") is not on $learner_node's NodeAddr $learner_addr"
# the actors reach the learner from their own node addresses
for a in a0 a1; do
  grep -q "^actor $a: " "$work/status1.txt" || fail "actor $a missing from status"
  if grep -q "^actor $a: .*address " "$work/status1.txt"; then
    grep -q "^actor $a: .*address ipv4:$net\.1[0-9]:" "$work/status1.txt" ||
      fail "actor $a is not reaching the learner from a node address"
  fi
done

# --- one actor node dies: its slurmd and everything in its namespace, SIGKILL ----
victim=$(echo "$actor_nodes" | head -n 1)
v_before=$(st | field version)
echo "killing node $victim (slurmd and its processes) at version $v_before"
for p in $(ip netns pids "$(ns_of "$victim")"); do kill -9 "$p" 2> /dev/null || true; done
node_down() { in_ctl sinfo -h -N -n "$victim" -o %t | grep -qE '^down'; }
wait_for 60 node_down || fail "slurmctld did not mark $victim down"
restart_count() { in_ctl scontrol show job "$job" | sed -n 's/.*Restarts=\([0-9]*\).*/\1/p'; }
job_state() { in_ctl squeue -h -j "$job" -o %T 2> /dev/null; }
requeued() { [[ $(restart_count) -ge 1 && $(job_state) == RUNNING ]]; }
wait_for 120 requeued || fail "job was not requeued after the node failure ($(job_state))"
nodes_now=$(in_ctl squeue -h -j "$job" -o %N)
echo "requeued job $job runs on $nodes_now (Restarts=$(restart_count))"
log1=$run/logs/learner-$job-r1.log
wait_for 60 grep -q "listening on .*port" "$log1" || fail "requeued learner did not start"
resumed=$(sed -n 's/^.*dehp-learner: resumed from .* at version \([0-9]*\)$/\1/p' "$log1")
[[ -n $resumed && $resumed -ge 1 ]] || fail "requeued learner did not resume from a checkpoint"
echo "resumed at version $resumed (the killed job had reached at least $v_before)"
job_gone() { [[ -z $(job_state) ]]; }
wait_for 240 job_gone || fail "the requeued job did not finish"
grep -q "dehp-learner: stopped at version $iterations$" "$log1" || fail "the run did not finish"

# --- nothing double-counted --------------------------------------------------------
/usr/bin/python3 - "$run/metrics.jsonl" "$iterations" << 'PY' || fail "metrics.jsonl double-counts"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
it = [r["version"] for r in rows if "version" in r]
steps = [r["env_steps"] for r in rows if "env_steps" in r]
assert len(it) == len(set(it)), f"a version appears twice: {sorted(v for v in set(it) if it.count(v) > 1)}"
assert it == sorted(it), "versions out of order"
assert it[-1] == int(sys.argv[2]), f"last version {it[-1]}"
assert all(b >= a for a, b in zip(steps, steps[1:])), "env steps went down"
print(f"metrics.jsonl: {len(it)} rows, versions {it[0]}..{it[-1]} once each, env steps {steps[0]}..{steps[-1]} rising")
PY
echo "slurm multi-node test passed: learner on $learner_node, actors on $(echo $actor_nodes), $victim killed at v$v_before, requeued on $nodes_now, resumed at v$resumed, finished at v$iterations"
