#!/usr/bin/env bash
# Regenerates results/multi_insertion/: 1000 expert demos -> [512]x3 base
# policy (configs/multi_insertion_policy.textproto, 160k steps) -> fixed-horizon
# sweep (resumable, one CSV row per cell) -> plots of success and stage 1 vs h.
#
#   tools/experiments/multi_insertion.sh [EPISODES] [SEEDS] [HS] [NOISES]
set -euo pipefail
episodes=${1:-300}
seeds=${2:-3}
hs=${3:-4,8,16,1,2,12,6}
noises=${4:-0,0.05,0.1,0.15}
dehp=${DEHP:-build/tools/dehp}
out=results/multi_insertion
work=${DEHP_WORK:-$out/work}
mkdir -p "$out" "$work"
log() { echo "[$(date +%H:%M:%S)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }

[[ -f $work/demos.h5 ]] ||
  run "$dehp" collect --task=multi_insertion --episodes=1000 --noise=0.05 --out=$work/demos.h5
# The committed policy: the config's 60k steps, then continued to 160k with
# --resume --steps (a warm restart of the cosine schedule), as run on
# 2026-12-15 (commands.log).
if [[ ! -f $work/policy.done ]]; then
  if [[ ! -f $work/policy60k.done ]]; then
    resume=(); [[ -f $work/policy.ckpt ]] && resume=(--resume)
    run "$dehp" pretrain --task=multi_insertion --demos=$work/demos.h5 \
      --config=configs/multi_insertion_policy.textproto --out=$work/policy.ckpt "${resume[@]}" --force
    touch "$work/policy60k.done"
  fi
  run "$dehp" pretrain --task=multi_insertion --demos=$work/demos.h5 \
    --config=configs/multi_insertion_policy.textproto --out=$work/policy.ckpt --resume \
    --steps="${PRETRAIN_STEPS:-160000}"
  cp "$work/policy.ckpt.loss.csv" "$out/pretrain_loss.csv"
  touch "$work/policy.done"
fi
run "$dehp" sweep --task=multi_insertion --policy=$work/policy.ckpt --hs=$hs --noises=$noises \
  --episodes=$episodes --seeds=$seeds --out=$out/sweep.csv
run /usr/bin/python3 tools/experiments/plot_sweep.py $out/sweep.csv $out/sweep.png \
  --title "multi_insertion: fixed execution horizon"
run /usr/bin/python3 tools/experiments/plot_sweep.py $out/sweep.csv $out/sweep_stage1.png \
  --metric stage1 --title "multi_insertion: stage 1 (2 mm peg) vs fixed h"
log "done"
