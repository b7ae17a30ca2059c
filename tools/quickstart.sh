#!/usr/bin/env bash
# The main job on a built-in default, end to end on point_insert (633 s
# on 2 cores, measured 2026-12-21): expert demos -> base-policy pretraining -> DEHP
# training with a dehp-learner and a dehp-actor process on loopback
# (`dehp train`) -> a table of every fixed horizon h = 1..16 vs the DEHP head
# on held-out evaluation seeds (1-3; the task was designed on seed 9001).
# The task (configs/point_insert_quickstart.textproto) has an interior best
# fixed h and a state-dependent horizon that beats it (results/README.md).
#
#   tools/quickstart.sh [OUT_DIR]      (default: quickstart/; rerun resumes)
set -euo pipefail
dehp=${DEHP:-build/tools/dehp}
out=${1:-quickstart}
task=configs/point_insert_quickstart.textproto
mkdir -p "$out"
step() { echo; echo "== $*"; }
start=$SECONDS

step "1/4 collect 1000 expert demonstrations (action noise 0.05)"
[[ -f $out/demos.h5 ]] || "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$out/demos.h5
step "2/4 pretrain the diffusion base policy ([512]x3, 12000 steps)"
if [[ ! -f $out/policy.done ]]; then
  resume=(); [[ -f $out/policy.ckpt ]] && resume=(--resume)
  "$dehp" pretrain --task=$task --demos=$out/demos.h5 --config=configs/point_insert_policy.textproto \
    --steps=12000 --out=$out/policy.ckpt --force "${resume[@]}"
  touch $out/policy.done
fi
step "3/4 DEHP: learner + actor processes (400 PPO iterations at action noise 0.1), then"
echo "    every fixed h = 1..16 and the trained head on held-out seeds (100 episodes x 3 seeds)"
"$dehp" train --task=$task --noise=0.1 --policy=$out/policy.ckpt \
  --config=configs/point_insert_train.textproto --steps=400 --out=$out/dehp --actors=1 \
  --actor_threads=2 --compare_hs=1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16 --episodes=100 --seeds=3
step "4/4 what the head chose: pi_len over one episode, and h by phase and distance"
"$dehp" eval --task=$task --noise=0.1 --policy=$out/policy.ckpt --head=$out/dehp/run/head.ckpt \
  --episodes=50 --seeds=1 --seed=101 --out=$out/dehp/head.json --video=1 | tail -n 13
echo
echo "quickstart: done in $((SECONDS - start)) s. Table: $out/dehp/comparison.txt (.json);"
echo "heatmaps: $out/dehp/head_heatmap.png, $out/dehp/head_phases.png;"
echo "video of the head: $out/dehp/head_video_ep0.mp4 (contact sheet head_video_sheet.png);"
echo "learner metrics: $out/dehp/run/metrics.jsonl; logs: $out/dehp/logs/."
echo "Full experiments: tools/experiments/point_insert.sh"
