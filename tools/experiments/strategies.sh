#!/usr/bin/env bash
# Training-free horizon strategies on the frozen Table 1 policy (issue 14): each
# strategy's knob tuned on the tuning seed 9001 (at most 6 values, 300 x 1 episodes
# each), then its best value at 1000 x 3 on the final seeds 7001-7003, at sigma 0
# and 0.1. Today: the speed-profile cut (speed_cut, fraction of the chunk's peak
# speed). Resumable: the CSVs skip finished cells.
#
#   tools/experiments/strategies.sh POLICY_NAME   (results/multi_insertion_t1/checkpoints/NAME.ckpt)
#
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2).
set -euo pipefail
name=$1
dehp=${DEHP:-build/tools/dehp}
threads=${THREADS:-2}
task=configs/multi_insertion_rack_dt4.textproto
policy=results/multi_insertion_t1/checkpoints/$name.ckpt
out=results/horizon_strategies
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
mkdir -p "$out"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
tune=$out/speed_cut_tuning_$name.csv
grid='fraction=0.2;fraction=0.35;fraction=0.5;fraction=0.65;fraction=0.8;fraction=0.95'
log "$dehp sweep --task=$task --policy=$policy --strategy=speed_cut --strategy_args='$grid' --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads=$threads --out=$tune"
"$dehp" sweep --task=$task --policy="$policy" --strategy=speed_cut --strategy_args="$grid" \
  --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads="$threads" --out="$tune"
for sigma in 0 0.1; do
  best=$(/usr/bin/python3 tools/experiments/best_cell.py "$tune" "$sigma" params)
  log "best speed_cut at sigma $sigma (seed 9001, 300 x 1): $best"
  log "$dehp sweep --task=$task --policy=$policy --strategy=speed_cut --strategy_args=$best --noises=$sigma --episodes=1000 --seeds=3 --seed=7001 --threads=$threads --out=$out/final_$name.csv"
  "$dehp" sweep --task=$task --policy="$policy" --strategy=speed_cut --strategy_args="$best" \
    --noises="$sigma" --episodes=1000 --seeds=3 --seed=7001 --threads="$threads" \
    --out="$out/final_$name.csv"
done
log "strategies done: $name"
