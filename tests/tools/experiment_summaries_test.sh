#!/usr/bin/env bash
# tools/experiments/demo_scale.py and async_vs_sync.py on small synthetic
# inputs: demo_scale keeps only sigma 0 rows, puts the demos column first and
# refuses a missing table; async_vs_sync compares every run at the fewest env
# steps any run reached and averages its last fifth. Also tools/experiments/queue.sh
# in a fake checkout (order, private copies, the stop at a failing step).
set -euo pipefail
root=$1
py=/usr/bin/python3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# demo_scale.py: two sizes, each a table1.csv with a sigma 0 and a sigma 0.1 row.
h="sigma,method,h,episodes,eval_seeds,train_runs,success_mean,success_std,stage1_attempt,stage2_attempt,stage3_attempt,calls_per_episode"
for n in 300 700; do
  mkdir -p "$work/d$n"
  {
    echo "$h"
    echo "0,best_fixed,3,3000,7001-7003,0,0.$((n / 100))0,0.01,0.9,0.9,0.9,160"
    echo "0,dehp_sampled,3.1,3000,7001-7003,1,0.$((n / 100 + 1))0,0.02,0.9,0.9,0.9,130"
    echo "0.1,best_fixed,3,3000,7001-7003,0,0.11,0.01,0.9,0.9,0.9,160"
  } > "$work/d$n/table1.csv"
done
$py "$root/tools/experiments/demo_scale.py" --out "$work/ds" 700="$work/d700/table1.csv" \
  300="$work/d300/table1.csv" > /dev/null
$py - "$work/ds/table.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert list(rows[0])[0] == "demos", rows[0]
assert [(r["demos"], r["method"]) for r in rows] == [
    ("300", "best_fixed"), ("300", "dehp_sampled"), ("700", "best_fixed"), ("700", "dehp_sampled")], rows
assert all(r["sigma"] == "0" for r in rows)
assert rows[3]["success_mean"] == "0.80"
PY
test -s "$work/ds/success_vs_demos.png"
if $py "$root/tools/experiments/demo_scale.py" --out "$work/ds2" 500="$work/missing.csv" 2> /dev/null; then
  echo "demo_scale.py accepted a missing table" >&2
  exit 1
fi

# async_vs_sync.py: sync reaches 1000 env steps, async only 500; async's
# success is 0.5 throughout, sync's 0.2 up to 400 env steps and 0.8 after.
mkdir -p "$work/avs"
for i in $(seq 0 9); do
  s=$(( (i + 1) * 100 ))
  succ=0.2; ((s > 400)) && succ=0.8
  echo "{\"iteration\": $i, \"env_steps\": $s, \"success\": $succ, \"time\": $((1000 + i))}" >> "$work/avs/metrics_sync_s1.jsonl"
  ((i < 5)) && echo "{\"iteration\": $i, \"env_steps\": $s, \"success\": 0.5, \"time\": $((1000 + 2 * i))}" >> "$work/avs/metrics_async_s1.jsonl"
done
out=$($py "$root/tools/experiments/async_vs_sync.py" "$work/avs")
grep -q "common budget: 500 env steps" <<< "$out" || { echo "$out" >&2; exit 1; }
# The last fifth of 500 env steps is [400, 500]: sync's 0.2 at 400 and 0.8 at 500.
grep -Eq "^sync +1 +1000 .* 50\.0%" <<< "$out" || { echo "$out" >&2; exit 1; }
grep -Eq "^async +1 +500 .* 50\.0%" <<< "$out" || { echo "$out" >&2; exit 1; }
# leg_failures.py: final observations of hand-placed legs (leg centre at [22, 25),
# quaternion w x y z at [25, 29), the recess floor at [36, 39)) land in their classes.
$py - "$work/legs.txt" <<'PY'
import math, sys
c45 = math.cos(math.pi / 4)
def line(env, leg, quat, floor=(0.30, 0.0, 0.02)):
    obs = [0.0] * 43
    obs[22:25], obs[25:29], obs[36:39] = leg, quat, floor
    return f"truncated env {env}: " + " ".join(f"{v:.6f}" for v in obs)
up, side = (1, 0, 0, 0), (c45, c45, 0, 0)  # side: 90 degrees about x
lines = [
    line(0, (0.30, 0.0, 0.02 + 0.050 + 0.002), up),  # in the bore, 2 mm above its floor
    line(1, (0.10, 0.10, 0.012), side),              # lying on the table
    line(2, (0.32, 0.05, 0.052), side),              # lying on the tabletop
    line(3, (0.05, -0.15, 0.050), up),               # upright where it stood
    line(4, (0.15, 0.0, 0.20), up),                  # held high, far from the bore
    "some other stderr line",
]
open(sys.argv[1], "w").write("\n".join(lines) + "\n")
PY
$py "$root/tools/experiments/leg_failures.py" "$work/legs.txt" --csv "$work/legs.csv" > "$work/legs_out.txt"
grep -q "^5 failed episodes" "$work/legs_out.txt" || { cat "$work/legs_out.txt" >&2; exit 1; }
$py - "$work/legs.csv" <<'PY'
import csv, sys
got = [r["class"] for r in csv.DictReader(open(sys.argv[1]))]
want = ["upright in the bore", "lying on the table", "lying on the tabletop",
        "upright where it stood", "held above the table"]
assert len(got) == len(want) and all(g.startswith(w) for g, w in zip(got, want)), got
PY
sed 's/^truncated env 0: .*/truncated env 0: 1 2 3/' "$work/legs.txt" > "$work/legs_bad.txt"
if $py "$root/tools/experiments/leg_failures.py" "$work/legs_bad.txt" 2> "$work/legs_err.txt"; then
  echo "FAIL: leg_failures.py read a short observation" >&2; exit 1
fi
grep -q "3 values, not leg_assembly's 43" "$work/legs_err.txt" || { cat "$work/legs_err.txt" >&2; exit 1; }
# strategies_table.py: the best fixed h per sigma, a strategy row, a DEHP run; rows at a
# sigma outside --sigmas are left out, and --timing's ms/episode replaces the rows' own.
st=$work/st
mkdir -p "$st/runs/p_s0_r1"
hdr="h,noise,episodes,seeds,seed,policy_crc32c,success_mean,success_std,stage1_mean,stage2_mean,stage1_std,stage2_std,mean_length,mean_executed_h,calls_per_episode"
{
  echo "$hdr"
  echo "2,0,1000,3,7001,abc,0.60,0.01,0.9,0.6,0.01,0.01,500,2,200,"
  echo "4,0,1000,3,7001,abc,0.70,0.01,0.8,0.7,0.01,0.01,450,4,120,"
  echo "3,0,1000,3,7001,abc,0.70,0.01,0.9,0.7,0.01,0.01,450,3,150,"
  echo "8,0,1000,3,9001,abc,0.90,0.01,0.9,0.9,0.01,0.01,450,8,80,"
  echo "3,0.05,1000,3,7001,abc,0.50,0.01,0.9,0.5,0.01,0.01,450,3,150,"
} | sed 's/,$//' > "$st/sweep.csv"
{
  echo "strategy,params,noise,episodes,seeds,seed,policy_crc32c,success_mean,success_std,stage1_mean,stage2_mean,stage1_std,stage2_std,mean_length,mean_executed_h,calls_per_episode,ms_per_episode"
  echo "speed_cut,fraction=0.5,0,1000,3,7001,abc,0.65,0.02,0.9,0.65,0.01,0.02,460,4,120,999.0"
} > "$st/final.csv"
cat > "$st/runs/p_s0_r1/eval_sampled.json" <<'JSON'
{"action_noise": 0, "success_mean": 0.8, "success_std": 0.01, "stage_mean": [0.95, 0.8],
 "episodes_per_seed": 1000, "num_seeds": 3, "mean_executed_h": 3.5, "calls_per_episode": 130,
 "ms_per_episode": 777.0}
JSON
{
  echo "sigma,strategy,params,episodes,threads,ms_per_episode,calls_per_episode,load_before,load_after"
  echo "0,best_fixed,h=3,30,1,100.00,150,0.1,0.1"
  echo "0,speed_cut,fraction=0.5,30,1,80.00,120,0.1,0.1"
  echo "0,dehp_sampled,,30,1,70.00,130,0.1,0.1"
  echo "0,speed_cut,fraction=0.9,30,1,60.00,120,0.1,0.1"
} > "$st/timing.csv"
$py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --strategies "$st/final.csv" \
  --seed 7001 --dehp "$st/runs/p_s0_r1/eval_sampled.json" --timing "$st/timing.csv" --out "$st/out" > /dev/null
$py - "$st/out/table.csv" <<'PY'
import csv, sys
table = list(csv.DictReader(open(sys.argv[1])))
assert len(table) == 3, table  # no sigma 0.05 row, no seed 9001 cell
rows = {r["strategy"]: r for r in table}
assert set(rows) == {"best_fixed", "speed_cut", "dehp_sampled"}, rows
# the tie at 0.70 goes to h = 3 (more stage progress), as in best_cell.py
assert rows["best_fixed"]["params"] == "h=3" and rows["best_fixed"]["success_mean"] == "0.7000"
assert rows["speed_cut"]["ms_per_episode"] == "80.0", rows["speed_cut"]   # the timing pass's
assert rows["best_fixed"]["ms_per_episode"] == "100.0"
assert rows["dehp_sampled"]["ms_per_episode"] == "70.0", rows["dehp_sampled"]
assert abs(float(rows["dehp_sampled"]["stage2_attempt"]) - 0.8 / 0.95) < 1e-3
PY
grep -q "from one timing pass" "$st/out/table.md" || { echo "FAIL: a one-round pass not named so" >&2; exit 1; }
# a pass of 3 rounds: the markdown gives each row's median ratio to the best fixed h and says
# what the figure is
{
  echo "sigma,strategy,params,episodes,threads,ms_per_episode,calls_per_episode,load_before,load_after,rounds,ms_min,ms_max,ratio_to_best_fixed"
  echo "0,best_fixed,h=3,30,1,100.00,150,0.1,0.1,3,90.00,130.00,1.000"
  echo "0,speed_cut,fraction=0.5,30,1,80.00,120,0.1,0.1,3,70.00,90.00,0.812"
  echo "0,dehp_sampled,,30,1,70.00,130,0.1,0.1,3,60.00,75.00,0.705"
} > "$st/timing_r.csv"
$py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --strategies "$st/final.csv" \
  --seed 7001 --dehp "$st/runs/p_s0_r1/eval_sampled.json" --timing "$st/timing_r.csv" --out "$st/out_r" > /dev/null
grep -q "| 70.0 (0.70x) |" "$st/out_r/table.md" && grep -q "| 100.0 (1.00x) |" "$st/out_r/table.md" &&
  grep -q "the median of 3 rounds" "$st/out_r/table.md" ||
  { echo "FAIL: the rounds' ratios are not in table.md" >&2; cat "$st/out_r/table.md" >&2; exit 1; }
grep -q "^0,dehp_sampled,.*,130.0,70.0.\?$" "$st/out_r/table.csv" ||
  { echo "FAIL: table.csv's ms_per_episode is not the median" >&2; cat "$st/out_r/table.csv" >&2; exit 1; }
# --blend: DEHP run 1's greedy head with blended seams, one row named from its file
mkdir -p "$st/blend"
cat > "$st/blend/final_w0.3_s0.json" <<'JSON'
{"action_noise": 0, "success_mean": 0.85, "success_std": 0.02, "stage_mean": [0.9, 0.85],
 "episodes_per_seed": 1000, "num_seeds": 3, "mean_executed_h": 3.1, "calls_per_episode": 140,
 "ms_per_episode": 700.0, "blend_seams": 0.3}
JSON
$py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --seed 7001 \
  --blend "$st/blend/final_w0.3_s0.json" --out "$st/out_blend" > /dev/null
$py - "$st/out_blend/table.csv" <<'PY'
import csv, sys
rows = {r["strategy"]: r for r in csv.DictReader(open(sys.argv[1]))}
b = rows["dehp_greedy_blend_seams"]
assert b["params"] == "w=0.3" and b["success_mean"] == "0.8500" and b["sigma"] == "0", b
assert abs(float(b["stage2_attempt"]) - 0.85 / 0.9) < 1e-3, b
PY
cp "$st/blend/final_w0.3_s0.json" "$st/blend/final_w0.3_s0.1.json"  # its name says 0.1, it holds 0
if $py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --seed 7001 \
    --blend "$st/blend/final_w0.3_s0.1.json" --out "$st/out_blend2" 2> "$st/err_blend.txt"; then
  echo "FAIL: a blend file whose name and sigma differ was accepted" >&2; exit 1
fi
grep -q "not its name's" "$st/err_blend.txt" || { cat "$st/err_blend.txt" >&2; exit 1; }
sed 's/"blend_seams": 0.3/"blend_seams": 0.5/' "$st/blend/final_w0.3_s0.json" > "$st/blend/w.json"
mv "$st/blend/w.json" "$st/blend/final_w0.3_s0.json"  # a run at another W under this name
if $py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --seed 7001 \
    --blend "$st/blend/final_w0.3_s0.json" --out "$st/out_blend3" 2> "$st/err_blend3.txt"; then
  echo "FAIL: a blend file run at another W than its name's was accepted" >&2; exit 1
fi
grep -q "was not run with --blend_seams=0.3" "$st/err_blend3.txt" || { cat "$st/err_blend3.txt" >&2; exit 1; }
# best_cell.py --seed picks by the same rule
[[ $($py "$root/tools/experiments/best_cell.py" --seed=7001 "$st/sweep.csv" 0 h) == 3 ]] ||
  { echo "best_cell.py --seed=7001 did not pick h = 3" >&2; exit 1; }
[[ $($py "$root/tools/experiments/best_cell.py" "$st/sweep.csv" 0 h) == 8 ]] ||
  { echo "best_cell.py without --seed did not see every seed" >&2; exit 1; }
# A timing row with other knobs than the table's is not used, and says so.
sed -i 's/^0,speed_cut,fraction=0.5,/0,speed_cut,fraction=0.2,/' "$st/timing.csv"
$py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --strategies "$st/final.csv" \
  --seed 7001 --timing "$st/timing.csv" --out "$st/out2" > /dev/null 2> "$st/err.txt"
grep -q "other knobs" "$st/err.txt" || { echo "no warning on stale timing" >&2; exit 1; }
$py - "$st/out2/table.csv" <<'PY'
import csv, sys
rows = {r["strategy"]: r for r in csv.DictReader(open(sys.argv[1]))}
assert rows["speed_cut"]["ms_per_episode"] == "", rows["speed_cut"]
assert rows["best_fixed"]["ms_per_episode"] == "100.0", rows["best_fixed"]
PY
if $py "$root/tools/experiments/strategies_table.py" --sweep "$st/sweep.csv" --seed 7001 \
    --sigmas 0.3 --out "$st/out3" 2> "$st/err3.txt"; then
  echo "a table without rows was written" >&2; exit 1
fi
grep -q "no rows at sigma" "$st/err3.txt" || { cat "$st/err3.txt" >&2; exit 1; }
grep -q "one timing pass" "$st/out/table.md" || { echo "no timing note in table.md" >&2; exit 1; }
test -s "$st/out/pareto.png"
# strategies.sh --table-only (the queue's timing step) rewrites the table from the CSVs
# already there, the timing pass's included, and runs no cell: its dehp fails if called.
tf=$work/table_only
mkdir -p "$tf/tools/experiments" "$tf/results/multi_insertion_t1/checkpoints" \
  "$tf/results/multi_insertion_t1/dehp/p_s0_r1" "$tf/results/horizon_strategies"
cp "$root"/tools/experiments/{strategies.sh,strategies_table.py,table1.py,best_cell.py} "$tf/tools/experiments/"
# (no policy checkpoint: the table does not read it)
cp "$st/sweep.csv" "$tf/results/multi_insertion_t1/table1_sweep_p.csv"
cp "$st/final.csv" "$tf/results/horizon_strategies/final_p.csv"
sed 's/^0,speed_cut,fraction=0.2,/0,speed_cut,fraction=0.5,/' "$st/timing.csv" > "$tf/results/horizon_strategies/timing_p.csv"
cp "$st/runs/p_s0_r1/eval_sampled.json" "$tf/results/multi_insertion_t1/dehp/p_s0_r1/"
printf '#!/bin/sh\necho "dehp ran: $*" >&2; exit 7\n' > "$work/failing_dehp" && chmod +x "$work/failing_dehp"
(cd "$tf" && DEHP=$work/failing_dehp bash tools/experiments/strategies.sh --table-only p > "$work/table_only.txt" 2>&1) ||
  { echo "FAIL: strategies.sh --table-only:" >&2; cat "$work/table_only.txt" >&2; exit 1; }
$py - "$tf/results/horizon_strategies/table.csv" <<'PY'
import csv, sys
rows = {r["strategy"]: r for r in csv.DictReader(open(sys.argv[1]))}
assert set(rows) == {"best_fixed", "speed_cut", "dehp_sampled"}, rows
assert rows["speed_cut"]["ms_per_episode"] == "80.0", rows["speed_cut"]
PY
[[ ! -e $tf/results/horizon_strategies/commands.log ]] || ! grep -q sweep "$tf/results/horizon_strategies/commands.log" ||
  { echo "FAIL: --table-only logged a cell" >&2; exit 1; }
if (cd "$tf" && DEHP=$work/failing_dehp bash tools/experiments/strategies.sh --table-only) > /dev/null 2>&1; then
  echo "FAIL: strategies.sh without a policy name was accepted" >&2; exit 1
fi
if (cd "$tf" && DEHP=$work/failing_dehp bash tools/experiments/strategies.sh --table-only p bid) > "$work/to2.txt" 2>&1; then
  echo "FAIL: strategies.sh --table-only with a strategy was accepted" >&2; exit 1
fi
grep -q "takes no STRATEGY" "$work/to2.txt" || { cat "$work/to2.txt" >&2; exit 1; }
# strategies_timing.sh in a fake checkout, with a fake dehp that records its arguments and
# writes the two figures the pass reads: one row for the best fixed h of the sweep (at seed
# 7001 only), one per final row (the best fixed h's own final row copied, BID's weak policy
# named by its path again), two per run-1 head (ablations included); --if-incomplete then
# runs nothing, and a new head makes it time every row again.
tf=$work/timing_repo
mkdir -p "$tf/tools/experiments" "$tf/results/multi_insertion_t1/checkpoints" "$tf/results/horizon_strategies"
cp "$root/tools/experiments/strategies_timing.sh" "$root/tools/experiments/best_cell.py" "$tf/tools/experiments/"
ck=$tf/results/multi_insertion_t1/checkpoints
touch "$ck/p.ckpt" "$ck/head_p_s0_r1.ckpt" "$ck/head_p_s0_r1_obs_only.ckpt" "$ck/head_p_s0_r2.ckpt"
{
  echo "h,noise,episodes,seeds,seed,success_mean,stage1_mean"
  echo "3,0,1000,3,7001,0.80,0.9"
  echo "4,0,1000,3,7001,0.70,0.9"
  echo "4,0,300,1,9001,0.99,0.9"
  echo "2,0.1,1000,3,7001,0.50,0.9"
  echo "3,0.1,1000,3,7001,0.40,0.9"
} > "$tf/results/multi_insertion_t1/table1_sweep_p.csv"
{
  echo "strategy,params,noise,success_mean"
  echo "speed_cut,fraction=0.95 min_h=1,0,0.6"
  echo "fixed,h=3,0,0.8"
  echo "bid,n=8 h=3 weak=p512.ckpt,0.1,0.3"
} > "$tf/results/horizon_strategies/final_p.csv"
cat > "$work/timing_dehp" <<'SH'
#!/bin/sh
echo "$*" >> "$CALLS"
for a in "$@"; do case $a in --out=*) out=${a#--out=} ;; esac; done
echo '{"ms_per_episode": 12.5, "calls_per_episode": 100}' > "$out"
SH
chmod +x "$work/timing_dehp"
# IDLE_LOAD high: this machine is busy while tests run, and no row may count as loaded here;
# one round per pass until the rounds' own case below
export IDLE_LOAD=1000 WAIT=0 ROUNDS=1
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=2 CPU=0 \
  tools/experiments/strategies_timing.sh p > "$work/timing.txt" 2>&1) ||
  { cat "$work/timing.txt" >&2; exit 1; }
$py - "$tf/results/horizon_strategies/timing_p.csv" "$work/calls.txt" <<'PY'
import csv, sys
rows = [(r["sigma"], r["strategy"], r["params"]) for r in csv.DictReader(open(sys.argv[1]))]
assert rows == [("0", "best_fixed", "h=3"), ("0", "speed_cut", "fraction=0.95 min_h=1"),
                ("0", "fixed", "h=3"), ("0", "dehp_sampled", ""), ("0", "dehp_greedy", ""),
                ("0", "dehp_obs_only_sampled", ""), ("0", "dehp_obs_only_greedy", ""),
                ("0.1", "best_fixed", "h=2"), ("0.1", "bid", "n=8 h=3 weak=p512.ckpt")], rows
calls = open(sys.argv[2]).read().splitlines()
assert len(calls) == 8, calls  # the fixed final row is the best fixed h's, not timed twice
assert "--strategy=fixed --strategy_args=h=3" in calls[0] and "--noise=0 " in calls[0], calls[0]
assert "--strategy_args=fraction=0.95,min_h=1" in calls[1], calls[1]
assert calls[3].endswith("--greedy --out=" + calls[3].split("--out=")[1]) and "head_p_s0_r1.ckpt" in calls[3]
assert "head_p_s0_r1_obs_only.ckpt" in calls[4] and "--greedy" not in calls[4], calls[4]
assert "--strategy_args=n=8,h=3,weak=results/multi_insertion_t1/checkpoints/p512.ckpt" in calls[7], calls[7]
PY
rm "$work/calls.txt"
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=2 tools/experiments/strategies_timing.sh \
  p --if-incomplete > "$work/timing2.txt" 2>&1) || { cat "$work/timing2.txt" >&2; exit 1; }
[[ ! -e $work/calls.txt ]] && grep -q "already times all 9 rows" "$work/timing2.txt" ||
  { echo "FAIL: --if-incomplete timed a complete pass again" >&2; cat "$work/timing2.txt" >&2; exit 1; }
touch "$ck/head_p_s0.1_r1.ckpt"
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=2 CPU=0 \
  tools/experiments/strategies_timing.sh --if-incomplete p > "$work/timing3.txt" 2>&1) ||
  { cat "$work/timing3.txt" >&2; exit 1; }
[[ $(wc -l < "$work/calls.txt") == 10 ]] && grep -q "lacks sigma 0.1 dehp_sampled" "$work/timing3.txt" ||
  { echo "FAIL: a new head did not start a whole new pass" >&2; cat "$work/timing3.txt" >&2; exit 1; }
[[ $(wc -l < "$tf/results/horizon_strategies/timing_p.csv") == 12 ]] ||
  { echo "FAIL: the new pass has not 11 rows" >&2; cat "$tf/results/horizon_strategies/timing_p.csv" >&2; exit 1; }
# Rows taken under load, or at another episode count, do not count as timed.
rm "$work/calls.txt"
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=3 CPU=0 \
  tools/experiments/strategies_timing.sh --if-incomplete p > "$work/timing4.txt" 2>&1) ||
  { cat "$work/timing4.txt" >&2; exit 1; }
[[ $(wc -l < "$work/calls.txt") == 10 ]] || { echo "FAIL: another episode count was not timed again" >&2; exit 1; }
rm "$work/calls.txt"
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=3 CPU=0 IDLE_LOAD=0 \
  tools/experiments/strategies_timing.sh --if-incomplete p > "$work/timing5.txt" 2>&1) ||
  { cat "$work/timing5.txt" >&2; exit 1; }
[[ $(wc -l < "$work/calls.txt") == 10 ]] && grep -q "not from an idle machine" "$work/timing5.txt" ||
  { echo "FAIL: a pass under load was not timed again, or not flagged" >&2; cat "$work/timing5.txt" >&2; exit 1; }
if (cd "$tf" && DEHP=$work/timing_dehp tools/experiments/strategies_timing.sh --no-such-flag p) 2> "$work/timing6.txt"; then
  echo "FAIL: an unknown flag was accepted" >&2; exit 1
fi
grep -q "unknown flag '--no-such-flag'" "$work/timing6.txt" || { cat "$work/timing6.txt" >&2; exit 1; }
# ROUNDS=3 times the whole plan three times, round after round. A fake host gets slower and
# faster between rounds (the best fixed h takes 10, 30, 20 ms; every other row 20, 60, 50):
# each row's figure is its median (20 and 50), its range is kept, and ratio_to_best_fixed is
# the median of the per-round ratios (2, 2, 2.5 -> 2.000), not the ratio of the medians (2.5).
cat > "$work/rounds_dehp" <<'SH'
#!/bin/sh
n=$(($(cat "$COUNT" 2>/dev/null || echo 0) + 1))
echo $n > "$COUNT"
round=$(( (n - 1) / 10 % 3 ))  # ten timed rows per round in this plan
case "$*" in
  *--strategy=fixed*) ms=$(echo 10 30 20 | cut -d' ' -f$((round + 1))) ;;
  *) ms=$(echo 20 60 50 | cut -d' ' -f$((round + 1))) ;;
esac
for a in "$@"; do case $a in --out=*) out=${a#--out=} ;; esac; done
echo "{\"ms_per_episode\": $ms, \"calls_per_episode\": 100}" > "$out"
SH
chmod +x "$work/rounds_dehp"
(cd "$tf" && COUNT=$work/count.txt DEHP=$work/rounds_dehp EPISODES=2 CPU=0 ROUNDS=3 \
  tools/experiments/strategies_timing.sh p > "$work/timing_r.txt" 2>&1) ||
  { cat "$work/timing_r.txt" >&2; exit 1; }
[[ $(cat "$work/count.txt") == 30 ]] || { echo "FAIL: 3 rounds did not time 3 x 10 rows" >&2; exit 1; }
$py - "$tf/results/horizon_strategies/timing_p.csv" <<'PY'
import csv, sys
rows = {(r["sigma"], r["strategy"]): r for r in csv.DictReader(open(sys.argv[1]))}
assert len(rows) == 11, sorted(rows)
for k in [("0", "best_fixed"), ("0", "fixed"), ("0.1", "best_fixed")]:
    r = rows[k]
    assert (r["ms_per_episode"], r["ms_min"], r["ms_max"], r["ratio_to_best_fixed"], r["rounds"]) == \
        ("20.00", "10.00", "30.00", "1.000", "3"), r
for k in [("0", "speed_cut"), ("0", "dehp_obs_only_greedy"), ("0.1", "bid")]:
    r = rows[k]
    assert (r["ms_per_episode"], r["ms_min"], r["ms_max"], r["ratio_to_best_fixed"]) == \
        ("50.00", "20.00", "60.00", "2.000"), r
PY
# a pass of 3 rounds is complete for ROUNDS=3, not for one round
(cd "$tf" && COUNT=$work/count.txt DEHP=$work/rounds_dehp EPISODES=2 ROUNDS=3 \
  tools/experiments/strategies_timing.sh --if-incomplete p > "$work/timing_r2.txt" 2>&1) ||
  { cat "$work/timing_r2.txt" >&2; exit 1; }
grep -q "already times all" "$work/timing_r2.txt" && [[ $(cat "$work/count.txt") == 30 ]] ||
  { echo "FAIL: a 3-round pass was timed again at ROUNDS=3" >&2; cat "$work/timing_r2.txt" >&2; exit 1; }
(cd "$tf" && COUNT=$work/count.txt DEHP=$work/rounds_dehp EPISODES=2 CPU=0 \
  tools/experiments/strategies_timing.sh --if-incomplete p > "$work/timing_r3.txt" 2>&1) ||
  { cat "$work/timing_r3.txt" >&2; exit 1; }
[[ $(cat "$work/count.txt") == 40 ]] ||
  { echo "FAIL: a 3-round pass counted as complete for 1 round" >&2; exit 1; }
# A blended-seams final cell adds its row: run 1's greedy head with --blend_seams=W.
mkdir -p "$tf/results/horizon_strategies/blend_seams"
echo '{}' > "$tf/results/horizon_strategies/blend_seams/final_w0.3_s0.json"
echo '{}' > "$tf/results/horizon_strategies/blend_seams/final_w0.30_s0.1.json"
rm -f "$work/calls.txt"
(cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=2 CPU=0 \
  tools/experiments/strategies_timing.sh p > "$work/timing7.txt" 2>&1) ||
  { cat "$work/timing7.txt" >&2; exit 1; }
grep -q -- "--head=results/multi_insertion_t1/checkpoints/head_p_s0_r1.ckpt --greedy --blend_seams=0.3 " "$work/calls.txt" ||
  { echo "FAIL: the blended-seams row was not timed" >&2; cat "$work/calls.txt" >&2; exit 1; }
grep -q -- "--noise=0.1 .*--head=results/multi_insertion_t1/checkpoints/head_p_s0.1_r1.ckpt --greedy --blend_seams=0.3 " "$work/calls.txt" ||
  { echo "FAIL: the sigma 0.1 blended-seams row was not timed with its own head" >&2; cat "$work/calls.txt" >&2; exit 1; }
[[ $(grep -c -- --blend_seams "$work/calls.txt") == 2 ]] || { echo "FAIL: not one blended-seams row per sigma" >&2; exit 1; }
grep -q "^0,dehp_greedy_blend_seams,w=0.3,2," "$tf/results/horizon_strategies/timing_p.csv" &&
  grep -q "^0.1,dehp_greedy_blend_seams,w=0.3,2," "$tf/results/horizon_strategies/timing_p.csv" ||
  { echo "FAIL: no blended-seams rows in the timing CSV" >&2; cat "$tf/results/horizon_strategies/timing_p.csv" >&2; exit 1; }
# a blended-seams cell without its run-1 head stops the pass with a message
rm "$ck/head_p_s0.1_r1.ckpt"
if (cd "$tf" && CALLS=$work/calls.txt DEHP=$work/timing_dehp EPISODES=2 CPU=0 \
    tools/experiments/strategies_timing.sh p > "$work/timing8.txt" 2>&1); then
  echo "FAIL: a blended-seams cell without its head was timed" >&2; exit 1
fi
grep -q "final_w0.30_s0.1.json needs results/multi_insertion_t1/checkpoints/head_p_s0.1_r1.ckpt" "$work/timing8.txt" ||
  { cat "$work/timing8.txt" >&2; exit 1; }
unset IDLE_LOAD WAIT
# queue.sh runs each step from a private copy of tools/experiments/ (so an edit
# of the working tree mid-run changes nothing), in order, with ABLATION set per
# ablation run, and stops at the first failing step. Here in a fake checkout
# whose step scripts only record how they were called.
fake=$work/fake_repo
mkdir -p "$fake/tools/experiments"
cp "$root/tools/experiments/queue.sh" "$fake/tools/experiments/"
cat > "$fake/tools/experiments/strategies.sh" <<'SH'
#!/usr/bin/env bash
echo "strategies $0 $*" >> "$DEHP_ROOT/ran.txt"
echo 'echo "EDITED $0" >> "$DEHP_ROOT/ran.txt"' >> "$DEHP_ROOT/tools/experiments/table1_dehp.sh"
SH
cat > "$fake/tools/experiments/table1_dehp.sh" <<'SH'
#!/usr/bin/env bash
echo "table1_dehp ${ABLATION:-none} $*" >> "$DEHP_ROOT/ran.txt"
[[ -z ${EVAL_EPISODES:-} ]] || exit 9  # a smoke-run size from the caller's shell
SH
cat > "$fake/tools/experiments/strategies_timing.sh" <<'SH'
#!/usr/bin/env bash
echo "timing $*" >> "$DEHP_ROOT/ran.txt"
SH
cat > "$fake/tools/experiments/system_study.sh" <<'SH'
#!/usr/bin/env bash
echo "system_study ${POLICY_ONLY:+policy_only }$*" >> "$DEHP_ROOT/ran.txt"
[[ ${POLICY_ONLY:-} == 1 ]] && exit 75  # deferred: the queue goes on
exit 0
SH
cat > "$fake/tools/experiments/demo_scale.sh" <<'SH'
#!/usr/bin/env bash
echo "demo_scale${*:+ $*}" >> "$DEHP_ROOT/ran.txt"
exit 3
SH
chmod +x "$fake"/tools/experiments/*.sh
printf '#!/bin/sh\n' > "$work/fake_dehp" && chmod +x "$work/fake_dehp"
# (EVAL_EPISODES, exported by the caller, does not reach the steps)
if EVAL_EPISODES=2 DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" > "$work/queue.txt" 2>&1; then
  echo "FAIL: queue.sh went on past a failing step" >&2; exit 1
fi
grep -q "queue: demo_scale failed" "$work/queue.txt" || { cat "$work/queue.txt" >&2; exit 1; }
grep -q "^strategies $work/dehp-queue\.[^/]*/strategies.sh p512x240k speed_cut" "$fake/ran.txt" ||
  { echo "FAIL: strategies did not run from the copy:" >&2; cat "$fake/ran.txt" >&2; exit 1; }
grep -q EDITED "$fake/ran.txt" && { echo "FAIL: the edited working-tree script ran" >&2; exit 1; }
[[ $(grep -c "^table1_dehp " "$fake/ran.txt") == 8 ]] && grep -q "^table1_dehp warm_h3 p512x240k 0 1$" "$fake/ran.txt" &&
  grep -q "^table1_dehp no_warmup p512x240k 0.1 1$" "$fake/ran.txt" ||
  { echo "FAIL: the four ablations at sigma 0 and 0.1:" >&2; cat "$fake/ran.txt" >&2; exit 1; }
# the sigma 0.1 ablations, the wall-time pass after them and the table again
# (strategies.sh --table-only), then the base policies, bimanual, leg_assembly low and
# medium (their policies are pretrained by then), bimanual's training runs 2 and 3, the low leg level's
# runs 2 and 3, then the demonstration-scale study
[[ $(grep -v EDITED "$fake/ran.txt" | cut -d' ' -f1,2 | sed 's|/[^ ]*/||' | tr '\n' ';') == \
   "strategies strategies.sh;table1_dehp obs_only;table1_dehp mse_critic;table1_dehp warm_h3;table1_dehp no_warmup;table1_dehp obs_only;table1_dehp mse_critic;table1_dehp warm_h3;table1_dehp no_warmup;timing --if-incomplete;strategies strategies.sh;system_study policy_only;system_study policy_only;system_study policy_only;system_study bimanual_insertion;system_study leg_assembly_low;system_study leg_assembly_med;system_study bimanual_insertion;system_study bimanual_insertion;system_study leg_assembly_low;system_study leg_assembly_low;demo_scale;" ]] ||
  { echo "FAIL: the order of the steps:" >&2; cat "$fake/ran.txt" >&2; exit 1; }
grep -q "^strategies [^ ]*/strategies.sh --table-only p512x240k$" "$fake/ran.txt" ||
  { echo "FAIL: the timing step's table is not --table-only:" >&2; cat "$fake/ran.txt" >&2; exit 1; }
# the policies step defers each policy (status 75) and the queue goes on
grep -q "^system_study policy_only leg_assembly_med$" "$fake/ran.txt" &&
  grep -q "queue: policies deferred" "$work/queue.txt" ||
  { echo "FAIL: the deferred policies:" >&2; cat "$fake/ran.txt" "$work/queue.txt" >&2; exit 1; }
grep -q "queue: demo_scale failed with status 3" "$work/queue.txt" &&
  grep -q "queue: leg_med done" "$work/queue.txt" ||
  { echo "FAIL: the queue did not stop at the failing step" >&2; cat "$work/queue.txt" >&2; exit 1; }
# FIRST_STEP skips the earlier steps; a failing step in the middle stops the queue
# (leg_med and demo_scale, after it, do not run); an unknown step is refused.
cat > "$fake/tools/experiments/system_study.sh" <<'SH'
#!/usr/bin/env bash
echo "system_study $*" >> "$DEHP_ROOT/ran.txt"
[[ $1 != leg_assembly_low ]] || exit 4
SH
rm -f "$fake/ran.txt"
rc=0
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" leg_low > "$work/queue_first.txt" 2>&1 || rc=$?
[[ $rc == 4 && $(cat "$fake/ran.txt") == "system_study leg_assembly_low" ]] &&
  grep -q "queue: leg_low failed with status 4" "$work/queue_first.txt" ||
  { echo "FAIL: FIRST_STEP, or a failing middle step (rc $rc):" >&2; cat "$fake/ran.txt" "$work/queue_first.txt" >&2; exit 1; }
if DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" no_such_step \
    > "$work/queue_bad.txt" 2>&1; then
  echo "FAIL: an unknown step was accepted" >&2; exit 1
fi
grep -q "no step 'no_such_step'" "$work/queue_bad.txt" || { cat "$work/queue_bad.txt" >&2; exit 1; }
# A step that exits 75 (system_study.sh past DEADLINE) is deferred: the queue goes on.
cat > "$fake/tools/experiments/system_study.sh" <<'SH'
#!/usr/bin/env bash
echo "system_study $*" >> "$DEHP_ROOT/ran.txt"
exit 75
SH
printf '#!/usr/bin/env bash\n' > "$fake/tools/experiments/demo_scale.sh"
rm -f "$fake/ran.txt"
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" bimanual \
  > "$work/queue_def.txt" 2>&1 || { echo "FAIL: deferred steps stopped the queue" >&2; cat "$work/queue_def.txt" >&2; exit 1; }
grep -q "queue: bimanual deferred" "$work/queue_def.txt" && grep -q "queue: leg_low deferred" "$work/queue_def.txt" &&
  grep -q "queue: demo_scale done" "$work/queue_def.txt" &&
  grep -q "queue: all steps done but 5 deferred: bimanual leg_low leg_med bimanual_runs leg_low_runs" "$work/queue_def.txt" &&
  grep -q "^system_study leg_assembly_med$" "$fake/ran.txt" &&
  grep -q "^system_study bimanual_insertion 2$" "$fake/ran.txt" && ! grep -q "^system_study bimanual_insertion 3$" "$fake/ran.txt" &&
  grep -q "^system_study leg_assembly_low 2$" "$fake/ran.txt" && ! grep -q "^system_study leg_assembly_low 3$" "$fake/ran.txt" ||
  { echo "FAIL: the deferred steps:" >&2; cat "$work/queue_def.txt" "$fake/ran.txt" >&2; exit 1; }
# One queue per LOGDIR: a second one, while the lock is held, runs nothing, and
# leaves a stop request meant for the running queue in place.
rm -f "$fake/ran.txt"
exec 8> "$work/queue.lock"
flock -n 8
touch "$work/queue.stop"
rc=0
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" bimanual \
  > "$work/queue_lock.txt" 2>&1 8>&- || rc=$?
exec 8>&-
[[ $rc == 3 && ! -e $fake/ran.txt && -e $work/queue.stop ]] && grep -q "another queue is running" "$work/queue_lock.txt" ||
  { echo "FAIL: a second queue (rc $rc), or it dropped the running queue's stop request:" >&2; cat "$work/queue_lock.txt" >&2; exit 1; }
rm -f "$work/queue.stop"
# A failing ablation other than the last stops the queue with its status.
cat > "$fake/tools/experiments/table1_dehp.sh" <<'SH'
#!/usr/bin/env bash
echo "table1_dehp ${ABLATION:-none} $*" >> "$DEHP_ROOT/ran.txt"
[[ $ABLATION != obs_only ]] || exit 5
SH
rm -f "$fake/ran.txt"
rc=0
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" ablations \
  > "$work/queue_abl.txt" 2>&1 || rc=$?
[[ $rc == 5 && $(cat "$fake/ran.txt") == "table1_dehp obs_only p512x240k 0 1" ]] ||
  { echo "FAIL: a failed first ablation (rc $rc):" >&2; cat "$fake/ran.txt" "$work/queue_abl.txt" >&2; exit 1; }
grep -q "ablations failed with status 5" "$work/queue_abl.txt" || { cat "$work/queue_abl.txt" >&2; exit 1; }
# queue.sh --stop: refused when no queue runs; from inside a step (the lock is
# held), the queue stops before its next step; a stale request does not stop a new queue.
for d in "$work" "$work/empty_logdir"; do  # a free lock file, and none at all
  mkdir -p "$d"
  rc=0
  DEHP=$work/fake_dehp LOGDIR=$d "$fake/tools/experiments/queue.sh" --stop > "$work/stop0.txt" 2>&1 || rc=$?
  [[ $rc == 1 && ! -e $d/queue.stop ]] && grep -q "no queue is running" "$work/stop0.txt" ||
    { echo "FAIL: --stop without a queue in $d (rc $rc):" >&2; cat "$work/stop0.txt" >&2; exit 1; }
done
rc=0
DEHP=$work/fake_dehp LOGDIR=$work "$fake/tools/experiments/queue.sh" --stop leg_low > "$work/stop1.txt" 2>&1 || rc=$?
[[ $rc == 2 ]] && grep -q "takes no other argument" "$work/stop1.txt" ||
  { echo "FAIL: --stop with a step (rc $rc):" >&2; cat "$work/stop1.txt" >&2; exit 1; }
cat > "$fake/tools/experiments/strategies.sh" <<'SH'
#!/usr/bin/env bash
echo "strategies $*" >> "$DEHP_ROOT/ran.txt"
"$DEHP_ROOT/tools/experiments/queue.sh" --stop >> "$DEHP_ROOT/ran.txt" 2>&1
SH
rm -f "$fake/ran.txt"
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" > "$work/queue_stop.txt" 2>&1 ||
  { echo "FAIL: a stopped queue did not exit 0" >&2; cat "$work/queue_stop.txt" >&2; exit 1; }
grep -q "queue: strategies done" "$work/queue_stop.txt" &&
  grep -q "queue: stopped before ablations, as asked" "$work/queue_stop.txt" &&
  ! grep -q "^table1_dehp" "$fake/ran.txt" && [[ ! -e $work/queue.stop ]] &&
  grep -q "stops once its current step ends" "$fake/ran.txt" ||
  { echo "FAIL: --stop from a step:" >&2; cat "$work/queue_stop.txt" "$fake/ran.txt" >&2; exit 1; }
touch "$work/queue.stop"
rm -f "$fake/ran.txt"
DEHP=$work/fake_dehp LOGDIR=$work TMPDIR=$work "$fake/tools/experiments/queue.sh" demo_scale > "$work/queue_stale.txt" 2>&1 ||
  { echo "FAIL: the queue after a stale stop request failed:" >&2; cat "$work/queue_stale.txt" >&2; exit 1; }
grep -q "queue: demo_scale done" "$work/queue_stale.txt" && [[ ! -e $work/queue.stop ]] ||
  { echo "FAIL: a stale stop request stopped a new queue:" >&2; cat "$work/queue_stale.txt" >&2; exit 1; }
ls "$work"/dehp-queue.* > /dev/null 2>&1 && { echo "FAIL: the queue left its copy behind" >&2; exit 1; }
echo "experiment summaries test passed"
