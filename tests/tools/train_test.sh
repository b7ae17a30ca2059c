#!/usr/bin/env bash
# `dehp train` (learner + actor processes on loopback, supervised): an actor
# killed with SIGKILL is restarted, a SIGKILLed learner is restarted and
# resumes from its checkpoint, the run ends with the comparison table; an
# interrupted run (SIGINT, as Ctrl-C) drains and the same command resumes it.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
dehp=$1
work=$(mktemp -d)
cleanup() {
  pkill -9 -f "$work" 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.log "$work"/*/logs/*.log; do [[ -f $f ]] && { echo "== $f"; tail -n 15 "$f"; }; done
  exit 1
}

make_tiny_policy "$work" || exit 1
sed 's/^iterations: .*/iterations: 120/; s/^checkpoint_every: .*/checkpoint_every: 5/; s/^eval_every: .*/eval_every: 20/' \
    tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
train=("$dehp" train --task=point_insert --policy="$work/policy.ckpt"
       --config="$work/train.textproto" --actors=2 --episodes=10 --seeds=2 --compare_hs=1,4)
version() {  # version RUN_DIR
  "$dehp" status --learner="127.0.0.1:$(cat "$1/run/learner.port" 2> /dev/null)" 2> /dev/null |
    sed -n 's/^version: //p'
}
version_at_least() { local v; v=$(version "$1") && [[ -n $v && $v -ge $2 ]]; }
evaluations_at_least() {  # evaluations_at_least RUN_DIR N: the learner holds N reports
  local n
  n=$("$dehp" status --learner="127.0.0.1:$(cat "$1/run/learner.port" 2> /dev/null)" 2> /dev/null |
      sed -n 's/^evaluations: //p') && [[ -n $n && $n -ge $2 ]]
}

# 0. bad flags are refused before any process starts
expect_error() {  # expect_error MESSAGE ARGS...
  local msg=$1; shift
  if "$@" > "$work/bad.log" 2>&1; then fail "accepted: $*"; fi
  grep -q -- "$msg" "$work/bad.log" || fail "unclear error for $*: $(cat "$work/bad.log")"
}
expect_error "--actors must be 1..64" "${train[@]}" --out="$work/bad" --actors=0
expect_error "exceeds the policy's H" "${train[@]}" --out="$work/bad" --compare_hs=1,99
expect_error "use sync or async" "${train[@]}" --out="$work/bad" --mode=fast
expect_error "missing.ckpt" "${train[@]}" --out="$work/bad" --policy="$work/missing.ckpt"
[[ -e $work/bad/logs ]] && fail "a refused run created its output directory"

# 1. crashes are survived
"${train[@]}" --out="$work/a" > "$work/train_a.log" 2>&1 &
train_pid=$!
wait_for 60 version_at_least "$work/a" 5 || fail "training did not start"
# The learner is held (SIGSTOP) while the actor is killed and restarted, so a
# fast machine cannot finish the 120 iterations before the learner is killed:
# every step waits on an event, none on the run still being alive.
lpid=$(pgrep -f -- "dehp-learner.*--out=$work/a/run") || fail "no learner process at version 5"
kill -STOP "$lpid"
pkill -9 -f -- "--policy=$work/.*--actor_id=actor-1" || fail "no actor-1 process"
wait_for 30 grep -q "actor-1 stopped (signal 9); restarting it" "$work/train_a.log" ||
  fail "killed actor was not restarted"
kill -CONT "$lpid"
v=$(version "$work/a")
[[ -n $v ]] || fail "no status from the resumed learner"
wait_for 60 version_at_least "$work/a" $((v + 3)) || fail "no progress after the actor restart"
kill -9 "$lpid" || fail "the learner ended before it could be killed (version $(version "$work/a"))"
wait_for 30 grep -q "dehp-learner stopped (signal 9); restarting it" "$work/train_a.log" ||
  fail "killed learner was not restarted"
rc=0; wait "$train_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "dehp train exit code $rc"
grep -q "resumed from" "$work/a/logs/learner.log" || fail "restarted learner did not resume"
grep -q "training done" "$work/train_a.log" || fail "no end of training"
grep -q "DEHP head" "$work/a/comparison.txt" || fail "no comparison table"
grep -q "fixed h = 4" "$work/a/comparison.txt" || fail "table lacks h = 4"
grep -q '"name": "DEHP head"' "$work/a/comparison.json" || fail "no comparison JSON"
cat "$work/a/comparison.txt"
# live evaluation: every 20 versions and the final head, the best head kept
# and readable, the results in metrics.jsonl
rows=$(wc -l < "$work/a/run/eval.jsonl")
((rows >= 6)) || fail "eval.jsonl has $rows rows, want >= 6 (every 20 of 120 versions)"
tail -n 1 "$work/a/run/eval.jsonl" | grep -q '^{"version": 120, "success": ' ||
  fail "the final head was not evaluated: $(tail -n 1 "$work/a/run/eval.jsonl")"
grep -q "train: eval .* (best .*); every evaluation in" "$work/train_a.log" || fail "no evaluation summary"
grep -q '"eval": {"version": [0-9]*, "episodes": 8, ' "$work/a/run/metrics.jsonl" ||
  fail "metrics.jsonl carries no evaluation"
"$dehp" inspect "$work/a/run/head_best.ckpt" > "$work/inspect_best.txt" || fail "inspect of head_best.ckpt failed"
grep -q "all weights finite: yes" "$work/inspect_best.txt" || fail "head_best: $(cat "$work/inspect_best.txt")"
"$dehp" eval --task=point_insert --policy="$work/policy.ckpt" --head="$work/a/run/head_best.ckpt" \
    --episodes=4 --seeds=1 --seed=9 > "$work/eval_best.log" 2>&1 || fail "dehp eval of head_best.ckpt failed"
# rerunning the finished run reports it at once: no learner, no actors, no new evaluation
t0=$SECONDS
"${train[@]}" --out="$work/a" > "$work/train_a2.log" 2>&1 || fail "rerun of a finished run failed"
grep -q "already holds a finished run" "$work/train_a2.log" || fail "rerun did not say the run is done"
grep -q "DEHP head" "$work/train_a2.log" || fail "rerun did not print the stored table"
grep -q "evaluating on held-out seeds" "$work/train_a2.log" && fail "rerun evaluated again"
((SECONDS - t0 < 20)) || fail "rerun of a finished run took $((SECONDS - t0)) s"
# dehp inspect reads head and learner checkpoints too
"$dehp" inspect "$work/a/run/head.ckpt" > "$work/inspect_head.txt" || fail "inspect of head.ckpt failed"
grep -q "a DEHP learner checkpoint" "$work/inspect_head.txt" || fail "inspect does not know head.ckpt"
grep -q "all weights finite: yes" "$work/inspect_head.txt" || fail "inspect: $(cat "$work/inspect_head.txt")"

# 2. SIGINT drains; the same command resumes
"${train[@]}" --out="$work/b" > "$work/train_b1.log" 2>&1 &
train_pid=$!
wait_for 60 version_at_least "$work/b" 3 || fail "second run did not start"
wait_for 90 evaluations_at_least "$work/b" 1 || fail "dehp status shows no evaluation"
"$dehp" status --learner="127.0.0.1:$(cat "$work/b/run/learner.port")" > "$work/status_b.txt" || true
grep -Eq '^best_evaluation: version (2[0-9]|[3-9][0-9]), success ' "$work/status_b.txt" ||
  fail "dehp status: no best_evaluation of a version >= 20: $(grep evaluation "$work/status_b.txt")"
first_eval=$(head -n 1 "$work/b/run/eval.jsonl")
kill -INT "$train_pid"
rc=0; wait "$train_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "interrupted dehp train exit code $rc"
grep -q "run the same command again to resume" "$work/train_b1.log" || fail "no resume hint"
pgrep -f -- "--out=$work/b/run" > /dev/null && fail "learner still running after SIGINT"
pgrep -f -- "$work/b/task.textproto" > /dev/null && fail "actors still running after SIGINT"
stopped=$(sed -n 's/^.*dehp-learner: stopped at version //p' "$work/b/logs/learner.log")
[[ -n $stopped ]] || fail "learner did not drain"
"${train[@]}" --out="$work/b" > "$work/train_b2.log" 2>&1 || fail "resumed run failed"
grep -q "resumed from .* at version $stopped" "$work/b/logs/learner.log" || fail "no resume"
grep -q "DEHP head" "$work/b/comparison.txt" || fail "resumed run has no table"
[[ $(head -n 1 "$work/b/run/eval.jsonl") == "$first_eval" ]] || fail "the resumed run lost its first evaluation"

# 3. a run directory of another base policy is refused before anything is
# written (the config and task files stay as they were)
"$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/demos.h5" --out="$work/other.ckpt" --threads=1 --steps=50 > "$work/other.log" 2>&1 ||
  fail "second pretrain failed"
before=$(cat "$work/b/train.textproto" "$work/b/task.textproto" | md5sum)
touch -d '2001-01-01' "$work/b/train.textproto"
if "${train[@]}" --out="$work/b" --policy="$work/other.ckpt" --steps=999 > "$work/train_b3.log" 2>&1; then
  fail "a run of another base policy was resumed"
fi
grep -q "holds a run of another base policy" "$work/train_b3.log" || fail "unclear refusal: $(cat "$work/train_b3.log")"
[[ $(cat "$work/b/train.textproto" "$work/b/task.textproto" | md5sum) == "$before" ]] ||
  fail "the refused run rewrote the run's config"
[[ $(stat -c %Y "$work/b/train.textproto") -lt 1000000000 ]] || fail "the refused run touched train.textproto"
echo "dehp train test passed"
