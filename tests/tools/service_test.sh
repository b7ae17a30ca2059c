#!/usr/bin/env bash
# Two-process DEHP on localhost: dehp-learner (sync mode) and two dehp-actor
# processes train a tiny head on point_insert. Checks: status shows the
# version rising and both actors; sync mode learns only from current-version
# chunks (used_lag_histogram, max_lag in metrics.jsonl); malformed, oversized,
# unknown-actor transitions are refused with the right codes while training
# continues; a wrong base-policy CRC or dims get FAILED_PRECONDITION; a
# re-sent batch is acked as duplicate and not counted twice; a SIGKILLed
# learner restarts from its newest valid checkpoint (a truncated one is
# skipped) and the actors reconnect; SIGTERM and the Shutdown RPC drain with
# a final checkpoint and exit 0; the run ends with everyone exiting 0; with
# every checkpoint corrupt the learner refuses to start over unless --fresh,
# which moves the old run aside.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
dehp=$1 learner=$2 actor=$3 probe=$4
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
sed 's/^iterations: .*/iterations: 30/' tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
port=$(free_port)
addr=127.0.0.1:$port
run=$work/run

learner_pid=
start_learner() {  # start_learner LOGNAME
  "$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
      --config="$work/train.textproto" --out="$run" --actors=2 --max_message_mb=1 \
      > "$work/$1.log" 2>&1 &
  learner_pid=$!
  pids+=("$learner_pid")
  wait_for 20 "$dehp" status --learner="$addr" || fail "learner did not come up"
}
status_field() { "$dehp" status --learner="$addr" | sed -n "s/^$1: //p"; }
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }

start_learner learner1
# a second learner on the same port must fail, not share it (SO_REUSEPORT off)
if "$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" \
    --config="$work/train.textproto" --out="$work/other" > "$work/dup.log" 2>&1; then
  fail "a second learner started on a busy port"
fi
grep -q "cannot listen" "$work/dup.log" || fail "no clear error for a busy port"

"$probe" "$addr" "$work/policy.ckpt" bad_crc | tee "$work/probe_crc.txt" ||
  fail "registration refusals had the wrong codes"
grep -q "different base policy" "$work/probe_crc.txt" || fail "CRC refusal message unclear"

for a in a b; do
  "$actor" --learner="$addr" --policy="$work/policy.ckpt" --task=point_insert --actor_id="$a" \
      --config="$work/train.textproto" --threads=1 --give_up_seconds=60 > "$work/actor_$a.log" 2>&1 &
  pids+=($!)
  eval "actor_${a}_pid=$!"
done
wait_for 60 version_at_least 2 || fail "version did not reach 2"
"$dehp" status --learner="$addr" | tee "$work/status1.txt"
grep -q "^actor a: " "$work/status1.txt" || fail "actor a missing from status"
grep -q "^actor b: " "$work/status1.txt" || fail "actor b missing from status"

# server reflection lists the service (a raw ServerReflectionInfo call:
# list_services is field 7 of ServerReflectionRequest)
if /usr/bin/python3 -c 'import grpc' 2> /dev/null; then
  /usr/bin/python3 - "$addr" << 'PY' || fail "server reflection does not list dehp.v1.Learner"
import sys, grpc
ch = grpc.insecure_channel(sys.argv[1])
call = ch.stream_stream("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                        request_serializer=lambda b: b, response_deserializer=lambda b: b)
reply = next(iter(call(iter([b"\x3a\x00"]), timeout=5)))
sys.exit(0 if b"dehp.v1.Learner" in reply and b"grpc.health.v1.Health" in reply else 1)
PY
  echo "server reflection lists dehp.v1.Learner and grpc.health.v1.Health"
  # bytes that are no message of the method's type: INVALID_ARGUMENT on every
  # method (gRPC's generated handlers would say UNIMPLEMENTED, or OK on the
  # stream), counted in status
  /usr/bin/python3 - "$addr" > "$work/garbage.txt" 2>&1 << 'PY' || fail "garbage payloads: $(cat "$work/garbage.txt")"
import sys, grpc
ch = grpc.insecure_channel(sys.argv[1])
raw = dict(request_serializer=lambda b: b, response_deserializer=lambda b: b)
garbage = b"\xff\xff\xff\xff\x0f\x01\x02garbage\x8a"
bad = []
def check(name, fn):
    try:
        fn()
        bad.append(f"{name}: OK")
    except grpc.RpcError as e:
        if e.code() != grpc.StatusCode.INVALID_ARGUMENT:
            bad.append(f"{name}: {e.code()}")
for m in ["Register", "GetStatus", "Shutdown"]:
    check(m, lambda: ch.unary_unary(f"/dehp.v1.Learner/{m}", **raw)(garbage, timeout=5))
check("StreamWeights", lambda: next(iter(ch.unary_stream("/dehp.v1.Learner/StreamWeights", **raw)(garbage, timeout=5))))
check("StreamTransitions", lambda: list(ch.stream_stream("/dehp.v1.Learner/StreamTransitions", **raw)(iter([garbage]), timeout=5)))
print("\n".join(bad) if bad else "all five methods: INVALID_ARGUMENT")
sys.exit(1 if bad else 0)
PY
  [[ $(status_field rejected_requests) -ge 5 ]] || fail "undecodable requests not counted"
  echo "undecodable requests: INVALID_ARGUMENT on every method, counted"
fi

# malformed transitions are refused; the actors keep training
v=$(status_field version)
"$probe" "$addr" "$work/policy.ckpt" bad_transitions | tee "$work/probe_bad.txt" ||
  fail "malformed batches got the wrong codes"
[[ $(grep -c INVALID_ARGUMENT "$work/probe_bad.txt") -eq 4 ]] || fail "expected 4 INVALID_ARGUMENT"
grep -q "size limit: RESOURCE_EXHAUSTED" "$work/probe_bad.txt" || fail "oversized not refused"
[[ $(status_field rejected_batches) -ge 3 ]] || fail "rejections not counted"
"$probe" "$addr" "$work/policy.ckpt" resend | tee "$work/probe_resend.txt" ||
  fail "a re-sent batch was not recognised"
[[ $(status_field duplicate_chunks) -ge 3 ]] || fail "duplicates not counted"
wait_for 40 version_at_least $((v + 1)) || fail "training stopped after the malformed batches"
# sync: every learned chunk was sampled by the version it was learned at
[[ $(status_field used_lag_histogram | wc -w) -eq 1 ]] || fail "sync mode has a lag histogram"
[[ $(status_field mode) == sync ]] || fail "mode is not sync"
if grep -q '"max_lag": [1-9]' "$run/metrics.jsonl"; then fail "sync mode learned stale chunks"; fi

# SIGKILL: the restarted learner resumes from its newest checkpoint
kill -9 "$learner_pid"
wait "$learner_pid" 2> /dev/null || true
# a truncated newest checkpoint is skipped with a warning: resume from the one before
newest=$(ls "$run" | grep -E '^ckpt-[0-9]{6}\.ckpt$' | sort | tail -1)
previous=$(ls "$run" | grep -E '^ckpt-[0-9]{6}\.ckpt$' | sort | tail -2 | head -1)
[[ $newest != "$previous" ]] || fail "fewer than two checkpoints to test with"
truncate -s 100 "$run/$newest"
resumed=$((10#${previous:5:6}))
start_learner learner2
grep -q "skipping .*$newest" "$work/learner2.log" || fail "truncated checkpoint not reported"
grep -q "resumed from .*$previous at version $resumed" "$work/learner2.log" || fail "no resume"
wait_for 60 version_at_least $((resumed + 1)) || fail "actors did not reconnect"
grep -q "reconnecting" "$work/actor_a.log" || fail "actor a did not report reconnecting"

# SIGTERM drains: exit 0 with a checkpoint of the current version
kill -TERM "$learner_pid"
rc=0; wait "$learner_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "SIGTERM exit code $rc"
grep -q "draining (SIGTERM)" "$work/learner2.log" || fail "no drain on SIGTERM"
stopped=$(sed -n 's/^.*dehp-learner: stopped at version //p' "$work/learner2.log")
[[ -e "$run/$(printf 'ckpt-%06d.ckpt' "$stopped")" ]] || fail "no final checkpoint for v$stopped"

# the Shutdown RPC drains the same way
start_learner learner3
grep -q "at version $stopped" "$work/learner3.log" || fail "did not resume at $stopped"
wait_for 60 version_at_least $((stopped + 1)) || fail "no progress after the SIGTERM restart"
"$probe" "$addr" "$work/policy.ckpt" shutdown || fail "Shutdown RPC failed"
rc=0; wait "$learner_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "Shutdown exit code $rc"
grep -q "draining (service_probe)" "$work/learner3.log" || fail "no drain on Shutdown"
stopped=$(sed -n 's/^.*dehp-learner: stopped at version //p' "$work/learner3.log")
[[ -e "$run/$(printf 'ckpt-%06d.ckpt' "$stopped")" ]] || fail "no final checkpoint for v$stopped"

# the last restart runs to the end; everyone exits 0
start_learner learner4
grep -q "at version $stopped" "$work/learner4.log" || fail "did not resume at $stopped"
rc=0; wait "$learner_pid" || rc=$?
[[ $rc -eq 0 ]] || fail "learner exit code $rc"
for p in "$actor_a_pid" "$actor_b_pid"; do
  rc=0; wait "$p" || rc=$?
  [[ $rc -eq 0 ]] || fail "actor exit code $rc"
done
grep -q "training done at version 30" "$work/actor_a.log" || fail "actor a did not finish"
[[ -e "$run/ckpt-000030.ckpt" && -e "$run/head.ckpt" ]] || fail "no final checkpoint"
[[ $(ls "$run" | grep -c '^ckpt-') -eq 2 ]] || fail "keep_checkpoints not honoured"
# each iteration learned once (the resumed ones may repeat after the SIGKILL)
[[ $(grep -c '"version": 30' "$run/metrics.jsonl") -eq 1 ]] || fail "metrics missing v30"
grep -q '"actors": \["a", "b"\]' "$run/metrics.jsonl" || fail "iterations lack an actor"

# every checkpoint corrupt: the learner refuses to start over on top of them (head.ckpt and
# metrics.jsonl untouched); --fresh moves them aside and starts a new run at version 0
head_sum=$(cksum < "$run/head.ckpt")
lines=$(wc -l < "$run/metrics.jsonl")
for f in "$run"/ckpt-*.ckpt; do truncate -s 50 "$f"; done
rc=0
"$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
    --config="$work/train.textproto" --out="$run" --actors=2 > "$work/learner5.log" 2>&1 || rc=$?
[[ $rc -ne 0 ]] || fail "the learner started over on top of all-corrupt checkpoints"
grep -q "none is readable.*--fresh" "$work/learner5.log" || fail "no clear refusal of corrupt checkpoints"
[[ $(cksum < "$run/head.ckpt") == "$head_sum" ]] || fail "head.ckpt was overwritten"
[[ $(wc -l < "$run/metrics.jsonl") -eq $lines ]] || fail "metrics.jsonl was changed"
"$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
    --config="$work/train.textproto" --out="$run" --actors=2 --fresh > "$work/learner6.log" 2>&1 &
learner_pid=$!
pids+=($learner_pid)
wait_for 20 grep -q "starting at version 0" "$work/learner6.log" || fail "--fresh did not start over"
aside=$(ls -d "$run"/corrupt-*)
[[ $(ls "$aside" | grep -c '^ckpt-') -eq 2 && -e "$aside/head.ckpt" && -e "$aside/metrics.jsonl" ]] ||
  fail "--fresh did not move the old run aside: $(ls "$aside")"
[[ ! -e "$run/metrics.jsonl" || $(wc -l < "$run/metrics.jsonl") -eq 0 ]] || fail "old metrics left"
kill -9 "$learner_pid"
echo "service two-process test passed"
