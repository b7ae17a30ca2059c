#!/usr/bin/env bash
# The first DEHP run on multi_insertion in two-process mode: `dehp train`
# (one dehp-learner + ACTORS dehp-actor processes on loopback) with the base
# policy of tools/experiments/multi_insertion.sh, then the learning curve
# (metrics.jsonl) against the best fixed horizon of the sweep.
#
#   tools/experiments/multi_insertion_dehp.sh [NOISE] [ACTORS] [EPISODES] [SEEDS] [HS]
# (env THREADS: threads per actor, default 1; STEPS: iterations, default the config's)
# (env MI_VARIANT: task variant as in multi_insertion.sh, e.g. rack; results then go
# to results/multi_insertion_VARIANT_dehp/ and the base policy comes from
# results/multi_insertion_VARIANT/work/)
# Rerunning resumes the training from its checkpoint (STEPS larger than the
# iterations done continues it). Then the head is evaluated at the sweep's count
# (env EVAL_EPISODES / EVAL_SEEDS, default 300 x 3) when the variant's sweep exists.
set -euo pipefail
noise=${1:-0}
actors=${2:-1}
episodes=${3:-100}
seeds=${4:-2}
hs=${5:-1,2,4,8,16}
threads=${THREADS:-1}
steps=(); [[ -n ${STEPS:-} ]] && steps=(--steps="$STEPS")
dehp=${DEHP:-build/tools/dehp}
variant=${MI_VARIANT:-}
task=multi_insertion
if [[ -n $variant ]]; then
  task=configs/multi_insertion_$variant.textproto
  [[ -f $task ]] || { echo "unknown MI_VARIANT '$variant': no $task" >&2; exit 2; }
fi
base=results/multi_insertion${variant:+_$variant}  # multi_insertion.sh's output: sweep, policy
out=${base}_dehp
work=${DEHP_WORK:-$base/work}
mkdir -p "$out"
log() { echo "[$(date +%H:%M:%S)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }
[[ -f $work/policy.ckpt ]] || { echo "no base policy in $work: run tools/experiments/multi_insertion.sh" >&2; exit 1; }
run "$dehp" train --task="$task" --noise="$noise" --policy="$work/policy.ckpt" \
  --config=configs/multi_insertion_train.textproto --out="$work/dehp" --actors="$actors" \
  --actor_threads="$threads" --compare_hs="$hs" --episodes="$episodes" --seeds="$seeds" \
  --threads="$threads" "${steps[@]}"
cp "$work/dehp/run/metrics.jsonl" "$out/metrics.jsonl"
cp "$work/dehp/comparison.txt" "$work/dehp/comparison.json" "$out/"
run /usr/bin/python3 tools/experiments/plot_learning_curve.py "$out/metrics.jsonl" \
  "$out/comparison.json" "$out/learning_curve.png" --title "multi_insertion${variant:+ ($variant)}, noise $noise"
# The trained head at the sweep's count (300 x 3), on the sweep's held-out seeds,
# drawn onto the fixed-h curves (sweep_dehp.png), when that sweep exists.
sweep=$base/sweep.csv
if [[ -f $sweep ]]; then
  run "$dehp" eval --task="$task" --noise="$noise" --policy="$work/policy.ckpt" \
    --head="$work/dehp/run/head.ckpt" --episodes="${EVAL_EPISODES:-300}" --seeds="${EVAL_SEEDS:-3}" \
    --threads="${EVAL_THREADS:-2}" --out="$out/head_eval.json" | tee "$out/head_eval.txt"
  run /usr/bin/python3 tools/experiments/plot_sweep.py "$sweep" "$out/sweep_dehp.png" \
    --title "multi_insertion${variant:+ ($variant)}: fixed h vs DEHP" --dehp "$noise=$out/head_eval.json"
fi
log "done"
