#!/usr/bin/env bash
# tools/experiments/demo_scale.sh end to end at toy sizes (3 and 4 demos, a [32]x3
# policy pretrained in warm-restart segments of 10 and 20 steps, 2 h, 2 episodes,
# one DEHP iteration on 2 envs): each size gets its demos, its policy in the Table 1
# checkpoints, its sweep, its DEHP run and its table, and the study's table has a
# demos column; a rerun repeats nothing. Then tools/experiments/carry.sh over a lost
# work/: a pretraining stopped after its first segment is carried (12 MB at full
# size, under the commit limit) and continues from there.
set -euo pipefail
root=$1
dehp=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$root"
source "$(dirname "$0")/lib.sh"  # toy_policy_config, toy_train_config
toy_policy_config configs/multi_insertion_rack_policy.textproto "$work/policy.textproto"
toy_train_config configs/multi_insertion_train.textproto "$work/train.textproto"
out=$work/multi_insertion_demo_scale
t1=$work/t1
export DEHP=$dehp POLICY_CONFIG=$work/policy.textproto TRAIN_CONFIG=$work/train.textproto \
  SEGMENTS=10,20 HS=1,16 EPISODES=2 SEEDS=1 STEPS=1 EVAL_EPISODES=2 EVAL_SEEDS=1 THREADS=1 \
  OUT=$out T1=$t1
tools/experiments/demo_scale.sh 3,4 > "$work/log1.txt" 2>&1 ||
  { tail -30 "$work/log1.txt"; echo "FAIL: demo_scale.sh" >&2; exit 1; }
for n in 3 4; do
  for f in "$t1/checkpoints/p512x240k_d$n.ckpt" "$t1/checkpoints/head_p512x240k_d${n}_s0_r1.ckpt" \
      "$out/sweep_d$n.csv" "$out/d$n/table1.csv" "$out/p512x240k_d${n}_pretrain_loss.csv" \
      "$t1/dehp/p512x240k_d${n}_s0_r1/eval_greedy.json"; do
    [[ -s $f ]] || { echo "FAIL: no $f" >&2; exit 1; }
  done
done
/usr/bin/python3 - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/table.csv")))
assert list(rows[0])[0] == "demos", rows[0]
assert {r["demos"] for r in rows} == {"3", "4"}, rows
assert {r["method"] for r in rows} >= {"best_fixed", "dehp_sampled", "dehp_greedy"}, rows
steps = [int(r["step"]) for r in csv.DictReader(open(f"{out}/p512x240k_d3_pretrain_loss.csv"))]
assert steps[-1] == 20 and len(steps) == len(set(steps)), steps  # both segments, no repeats
PY
tools/experiments/demo_scale.sh 3,4 > "$work/log2.txt" 2>&1
if grep -E "dehp (collect|pretrain|train|eval) " "$work/log2.txt"; then
  echo "FAIL: the rerun repeated a finished step" >&2; exit 1
fi
# A pretraining stopped after its first segment (the state demo_scale.sh leaves:
# the part at step 10 and that segment's marker), on a machine that then loses work/.
rm -r "$t1/checkpoints/p512x240k_d3.ckpt" "$out/sweep_d3.csv" "$t1/dehp/p512x240k_d3_s0_r1" \
  "$t1/checkpoints/head_p512x240k_d3_s0_r1.ckpt" "$t1/work/dehp_p512x240k_d3_s0_r1" \
  "$out/work"/p512x240k_d3.*
"$dehp" pretrain --task=configs/multi_insertion_rack_dt4.textproto --demos="$out/work/demos_d3.h5" \
  --config="$POLICY_CONFIG" --out="$out/work/p512x240k_d3.ckpt" --threads=1 --steps=10 > /dev/null 2>&1
touch "$out/work/p512x240k_d3.10.done"
tools/experiments/carry.sh "$out" > "$work/carry.txt" 2>&1 || { cat "$work/carry.txt" >&2; exit 1; }
grep -q "then: git add -A $out/carry/p512x240k_d3$" "$work/carry.txt" ||
  { echo "FAIL: carry.sh did not carry (only) the unfinished pretraining:" >&2; cat "$work/carry.txt" >&2; exit 1; }
[[ -f $out/carry/p512x240k_d3/p512x240k_d3.10.done ]] ||
  { echo "FAIL: the carry lacks the finished segment's marker" >&2; ls "$out/carry/p512x240k_d3" >&2; exit 1; }
rm -rf "$out/work"
tools/experiments/demo_scale.sh 3 > "$work/log3.txt" 2>&1 ||
  { tail -30 "$work/log3.txt"; echo "FAIL: the rerun from the carry" >&2; exit 1; }
grep -q "resuming pretraining from the carried-over" "$work/log3.txt" && grep -q "(resuming at 10)" "$work/log3.txt" ||
  { echo "FAIL: the pretraining did not continue from its carry" >&2; cat "$work/log3.txt" >&2; exit 1; }
if grep -E "dehp pretrain .*--steps=10 " "$work/log3.txt"; then
  echo "FAIL: the carried, finished first segment ran again" >&2; exit 1
fi
[[ ! -e $out/carry/p512x240k_d3 && -s $t1/checkpoints/p512x240k_d3.ckpt ]] ||
  { echo "FAIL: the spent carry was kept, or no policy was written" >&2; exit 1; }
/usr/bin/python3 - "$out/p512x240k_d3_pretrain_loss.csv" <<'PY'
import csv, sys
steps = [int(r["step"]) for r in csv.DictReader(open(sys.argv[1]))]
assert steps[-1] == 20 and len(steps) == len(set(steps)), steps
PY
# A carry left behind although the policy exists (say, committed by a session that
# finished the pretraining elsewhere) is dropped by the next run, which pretrains nothing.
mkdir -p "$out/carry/p512x240k_d3" && touch "$out/carry/p512x240k_d3/p512x240k_d3.10.done"
tools/experiments/demo_scale.sh 3 > "$work/log4.txt" 2>&1 || { tail -30 "$work/log4.txt"; exit 1; }
[[ ! -e $out/carry/p512x240k_d3 ]] && ! grep -q "dehp pretrain " "$work/log4.txt" ||
  { echo "FAIL: a spent carry beside a finished policy was kept, or pretraining ran" >&2; exit 1; }
echo "demo_scale test passed"
