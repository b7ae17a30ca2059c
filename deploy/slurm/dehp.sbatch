#!/usr/bin/env bash
# DEHP on Slurm: one learner step and N actor steps inside one job allocation.
#
#   sbatch --nodes=3 --ntasks-per-node=8 --cpus-per-task=2 \
#       --export=ALL,DEHP_RUN_DIR=/shared/runs/pi1,DEHP_POLICY=/shared/policy.ckpt,DEHP_CONFIG=/shared/train.textproto \
#       deploy/slurm/dehp.sbatch
#
# Task 0 of the allocation is the learner, the other SLURM_NTASKS-1 tasks are
# actors (DEHP_ACTORS overrides). Everything the run writes goes to
# DEHP_RUN_DIR, which must be on a file system every node sees: checkpoints,
# metrics.jsonl, learner.addr (host:port for `dehp status`) and logs/.
# Preemption, scancel, `scontrol requeue` and the time limit all end in the
# same place: the learner drains on SIGTERM and writes a checkpoint, and the
# next start of this script (requeue or a new sbatch with the same
# DEHP_RUN_DIR) resumes from the newest valid checkpoint in DEHP_RUN_DIR.
#
# Settings (environment, exported by sbatch):
#   DEHP_RUN_DIR        shared run directory (required)
#   DEHP_POLICY         frozen base policy checkpoint, readable on every node (required)
#   DEHP_CONFIG         TrainConfig textproto (optional; learner defaults otherwise)
#   DEHP_TASK           task name or TaskConfig .textproto (default point_insert)
#   DEHP_ACTORS         actor steps (default SLURM_NTASKS - 1)
#   DEHP_ACTOR_THREADS  threads per actor (default SLURM_CPUS_PER_TASK, else 1)
#   DEHP_PORT           learner port (default 0: any free port, read back from learner.port)
#   DEHP_OVERLAP        1: steps share CPUs (srun --overlap); for allocations smaller
#                       than 1 + DEHP_ACTORS tasks, e.g. a one-node test cluster
#   DEHP_LEARNER_BIN / DEHP_ACTOR_BIN   binaries (default dehp-learner / dehp-actor on PATH)
#   DEHP_TOKEN_FILE     shared bearer token (default DEHP_RUN_DIR/token, made on first start
#                       with mode 600: only the job's user can read it on the shared disk)
#   DEHP_TLS_CERT / DEHP_TLS_KEY / DEHP_TLS_CA   optional TLS for the learner's port: its
#                       certificate and key, and the CA actors verify it with
#                       (deploy/README.md, Security, makes them with openssl)
#
# The learner listens on every interface of its node, so every call must carry
# the token; `dehp status --learner=$(cat DEHP_RUN_DIR/learner.addr)
# --token_file=DEHP_RUN_DIR/token` reads the status.
#
#SBATCH --job-name=dehp
#SBATCH --ntasks=3
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=dehp-%j.out
# 120 s before the time limit the batch shell gets SIGUSR1: it drains the
# learner and requeues the job, so a long run continues in the next slot.
#SBATCH --signal=B:USR1@120
set -euo pipefail

: "${DEHP_RUN_DIR:?set DEHP_RUN_DIR to a shared run directory}"
: "${DEHP_POLICY:?set DEHP_POLICY to the base policy checkpoint}"
task=${DEHP_TASK:-point_insert}
actors=${DEHP_ACTORS:-$((SLURM_NTASKS - 1))}
threads=${DEHP_ACTOR_THREADS:-${SLURM_CPUS_PER_TASK:-1}}
learner_bin=${DEHP_LEARNER_BIN:-dehp-learner}
actor_bin=${DEHP_ACTOR_BIN:-dehp-actor}
restart=${SLURM_RESTART_COUNT:-0}
run=$DEHP_RUN_DIR
logs=$run/logs
if ((actors < 1)); then
  echo "dehp.sbatch: need at least one actor task (SLURM_NTASKS=$SLURM_NTASKS)" >&2
  exit 2
fi
config_flag=()
[[ -n ${DEHP_CONFIG:-} ]] && config_flag=(--config="$DEHP_CONFIG")
token=${DEHP_TOKEN_FILE:-$run/token}
mkdir -p "$run"
if [[ ! -s $token ]]; then
  (umask 077 && head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$token.tmp" &&
    mv "$token.tmp" "$token")
fi
learner_auth=(--host=0.0.0.0 --token_file="$token")
actor_auth=(--token_file="$token")
if [[ -n ${DEHP_TLS_CERT:-} ]]; then
  learner_auth+=(--tls_cert="$DEHP_TLS_CERT" --tls_key="${DEHP_TLS_KEY:?DEHP_TLS_KEY too}")
  actor_auth+=(--tls_ca="${DEHP_TLS_CA:?DEHP_TLS_CA too}")
fi
step_flags=(--ntasks=1 --nodes=1 --kill-on-bad-exit=0)
if [[ ${DEHP_OVERLAP:-0} == 1 ]]; then step_flags+=(--overlap); else step_flags+=(--exact); fi
mkdir -p "$logs"
echo "dehp.sbatch: job $SLURM_JOB_ID restart $restart on $SLURM_JOB_NODELIST: 1 learner + $actors actors"

# The learner runs on the allocation's first node, so its host is known
# before it starts; the port comes back through learner.port. A learner.port
# left by an earlier start (requeue, resubmission) must not be mistaken for
# this one's.
learner_node=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
rm -f "$run/learner.port" "$run/learner.addr"
srun "${step_flags[@]}" --nodelist="$learner_node" --job-name=dehp-learner \
    --output="$logs/learner-$SLURM_JOB_ID-r$restart.log" \
    "$learner_bin" --port="${DEHP_PORT:-0}" --policy="$DEHP_POLICY" --task="$task" \
    "${config_flag[@]}" --out="$run" --actors="$actors" "${learner_auth[@]}" &
learner_pid=$!
actor_pids=()

# Drain first, then let Slurm (or the requeue) take the rest down: the
# learner finishes the iteration it is learning and checkpoints on SIGTERM;
# actors hold nothing that a restart needs (the learner drops what a dead
# actor half-sent). The signal goes to the learner step through scancel:
# SIGTERM to its srun would not be passed on, srun ends the step instead
# (the learner would be killed without a checkpoint).
drain() {
  echo "dehp.sbatch: $1: draining the learner"
  local step
  step=$(squeue -h -s -j "$SLURM_JOB_ID" -o '%i %j' | awk '$2 == "dehp-learner" { print $1 }')
  if [[ -n $step ]]; then
    scancel --quiet --signal=TERM "$step" || true
  fi
  wait "$learner_pid" 2> /dev/null || true
  for p in "${actor_pids[@]}"; do kill -TERM "$p" 2> /dev/null || true; done
}
# scancel / preemption: slurmd also signals every step itself; waiting here
# keeps the batch shell (and so the job) alive until the checkpoint is out,
# within the cluster's KillWait.
trap 'drain SIGTERM; exit 143' TERM
# Time limit approaching (--signal=B:USR1@120): drain, then requeue so the
# run continues; the next start resumes from the checkpoint just written.
trap 'drain "time limit"; scontrol requeue "$SLURM_JOB_ID"; exit 0' USR1

for ((i = 0; i < 600; i++)); do
  [[ -s $run/learner.port ]] && break
  if ! kill -0 "$learner_pid" 2> /dev/null; then
    echo "dehp.sbatch: learner exited before listening; see $logs" >&2
    wait "$learner_pid" || exit $?
    exit 1
  fi
  sleep 0.2
done
[[ -s $run/learner.port ]] || { echo "dehp.sbatch: no learner.port after 120 s" >&2; exit 1; }
# Actors dial the node's NodeAddr (what slurmd itself is reached at; it defaults to the
# NodeName, and differs where node names do not resolve, e.g. nodes in network namespaces).
learner_host=$(scontrol show node "$learner_node" -o 2> /dev/null |
  sed -n 's/.* NodeAddr=\([^ ]*\).*/\1/p')
addr=${learner_host:-$learner_node}:$(< "$run/learner.port")
echo "$addr" > "$run/learner.addr.tmp" && mv "$run/learner.addr.tmp" "$run/learner.addr"
echo "dehp.sbatch: learner at $addr"

# Actor ids are stable across restarts (a0, a1, ...) so status and metrics
# name the same actors after a requeue; the incarnation tells them apart.
for ((i = 0; i < actors; i++)); do
  srun "${step_flags[@]}" --job-name="dehp-actor-$i" \
      --output="$logs/actor-$i-$SLURM_JOB_ID-r$restart.log" \
      "$actor_bin" --learner="$addr" --policy="$DEHP_POLICY" --task="$task" \
      "${config_flag[@]}" --actor_id="a$i" --threads="$threads" "${actor_auth[@]}" &
  actor_pids+=($!)
done

# `wait PID` returns early when a trapped signal arrives, so the traps run
# promptly; the learner's exit status is the job's.
rc=0
wait "$learner_pid" || rc=$?
echo "dehp.sbatch: learner exited with $rc"
# a failed learner would leave actors retrying for --give_up_seconds
if ((rc != 0)); then
  for p in "${actor_pids[@]}"; do kill -TERM "$p" 2> /dev/null || true; done
fi
for p in "${actor_pids[@]}"; do wait "$p" || echo "dehp.sbatch: an actor step exited with $?"; done
exit "$rc"
