#!/usr/bin/env bash
# Async mode and actor failures: dehp-learner --mode=async --max_policy_lag=1
# with two actors. Checks: no learned chunk is older than max_policy_lag
# (metrics.jsonl max_lag, status used_lag_histogram) while lag-1 chunks are
# used; an actor killed with SIGKILL and restarted rejoins as a new
# incarnation and the learner drops and counts what the dead one had
# buffered; an actor killed and not restarted is evicted after
# --actor_timeout_s and training goes on; a SIGKILLed learner restarts from an
# older checkpoint than the actor's weights and the actor rejoins; `dehp
# shutdown` drains the learner (exit 0, final checkpoint).
set -euo pipefail
source "$(dirname "$0")/lib.sh"
dehp=$1 learner=$2 actor=$3
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.log; do echo "== $f"; tail -n 20 "$f"; done
  exit 1
}

make_tiny_policy "$work" || exit 1
sed 's/^iterations: .*/iterations: 100000/; s/^checkpoint_every: .*/checkpoint_every: 20/' tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
port=$(free_port)
addr=127.0.0.1:$port
run=$work/run

"$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
    --config="$work/train.textproto" --out="$run" --mode=async --max_policy_lag=1 \
    --chunks_per_iteration=200 --actor_timeout_s=3 > "$work/learner.log" 2>&1 &
learner_pid=$!
pids+=("$learner_pid")
wait_for 20 "$dehp" status --learner="$addr" || fail "learner did not come up"
status_field() { "$dehp" status --learner="$addr" | sed -n "s/^$1: //p"; }
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }
field_at_least() { local v; v=$(status_field "$1") && [[ -n $v && $v -ge $2 ]]; }

start_actor() {  # start_actor ID LOGNAME
  "$actor" --learner="$addr" --policy="$work/policy.ckpt" --task=point_insert --actor_id="$1" \
      --threads=1 --batch_chunks=16 --give_up_seconds=60 > "$work/$2.log" 2>&1 &
  pids+=($!)
  eval "actor_${1}_pid=$!"
}
start_actor a actor_a
start_actor b actor_b1
wait_for 60 version_at_least 4 || fail "version did not reach 4"
"$dehp" status --learner="$addr" | tee "$work/status1.txt"
[[ $(status_field mode) == async ]] || fail "mode is not async"
[[ $(status_field max_policy_lag) == 1 ]] || fail "max_policy_lag not reported"
grep -q "registered at version .*async mode" "$work/actor_a.log" || fail "actor not in async mode"

# SIGKILL actor b while it has chunks in the buffer; its restart (a new
# incarnation) makes the learner drop and count them. Actor a is paused
# meanwhile (its streams stay open) so that no iteration takes b's chunks
# before b is back.
kill -STOP "$actor_a_pid"
dropped=0
for attempt in 1 2 3 4 5; do
  wait_for 20 field_at_least buffered_chunks 16 || fail "nothing buffered"
  kill -9 "$actor_b_pid"
  wait "$actor_b_pid" 2> /dev/null || true
  start_actor b "actor_b$((attempt + 1))"
  wait_for 30 grep -q "registered" "$work/actor_b$((attempt + 1)).log" || fail "b did not rejoin"
  sleep 0.5
  dropped=$(status_field dropped_incarnation_chunks)
  [[ $dropped -gt 0 ]] && break
done
[[ $dropped -gt 0 ]] || fail "no partial data of a dead incarnation was dropped"
kill -CONT "$actor_a_pid"
echo "dropped $dropped chunks of dead incarnations of actor b"
v=$(status_field version)
wait_for 60 version_at_least $((v + 2)) || fail "training stopped after the actor restart"

# SIGKILL actor a for good: evicted after 3 s, training continues with b
kill -9 "$actor_a_pid"
wait "$actor_a_pid" 2> /dev/null || true
wait_for 30 field_at_least evicted_actors 1 || fail "dead actor a was not evicted"
v=$(status_field version)
wait_for 60 version_at_least $((v + 2)) || fail "training stopped after the eviction"
"$dehp" status --learner="$addr" | tee "$work/status2.txt"
grep -q "^actor a: " "$work/status2.txt" && fail "evicted actor still listed"

# no chunk older than max_policy_lag was learned from; lag-1 chunks were
if grep -q '"max_lag": [2-9]' "$run/metrics.jsonl"; then fail "learned chunks older than lag 1"; fi
read -r lag0 lag1 extra <<< "$(status_field used_lag_histogram)"
[[ -z ${extra:-} ]] || fail "lag histogram longer than max_policy_lag + 1"
[[ $lag1 -gt 0 ]] || fail "async run used no lag-1 chunks (lag0=$lag0)"
[[ $(status_field stale_chunks) =~ ^[0-9]+$ ]] || fail "no stale counter in status"
echo "lag histogram: lag 0: $lag0, lag 1: $lag1, stale dropped: $(status_field stale_chunks)"

# Cut the actor's connections under it (ss -K kills the TCP sockets; the
# learner stays up): the actor reconnects as the same incarnation and re-sends
# what was not acknowledged; nothing is rejected and no data is dropped as a
# dead incarnation's
inc_before=$("$dehp" status --learner="$addr" | sed -n 's/^actor b: .*incarnation \([0-9a-f]*\),.*/\1/p')
dropped_before=$(status_field dropped_incarnation_chunks)
cuts=0
for _ in 1 2 3 4 5 6; do
  if ss -K dst 127.0.0.1 dport = ":$port" > /dev/null 2>&1; then cuts=$((cuts + 1)); fi
  sleep 1
done
if ((cuts > 0)) && [[ $(grep -c "reconnecting" "$work/actor_b$((attempt + 1)).log") -gt 0 ]]; then
  v=$(status_field version)
  wait_for 60 version_at_least $((v + 2)) || fail "training stopped after the connection cuts"
  inc_after=$("$dehp" status --learner="$addr" | sed -n 's/^actor b: .*incarnation \([0-9a-f]*\),.*/\1/p')
  [[ $inc_after == "$inc_before" ]] || fail "a reconnect started a new incarnation"
  [[ $(status_field dropped_incarnation_chunks) -eq $dropped_before ]] ||
    fail "a reconnect dropped buffered data"
  [[ $(status_field rejected_batches) -eq 0 ]] || fail "re-sent batches were rejected"
  echo "connection cuts: $(grep -c reconnecting "$work/actor_b$((attempt + 1)).log") reconnects," \
    "$(grep -c 're-sent' "$work/actor_b$((attempt + 1)).log") re-sends," \
    "$(status_field duplicate_chunks) duplicate chunks recognised"
else
  echo "connection cuts: SKIPPED (ss -K cannot kill sockets here)"
fi

# SIGKILL the learner: restarted, it resumes from an older checkpoint than
# the weights the actor holds; the actor reconnects, takes the learner's
# weights and its chunks are accepted again
kill -9 "$learner_pid"
wait "$learner_pid" 2> /dev/null || true
"$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
    --config="$work/train.textproto" --out="$run" --mode=async --max_policy_lag=1 \
    --chunks_per_iteration=200 --actor_timeout_s=3 > "$work/learner2.log" 2>&1 &
learner_pid=$!
pids+=("$learner_pid")
wait_for 20 "$dehp" status --learner="$addr" || fail "restarted learner did not come up"
resumed=$(sed -n 's/^.*dehp-learner: resumed from .* at version \([0-9]*\)$/\1/p' "$work/learner2.log")
[[ -n $resumed ]] || fail "restarted learner did not resume"
wait_for 60 version_at_least $((resumed + 3)) || fail "actor b did not rejoin the restarted learner"
kill -0 "$actor_b_pid" || fail "actor b died across the learner restart"
[[ $(status_field rejected_batches) -eq 0 ]] || fail "the rejoined actor's batches were rejected"
echo "learner restarted at version $resumed; actor b rejoined"

"$dehp" shutdown --learner="$addr" --reason="async test done" || fail "dehp shutdown failed"
rc=0; wait "$learner_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "learner exit code $rc"
grep -q "draining (async test done)" "$work/learner2.log" || fail "no drain"
stopped=$(sed -n 's/^.*dehp-learner: stopped at version //p' "$work/learner2.log")
[[ -e "$run/$(printf 'ckpt-%06d.ckpt' "$stopped")" ]] || fail "no final checkpoint for v$stopped"
echo "service async test passed"
