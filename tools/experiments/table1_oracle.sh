#!/usr/bin/env bash
# What a horizon alone can give on the frozen Table 1 policy (issue 13, item 4):
# the two-phase oracle (h_near while the current peg is within R mm of its hole,
# from the privileged state; h_far elsewhere), every (h_near, h_far) in
# {1,2,4,8,16}^2 at R = 20 and 50 mm, at sigma 0 and 0.1.
#   1. screening: 300 episodes x 1 seed on the tuning seed 9001 (results/PLAN.md);
#   2. the best cell per sigma (success, then stage progress) at 1000 x 3 on the
#      final seeds 7001-7003, the seeds of the Table 1 rows.
# Resumable: the screening CSV skips finished cells, a finished final JSON is kept.
# The screening grids go to results/multi_insertion_t1/oracle_screen_NAME.md
# (tools/experiments/oracle_table.py).
#
#   tools/experiments/table1_oracle.sh POLICY_NAME   (results/multi_insertion_t1/checkpoints/NAME.ckpt)
#
# env: DEHP (binary, default build/tools/dehp), THREADS (default 2).
set -euo pipefail
name=$1
dehp=${DEHP:-build/tools/dehp}
threads=${THREADS:-2}
task=configs/multi_insertion_rack_dt4.textproto
out=results/multi_insertion_t1
policy=$out/checkpoints/$name.ckpt
[[ -f $policy ]] || { echo "no $policy" >&2; exit 2; }
screen=$out/table1_oracle_screen_$name.csv
log() { echo "[$(date +%T)] $*" | tee -a "$out/commands.log"; }
log "$dehp sweep --task=$task --policy=$policy --oracle_radii_mm=20,50 --hs=1,2,4,8,16 --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads=$threads --out=$screen"
"$dehp" sweep --task=$task --policy="$policy" --oracle_radii_mm=20,50 --hs=1,2,4,8,16 \
  --noises=0,0.1 --episodes=300 --seeds=1 --seed=9001 --threads="$threads" --out="$screen"
/usr/bin/python3 tools/experiments/oracle_table.py "$screen" "$out/oracle_screen_$name.md" > /dev/null
for sigma in 0 0.1; do
  best=$(/usr/bin/python3 tools/experiments/best_cell.py "$screen" "$sigma" h_near h_far radius_mm)
  final=$out/oracle_best_${name}_s${sigma}.json
  [[ -f $final ]] && continue
  log "best oracle cell at sigma $sigma (seed 9001, 300 x 1): h_near,h_far,radius_mm = $best"
  log "$dehp eval --task=$task --noise=$sigma --policy=$policy --oracle=$best --episodes=1000 --seeds=3 --seed=7001 --threads=$threads --out=$final"
  "$dehp" eval --task=$task --noise="$sigma" --policy="$policy" --oracle="$best" \
    --episodes=1000 --seeds=3 --seed=7001 --threads="$threads" --out="$final.partial" |
    tee "${final%.json}.txt"
  mv "$final.partial" "$final"
done
log "table1 oracle done: $name"
