#!/usr/bin/env bash
# Training-free horizon strategies on one frozen multi_insertion policy (issue 14, items 2
# and 4): each strategy's knob tuned on the tuning seed 9001 (at most 6 values, 300 x 1
# episodes each, at sigma 0 and 0.1), then its best value at 1000 x 3 on the final seeds
# 7001-7003. Writes results/horizon_strategies/tune_<strategy>_<policy>.csv and
# final_<policy>.csv (strategy, params, success, stages, calls and ms per episode).
# Resumable: the CSVs skip finished cells.
# The final cells' own ms/episode depend on the load they ran under; the table's
# ms_per_episode column comes from tools/experiments/strategies_timing.sh, one pass on an
# idle machine (tools/experiments/queue.sh, step timing), whose CSV this script passes to
# strategies_table.py --timing once it exists.
#
#   tools/experiments/strategies.sh [--table-only] POLICY_NAME [STRATEGY ...]
#
#   --table-only only rewrite table.csv / table.md / pareto.png from the CSVs already
#                written (no cell is run; the queue's timing step uses it)
#   POLICY_NAME  results/multi_insertion_t1/checkpoints/NAME.ckpt
#   STRATEGY     default all: speed_cut temporal_ensemble similarity entropy queue bid
#                (also fixed: the best fixed h of the Table 1 sweep at each sigma, rerun
#                through the strategy loop; it repeats the sweep's episodes exactly, so it is
#                not in the default: strategies_timing.sh times the best fixed h instead)
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2),
#      WEAK (BID's weaker policy, default results/multi_insertion_t1/checkpoints/p512.ckpt:
#      the 120k-step checkpoint of the run that p512x240k continues).
set -euo pipefail
table_only=0
if [[ ${1:-} == --table-only ]]; then table_only=1; shift; fi
[[ $# -ge 1 && ${1:-} != -* ]] || {
  echo "usage: strategies.sh [--table-only] POLICY_NAME [STRATEGY ...]" >&2; exit 2; }
name=$1
shift
strategies=("$@")
n_given=$#
[[ ${#strategies[@]} -gt 0 ]] || strategies=(speed_cut temporal_ensemble similarity entropy queue bid)
dehp=${DEHP:-build/tools/dehp}
threads=${THREADS:-2}
weak=${WEAK:-results/multi_insertion_t1/checkpoints/p512.ckpt}
task=configs/multi_insertion_rack_dt4.textproto
policy=results/multi_insertion_t1/checkpoints/$name.ckpt
out=results/horizon_strategies
if ((table_only)); then
  ((n_given == 0)) ||
    { echo "strategies.sh: --table-only takes no STRATEGY (the table has every row of the CSVs)" >&2; exit 2; }
else
  [[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
fi
mkdir -p "$out"
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }

# Each strategy's tuning grid (<= 6 values of its one knob; H = 16 on this task).
grid() {
  case $1 in
    speed_cut) echo 'fraction=0.2;fraction=0.35;fraction=0.5;fraction=0.65;fraction=0.8;fraction=0.95' ;;
    temporal_ensemble) echo 'm=0;m=0.01;m=0.05;m=0.1;m=0.3;m=1' ;;
    similarity) echo 'tau=0.5;tau=0.7;tau=0.8;tau=0.9;tau=0.95;tau=0.99' ;;
    entropy) echo 'n=8,tau=0.02;n=8,tau=0.05;n=8,tau=0.1;n=8,tau=0.2;n=8,tau=0.4;n=8,tau=0.8' ;;
    queue) echo 'fraction=0.1;fraction=0.25;fraction=0.5;fraction=0.625;fraction=0.75;fraction=0.875' ;;
    # BID at N = 8 (not the paper's 16): 2 x 8 denoiser calls per decision already make
    # it the costliest row; the knob is the executed h.
    bid) echo "n=8,h=2,weak=$weak;n=8,h=3,weak=$weak;n=8,h=4,weak=$weak;n=8,h=6,weak=$weak;n=8,h=8,weak=$weak" ;;
    *) echo "unknown strategy $1" >&2; exit 2 ;;
  esac
}

sweep=results/multi_insertion_t1/table1_sweep_$name.csv
((table_only)) && strategies=()
for s in "${strategies[@]}"; do
  if [[ $s == fixed ]]; then
    for sigma in 0 0.1; do
      h=$(/usr/bin/python3 tools/experiments/best_cell.py --seed=7001 "$sweep" "$sigma" h)
      log "best fixed h at sigma $sigma (Table 1 sweep, $sweep): $h"
      log "$dehp sweep --task=$task --policy=$policy --strategy=fixed --strategy_args=h=$h --noises=$sigma --episodes=1000 --seeds=3 --seed=7001 --threads=$threads --out=$out/final_$name.csv"
      nice -n 5 "$dehp" sweep --task=$task --policy="$policy" --strategy=fixed --strategy_args="h=$h" \
        --noises="$sigma" --episodes=1000 --seeds=3 --seed=7001 --threads="$threads" \
        --out="$out/final_$name.csv"
    done
    continue
  fi
  tune=$out/tune_${s}_$name.csv
  g=$(grid "$s")
  log "$dehp sweep --task=$task --policy=$policy --strategy=$s --strategy_args='$g' --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads=$threads --out=$tune"
  nice -n 5 "$dehp" sweep --task=$task --policy="$policy" --strategy="$s" --strategy_args="$g" \
    --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads="$threads" --out="$tune"
  for sigma in 0 0.1; do
    best=$(/usr/bin/python3 tools/experiments/best_cell.py "$tune" "$sigma" params)
    # the CSV names BID's weak policy by file name; hand it the path again
    best=$(echo "$best" | sed "s|weak=[^,]*|weak=$weak|")
    log "best $s at sigma $sigma (seed 9001, 300 x 1): $best"
    log "$dehp sweep --task=$task --policy=$policy --strategy=$s --strategy_args=$best --noises=$sigma --episodes=1000 --seeds=3 --seed=7001 --threads=$threads --out=$out/final_$name.csv"
    nice -n 5 "$dehp" sweep --task=$task --policy="$policy" --strategy="$s" --strategy_args="$best" \
      --noises="$sigma" --episodes=1000 --seeds=3 --seed=7001 --threads="$threads" \
      --out="$out/final_$name.csv"
  done
done
((table_only)) || log "strategies done: $name ${strategies[*]}"
shopt -s nullglob
evals=(results/multi_insertion_t1/dehp/"$name"_s*/eval_{sampled,greedy}.json)
# the wall-time pass's figures, once it has run (tools/experiments/queue.sh, step timing)
# DEHP run 1's greedy head with blended seams (results/horizon_strategies/blend_seams/)
blend=("$out"/blend_seams/final_w*_s*.json)
timing=()
[[ -f $out/timing_$name.csv ]] && timing=(--timing "$out/timing_$name.csv")
/usr/bin/python3 tools/experiments/strategies_table.py --sweep "$sweep" \
  --strategies "$out/final_$name.csv" --seed 7001 --dehp "${evals[@]}" --blend "${blend[@]}" "${timing[@]}" --out "$out"
