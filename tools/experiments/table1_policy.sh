#!/usr/bin/env bash
# The Table 1 base policy (issue 13, item 1): 1000 expert demos on the Table 1
# task (configs/multi_insertion_rack_dt4.textproto) -> a DiffusionMLP base
# policy -> quick checks at sigma 0 on the tuning seeds (9001, 300 x 1).
# Resumable: finished steps are skipped, an interrupted pretraining continues
# from its last checkpoint.
#
#   tools/experiments/table1_policy.sh NAME POLICY_CONFIG STEPS [HS]
#
#   NAME           results/multi_insertion_t1/work/NAME.ckpt (and NAME.done)
#   POLICY_CONFIG  e.g. configs/multi_insertion_rack_policy.textproto
#   STEPS          pretraining steps: the config's total_steps, then continued
#                  with --resume --steps=STEPS (a warm restart) if larger
#   HS             quick-check horizons (default 2,4,8)
#
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2).
set -euo pipefail
name=$1
policy_config=$2
steps=$3
hs=${4:-2,4,8}
dehp=${DEHP:-build/tools/dehp}
threads=${THREADS:-2}
task=configs/multi_insertion_rack_dt4.textproto
out=results/multi_insertion_t1
work=$out/work
mkdir -p "$work"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }

[[ -f $work/demos.h5 ]] ||
  run "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$work/demos.h5 \
    --threads="$threads"
ckpt=$work/$name.ckpt
if [[ ! -f $work/$name.done ]]; then
  if [[ ! -f $work/$name.base.done ]]; then
    resume=(--force); [[ -f $ckpt ]] && resume=(--resume)
    run "$dehp" pretrain --task=$task --demos=$work/demos.h5 --config="$policy_config" \
      --out="$ckpt" --threads="$threads" "${resume[@]}"
    touch "$work/$name.base.done"
  fi
  total=$(sed -n 's/^ *total_steps: *\([0-9]*\).*/\1/p' "$policy_config")
  if ((steps > total)); then
    run "$dehp" pretrain --task=$task --demos=$work/demos.h5 --config="$policy_config" \
      --out="$ckpt" --threads="$threads" --resume --steps="$steps"
  fi
  cp "$ckpt.loss.csv" "$out/${name}_pretrain_loss.csv"
  touch "$work/$name.done"
fi
# Quick checks: tuning seeds only (results/PLAN.md), 300 x 1 per h at sigma 0.
run "$dehp" sweep --task=$task --policy="$ckpt" --hs="$hs" --noises=0 --episodes=300 --seeds=1 \
  --seed=9001 --threads="$threads" --out="$out/${name}_check.csv"
log "done $name"
