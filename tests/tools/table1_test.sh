#!/usr/bin/env bash
# tools/experiments/table1.py on a small synthetic sweep and two DEHP runs: the
# best fixed h is picked at each sigma from the final seed's rows only, and
# only once that sigma's sweep is complete; the per-attempt rates are ratios
# of completion rates, and DEHP's spread is over training runs.
set -euo pipefail
root=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/sweep.csv" <<'CSV'
h,noise,episodes,seeds,seed,policy_crc32c,success_mean,success_std,stage1_mean,stage2_mean,stage3_mean,stage1_std,stage2_std,stage3_std,mean_length,mean_executed_h,calls_per_episode
1,0,10,3,7001,abcd,0.05,0.01,0.5,0.2,0.05,0,0,0,600,1,600
2,0,10,3,7001,abcd,0.2,0.01,0.8,0.4,0.2,0,0,0,500,2,250
3,0,10,3,7001,abcd,0.25,0.01,0.8,0.5,0.25,0,0,0,500,3,170
4,0,10,3,7001,abcd,0.3,0.02,0.9,0.6,0.3,0,0,0,500,4,125
6,0,10,3,7001,abcd,0.2,0.02,0.9,0.5,0.2,0,0,0,500,6,90
8,0,10,3,7001,abcd,0.1,0.02,0.9,0.3,0.1,0,0,0,500,8,62
8,0,10,3,9001,abcd,0.9,0.02,0.9,0.9,0.9,0,0,0,500,8,62
12,0,10,3,7001,abcd,0.05,0.02,0.6,0.2,0.05,0,0,0,500,12,50
16,0,10,3,7001,abcd,0.02,0.02,0.5,0.1,0.02,0,0,0,500,16,40
2,0.1,10,3,7001,abcd,0.1,0.01,0.5,0.25,0.1,0,0,0,500,2,250
CSV
for run in 1 2; do
  s=$((3 + run)); printf '{"episodes_per_seed": 10, "num_seeds": 3, "action_noise": 0, "success_mean": 0.%d, "success_std": 0.03, "stage_mean": [0.95, 0.76, 0.%d], "stage_std": [0, 0, 0], "mean_length": 400, "mean_executed_h": 5.0, "calls_per_episode": 80, "seeds": []}\n' $s $s > "$work/run${run}_sampled.json"
done
cp "$work/run1_sampled.json" "$work/run1_greedy.json"
/usr/bin/python3 "$root/tools/experiments/table1.py" --sweep "$work/sweep.csv" --seed 7001 \
  --dehp "$work"/run*.json --out "$work/out" > /dev/null
/usr/bin/python3 - "$work/out/table1.csv" <<'PY'
import csv, sys
rows = {(r["sigma"], r["method"]): r for r in csv.DictReader(open(sys.argv[1]))}
# sigma 0.1 has one h of eight: no best_fixed there yet.
assert set(rows) == {("0", f"fixed_h{h}") for h in (1, 2, 3, 4, 6, 8, 12, 16)} | {
    ("0", "best_fixed"), ("0.1", "fixed_h2"), ("0", "dehp_sampled"), ("0", "dehp_greedy")}, rows.keys()
assert rows[("0", "best_fixed")]["h"] == "4"  # h = 8's 0.9 is from another seed
assert abs(float(rows[("0", "fixed_h4")]["stage2_attempt"]) - 0.6667) < 1e-4
assert abs(float(rows[("0", "fixed_h4")]["stage3_attempt"]) - 0.5) < 1e-4
s = rows[("0", "dehp_sampled")]
assert s["train_runs"] == "2" and abs(float(s["success_mean"]) - 0.45) < 1e-4
assert abs(float(s["success_std"]) - 0.0707) < 1e-4  # over the two runs, not the seeds
g = rows[("0", "dehp_greedy")]
assert g["train_runs"] == "1" and abs(float(g["success_std"]) - 0.03) < 1e-4
assert s["eval_seeds"] == "7001-7003" and s["episodes"] == "30"
PY
grep -q "best_fixed" "$work/out/table1.md"
# The other systems' tables: one stage (bimanual), their own h set, a leading
# randomization column and another file name.
cat > "$work/sweep1.csv" <<'CSV'
h,noise,episodes,seeds,seed,policy_crc32c,success_mean,success_std,stage1_mean,stage1_std,mean_length,mean_executed_h,calls_per_episode
1,0,10,3,7001,abcd,0.1,0.01,0.1,0.01,190,1,190
8,0,10,3,7001,abcd,0.3,0.01,0.3,0.01,150,8,19
16,0,10,3,7001,abcd,0.2,0.01,0.2,0.01,150,16,10
CSV
printf '{"episodes_per_seed": 10, "num_seeds": 3, "action_noise": 0, "success_mean": 0.5, "success_std": 0.05, "stage_mean": [0.5], "stage_std": [0.05], "mean_length": 120, "mean_executed_h": 6.0, "calls_per_episode": 20, "seeds": []}\n' > "$work/b_greedy.json"
/usr/bin/python3 "$root/tools/experiments/table1.py" --sweep "$work/sweep1.csv" --seed 7001 \
  --hs 1,8,16 --column randomization=low --name table --dehp "$work/b_greedy.json" \
  --out "$work/out1" > /dev/null
/usr/bin/python3 - "$work/out1/table.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert list(rows[0].keys()) == ["randomization", "sigma", "method", "h", "episodes", "eval_seeds",
    "train_runs", "success_mean", "success_std", "stage1_attempt", "calls_per_episode"], rows[0].keys()
by = {r["method"]: r for r in rows}
assert by["best_fixed"]["h"] == "8" and all(r["randomization"] == "low" for r in rows)
assert by["dehp_greedy"]["stage1_attempt"] == "0.5000"
PY
grep -q "| randomization | σ |" "$work/out1/table.md"
# Without h = 16 the sweep is incomplete: no best_fixed; a DEHP file with
# another stage count is refused.
/usr/bin/python3 "$root/tools/experiments/table1.py" --sweep "$work/sweep1.csv" --seed 7001 \
  --hs 1,8,16,32 --out "$work/out2" > /dev/null 2>&1
if grep -q best_fixed "$work/out2/table1.csv"; then
  echo "an incomplete sweep got a best_fixed row" >&2; exit 1
fi
if /usr/bin/python3 "$root/tools/experiments/table1.py" --sweep "$work/sweep1.csv" --seed 7001 \
    --dehp "$work/run1_sampled.json" --out "$work/out3" > /dev/null 2>&1; then
  echo "a 3-stage DEHP evaluation was accepted against a 1-stage sweep" >&2; exit 1
fi
if /usr/bin/python3 "$root/tools/experiments/table1.py" --sweep "$work/sweep1.csv" --seed 7001 \
    --column sigma=1 --out "$work/out4" > /dev/null 2>&1; then
  echo "a --column named like a standard column was accepted" >&2; exit 1
fi
echo "table1 test passed"
