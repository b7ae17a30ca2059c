#!/usr/bin/env bash
# One DEHP row of Table 1 (issue 13, items 2-3): `dehp train` (one dehp-learner and two
# dehp-actor processes on loopback, one thread each) with the paper's settings
# (configs/multi_insertion_train.textproto: ~16 M env steps) at one noise level and one
# training seed, on a frozen base policy of results/multi_insertion_t1/checkpoints/; then
# the sampled and the greedy head at 1000 x 3 on the final evaluation seeds (7001-7003), the
# heatmaps, and the learning curve against env steps and wall time.
# Resumable: rerun the same command after an interruption (training resumes from its
# newest checkpoint; finished evaluations are kept).
#
#   tools/experiments/table1_dehp.sh POLICY_NAME SIGMA RUN
#
#   RUN  1, 2, 3, ...: the training seed (the config's seed is replaced by RUN)
# env: DEHP (binary, default build/tools/dehp), STEPS (iterations, default the config's),
#      EVAL_EPISODES / EVAL_SEEDS (default 1000 / 3), and for smoke runs BASE (the
#      experiment directory, default results/multi_insertion_t1) and TRAIN_CONFIG
#      (default configs/multi_insertion_train.textproto),
#      ABLATION (issue 14, item 3; the run is tagged NAME_sSIGMA_rRUN_ABLATION):
#        obs_only    the head sees the observation only, not the chunk
#        mse_critic  a scalar critic trained by squared error instead of the distributional one
#        warm_hN     pi_len starts at 0.9 on h = N (the best fixed h) instead of uniform
#        no_warmup   no critic warm-up (critic_warmup_iterations 0)
set -euo pipefail
name=$1
sigma=$2
run=$3
dehp=${DEHP:-build/tools/dehp}
task=configs/multi_insertion_rack_dt4.textproto
base=${BASE:-results/multi_insertion_t1}
train_config=${TRAIN_CONFIG:-configs/multi_insertion_train.textproto}
policy=$base/checkpoints/$name.ckpt
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
tag=${name}_s${sigma}_r${run}
ablation=${ABLATION:-}
[[ -n $ablation ]] && tag=${tag}_$ablation
out=$base/dehp/$tag
work=$base/work/dehp_$tag
mkdir -p "$out" "$base/checkpoints" "$base/work"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }
# shellcheck source=tools/experiments/dehp_run_lib.sh
source "$(dirname "$0")/dehp_run_lib.sh"  # beside this script (a queue runs a copy)

cfg=$out/train.textproto
if [[ ! -f $cfg ]]; then
  sed "s/^seed: .*/seed: $run/" "$train_config" > "$cfg"
  grep -q "^seed: $run\$" "$cfg" || { echo "no seed line in the train config" >&2; exit 2; }
  case $ablation in
    "") ;;
    obs_only) sed -i 's/^head { hidden_dims: \[256, 256\] }$/head { hidden_dims: [256, 256] inputs: OBS_ONLY }/' "$cfg" ;;
    mse_critic) sed -i 's/^critic { \(.*\) }$/critic { \1 loss: MSE }/' "$cfg" ;;
    warm_h[0-9]*) sed -i "s/^head { hidden_dims: \[256, 256\] }\$/head { hidden_dims: [256, 256] warm_start_h: ${ablation#warm_h} }/" "$cfg" ;;
    no_warmup) sed -i 's/^  critic_warmup_iterations: .*/  critic_warmup_iterations: 0/' "$cfg" ;;
    *) echo "unknown ABLATION '$ablation'" >&2; rm -f "$cfg"; exit 2 ;;
  esac
  if [[ -n $ablation ]] && cmp -s "$cfg" <(sed "s/^seed: .*/seed: $run/" "$train_config"); then
    echo "ABLATION=$ablation changed nothing in the config (its pattern no longer matches)" >&2
    rm -f "$cfg"
    exit 2
  fi
fi
steps=(); [[ -n ${STEPS:-} ]] && steps=(--steps="$STEPS")
# $out/train.done (committed) says that training finished and that its metrics
# and head are in $out and checkpoints/: a checkout without work/ goes straight
# to the evaluations instead of training again.
if [[ ! -f $out/train.done ]]; then
  # A run carried over from an earlier session (tools/experiments/carry.sh)
  # continues from there.
  dehp_restore_carry "$out" "$work"
  if [[ ! -f $work/train.done ]]; then
    dehp_train "$work.train.log" "$dehp" train --task=$task --noise="$sigma" --policy="$policy" \
      --config="$cfg" --out="$work" --actors=2 --actor_threads=1 --compare_hs= "${steps[@]}" || exit
    touch "$work/train.done"
  fi
  dehp_keep_training "$work/run" "$out" "$base/checkpoints/head_$tag.ckpt"
fi
head=$base/checkpoints/head_$tag.ckpt
dehp_eval_heads "$out" "$head" "$dehp" eval --task=$task --noise="$sigma" --policy="$policy" \
  --episodes="${EVAL_EPISODES:-1000}" --seeds="${EVAL_SEEDS:-3}" --seed=7001 --threads=2
run /usr/bin/python3 tools/experiments/plot_dehp_curve.py "$out/learning_curve.png" \
  "$out/metrics.jsonl" --title "multi_insertion (Table 1 task), sigma $sigma, run $run"
log "done $tag"
