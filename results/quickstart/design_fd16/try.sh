#!/bin/bash
# usage: try.sh NAME TASKCFG
# The design runs of 2026-12-21 (results/README.md, quickstart): NAME fd16, TASKCFG
# configs/point_insert_quickstart.textproto; OUT (default /tmp/qst) holds the work files.
set -e
cd /work/main; d=build/tools/dehp; n=$1; t=$2; o=${OUT:-/tmp/qst}/$n; mkdir -p $o
[[ -f $o/demos.h5 ]] || $d collect --task=$t --episodes=1000 --noise=0.05 --out=$o/demos.h5 --threads=2
[[ -f $o/policy.done ]] || { $d pretrain --task=$t --demos=$o/demos.h5 --config=configs/point_insert_policy.textproto --steps=12000 --out=$o/policy.ckpt --force && touch $o/policy.done; }
$d sweep --task=$t --policy=$o/policy.ckpt --hs=1,2,4,8,12,16 --noises=0,0.1 --episodes=100 --seeds=2 --seed=9001 --threads=2 --out=$o/sweep.csv
$d sweep --task=$t --policy=$o/policy.ckpt --oracle_radii_mm=15,30 --hs=1,4,12,16 --noises=0.1 --episodes=100 --seeds=2 --seed=9001 --threads=2 --out=$o/oracle.csv
echo TRY_DONE
