#!/usr/bin/env bash
# The main job on a built-in default, end to end on point_insert (about 10
# minutes on 2 cores): expert demos -> base-policy pretraining -> fixed-horizon
# baseline -> DEHP head training -> DEHP evaluation on held-out seeds.
#
#   tools/quickstart.sh [OUT_DIR]      (default: quickstart/; rerun resumes)
set -euo pipefail
dehp=${DEHP:-build/tools/dehp}
out=${1:-quickstart}
task=configs/point_insert_post.textproto
mkdir -p "$out"
step() { echo; echo "== $*"; }

step "1/5 collect 1000 expert demonstrations (action noise 0.05)"
[[ -f $out/demos.h5 ]] || "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$out/demos.h5
step "2/5 pretrain the diffusion base policy ([512]x3, 12000 steps)"
if [[ ! -f $out/policy.done ]]; then
  resume=(); [[ -f $out/policy.ckpt ]] && resume=(--resume)
  "$dehp" pretrain --task=$task --demos=$out/demos.h5 --config=configs/point_insert_policy.textproto \
    --steps=12000 --out=$out/policy.ckpt --force "${resume[@]}"
  touch $out/policy.done
fi
step "3/5 fixed-horizon baseline at action noise 0.1 (100 episodes x 2 seeds per h)"
"$dehp" sweep --task=$task --policy=$out/policy.ckpt --hs=1,2,4,8 --noises=0.1 --episodes=100 \
  --seeds=2 --out=$out/sweep.csv
step "4/5 train the DEHP horizon head (PPO, 200 iterations)"
resume=(); [[ -f $out/dehp/metrics.csv ]] && resume=(--resume)
"$dehp" train-local --task=$task --noise=0.1 --policy=$out/policy.ckpt \
  --config=configs/point_insert_train.textproto --steps=200 --out=$out/dehp "${resume[@]}"
step "5/5 evaluate DEHP on held-out seeds (100 episodes x 2 seeds)"
"$dehp" eval --task=$task --noise=0.1 --policy=$out/policy.ckpt --head=$out/dehp/head.ckpt \
  --episodes=100 --seeds=2 --out=$out/dehp_eval.json
echo
echo "quickstart: done. Fixed-h table: $out/sweep.csv; DEHP: $out/dehp_eval.json;"
echo "training metrics: $out/dehp/metrics.csv. Full experiments: tools/experiments/point_insert.sh"
