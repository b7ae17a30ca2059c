#!/usr/bin/env bash
# Regenerates results/multi_insertion[_VARIANT]/: 1000 expert demos -> [512]x3 base
# policy (configs/multi_insertion_policy.textproto, 160k steps) -> fixed-horizon
# sweep (resumable, one CSV row per cell) -> plots of success and stage 1 vs h.
#
#   tools/experiments/multi_insertion.sh [EPISODES] [SEEDS] [HS] [NOISES]
#
# env MI_VARIANT picks the task variant (results/README.md, issue 4 item 4):
#   (unset)  the default task (obs 49), policy continued 60k -> 160k steps
#   rack     configs/multi_insertion_rack.textproto (pegs in a rack, holes in a
#            plate, ±20 mm; clipped egocentric features, obs 64) - the headline
#   r15      configs/multi_insertion_r15.textproto (±15 mm per object, obs 49)
# A variant's policy trains for its config's total_steps, then to PRETRAIN_STEPS
# if set (rack: 120000 by default).
set -euo pipefail
episodes=${1:-300}
seeds=${2:-3}
hs=${3:-4,8,16,1,2,12,6}
noises=${4:-0,0.05,0.1,0.15}
dehp=${DEHP:-build/tools/dehp}
variant=${MI_VARIANT:-}
task=multi_insertion
policy_config=configs/multi_insertion_policy.textproto
out=results/multi_insertion
if [[ -n $variant ]]; then
  task=configs/multi_insertion_$variant.textproto
  [[ -f $task ]] || { echo "unknown MI_VARIANT '$variant': no $task" >&2; exit 2; }
  [[ -f configs/multi_insertion_${variant}_policy.textproto ]] &&
    policy_config=configs/multi_insertion_${variant}_policy.textproto
  out=results/multi_insertion_$variant
fi
work=${DEHP_WORK:-$out/work}
mkdir -p "$out" "$work"
log() { echo "[$(date +%H:%M:%S)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }

[[ -f $work/demos.h5 ]] ||
  run "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$work/demos.h5
if [[ -n $variant && ! -f $work/policy.done ]]; then
  # The config's total_steps, then (rack: as run on 2026-12-15) continued to
  # PRETRAIN_STEPS with --resume --steps (a warm restart of the cosine schedule).
  if [[ ! -f $work/policy_base.done ]]; then
    resume=(); [[ -f $work/policy.ckpt ]] && resume=(--resume)
    run "$dehp" pretrain --task=$task --demos=$work/demos.h5 --config=$policy_config \
      --out=$work/policy.ckpt "${resume[@]}" --force
    touch "$work/policy_base.done"
  fi
  more=${PRETRAIN_STEPS:-}; [[ -z $more && $variant == rack ]] && more=120000
  if [[ -n $more ]]; then
    run "$dehp" pretrain --task=$task --demos=$work/demos.h5 --config=$policy_config \
      --out=$work/policy.ckpt --resume --steps="$more"
  fi
  cp "$work/policy.ckpt.loss.csv" "$out/pretrain_loss.csv"
  touch "$work/policy.done"
fi
# The default task's committed policy: the config's 60k steps, then continued
# to 160k with --resume --steps, as run on 2026-12-15 (commands.log).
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
# 300 x 3 (the committed sweep) goes to sweep.csv; any other count to its own
# files (sweep_1000x3.csv, ...) so that one CSV and one plot hold one count.
tag=; [[ $episodes == 300 && $seeds == 3 ]] || tag=_${episodes}x$seeds
run "$dehp" sweep --task=$task --policy=$work/policy.ckpt --hs=$hs --noises=$noises \
  --episodes=$episodes --seeds=$seeds --out=$out/sweep$tag.csv
run /usr/bin/python3 tools/experiments/plot_sweep.py $out/sweep$tag.csv $out/sweep$tag.png \
  --title "multi_insertion${variant:+ ($variant)}: fixed execution horizon"
run /usr/bin/python3 tools/experiments/plot_sweep.py $out/sweep$tag.csv $out/sweep${tag}_stage1.png \
  --metric stage1 --title "multi_insertion${variant:+ ($variant)}: stage 1 (2 mm peg) vs fixed h"
log "done"
