#!/usr/bin/env bash
# End-to-end env steps/s of `dehp train` (learner + actor processes over
# loopback gRPC) against the batched runner alone (`dehp bench rollout`, the
# simulation-only limit), in one run on this machine.
#
#   tools/bench/service_e2e.sh TASK POLICY [TRAIN_CONFIG] [SECONDS] [MODES]
#
# Rows: runner alone with 1 and 2 threads; dehp train with 1 actor x 1
# thread and 2 actors x 1 thread, in each of MODES (default "sync async").
# The dehp train rate is the learner's env_steps between two iteration
# boundaries at least SECONDS (default 60) apart, after its second
# iteration; the runs are then interrupted.
set -euo pipefail
task=$1 policy=$2 config=${3:-} secs=${4:-60} modes=${5:-sync async}
dehp=${DEHP:-build/tools/dehp}
work=$(mktemp -d)
trap 'pkill -INT -f "$work" 2> /dev/null || true; sleep 1; pkill -9 -f "$work" 2> /dev/null || true; rm -rf "$work"' EXIT
cfg=(); [[ -n $config ]] && cfg=(--config="$config")
echo "service_e2e: $task, policy $policy, ${config:-default TrainConfig}, ${secs}s per row, $(nproc) CPUs"
printf '%-34s %14s %12s\n' "configuration" "env steps/s" "vs runner"
declare -A sim
for t in 1 2; do
  r=$("$dehp" bench rollout --task="$task" --policy="$policy" "${cfg[@]}" --threads=$t \
      --seconds="$secs" | sed -n 's/.* \([0-9]*\) env steps\/s$/\1/p')
  sim[$t]=$r
  printf '%-34s %14s %12s\n' "runner alone, $t thread(s)" "$r" "1.00"
done
steps_now() {  # env_steps of the run in $1 (empty if not answering)
  "$dehp" status --learner="127.0.0.1:$(cat "$1/run/learner.port" 2> /dev/null)" 2> /dev/null |
    sed -n 's/^env_steps: //p'
}
version_now() {
  "$dehp" status --learner="127.0.0.1:$(cat "$1/run/learner.port" 2> /dev/null)" 2> /dev/null |
    sed -n 's/^version: //p'
}
for mode in $modes; do
  for actors in 1 2; do
    out=$work/$mode-$actors
    "$dehp" train --task="$task" --policy="$policy" "${cfg[@]}" --out="$out" --steps=1000000 \
        --actors=$actors --actor_threads=1 --mode="$mode" --compare_hs= > "$work/$mode-$actors.log" 2>&1 &
    pid=$!
    # env_steps grows when an iteration is learned: measure between two
    # iteration boundaries (status polled every 0.2 s), the first after
    # version 1, the last at least SECONDS later.
    boundary() {  # boundary MIN_VERSION -> "version steps time" once version >= MIN_VERSION
      local v=""
      for ((i = 0; i < 6000; i++)); do
        v=$(version_now "$out" || true)
        [[ -n $v && $v -ge $1 ]] && break
        sleep 0.2
      done
      echo "$v $(steps_now "$out") $(date +%s.%N)"
    }
    read -r v0 s0 t0 <<< "$(boundary 2)"
    end=$(awk -v t="$t0" -v d="$secs" 'BEGIN { printf "%.0f", t + d }')
    v1=$v0
    while (($(date +%s) < end)); do sleep 0.5; v1=$(version_now "$out" || echo "$v1"); done
    read -r v1 s1 t1 <<< "$(boundary $((v1 + 1)))"
    kill -INT "$pid"; wait "$pid" || true
    rate=$(awk -v a="$s0" -v b="$s1" -v x="$t0" -v y="$t1" 'BEGIN { printf "%.0f", (b - a) / (y - x) }')
    ratio=$(awk -v r="$rate" -v s="${sim[$actors]}" 'BEGIN { printf "%.2f", r / s }')
    printf '%-34s %14s %12s\n' "dehp train $mode, $actors actor(s) x 1 thread" "$rate" "$ratio"
  done
done
echo "(vs runner: against the runner alone with as many threads as actors; the learner's PPO"
echo " work shares the same cores, and in sync mode actors wait while it learns)"
