#!/usr/bin/env bash
# The demonstration-scale study (issue 15 item 3, the paper's Figure 3, right):
# multi_insertion base policies trained on 300, 500 and 700 demos with the
# architecture and the gradient steps of the Table 1 policy p512x240k, which
# itself is the 1000-demo point (configs/multi_insertion_rack_policy.textproto:
# 60k steps, then warm restarts to 120k and 240k, as p512x240k was trained).
# For each size: the sigma 0 fixed-h sweep (8 h, 1000 x 3 on seeds 7001-7003)
# and DEHP at sigma 0 (tools/experiments/table1_dehp.sh NAME 0 1; the 1000-demo
# point reuses Table 1's sweep row and DEHP runs).
#
#   tools/experiments/demo_scale.sh [SIZES]     (default 300,500,700,1000)
#
# Resumable: finished steps are skipped, an interrupted pretraining continues.
# Writes results/multi_insertion_t1/checkpoints/p512x240k_d<N>.ckpt (12 MB each)
# and results/multi_insertion_demo_scale/: sweep_d<N>.csv, d<N>/table1.csv,
# table.csv and table.md (a demos column first), success_vs_demos.png.
# About 8 CPU-hours per size on 2 cores (results/PLAN.md, row 15).
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2), PYTHON, and for
#      smoke runs (tests/tools/demo_scale_test.sh) POLICY_CONFIG, SEGMENTS (the
#      pretraining's warm-restart steps, default 60000,120000,240000), HS, EPISODES /
#      SEEDS (sweep, default 1000 / 3), OUT, T1 (where the policies and the DEHP runs
#      go, default results/multi_insertion_t1), and table1_dehp.sh's STEPS,
#      EVAL_EPISODES, EVAL_SEEDS and TRAIN_CONFIG.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)  # its sibling scripts (a queue runs copies)
dehp=${DEHP:-build/tools/dehp}
py=${PYTHON:-/usr/bin/python3}
threads=${THREADS:-2}
sizes=${1:-300,500,700,1000}
task=configs/multi_insertion_rack_dt4.textproto
config=${POLICY_CONFIG:-configs/multi_insertion_rack_policy.textproto}
t1=${T1:-results/multi_insertion_t1}
out=${OUT:-results/multi_insertion_demo_scale}
segments=${SEGMENTS:-60000,120000,240000}
hs=${HS:-1,2,3,4,6,8,12,16}
episodes=${EPISODES:-1000}
seeds=${SEEDS:-3}
work=$out/work
mkdir -p "$work" "$t1/checkpoints"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
run() { log "$*"; "$@"; }
# shellcheck source=tools/experiments/dehp_run_lib.sh
source "$here/dehp_run_lib.sh"

tables=()
for n in ${sizes//,/ }; do
  [[ $n =~ ^[0-9]+$ ]] || { echo "demo_scale.sh: '$n' is not a number of demos" >&2; exit 2; }
  if [[ $n == 1000 ]]; then name=p512x240k; else name=p512x240k_d$n; fi
  ckpt=$t1/checkpoints/$name.ckpt
  if [[ ! -f $ckpt ]]; then
    demos=$work/demos_d$n.h5
    [[ -f $demos ]] ||
      run "$dehp" collect --task=$task --episodes="$n" --noise=0.05 --out="$demos" --threads="$threads"
    part=$work/$name.ckpt
    # a pretraining carried over by tools/experiments/carry.sh (its 12 MB resume
    # state is committed) continues; the demos regenerate identically
    dehp_restore_pretrain "$out/carry" "$work" "$name"
    for steps in ${segments//,/ }; do
      [[ -f $work/$name.$steps.done ]] && continue
      resume=(--force); [[ -f $part ]] && resume=(--resume)
      run "$dehp" pretrain --task=$task --demos="$demos" --config=$config --out="$part" \
        --threads="$threads" --steps="$steps" "${resume[@]}"
      touch "$work/$name.$steps.done"
    done
    cp "$part.loss.csv" "$out/${name}_pretrain_loss.csv"
    cp "$part" "$ckpt.tmp"
    mv "$ckpt.tmp" "$ckpt"
    touch "$work/$name.done"  # tells carry.sh that the pretraining is finished
  fi
  rm -rf "$out/carry/$name"  # the policy exists: a carried-over part of its pretraining is spent
  if [[ $n == 1000 ]]; then
    sweep=$t1/table1_sweep_p512x240k.csv
  else
    sweep=$out/sweep_d$n.csv
    run "$dehp" sweep --task=$task --policy="$ckpt" --hs="$hs" --noises=0 \
      --episodes="$episodes" --seeds="$seeds" --seed=7001 --threads="$threads" --out="$sweep"
    [[ -f $t1/dehp/${name}_s0_r1/eval_greedy.json ]] ||
      ABLATION= BASE=$t1 run "$here/table1_dehp.sh" "$name" 0 1
  fi
  # This size's DEHP runs at sigma 0 (not the ablations, whose tags go on).
  evals=()
  for d in "$t1"/dehp/"${name}"_s0_r*; do
    [[ $(basename "$d") =~ ^${name}_s0_r[0-9]+$ ]] || continue
    for f in "$d"/eval_sampled.json "$d"/eval_greedy.json; do [[ -f $f ]] && evals+=("$f"); done
  done
  run "$py" tools/experiments/table1.py --sweep "$sweep" --seed 7001 --hs "$hs" --dehp "${evals[@]}" \
    --out "$out/d$n"
  tables+=("$n=$out/d$n/table1.csv")
done
run "$py" tools/experiments/demo_scale.py --out "$out" "${tables[@]}"
