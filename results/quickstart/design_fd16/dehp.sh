#!/bin/bash
# usage: dehp.sh NAME TASKCFG ITERS [TRAINCFG]
# The DEHP run of the design record: dehp.sh fd16 configs/point_insert_quickstart.textproto 400
# (after try.sh; OUT as there).
set -e
cd /work/main; d=build/tools/dehp; n=$1; t=$2; it=$3; cfg=${4:-configs/point_insert_train.textproto}; o=${OUT:-/tmp/qst}/$n; r=$o/dehp$it
SECONDS=0
$d train --task=$t --noise=0.1 --policy=$o/policy.ckpt --config=$cfg --out=$r --actors=1 --actor_threads=2 --steps=$it --compare_hs= 2>&1 | grep -v "^train: iteration" | tail -5
echo "train seconds $SECONDS"
$d eval --task=$t --noise=0.1 --policy=$o/policy.ckpt --head=$r/run/head.ckpt --episodes=100 --seeds=2 --seed=9001 --threads=2 --out=$r/eval_s.json | tail -15
$d eval --task=$t --noise=0.1 --policy=$o/policy.ckpt --head=$r/run/head.ckpt --greedy --episodes=100 --seeds=2 --seed=9001 --threads=2 --out=$r/eval_g.json | tail -4
echo DEHP_DONE $SECONDS
