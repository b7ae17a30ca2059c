#!/usr/bin/env bash
# Stalled and impersonating peers (issue 18, item 3), on loopback:
#  1. a SIGSTOPped actor (its stream stays open) is evicted after
#     --actor_timeout_s of silence, training goes on without it, and after
#     SIGCONT it registers again and delivers again instead of exiting;
#  2. with eviction out of reach (a long --actor_timeout_s), the iteration
#     deadline (--iteration_timeout_s) learns from the actor that delivered and
#     counts the late one's chunks;
#  3. a client registering a live actor's id is refused (ALREADY_EXISTS) and
#     the real actor goes on;
#  4. with --actors=0, a registered client that only holds StreamWeights open
#     does not stall training.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
dehp=$1 learner=$2 actor=$3 probe=$4
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2> /dev/null || true; kill -9 "$p" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.log; do echo "== $f"; tail -n 20 "$f"; done
  exit 1
}

# curated --help: grouped flags, exit code 0
"$learner" --help > "$work/learner_help.txt" || fail "dehp-learner --help did not exit 0"
grep -q "^Actors and iterations:" "$work/learner_help.txt" || fail "dehp-learner --help has no groups"
grep -q "^  --iteration_timeout_s" "$work/learner_help.txt" || fail "dehp-learner --help lacks a flag"
"$actor" -h > "$work/actor_help.txt" || fail "dehp-actor -h did not exit 0"
grep -q "^Security:" "$work/actor_help.txt" || fail "dehp-actor --help has no groups"

make_tiny_policy "$work" || exit 1
sed 's/^iterations: .*/iterations: 100000/' tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
port=$(free_port)
addr=127.0.0.1:$port
status_field() { "$dehp" status --learner="$addr" > "$work/st.txt" 2>&1 && sed -n "s/^$1: //p" "$work/st.txt"; }
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }
field_at_least() { local v; v=$(status_field "$1") && [[ -n $v && $v -ge $2 ]]; }

start_learner() {  # start_learner NAME ARGS...
  local name=$1; shift
  "$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
      --config="$work/train.textproto" --out="$work/run_$name" "$@" > "$work/learner_$name.log" 2>&1 &
  learner_pid=$!
  pids+=("$learner_pid")
  wait_for 20 "$dehp" status --learner="$addr" || fail "learner $name did not come up"
}
start_actor() {  # start_actor ID
  "$actor" --learner="$addr" --policy="$work/policy.ckpt" --task=point_insert --actor_id="$1" \
      --threads=1 --give_up_seconds=60 > "$work/actor_$1.log" 2>&1 &
  pids+=($!)
  last_actor=$!
}
stop_all() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2> /dev/null || true; kill -9 "$p" 2> /dev/null || true; done
  pids=()
  sleep 0.5
}

# 1. SIGSTOP: eviction after 3 s of silence (heartbeats every 0.75 s)
start_learner evict --actors=2 --actor_timeout_s=3 --iteration_timeout_s=0
start_actor a; a_pid=$last_actor
start_actor b; b_pid=$last_actor
wait_for 60 version_at_least 3 || fail "training did not start"
kill -STOP "$b_pid"
v=$(status_field version)
wait_for 30 version_at_least $((v + 3)) || fail "a SIGSTOPped actor stalled training"
field_at_least evicted_actors 1 || fail "the stopped actor was not evicted"
kill -CONT "$b_pid"
wait_for 30 grep -q "evicted" "$work/actor_b.log" || fail "the resumed actor was not told it was evicted"
registered_twice() { [[ $(grep -c "registered at version" "$work/actor_b.log") -ge 2 ]]; }
wait_for 30 registered_twice || fail "the resumed actor did not register again"
v=$(status_field version)
wait_for 60 version_at_least $((v + 3)) || fail "no progress after the actor came back"
kill -0 "$b_pid" 2> /dev/null || fail "the resumed actor exited"
grep -q "^actor b: alive" "$work/st.txt" || { "$dehp" status --learner="$addr" > "$work/st.txt"; grep -q "^actor b: alive" "$work/st.txt"; } ||
  fail "actor b is not alive after it came back"
echo "ok 1: a SIGSTOPped actor is evicted; after SIGCONT it registers again and goes on"

# 3. (same learner) a live actor's id is not taken over
"$probe" "$addr" "$work/policy.ckpt" takeover a > "$work/probe_takeover.log" 2>&1 ||
  fail "registering a live actor's id was not refused with ALREADY_EXISTS"
v=$(status_field version)
wait_for 60 version_at_least $((v + 2)) || fail "no progress after the takeover attempt"
kill -0 "$a_pid" 2> /dev/null || fail "the real actor exited after the takeover attempt"
grep -q "unknown actor" "$work/actor_a.log" && fail "the real actor lost its registration"
field_at_least refused_takeovers 1 || fail "refused_takeovers not counted"
echo "ok 3: a live actor's id is not taken over"
stop_all

# 2. the iteration deadline, with eviction out of reach
start_learner deadline --actors=2 --actor_timeout_s=600 --iteration_timeout_s=2
start_actor a
start_actor b; b_pid=$last_actor
wait_for 60 version_at_least 3 || fail "training did not start (deadline run)"
kill -STOP "$b_pid"
v=$(status_field version)
wait_for 30 version_at_least $((v + 3)) || fail "the iteration deadline did not let training go on"
field_at_least deadline_iterations 2 || fail "deadline_iterations not counted"
grep -q "iteration deadline passed" "$work/learner_deadline.log" || fail "the deadline was not logged"
field_at_least evicted_actors 1 && fail "evicted although --actor_timeout_s=600"
kill -CONT "$b_pid"
echo "ok 2: the iteration deadline learns from the actors that delivered"
stop_all

# 4. --actors=0: a weights-only subscriber does not gate iterations
start_learner weights --actors=0 --actor_timeout_s=600 --iteration_timeout_s=0
"$probe" "$addr" "$work/policy.ckpt" hold_weights fake > "$work/probe_hold.log" 2>&1 &
pids+=($!)
wait_for 10 grep -q "register: OK" "$work/probe_hold.log" || fail "the probe did not register"
start_actor a
wait_for 60 version_at_least 3 || fail "a weights-only subscriber stalled training"
echo "ok 4: a weights-only subscriber does not gate iterations"
stop_all
echo "PASS"
