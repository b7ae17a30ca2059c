#!/usr/bin/env bash
# Soak test of `dehp train` (issue 18, item 8): a long run on point_insert with
# the tiny test networks, one learner and two actors, while actors are
# SIGKILLed at random (every 45-120 s) and the learner is SIGKILLed twice (at
# 1/3 and 2/3 of the run). Every 10 s it samples the RSS of the learner and of
# each actor, and the learner's env steps/s. At the end it drains the run
# (SIGINT) and reports, in OUT/report.md:
#   - RSS growth of the learner and of each actor within their last lifetime
#     (median of the first vs the last fifth, after 60 s of warm-up; goal < 5%);
#   - throughput drift (median env steps/s, first vs last third);
#   - exact chunk accounting: for every version in metrics.jsonl, the chunks
#     learned equal the chunks the actors' last delivery of that version sent.
#
#   tools/experiments/soak.sh OUT [MINUTES]      (default 30)
# env: DEHP (default build/tools/dehp), SEED (kill schedule, default 1).
set -euo pipefail
out=$1
minutes=${2:-30}
dehp=$(realpath "${DEHP:-build/tools/dehp}")
cd "$(dirname "$0")/../.."
mkdir -p "$out"
out=$(realpath "$out")
work=$out/work
rm -rf "$work"
mkdir -p "$work"
source tests/tools/lib.sh
RANDOM=${SEED:-1}

make_tiny_policy "$work" || exit 1
sed 's/^iterations: .*/iterations: 1000000/; s/^checkpoint_every: .*/checkpoint_every: 5/' \
    tests/data/point_insert_tiny_train.textproto > "$work/train.textproto"
"$dehp" train --task=point_insert --policy="$work/policy.ckpt" --config="$work/train.textproto" \
    --out="$work/run" --actors=2 --compare_hs= --max_restarts=1000 > "$work/train.log" 2>&1 &
train_pid=$!
port_file=$work/run/run/learner.port
wait_for 60 test -s "$port_file" || { echo "soak: the learner did not start"; exit 1; }

echo "time_s,process,pid,rss_kb,env_steps_per_second" > "$out/samples.csv"
echo "time_s,event" > "$out/events.csv"
start=$SECONDS
end=$((start + minutes * 60))
next_actor_kill=$((start + 45 + RANDOM % 76))
learner_kills=("$((start + minutes * 20))" "$((start + minutes * 40))")
next_sample=$start
while ((SECONDS < end)); do
  now=$((SECONDS - start))
  if ((SECONDS >= next_sample)); then
    sps=$("$dehp" status --learner="127.0.0.1:$(cat "$port_file")" 2> /dev/null |
          sed -n 's/^env_steps_per_second: //p' || true)
    for p in $(pgrep -f -- "dehp-learner.*--out=$work/run/run" || true); do
      echo "$now,learner,$p,$(awk '/VmRSS/ {print $2}' /proc/$p/status 2> /dev/null),${sps:-}" >> "$out/samples.csv"
    done
    for a in 0 1; do
      for p in $(pgrep -f -- "dehp-actor.*--policy=$work/.*--actor_id=actor-$a" || true); do
        echo "$now,actor-$a,$p,$(awk '/VmRSS/ {print $2}' /proc/$p/status 2> /dev/null)," >> "$out/samples.csv"
      done
    done
    next_sample=$((SECONDS + 10))
  fi
  if ((SECONDS >= next_actor_kill)); then
    a=$((RANDOM % 2))
    # Scoped to this soak's processes: other runs on the machine have actors
    # named actor-N too.
    if pkill -9 -f -- "dehp-actor.*--policy=$work/.*--actor_id=actor-$a"; then echo "$now,kill actor-$a" >> "$out/events.csv"; fi
    next_actor_kill=$((SECONDS + 45 + RANDOM % 76))
  fi
  if ((${#learner_kills[@]} > 0 && SECONDS >= learner_kills[0])); then
    if pkill -9 -f -- "dehp-learner.*--out=$work/run/run"; then echo "$now,kill learner" >> "$out/events.csv"; fi
    learner_kills=("${learner_kills[@]:1}")
  fi
  kill -0 "$train_pid" 2> /dev/null || { echo "soak: dehp train exited early"; tail -n 20 "$work/train.log"; exit 1; }
  sleep 1
done
kill -INT "$train_pid"
rc=0
wait "$train_pid" || rc=$?
echo "$((SECONDS - start)),drained (dehp train exit code $rc)" >> "$out/events.csv"
cp "$work/train.log" "$out/train.log"
/usr/bin/python3 tools/experiments/soak_report.py "$out" "$work/run" "$minutes" > "$out/report.md"
cat "$out/report.md"
