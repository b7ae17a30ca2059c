#!/usr/bin/env bash
# Wall time per episode of every row of the horizon-strategy table (issue 14, item 4),
# measured in one short pass under one load: the final cells of tools/experiments/
# strategies.sh run for hours, at whatever priority and beside whatever else the machine
# was doing, so their own ms/episode figures are not comparable between rows. This pass
# runs each row's method for a few episodes back to back, on one pinned core and one
# thread, and writes results/horizon_strategies/timing_<policy>.csv; strategies_table.py
# --timing puts those figures in the table's ms_per_episode column.
#
#   tools/experiments/strategies_timing.sh POLICY_NAME
#
# Rows: the best fixed h of the Table 1 sweep (best_cell.py at seed 7001) and every (sigma, strategy, params) of
# final_<policy>.csv, at sigma 0 and 0.1, plus the sampled and greedy heads of DEHP run 1 at
# each of those sigma (results/multi_insertion_t1/checkpoints/head_<policy>_s<sigma>_r1.ckpt;
# the DEHP ablations' heads too when they exist). For a fair figure, run it on an otherwise
# idle machine: it records the load average before and after each row and warns when the
# 1-minute load before a row is at or above 1.5.
#
# env: DEHP (binary, default build/tools/dehp), EPISODES (per row, default 30), CPU (the
#      core to pin to, default 1), SEED (evaluation seed, default 8001: a timing seed, not one
#      of the final seeds, and no success figure is read from this pass).
set -euo pipefail
name=${1:-}
[[ -n $name ]] || { echo "usage: strategies_timing.sh POLICY_NAME" >&2; exit 2; }
dehp=${DEHP:-build/tools/dehp}
episodes=${EPISODES:-30}
cpu=${CPU:-1}
seed=${SEED:-8001}
[[ $episodes =~ ^[0-9]+$ && $episodes -ge 1 ]] || { echo "EPISODES must be a number >= 1" >&2; exit 2; }
task=configs/multi_insertion_rack_dt4.textproto
policy=results/multi_insertion_t1/checkpoints/$name.ckpt
out=results/horizon_strategies
final=$out/final_$name.csv
sweep=results/multi_insertion_t1/table1_sweep_$name.csv
weak=${WEAK:-results/multi_insertion_t1/checkpoints/p512.ckpt}
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
[[ -f $sweep ]] || { echo "no $sweep (the Table 1 sweep names the best fixed h)" >&2; exit 2; }
csv=$out/timing_$name.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "sigma,strategy,params,episodes,threads,ms_per_episode,calls_per_episode,load_before,load_after" > "$tmp/timing.csv"

load1() { cut -d' ' -f1 /proc/loadavg; }
# time_row SIGMA STRATEGY PARAMS -- dehp eval arguments
time_row() {
  local sigma=$1 strategy=$2 params=$3
  shift 4
  local before after
  before=$(load1)
  if awk -v l="$before" 'BEGIN { exit !(l >= 1.5) }'; then
    echo "warning: load average $before before $strategy at sigma $sigma: the figure is not from an idle machine" >&2
  fi
  taskset -c "$cpu" "$dehp" eval --task=$task --policy="$policy" --noise="$sigma" \
    --episodes="$episodes" --seeds=1 --seed="$seed" --threads=1 --envs=32 "$@" \
    --out="$tmp/row.json" < /dev/null > "$tmp/row.txt" 2>&1 ||
    { cat "$tmp/row.txt" >&2; echo "strategies_timing.sh: eval failed for $strategy at sigma $sigma" >&2; exit 1; }
  after=$(load1)
  /usr/bin/python3 - "$tmp/row.json" "$sigma" "$strategy" "$params" "$episodes" "$before" "$after" \
    >> "$tmp/timing.csv" <<'PY'
import json, sys
path, sigma, strategy, params, episodes, before, after = sys.argv[1:]
r = json.load(open(path))
params = '"' + params.replace('"', '""') + '"' if "," in params else params
print(f"{sigma},{strategy},{params},{episodes},1,{r['ms_per_episode']:.2f},"
      f"{r['calls_per_episode']:.1f},{before},{after}")
PY
  echo "[$(date +%T)] sigma $sigma $strategy ${params:-}: $(tail -n 1 "$tmp/timing.csv" | awk -F, '{print $(NF-3)}') ms/episode"
}

for sigma in 0 0.1; do
  # the rule and the seed strategies.sh and strategies_table.py use; through the
  # strategy loop, as every other row
  h=$(/usr/bin/python3 tools/experiments/best_cell.py --seed=7001 "$sweep" "$sigma" h)
  time_row "$sigma" best_fixed "h=$h" -- --strategy=fixed --strategy_args="h=$h"
  if [[ -f $final ]]; then
    # strategy,params of every final row at this sigma (params may hold commas, so csv)
    /usr/bin/python3 - "$final" "$sigma" > "$tmp/rows.txt" <<'PY'
import csv, sys
for r in csv.DictReader(open(sys.argv[1])):
    if float(r["noise"]) == float(sys.argv[2]):
        print(r["strategy"] + "\t" + r["params"])
PY
    while IFS=$'\t' read -r strategy params; do
      if [[ $strategy == fixed && $params == "h=$h" ]]; then  # the row just timed
        grep "^$sigma,best_fixed," "$tmp/timing.csv" | sed 's/,best_fixed,/,fixed,/' >> "$tmp/timing.csv"
        continue
      fi
      # the CSV writes knobs space-separated and names BID's weak policy by file name:
      # commas for --strategy_args, and the weak policy's path again
      args=$(echo "$params" | tr ' ' ',' | sed "s|weak=[^,]*|weak=$weak|")
      time_row "$sigma" "$strategy" "$params" -- --strategy="$strategy" --strategy_args="$args"
    done < "$tmp/rows.txt"
  fi
  shopt -s nullglob
  for head in results/multi_insertion_t1/checkpoints/head_${name}_s${sigma}_r1.ckpt \
      results/multi_insertion_t1/checkpoints/head_${name}_s${sigma}_r1_*.ckpt; do
    [[ -f $head ]] || continue  # no run 1 at this sigma (yet)
    tag=$(basename "$head" .ckpt)
    ablation=${tag#head_${name}_s${sigma}_r1}
    ablation=${ablation#_}
    method=dehp${ablation:+_$ablation}
    time_row "$sigma" "${method}_sampled" "" -- --head="$head"
    time_row "$sigma" "${method}_greedy" "" -- --head="$head" --greedy
  done
  shopt -u nullglob
done
mkdir -p "$out"
cp "$tmp/timing.csv" "$csv.tmp" && mv "$csv.tmp" "$csv"
echo "wrote $csv ($(($(wc -l < "$csv") - 1)) rows; $episodes episodes each, one thread on core $cpu)"
