#!/usr/bin/env bash
# Physics-solver settings of the arm tasks (issue 17, item 2): for each setting,
# the expert's success at sigma 0 and 0.1 on 200 seeds, the pass-through check
# (a peg 1 mm wider than its hole must never complete a stage: 20 episodes),
# and control steps/s (`dehp bench envs`, expert-driven and zero-action, one
# thread). One CSV row per (task, setting); resumable (done rows are skipped).
#
#   tools/experiments/physics_study.sh [OUT_DIR]   (default results/physics_study)
#
# A setting is a PhysicsConfig textproto fragment (proto/dehp/v1/task.proto).
# env: DEHP (binary), TASKS / SETTINGS (space-separated labels: run only those rows of
# the lists below; default all), EPISODES (expert episodes per sigma, default 200).
set -euo pipefail
out=${1:-results/physics_study}
dehp=${DEHP:-build/tools/dehp}
work=$out/work
mkdir -p "$out" "$work"
csv=$out/physics.csv
[[ -f $csv ]] || echo "task,setting,expert_s0,expert_s01,passthrough_success,expert_ctl_per_s,zero_ctl_per_s,raw_ctl_per_s" >"$csv"

settings=(
  "default|"
  "it20_tol1e-6|iterations: 20 tolerance: 1e-6"
  "dt4ms|timestep_ms: 4"
  "dt5ms|timestep_ms: 5"
  "dt8ms|timestep_ms: 8"
)
# label|task name|task body (any TaskConfig fields)|the body with a part too wide to fit
tasks=(
  "multi_insertion|multi_insertion|multi_insertion { shared_jitter: true relative_features: true randomization_mm: 20 }|multi_insertion { shared_jitter: true relative_features: true randomization_mm: 20 peg1_clearance_mm: -1 allow_interference: true }"
  "bimanual_insertion|bimanual_insertion|bimanual_insertion { }|bimanual_insertion { tip_radius_mm: 3.5 allow_interference: true }"
  # configs/bimanual_insertion_tilted.textproto, issue 15's variant (randomised meeting pose,
  # the paper's 200-step limit)
  "bimanual_insertion_tilted|bimanual_insertion|max_steps: 200 bimanual_insertion { meet_yaw_deg: 30 meet_pitch_deg: 20 }|max_steps: 200 bimanual_insertion { meet_yaw_deg: 30 meet_pitch_deg: 20 tip_radius_mm: 3.5 allow_interference: true }"
)
episodes=${EPISODES:-200}
selected() { [[ -z $2 ]] || [[ " $2 " == *" $1 "* ]]; }
# A label in TASKS or SETTINGS that names no row is a typo, not an empty study.
known_tasks=" $(for t in "${tasks[@]}"; do printf '%s ' "${t%%|*}"; done)"
known_settings=" $(for s in "${settings[@]}"; do printf '%s ' "${s%%|*}"; done)"
for l in ${TASKS:-}; do
  [[ $known_tasks == *" $l "* ]] || { echo "physics_study.sh: TASKS: unknown '$l' (known:$known_tasks)" >&2; exit 2; }
done
for l in ${SETTINGS:-}; do
  [[ $known_settings == *" $l "* ]] || { echo "physics_study.sh: SETTINGS: unknown '$l' (known:$known_settings)" >&2; exit 2; }
done

# success fraction from collect's summary line "... N/M successful"
success_of() { sed -n 's/.* \([0-9]*\)\/\([0-9]*\) successful.*/\1 \2/p' "$1" | tail -1 | awk '{printf "%.3f", $1 / $2}'; }

for t in "${tasks[@]}"; do
  IFS='|' read -r task task_name body wide <<<"$t"
  selected "$task" "${TASKS:-}" || continue
  for s in "${settings[@]}"; do
    IFS='|' read -r name phys <<<"$s"
    selected "$name" "${SETTINGS:-}" || continue
    grep -q "^$task,$name," "$csv" && continue
    cfg=$work/${task}_$name.textproto
    printf 'name: "%s"\n%s\nphysics { %s }\n' "$task_name" "$body" "$phys" >"$cfg"
    wcfg=$work/${task}_${name}_wide.textproto
    printf 'name: "%s"\n%s\nphysics { %s }\n' "$task_name" "$wide" "$phys" >"$wcfg"
    echo "== $task $name: $phys"
    "$dehp" collect --task="$cfg" --episodes="$episodes" --noise=0 --seed=11 --threads=2 \
      --out="$work/x.h5" --force >"$work/${task}_${name}_s0.log" 2>&1
    "$dehp" collect --task="$cfg" --episodes="$episodes" --noise=0.1 --seed=12 --threads=2 \
      --out="$work/x.h5" --force >"$work/${task}_${name}_s01.log" 2>&1 || true
    "$dehp" collect --task="$wcfg" --episodes=20 --noise=0 --seed=13 --threads=2 \
      --out="$work/x.h5" --force --keep_failed >"$work/${task}_${name}_wide.log" 2>&1 || true
    "$dehp" bench envs --tasks="$cfg" --envs=8 --seconds=3 >"$work/${task}_${name}_bench.log" 2>&1
    # bench row: task raw direct runner1T of-raw of-dir runner2T scaling expert1T us/ctl
    read -r raw one expert <<<"$(awk -v c="$cfg" '$1 == c {print $2, $4, $9}' "$work/${task}_${name}_bench.log")"
    row="$task,$name,$(success_of "$work/${task}_${name}_s0.log"),$(success_of "$work/${task}_${name}_s01.log"),$(success_of "$work/${task}_${name}_wide.log"),$expert,$one,$raw"
    echo "$row" | tee -a "$csv"
  done
done
rm -f "$work/x.h5"
