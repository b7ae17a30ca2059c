#!/usr/bin/env bash
# tools/experiments/system_study.sh end to end on bimanual_insertion at toy sizes (4
# demos, a [32]x3 policy for 20 steps, 2 h, 2 episodes, one DEHP iteration on 2 envs):
# every stage runs, the table has the task's three stages, its sweep's h, the DEHP
# rows and the 200-step limit of the tilted config, and a rerun skips what is done;
# tools/experiments/carry.sh carries unfinished runs over a lost work/.
set -euo pipefail
root=$1
dehp=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$root"
source "$(dirname "$0")/lib.sh"  # toy_policy_config, toy_train_config
toy_policy_config configs/bimanual_insertion_policy.textproto "$work/policy.textproto"
toy_train_config configs/bimanual_insertion_train.textproto "$work/train.textproto"
export DEHP=$dehp DEMOS=4 POLICY_CONFIG=$work/policy.textproto TRAIN_CONFIG=$work/train.textproto \
  PRETRAIN_STEPS=20 HS=1,16 EPISODES=2 SEEDS=1 STEPS=1 THREADS=1 OUT=$work/out
# With the session's DEADLINE a minute away, a policy that could not be carried over
# is not started: nothing runs and the status is 75 (deferred).
rc=0
DEADLINE=$(($(date +%s) + 60)) tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log0.txt" 2>&1 || rc=$?
[[ $rc == 75 ]] && grep -q "deferred: the demonstrations and pretraining of policy_tilted" "$work/log0.txt" &&
  ! grep -q "dehp collect" "$work/log0.txt" && [[ ! -e $work/out/work/demos_tilted.h5 ]] ||
  { echo "FAIL: past the deadline (rc $rc):" >&2; cat "$work/log0.txt" >&2; exit 1; }
if DEADLINE=soon tools/experiments/system_study.sh bimanual_insertion 1 > /dev/null 2>&1; then
  echo "FAIL: DEADLINE=soon was accepted" >&2; exit 1
fi
# POLICY_ONLY, with time enough: the frozen policy and nothing after it.
DEADLINE=$(($(date +%s) + 3600)) PRETRAIN_MINUTES=1 POLICY_ONLY=1 \
  tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log0b.txt" 2>&1 ||
  { tail -20 "$work/log0b.txt"; echo "FAIL: POLICY_ONLY=1" >&2; exit 1; }
[[ -s $work/out/checkpoints/policy_tilted.ckpt && ! -e $work/out/sweep_tilted.csv ]] &&
  grep -q "POLICY_ONLY: the frozen policy" "$work/log0b.txt" ||
  { echo "FAIL: POLICY_ONLY did not stop at the frozen policy" >&2; cat "$work/log0b.txt" >&2; exit 1; }
# Then the rest, the policy done (past a deadline too: nothing left to defer).
DEADLINE=$(($(date +%s) + 60)) tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log1.txt" 2>&1 ||
  { tail -20 "$work/log1.txt"; echo "FAIL: system_study.sh" >&2; exit 1; }
/usr/bin/python3 - "$work/out" <<'PY'
import csv, json, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/table.csv")))
methods = {r["method"] for r in rows}
assert methods == {"fixed_h1", "fixed_h16", "best_fixed", "dehp_sampled", "dehp_greedy"}, methods
assert "stage3_attempt" in rows[0] and "stage4_attempt" not in rows[0], rows[0].keys()
ev = json.load(open(f"{out}/dehp/tilted_s0_r1/eval_greedy.json"))
assert ev["mean_length"] <= 200, ev["mean_length"]  # the tilted config's limit
assert ev["num_seeds"] == 1 and ev["episodes_per_seed"] == 2
PY
# The sweep and DEHP ran on the committed frozen policy (no resume state).
"$dehp" inspect "$work/out/checkpoints/policy_tilted.ckpt" | grep -q "^resume state: no" ||
  { echo "FAIL: the committed policy holds resume state" >&2; exit 1; }
grep -q -- "--policy=$work/out/checkpoints/policy_tilted.ckpt" "$work/out/commands.log" ||
  { echo "FAIL: the runs did not use the committed policy" >&2; exit 1; }
for f in checkpoints/policy_tilted.ckpt checkpoints/head_tilted_s0_r1.ckpt table.md \
    dehp/tilted_s0_r1/learning_curve.png dehp/tilted_s0_r1/metrics.jsonl \
    dehp/tilted_s0_r1/train_eval.jsonl; do
  [[ -s $work/out/$f ]] || { echo "FAIL: no $f" >&2; exit 1; }
done
[[ -f $work/out/dehp/tilted_s0_r1/train.done ]] || { echo "FAIL: no train.done marker" >&2; exit 1; }
# the evaluation's printed output names its files by their final names
grep -q "eval_greedy_heatmap.png" "$work/out/dehp/tilted_s0_r1/eval_greedy.txt" &&
  ! grep -q "partial" "$work/out/dehp/tilted_s0_r1/eval_greedy.txt" ||
  { echo "FAIL: eval_greedy.txt names the .partial files" >&2; cat "$work/out/dehp/tilted_s0_r1/eval_greedy.txt" >&2; exit 1; }
# A rerun collects, pretrains, trains and evaluates nothing again.
tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log2.txt" 2>&1
if grep -E "dehp (collect|pretrain|train|eval) " "$work/log2.txt"; then
  echo "FAIL: the rerun repeated a finished step" >&2; exit 1
fi
grep -q "training skipped" "$work/log2.txt" || { echo "FAIL: the rerun did not say it skipped training" >&2; exit 1; }
# So does one without work/ (a fresh clone of the committed files): it rebuilds
# the table from the committed sweep and evaluations.
rm -rf "$work/out/work" "$work/out/table.csv"
tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log3.txt" 2>&1 ||
  { tail -20 "$work/log3.txt"; echo "FAIL: the rerun without work/" >&2; exit 1; }
if grep -E "dehp (collect|pretrain|train|eval) " "$work/log3.txt"; then
  echo "FAIL: the rerun without work/ repeated a finished step" >&2; exit 1
fi
grep -q "pretraining skipped" "$work/log3.txt" || { echo "FAIL: no word on the skipped pretraining" >&2; exit 1; }
[[ -s $work/out/table.csv ]] || { echo "FAIL: the rerun without work/ wrote no table" >&2; exit 1; }
# A marker without its head is an error that says what to do, not a retraining.
mv "$work/out/checkpoints/head_tilted_s0_r1.ckpt" "$work/head.bak"
if tools/experiments/system_study.sh bimanual_insertion 1 > "$work/log4.txt" 2>&1; then
  echo "FAIL: a train.done without its head was accepted" >&2; exit 1
fi
grep -q "restore it from git" "$work/out/commands.log" || { echo "FAIL: no advice on the missing head" >&2; exit 1; }
# tools/experiments/carry.sh and a machine that lost work/. First an unfinished
# pretraining (its resume state is under 20 MB) is carried into the committed
# tree, and a rerun without work/ continues it from step 20 to 30 instead of
# starting over, then drops the carry; then the same for an unfinished DEHP run,
# from iteration 3 to 5.
export OUT=$work/out2 STEPS=3
tools/experiments/system_study.sh bimanual_insertion 1 > "$work/c1.txt" 2>&1 ||
  { tail -20 "$work/c1.txt"; echo "FAIL: system_study.sh (carry run)" >&2; exit 1; }
o=$OUT
# an unfinished pretraining, as at the end of a session: nothing after it yet
rm -r "$o/work"/policy_tilted*.done "$o/checkpoints" "$o"/sweep_*.csv "$o/dehp" "$o/work"/dehp_*
tools/experiments/carry.sh "$o" > "$work/carry.txt" 2>&1 || { cat "$work/carry.txt" >&2; exit 1; }
grep -q "then: git add -A $o/carry/policy_tilted$" "$work/carry.txt" ||
  { echo "FAIL: carry.sh did not carry the pretraining:" >&2; cat "$work/carry.txt" >&2; exit 1; }
rm -rf "$o/work"
PRETRAIN_STEPS=30 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/c2.txt" 2>&1 ||
  { tail -20 "$work/c2.txt"; echo "FAIL: the rerun from the pretraining carry" >&2; exit 1; }
grep -q "resuming pretraining from the carried-over" "$work/c2.txt" && grep -q "(resuming at 20)" "$work/c2.txt" ||
  { echo "FAIL: pretraining did not resume from its carry" >&2; cat "$work/c2.txt" >&2; exit 1; }
[[ ! -e $o/carry/policy_tilted ]] || { echo "FAIL: the finished pretraining's carry was kept" >&2; exit 1; }
# an unfinished DEHP run on the finished policy
rm "$o/dehp/tilted_s0_r1/train.done" "$o"/dehp/tilted_s0_r1/eval_*
tools/experiments/carry.sh "$o" > "$work/carry2.txt" 2>&1 || { cat "$work/carry2.txt" >&2; exit 1; }
grep -q "then: git add -A $o/dehp/tilted_s0_r1/carry$" "$work/carry2.txt" ||
  { echo "FAIL: carry.sh did not carry (only) the DEHP run:" >&2; cat "$work/carry2.txt" >&2; exit 1; }
for f in ckpt-000003.ckpt metrics.jsonl head.ckpt; do
  [[ -s $o/dehp/tilted_s0_r1/carry/$f ]] || { echo "FAIL: carry.sh wrote no $f" >&2; exit 1; }
done
rm -rf "$o/work"
# an earlier policy's run set aside beside it stays out of the table (one training run)
mkdir -p "$o/dehp/tilted_s0_r1_policy7" && echo '{}' > "$o/dehp/tilted_s0_r1_policy7/eval_greedy.json"
STEPS=5 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/c3.txt" 2>&1 ||
  { tail -20 "$work/c3.txt"; echo "FAIL: the rerun from the DEHP carry" >&2; exit 1; }
grep -q "resuming from the carried-over .*ckpt-000003.ckpt" "$work/c3.txt" ||
  { echo "FAIL: DEHP did not resume from its carry" >&2; cat "$work/c3.txt" >&2; exit 1; }
[[ ! -e $o/dehp/tilted_s0_r1/carry ]] || { echo "FAIL: the finished DEHP run's carry was kept" >&2; exit 1; }
/usr/bin/python3 - "$o" <<'PY'
import csv, json, sys
o = sys.argv[1]
dehp_rows = [r for r in csv.DictReader(open(f"{o}/table.csv")) if r["method"].startswith("dehp")]
assert dehp_rows and all(r["train_runs"] == "1" for r in dehp_rows), dehp_rows
its = [json.loads(l)["iteration"] for l in open(f"{o}/dehp/tilted_s0_r1/metrics.jsonl") if l.strip()]
assert its == [0, 1, 2, 3, 4], its  # iterations 0-2 carried, 3-4 trained after the resume
steps = [int(r["step"]) for r in csv.DictReader(open(f"{o}/policy_tilted_pretrain_loss.csv"))]
assert steps and steps[-1] == 30 and len(steps) == len(set(steps)), steps
PY
# carry.sh removes a carry that a finished run has spent, stages the removal, and
# names a run it cannot carry (metrics that do not match its checkpoint) with
# status 1, carrying the others all the same.
mkdir -p "$o/dehp/tilted_s0_r1/carry" "$o/work/dehp_broken_s0_r1/run"
touch "$o/dehp/tilted_s0_r1/carry/ckpt-000001.ckpt"
cp "$o/work/dehp_tilted_s0_r1/run/ckpt-000005.ckpt" "$o/work/dehp_broken_s0_r1/run/"
: > "$o/work/dehp_broken_s0_r1/run/metrics.jsonl"
rc=0
tools/experiments/carry.sh "$o" > "$work/carry3.txt" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "broken_s0_r1 NOT carried" "$work/carry3.txt" &&
  grep -q "then: git add -A $o/dehp/tilted_s0_r1/carry$" "$work/carry3.txt" &&
  [[ ! -e $o/dehp/tilted_s0_r1/carry && ! -e $o/dehp/broken_s0_r1/carry.new ]] ||
  { echo "FAIL: carry.sh on a spent carry and a broken run (rc $rc):" >&2; cat "$work/carry3.txt" >&2; exit 1; }
rm -r "$o/work/dehp_broken_s0_r1"
unset STEPS
# leg_assembly_low at toy sizes: the H = 32 task with its 1100-step limit, its own
# sweep of h and a randomization column; with a commit limit below the toy policy's
# size, the frozen policy is kept at half precision, as the [1024]x7 one will be.
toy_policy_config configs/leg_assembly_policy.textproto "$work/leg_policy.textproto"
grep -q "use_layernorm: true" "$work/leg_policy.textproto" || { echo "FAIL: the toy leg policy lost its layer norm" >&2; exit 1; }
toy_train_config configs/leg_assembly_train.textproto "$work/leg_train.textproto"
sed -i 's/^steps_per_env: .*/steps_per_env: 8/' "$work/leg_train.textproto"
grep -q "^steps_per_env: 8$" "$work/leg_train.textproto" || { echo "FAIL: leg train config pattern" >&2; exit 1; }
OUT=$work/leg DEMOS=2 POLICY_CONFIG=$work/leg_policy.textproto TRAIN_CONFIG=$work/leg_train.textproto \
  HS=1,32 EPISODES=1 STEPS=1 COMMIT_LIMIT=1000 SEGMENTS=40 \
  tools/experiments/system_study.sh leg_assembly_low 1 > "$work/leg.txt" 2>&1 ||
  { tail -20 "$work/leg.txt"; echo "FAIL: system_study.sh leg_assembly_low" >&2; exit 1; }
grep -q "keeps its weights at half precision" "$work/leg.txt" ||
  { echo "FAIL: the frozen leg policy is not at half precision" >&2; tail -20 "$work/leg.txt" >&2; exit 1; }
"$dehp" inspect "$work/leg/checkpoints/policy_low.ckpt" | grep -q "half precision" ||
  { echo "FAIL: dehp inspect does not report half precision" >&2; "$dehp" inspect "$work/leg/checkpoints/policy_low.ckpt" >&2; exit 1; }
/usr/bin/python3 - "$work/leg" <<'PY'
import csv, json, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/table.csv")))
assert {r["method"] for r in rows} == {"fixed_h1", "fixed_h32", "best_fixed", "dehp_sampled", "dehp_greedy"}, rows
assert all(r["randomization"] == "low" for r in rows), rows
ev = json.load(open(f"{out}/dehp/low_s0_r1/eval_greedy.json"))
assert ev["mean_length"] <= 1100, ev["mean_length"]
PY
# SEGMENTS: warm restarts of the pretraining past its config's steps, each run once;
# the committed frozen policy stands on its own only when it has the last segment's
# steps (a new segment on a clone without work/ means pretraining again).
g=$work/seg
OUT=$g SEGMENTS=30 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s1.txt" 2>&1 ||
  { tail -20 "$work/s1.txt"; echo "FAIL: SEGMENTS=30" >&2; exit 1; }
grep -q -- "--steps=30 --resume" "$work/s1.txt" && [[ -f $g/work/policy_tilted.30.done ]] &&
  "$dehp" inspect "$g/checkpoints/policy_tilted.ckpt" | grep -q "^train_step: 30$" ||
  { echo "FAIL: the segment to 30 steps:" >&2; cat "$work/s1.txt" >&2; exit 1; }
OUT=$g SEGMENTS=30 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s2.txt" 2>&1 ||
  { tail -20 "$work/s2.txt"; echo "FAIL: SEGMENTS=30 again" >&2; exit 1; }
! grep -q "dehp pretrain\|dehp collect" "$work/s2.txt" ||
  { echo "FAIL: a rerun pretrained again:" >&2; cat "$work/s2.txt" >&2; exit 1; }
# a second segment on the finished first: one warm restart, and the frozen policy
# (newer than nothing stale) exported again with its steps; the 30-step policy's
# sweep and DEHP run (planted here) are set aside under its name, not mixed with the
# new policy's
# (and a work/ from before the base part had its own marker: NAME.done, no base.done)
rm "$g/work/policy_tilted.base.done"
mkdir -p "$g/dehp/tilted_s0_r1" "$g/work/dehp_tilted_s0_r1"
echo "train: ..." > "$g/work/dehp_tilted_s0_r1.log"
echo "h,success_mean" > "$g/sweep_tilted.csv"
touch "$g/dehp/tilted_s0_r1/eval_greedy.json" "$g/checkpoints/head_tilted_s0_r1.ckpt"
OUT=$g SEGMENTS=30,40 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s2b.txt" 2>&1 ||
  { tail -20 "$work/s2b.txt"; echo "FAIL: SEGMENTS=30,40" >&2; exit 1; }
[[ $(grep -c "dehp pretrain" "$work/s2b.txt") == 1 ]] && grep -q -- "--steps=40 --resume" "$work/s2b.txt" &&
  ! grep -q "dehp collect" "$work/s2b.txt" &&
  "$dehp" inspect "$g/checkpoints/policy_tilted.ckpt" | grep -q "^train_step: 40$" ||
  { echo "FAIL: the segment to 40 steps:" >&2; cat "$work/s2b.txt" >&2; exit 1; }
for f in sweep_tilted dehp/tilted_s0_r1 checkpoints/head_tilted_s0_r1 work/dehp_tilted_s0_r1; do
  ext=; [[ $f == sweep_* ]] && ext=.csv; [[ $f == checkpoints/* ]] && ext=.ckpt
  to=$g/${f}_policy30$ext; [[ $f == work/* ]] && to=$g/work/old_${f#work/}_policy30
  [[ -e $to && ! -e $g/$f$ext ]] ||
    { echo "FAIL: the 30-step policy's $f$ext was not set aside:" >&2; cat "$work/s2b.txt" >&2; exit 1; }
done
[[ -e $g/dehp/tilted_s0_r1_policy30/eval_greedy.json ]] || { echo "FAIL: the set-aside run lost its files" >&2; exit 1; }
[[ -f $g/work/old_dehp_tilted_s0_r1_policy30.log ]] || { echo "FAIL: the run's log was not set aside by name" >&2; ls "$g/work" >&2; exit 1; }
# (the replaced policy, in no commit here, is kept beside its results)
"$dehp" inspect "$g/checkpoints/policy_tilted_policy30.ckpt" | grep -q "^train_step: 30$" ||
  { echo "FAIL: the replaced 30-step policy was not kept:" >&2; cat "$work/s2b.txt" >&2; exit 1; }
# a warm restart cut off (to 50 steps: its policy in work/ at 40 and unmarked) is
# carried with the finished parts' markers, and kept by a second carry.sh although
# the frozen 40-step policy stands in checkpoints/; a rerun without work/ resumes it
# from the carry at step 40
rm "$g/work/policy_tilted.done"
tools/experiments/carry.sh "$g" > "$work/sc1.txt" 2>&1 && tools/experiments/carry.sh "$g" > "$work/sc2.txt" 2>&1 ||
  { cat "$work"/sc*.txt >&2; exit 1; }
grep -q "then: git add -A $g/carry/policy_tilted$" "$work/sc2.txt" && ! grep -q "is spent" "$work/sc2.txt" &&
  [[ -f $g/carry/policy_tilted/policy_tilted.base.done && -f $g/carry/policy_tilted/policy_tilted.40.done ]] ||
  { echo "FAIL: the cut-off warm restart's carry:" >&2; cat "$work"/sc*.txt >&2; ls "$g/carry/policy_tilted" >&2; exit 1; }
cp -a "$g/carry/policy_tilted" "$work/carry40"
mv "$g/work" "$g/work.bak" && cp -a "$g/checkpoints" "$g/checkpoints.bak"
OUT=$g SEGMENTS=30,40,50 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/sc3.txt" 2>&1 ||
  { tail -20 "$work/sc3.txt"; echo "FAIL: the rerun from the segment's carry" >&2; exit 1; }
[[ $(grep -c "dehp pretrain" "$work/sc3.txt") == 1 ]] && grep -q -- "--steps=50 --resume" "$work/sc3.txt" &&
  [[ ! -e $g/carry/policy_tilted && -f $g/work/policy_tilted.done ]] &&
  "$dehp" inspect "$g/checkpoints/policy_tilted.ckpt" | grep -q "^train_step: 50$" ||
  { echo "FAIL: the segment did not resume from its carry:" >&2; cat "$work/sc3.txt" >&2; exit 1; }
# the 40-step carry beside the 50-step frozen policy and an unmarked work/: spent
cp -a "$work/carry40" "$g/carry/policy_tilted"
rm "$g/work/policy_tilted.done"
# (but with the frozen policy unreadable, which is past it is not known: kept)
cp "$g/checkpoints/policy_tilted.ckpt" "$work/frozen50.ckpt"
head -c 300 "$work/frozen50.ckpt" > "$g/checkpoints/policy_tilted.ckpt"
tools/experiments/carry.sh "$g" > "$work/sc5.txt" 2>&1 || { cat "$work/sc5.txt" >&2; exit 1; }
! grep -q "is spent" "$work/sc5.txt" && [[ -f $g/carry/policy_tilted/policy_tilted.ckpt ]] ||
  { echo "FAIL: a carry beside an unreadable frozen policy was dropped:" >&2; cat "$work/sc5.txt" >&2; exit 1; }
cp "$work/frozen50.ckpt" "$g/checkpoints/policy_tilted.ckpt"
rm -rf "$g/carry/policy_tilted" && cp -a "$work/carry40" "$g/carry/policy_tilted"
tools/experiments/carry.sh "$g" > "$work/sc4.txt" 2>&1 || { cat "$work/sc4.txt" >&2; exit 1; }
grep -q "$g/carry/policy_tilted is spent" "$work/sc4.txt" ||
  { echo "FAIL: a carry behind the frozen policy was kept:" >&2; cat "$work/sc4.txt" >&2; exit 1; }
rm -rf "$g/work" "$g/checkpoints" "$g/carry"  # back to the finished 40-step run
mv "$g/work.bak" "$g/work" && mv "$g/checkpoints.bak" "$g/checkpoints"
touch "$g/work/policy_tilted.done"
# markers left without the policy they belong to: an error, not a silent restart
mv "$g/work/policy_tilted.ckpt" "$g/policy.bak"
rc=0
OUT=$g SEGMENTS=30,40,50 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s2c.txt" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "to warm-restart to 50 steps" "$work/s2c.txt" && ! grep -q "dehp pretrain" "$work/s2c.txt" ||
  { echo "FAIL: a segment without its policy (rc $rc):" >&2; cat "$work/s2c.txt" >&2; exit 1; }
rm -rf "$g/work"
# a committed policy that cannot be read: an error that names it, not a retraining
cp "$g/checkpoints/policy_tilted.ckpt" "$work/frozen40.ckpt"
head -c 300 "$work/frozen40.ckpt" > "$g/checkpoints/policy_tilted.ckpt"
rc=0
OUT=$g SEGMENTS=30,40 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s2d.txt" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "cannot read the train_step of $g/checkpoints/policy_tilted.ckpt" "$work/s2d.txt" &&
  ! grep -q "dehp pretrain\|dehp collect" "$work/s2d.txt" ||
  { echo "FAIL: an unreadable frozen policy (rc $rc):" >&2; cat "$work/s2d.txt" >&2; exit 1; }
cp "$work/frozen40.ckpt" "$g/checkpoints/policy_tilted.ckpt"
# without work/: the committed policy at 40 steps is final for SEGMENTS=30 and 30,40
OUT=$g SEGMENTS=30,40 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s3b.txt" 2>&1 ||
  { tail -20 "$work/s3b.txt"; echo "FAIL: SEGMENTS=30,40 without work/" >&2; exit 1; }
grep -q "is committed and work/ has no pretraining state" "$work/s3b.txt" ||
  { echo "FAIL: the committed 40-step policy was not taken:" >&2; cat "$work/s3b.txt" >&2; exit 1; }
OUT=$g SEGMENTS=30 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s3.txt" 2>&1 ||
  { tail -20 "$work/s3.txt"; echo "FAIL: SEGMENTS=30 without work/" >&2; exit 1; }
grep -q "is committed and work/ has no pretraining state" "$work/s3.txt" ||
  { echo "FAIL: the committed 30-step policy was not taken:" >&2; cat "$work/s3.txt" >&2; exit 1; }
# a new segment without work/: pretraining again, each part budgeted by its steps
# (the base's 20 and the segments' 10 each: 1 min; 50 -> 160: 6 min). Against a
# deadline 4 min away the parts that fit run, and the last is deferred (status 75)
# with the policy so far (50 steps) exported over the committed 40-step one.
rc=0
OUT=$g SEGMENTS=30,40,50,160 DEADLINE=$(($(date +%s) + 240)) PRETRAIN_MINUTES=1 POLICY_ONLY=1 \
  tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s4.txt" 2>&1 || rc=$?
[[ $rc == 75 ]] && grep -q "warm restart of policy_tilted from 50 to 160 steps (~6 min)" "$work/s4.txt" &&
  [[ $(grep -c "dehp pretrain" "$work/s4.txt") == 4 && -f $g/work/policy_tilted.50.done ]] &&
  [[ ! -f $g/work/policy_tilted.160.done && ! -f $g/work/policy_tilted.done ]] &&
  "$dehp" inspect "$g/checkpoints/policy_tilted.ckpt" | grep -q "^train_step: 50$" ||
  { echo "FAIL: a part past the deadline (rc $rc):" >&2; cat "$work/s4.txt" >&2; exit 1; }
# again without work/, deferred at 30 steps: the committed 50-step policy is kept
rm -rf "$g/work"
rc=0
OUT=$g SEGMENTS=30,160 DEADLINE=$(($(date +%s) + 240)) PRETRAIN_MINUTES=1 POLICY_ONLY=1 \
  tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s4b.txt" 2>&1 || rc=$?
[[ $rc == 75 ]] && grep -q "kept .*policy_tilted.ckpt (50 steps): work/'s policy so far has 30" "$work/s4b.txt" &&
  "$dehp" inspect "$g/checkpoints/policy_tilted.ckpt" | grep -q "^train_step: 50$" ||
  { echo "FAIL: a less-trained policy replaced the committed one (rc $rc):" >&2; cat "$work/s4b.txt" >&2; exit 1; }
# then, with that part alone left, nothing runs
rc=0
OUT=$g SEGMENTS=30,160 DEADLINE=$(($(date +%s) + 240)) PRETRAIN_MINUTES=1 POLICY_ONLY=1 \
  tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s4c.txt" 2>&1 || rc=$?
[[ $rc == 75 ]] && grep -q "(1 part(s) left, the next ~7 min)" "$work/s4c.txt" &&
  ! grep -q "dehp pretrain" "$work/s4c.txt" ||
  { echo "FAIL: the deferred part alone (rc $rc):" >&2; cat "$work/s4c.txt" >&2; exit 1; }
for bad in lots 40,30 0120; do
  rc=0
  OUT=$g SEGMENTS=$bad POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s5.txt" 2>&1 || rc=$?
  [[ $rc == 2 ]] && grep -q "SEGMENTS must be increasing step counts" "$work/s5.txt" ||
    { echo "FAIL: SEGMENTS=$bad (rc $rc):" >&2; cat "$work/s5.txt" >&2; exit 1; }
done
rc=0
OUT=$g SEGMENTS=20,40 POLICY_ONLY=1 tools/experiments/system_study.sh bimanual_insertion 1 > "$work/s6.txt" 2>&1 || rc=$?
[[ $rc == 2 ]] && grep -q "SEGMENTS must be past the policy config's 20 steps" "$work/s6.txt" ||
  { echo "FAIL: a segment at the base's steps (rc $rc):" >&2; cat "$work/s6.txt" >&2; exit 1; }
if tools/experiments/system_study.sh no_such_system > /dev/null 2>&1; then
  echo "FAIL: an unknown system was accepted" >&2; exit 1
fi
echo "system_study test passed"
