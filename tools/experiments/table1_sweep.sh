#!/usr/bin/env bash
# Table 1's fixed-horizon rows (issue 13, item 3): every h in {1,2,3,4,6,8,12,16} at
# sigma in {0, 0.05, 0.07, 0.10, 0.15}, 1000 episodes x 3 evaluation seeds per cell, on the
# final evaluation seeds (7001-7003, results/PLAN.md), for one base policy of
# results/multi_insertion_t1/. sigma 0 and 0.1 (the levels with three DEHP runs) go first.
# Resumable: each finished cell is one CSV row, and a rerun skips it.
#
#   tools/experiments/table1_sweep.sh POLICY_NAME   (results/multi_insertion_t1/checkpoints/NAME.ckpt)
#
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2).
set -euo pipefail
name=$1
dehp=${DEHP:-build/tools/dehp}
threads=${THREADS:-2}
out=results/multi_insertion_t1
policy=$out/checkpoints/$name.ckpt
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
for noises in 0,0.1 0.05,0.07,0.15; do
  log "$dehp sweep --task=configs/multi_insertion_rack_dt4.textproto --policy=$policy --hs=1,2,3,4,6,8,12,16 --noises=$noises --episodes=1000 --seeds=3 --seed=7001 --threads=$threads --out=$out/table1_sweep_$name.csv"
  "$dehp" sweep --task=configs/multi_insertion_rack_dt4.textproto --policy="$policy" \
    --hs=1,2,3,4,6,8,12,16 --noises=$noises --episodes=1000 --seeds=3 --seed=7001 \
    --threads="$threads" --out="$out/table1_sweep_$name.csv"
done
log "table1 sweep done: $name"
