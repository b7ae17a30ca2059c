#!/usr/bin/env bash
# End-to-end pipeline on point_insert with tiny models: collect -> HDF5 (read
# back by h5py) -> pretrain (+ resume) -> eval -> sweep (+ resume) ->
# train-local (+ resume, which must continue exactly), and the clear errors
# for bad inputs along the way.
set -euo pipefail
dehp=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
py=/usr/bin/python3

expect_fail() {  # expect_fail "<text the error must contain>" cmd...
  local want=$1; shift
  if "$@" > "$work/out.txt" 2>&1; then echo "expected failure: $*"; cat "$work/out.txt"; exit 1; fi
  grep -q -- "$want" "$work/out.txt" || { echo "missing '$want' in:"; cat "$work/out.txt"; exit 1; }
}

# collect: successful demos only, robomimic layout, readable by h5py
"$dehp" collect --task=point_insert --episodes=40 --out="$work/demos.h5" | tee "$work/c.txt"
grep -q "40 demos" "$work/c.txt"
$py - "$work/demos.h5" <<'PY'
import sys, h5py
f = h5py.File(sys.argv[1], "r")
d = f["data"]
assert d.attrs["task"] == b"point_insert", d.attrs["task"]
assert len([k for k in d.keys() if k.startswith("demo_")]) == 40
g = d["demo_0"]
keys = d.attrs["obs_keys"].decode().split(",")
T = g["actions"].shape[0]
assert sum(g["obs"][k].shape[1] for k in keys) == 13 and g["actions"].shape == (T, 3)
assert g["rewards"].shape == (T,) and g["dones"].shape == (T,)
assert g["rewards"][-1] == 1.0 and g["dones"][-1] == 1 and g.attrs["num_samples"] == T
assert abs(g["actions"][:]).max() <= 1.0
PY
expect_fail "already exists" "$dehp" collect --episodes=2 --out="$work/demos.h5"
expect_fail "unknown task 'nope'" "$dehp" collect --task=nope --episodes=2 --out="$work/x.h5"
ls "$work" | grep -q partial && { echo "partial file left behind"; exit 1; }

# bad datasets are refused before training
$py - "$work" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
src = h5py.File(w + "/demos.h5", "r")
with h5py.File(w + "/nan.h5", "w") as f:
    src.copy("data", f)
    a = f["data/demo_3/actions"]; x = a[:]; x[2, 1] = np.nan; a[...] = x
with h5py.File(w + "/nokey.h5", "w") as f:
    src.copy("data", f); del f["data/demo_1/actions"]
with h5py.File(w + "/empty.h5", "w") as f:
    f.create_group("data")
with h5py.File(w + "/shape.h5", "w") as f:
    src.copy("data", f); del f["data/demo_2/obs/point_pos"]
    f["data/demo_2/obs/point_pos"] = np.zeros((5, 3), np.float32)
with h5py.File(w + "/nudged.h5", "w") as f:  # plausible, in range: only the checksum sees it
    src.copy("data", f)
    o = f["data/demo_4/obs/point_pos"]; x = o[:]; x[0, 0] += 0.01; o[...] = x
with h5py.File(w + "/huge.h5", "w") as f:
    src.copy("data", f)
    a = f["data/demo_1/actions"]; x = a[:]; x[0, 0] = 3e38; a[...] = x
with h5py.File(w + "/short.h5", "w") as f:  # the last demo dropped
    src.copy("data", f); del f["data/demo_%d" % (len(src["data"]) - 1)]
PY
pre=(pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto)
expect_fail "demo_3/actions\[2, 1\] = nan is not finite" "$dehp" "${pre[@]}" --demos="$work/nan.h5" --out="$work/p.ckpt"
expect_fail "demo_4: content checksum mismatch" "$dehp" "${pre[@]}" --demos="$work/nudged.h5" --out="$work/p.ckpt"
expect_fail "demo_1/actions\[0, 0\] = 3e+38 is outside" "$dehp" "${pre[@]}" --demos="$work/huge.h5" --out="$work/p.ckpt"
expect_fail "file checksum mismatch" "$dehp" "${pre[@]}" --demos="$work/short.h5" --out="$work/p.ckpt"
expect_fail "demo_1: missing dataset 'actions'" "$dehp" "${pre[@]}" --demos="$work/nokey.h5" --out="$work/p.ckpt"
expect_fail "no demos" "$dehp" "${pre[@]}" --demos="$work/empty.h5" --out="$work/p.ckpt"
expect_fail "rows, but point_pos has 5" "$dehp" "${pre[@]}" --demos="$work/shape.h5" --out="$work/p.ckpt"
expect_fail "does not exist" "$dehp" "${pre[@]}" --demos="$work/missing.h5" --out="$work/p.ckpt"
[[ ! -e "$work/p.ckpt" ]]

# pretrain, interrupted at 100 steps and resumed, equals one straight run
"$dehp" "${pre[@]}" --demos="$work/demos.h5" --out="$work/straight.ckpt" --threads=1
"$dehp" "${pre[@]}" --demos="$work/demos.h5" --out="$work/resumed.ckpt" --threads=1 --stop_after=100
"$dehp" "${pre[@]}" --demos="$work/demos.h5" --out="$work/resumed.ckpt" --threads=1 --resume
cmp "$work/straight.ckpt" "$work/resumed.ckpt"
[[ $(wc -l < "$work/straight.ckpt.loss.csv") -eq 3 ]]
expect_fail "pass --resume" "$dehp" "${pre[@]}" --demos="$work/demos.h5" --out="$work/straight.ckpt"
# a config without a chunk shape takes the task's: the same policy, byte for byte;
# a shape field it does give must agree with the task
grep -v "obs_dim\|action_dim\|horizon" tests/data/point_insert_tiny_policy.textproto > "$work/noshape.textproto"
"$dehp" pretrain --task=point_insert --config="$work/noshape.textproto" --demos="$work/demos.h5" \
    --out="$work/noshape.ckpt" --threads=1 > /dev/null
cmp "$work/straight.ckpt" "$work/noshape.ckpt"
sed 's/^model {/model {\n  shape { horizon: 16 }/' "$work/noshape.textproto" > "$work/h16.textproto"
expect_fail "H 16 but task point_insert has obs 13, action 3, H 8" "$dehp" pretrain --task=point_insert \
    --config="$work/h16.textproto" --demos="$work/demos.h5" --out="$work/h16.ckpt"
policy="$work/straight.ckpt"
# inspect --out: the frozen policy (no resume state), smaller, evaluates the same
"$dehp" inspect "$policy" --out="$work/frozen.ckpt" | grep -q "task config (demos)"
(( $(stat -c %s "$work/frozen.ckpt") * 2 < $(stat -c %s "$policy") ))
expect_fail "holds no training state" "$dehp" "${pre[@]}" --demos="$work/demos.h5" \
    --out="$work/frozen.ckpt" --resume
# --half: half the frozen size, reported as such, and it samples
"$dehp" inspect "$work/frozen.ckpt" --out="$work/half.ckpt" --half | grep -q "half precision"
(( $(stat -c %s "$work/half.ckpt") * 10 < $(stat -c %s "$work/frozen.ckpt") * 6 ))
"$dehp" inspect "$work/half.ckpt" | grep -q "^weights: half precision"
"$dehp" eval --task=point_insert --policy="$work/half.ckpt" --h=8 --episodes=4 --seeds=1 \
    | grep -q "success"
expect_fail "give --out" "$dehp" inspect "$work/frozen.ckpt" --half

# eval and sweep (the sweep resumes: a second run reruns nothing)
"$dehp" eval --task=point_insert --policy="$policy" --h=8 --episodes=8 --seeds=2 --out="$work/e.json" \
    | grep "success" > /dev/null
$py -c "import json,sys; r=json.load(open('$work/e.json')); assert len(r['seeds'])==2"
expect_fail "--h must be in 1..8" "$dehp" eval --task=point_insert --policy="$policy" --h=9
sw=(sweep --task=point_insert --policy="$policy" --hs=2,8 --noises=0,0.1 --episodes=4 --seeds=1)
"$dehp" "${sw[@]}" --out="$work/sweep.csv"
[[ $(wc -l < "$work/sweep.csv") -eq 5 ]]
"$dehp" "${sw[@]}" --out="$work/sweep.csv" | grep -c "already in" | grep -q 4
[[ $(wc -l < "$work/sweep.csv") -eq 5 ]]
# ... but not across evaluation seeds: a new --seed reruns every cell beside the old rows
"$dehp" "${sw[@]}" --seed=5 --out="$work/sweep.csv" > "$work/sw5.txt"
! grep -q "already in" "$work/sw5.txt"
[[ $(wc -l < "$work/sweep.csv") -eq 9 ]]
[[ $(awk -F, '$5 == 5' "$work/sweep.csv" | wc -l) -eq 4 ]]

# the two-phase oracle: a radius covering the whole table executes h_near only, a
# vanishing one h_far only (its own CSV, keyed h_near,h_far,radius_mm; resumable)
or=(sweep --task=point_insert --policy="$policy" --hs=2,8 --noises=0 --episodes=2 --seeds=1
    --oracle_radii_mm=0.001,5000 --out="$work/oracle.csv")
"$dehp" "${or[@]}" > /dev/null
$py - "$work/oracle.csv" <<'PY'
import csv, sys
rows = {(r["h_near"], r["h_far"], r["radius_mm"]): float(r["mean_executed_h"]) for r in csv.DictReader(open(sys.argv[1]))}
assert len(rows) == 8, rows
assert rows[("2", "8", "5000")] == 2.0 and rows[("8", "2", "5000")] == 8.0, rows
assert rows[("2", "8", "0.001")] == 8.0 and rows[("8", "2", "0.001")] == 2.0, rows
PY
"$dehp" "${or[@]}" | grep -c "already in" | grep -q 8

# the policy records its task: another point_insert layout is refused (and so
# is pretraining on demos of another layout), unless asked for explicitly
printf 'name: "point_insert"\npoint_insert { clearance_mm: 3 }\n' > "$work/other.textproto"
expect_fail "different task than --task" "$dehp" eval --task="$work/other.textproto" \
    --policy="$policy" --h=8 --episodes=2 --seeds=1
expect_fail "clearance_mm" "$dehp" eval --task="$work/other.textproto" \
    --policy="$policy" --h=8 --episodes=2 --seeds=1
"$dehp" eval --task="$work/other.textproto" --policy="$policy" --h=8 --episodes=2 --seeds=1 \
    --allow_task_mismatch > "$work/mismatch.txt" 2>&1
grep -q "warning (--allow_task_mismatch)" "$work/mismatch.txt"
expect_fail "dataset '$work/demos.h5' was made for a different task" "$dehp" pretrain \
    --task="$work/other.textproto" --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/demos.h5" --out="$work/other.ckpt"

# train-local: 4 iterations straight vs 2 + resume 2 give the same head
tr=(train-local --task=point_insert --policy="$policy" --config=tests/data/point_insert_tiny_train.textproto)
"$dehp" "${tr[@]}" --out="$work/run_a" --threads=2
"$dehp" "${tr[@]}" --out="$work/run_b" --threads=1 --stop_after=2
"$dehp" "${tr[@]}" --out="$work/run_b" --threads=1 --resume | grep "resumed from" > /dev/null
cmp "$work/run_a/head.ckpt" "$work/run_b/head.ckpt"
[[ $(wc -l < "$work/run_b/metrics.csv") -eq 5 ]]
[[ $(ls "$work/run_a" | grep -c '^ckpt-') -eq 2 ]]
grep -q h_vs_distance "$work/run_a/eval.jsonl"
"$dehp" eval --task=point_insert --policy="$policy" --head="$work/run_a/head.ckpt" --episodes=4 --seeds=1 \
    --out="$work/head.json" | grep "mean chosen h by task phase" > /dev/null
# beside the JSON: the traced episode (pi_len per decision) and the two plots
$py - "$work/head.json" "$work/head.trace.json" <<'PY'
import json, sys
r, t = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert {p["phase"] for p in r["decisions"]["h_by_phase"]} == {"approach", "align", "insert"}
assert sum(p["decisions"] for p in r["decisions"]["h_by_phase"]) > 0
d = t["decisions"]
assert t["horizon"] == 8 and len(d) > 1 and d[0]["t"] == 0
assert all(abs(sum(x["probs"]) - 1) < 1e-3 and len(x["probs"]) == 8 for x in d)
assert all(b["t"] == a["t"] + a["executed"] for a, b in zip(d, d[1:]))  # one episode, in order
PY
[[ -s "$work/head_heatmap.png" && -s "$work/head_phases.png" ]]
"$dehp" eval --task=point_insert --policy="$policy" --head="$work/run_a/head.ckpt" --episodes=2 --seeds=1 \
    --greedy > "$work/greedy.txt"
grep -q "greedy head" "$work/greedy.txt"
expect_fail "--greedy applies to a trained head" "$dehp" eval --task=point_insert --policy="$policy" --greedy
# train configs: a set field out of range is refused, naming the file and the field
for bad in "envs: -5" "iterations: -1" "keep_checkpoints: -1" "checkpoint_every: 0" "envs: 2000000000"; do
  echo "$bad" > "$work/bad_train.textproto"
  expect_fail "train config '$work/bad_train.textproto': ${bad%%:*} must be in" "$dehp" train-local \
      --task=point_insert --policy="$policy" --config="$work/bad_train.textproto" --out="$work/run_bad"
done
[[ ! -e "$work/run_bad" ]]
# a head is only evaluated with the base policy it was trained on
"$dehp" "${pre[@]}" --demos="$work/demos.h5" --out="$work/seed2.ckpt" --threads=1 --seed=2
expect_fail "was trained on the base policy with checkpoint CRC" "$dehp" eval --task=point_insert \
    --policy="$work/seed2.ckpt" --head="$work/run_a/head.ckpt" --episodes=2 --seeds=1
expect_fail "already holds a run" "$dehp" "${tr[@]}" --out="$work/run_a"
# a corrupt newest checkpoint is skipped with a warning
newest=$(ls "$work/run_b"/ckpt-* | tail -1)
head -c 100 "$newest" > "$newest.tmp" && mv "$newest.tmp" "$newest"
"$dehp" "${tr[@]}" --out="$work/run_b" --steps=4 --resume 2>&1 | grep "warning: skipping" > /dev/null
echo "pipeline test passed"
