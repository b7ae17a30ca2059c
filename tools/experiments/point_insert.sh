#!/usr/bin/env bash
# Regenerates results/point_insert/: demos -> base policy -> fixed-horizon
# sweep -> DEHP head (train-local) -> DEHP eval on held-out seeds + the
# h-vs-distance-to-hole profile -> plot. Every stage is resumable: rerun the
# script after an interruption and finished stages are skipped. The base policy
# and the DEHP heads are copied to results/VARIANT/checkpoints/ (re-evaluation
# by anyone: results/README.md).
#
#   tools/experiments/point_insert.sh VARIANT [EPISODES] [SEEDS] [NOISES]
#
# VARIANT names configs/VARIANT.textproto (point_insert_post: fixed hole;
# point_insert_detour: wandering hole); results go to results/VARIANT/.
set -euo pipefail
variant=${1:?usage: point_insert.sh VARIANT [EPISODES] [SEEDS] [DEHP_NOISES]}
episodes=${2:-300}
seeds=${3:-3}
dehp_noises=${4:-0.1}
dehp=${DEHP:-build/tools/dehp}
out=results/$variant
work=${DEHP_WORK:-$out/work}   # large files (demos, checkpoints) stay out of git
mkdir -p "$out" "$work"
task=configs/$variant.textproto
log() { echo "[$(date +%H:%M:%S)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }

[[ -f $work/demos.h5 ]] ||
  run "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$work/demos.h5
if [[ ! -f $work/policy.done ]]; then
  resume=(); [[ -f $work/policy.ckpt ]] && resume=(--resume)
  run "$dehp" pretrain --task=$task --demos=$work/demos.h5 \
    --config=configs/point_insert_policy.textproto --out=$work/policy.ckpt "${resume[@]}" --force
  cp "$work/policy.ckpt.loss.csv" "$out/pretrain_loss.csv"
  touch "$work/policy.done"
fi
mkdir -p "$out/checkpoints"
cp "$work/policy.ckpt" "$out/checkpoints/policy.ckpt"
run "$dehp" sweep --task=$task --policy=$work/policy.ckpt --hs=1,2,3,4,5,6,7,8 \
  --noises=0,0.05,0.1,0.15 --episodes=$episodes --seeds=$seeds --out=$out/sweep.csv

for noise in $dehp_noises; do
  run_dir=$work/dehp_noise$noise
  if [[ ! -f $run_dir/done ]]; then
    resume=(); [[ -f $run_dir/metrics.csv ]] && resume=(--resume)
    run "$dehp" train-local --task=$task --noise=$noise --policy=$work/policy.ckpt \
      --config=configs/point_insert_train.textproto --out=$run_dir "${resume[@]}"
    touch "$run_dir/done"
  fi
  cp "$run_dir/metrics.csv" "$out/dehp_noise${noise}_metrics.csv"
  cp "$run_dir/head.ckpt" "$out/checkpoints/head_noise${noise}.ckpt"
  cp "$run_dir/eval.jsonl" "$out/dehp_noise${noise}_eval_during_training.jsonl"
  run "$dehp" eval --task=$task --noise=$noise --policy=$work/policy.ckpt \
    --head=$run_dir/head.ckpt --episodes=$episodes --seeds=$seeds \
    --out=$out/dehp_noise${noise}_eval.json | tee $out/dehp_noise${noise}_eval.txt
done
marks=(); for noise in $dehp_noises; do marks+=("$noise=$out/dehp_noise${noise}_eval.json"); done
run /usr/bin/python3 tools/experiments/plot_sweep.py $out/sweep.csv $out/sweep.png \
  --title "$variant: fixed h vs DEHP" --dehp "${marks[@]}"
log "done"
