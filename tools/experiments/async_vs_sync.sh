#!/usr/bin/env bash
# Async against sync learner mode (issue 17 item 3): DEHP on point_insert_post at
# action noise 0.1, 3 training seeds per mode, 2 actor processes, the same
# iterations and config otherwise (configs/point_insert_train.textproto); and
# async_cpi, async learning from a sync iteration's worth of chunks per update.
# Writes OUT (default results/async_vs_sync/): metrics_<mode>_s<seed>.jsonl (the
# learners' per-iteration metrics), eval_<mode>_s<seed>.json (the trained head on
# held-out seeds), curves.png (training success against env steps and wall time)
# and summary.txt (tools/experiments/async_vs_sync.py).
#
#   tools/experiments/async_vs_sync.sh        (rerun resumes; finished runs are kept)
#
# env: DEHP (binary), OUT, MODES (default "sync async async_cpi"), ASYNC_STEPS
#   (async iterations, default 200). Until 2026-12-19 an async iteration learned
#   from a quarter of a sync iteration's chunks, and the 2026-12-18 runs in
#   results/async_vs_sync/ used ASYNC_STEPS=880 to reach sync's env steps; since
#   then (IterationBuffer::AsyncIterationChunks) it is sized as a sync iteration,
#   so 200 async iterations cover about sync's 200 (results/async_vs_sync_v2/).
set -euo pipefail
dehp=${DEHP:-build/tools/dehp}
py=${PYTHON:-/usr/bin/python3}
out=${OUT:-results/async_vs_sync}
modes=(${MODES:-sync async async_cpi})
work=$out/work
task=configs/point_insert_post.textproto
mkdir -p "$work"

[[ -f $work/demos.h5 ]] ||
  "$dehp" collect --task=$task --episodes=1000 --noise=0.05 --out=$work/demos.h5
if [[ ! -f $work/policy.done ]]; then
  resume=(); [[ -f $work/policy.ckpt ]] && resume=(--resume)
  "$dehp" pretrain --task=$task --demos=$work/demos.h5 \
    --config=configs/point_insert_policy.textproto --steps=12000 --out=$work/policy.ckpt \
    --force "${resume[@]}"
  touch $work/policy.done
fi

for seed in 1 2 3; do
  sed "s/^seed: 1$/seed: $seed/" configs/point_insert_train.textproto > $work/train_s$seed.textproto
  # async_cpi: async with a sync iteration's worth of chunks per update
  # (~2,050 measured: 32 envs x ~9.4k env steps x 0.218 chunks per env step),
  # which separates the effect of stale weights from that of the update rate.
  { cat $work/train_s$seed.textproto; echo "chunks_per_iteration: 2048"; } \
    > $work/train_cpi_s$seed.textproto
  for mode in "${modes[@]}"; do
    run=$work/${mode}_s$seed
    [[ -f $run/done ]] && continue
    echo "== $mode, training seed $seed"
    # The summary compares the curves at the env steps every run reached.
    steps=200 config=$work/train_s$seed.textproto learner_mode=$mode
    [[ $mode == async ]] && steps=${ASYNC_STEPS:-200}
    [[ $mode == async_cpi ]] && config=$work/train_cpi_s$seed.textproto learner_mode=async
    "$dehp" train --task=$task --noise=0.1 --policy=$work/policy.ckpt \
      --config=$config --mode=$learner_mode --actors=2 --out=$run --steps=$steps \
      --compare_hs=8 --episodes=100 --seeds=2 | tee $run.log
    cp $run/run/metrics.jsonl $out/metrics_${mode}_s$seed.jsonl
    cp $run/comparison.json $out/eval_${mode}_s$seed.json
    touch $run/done
  done
done

files=() labels=()
for mode in "${modes[@]}"; do
  for seed in 1 2 3; do files+=($out/metrics_${mode}_s$seed.jsonl); labels+=($mode); done
done
"$py" tools/experiments/plot_dehp_curve.py $out/curves.png "${files[@]}" \
  --labels "$(IFS=,; echo "${labels[*]}")" --title "point_insert_post, sigma 0.1: sync vs async"
"$py" tools/experiments/async_vs_sync.py $out | tee $out/summary.txt
