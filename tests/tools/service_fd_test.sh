#!/usr/bin/env bash
# File-descriptor exhaustion (issue 18, item 4), on loopback: a learner whose
# hard open-file limit is 256 (it raises its soft limit to that) serves an
# actor while a client holds 400 idle TCP connections to it. gRPC stops
# accepting once accept() fails with EMFILE and never recovers on its own;
# the learner's watchdog sees connections stuck in the accept queue and
# rebuilds the server. Checks: the learner logs the exhaustion and the
# rebuild, `dehp status` connects again after the connections are released,
# training goes on, and a checkpoint write that failed meanwhile is counted
# and retried.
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
sed 's/^iterations: .*/iterations: 100000/; s/^checkpoint_every: .*/checkpoint_every: 1/' \
    tests/data/point_insert_tiny_train.textproto > "$work/train.textproto"
grep -q "^checkpoint_every: 1" "$work/train.textproto" || echo "checkpoint_every: 1" >> "$work/train.textproto"
port=$(free_port)
addr=127.0.0.1:$port
status_field() { timeout 10 "$dehp" status --learner="$addr" > "$work/st.txt" 2>&1 && sed -n "s/^$1: //p" "$work/st.txt"; }
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }

(ulimit -Sn 64; ulimit -Hn 256; exec "$learner" --host=127.0.0.1 --port="$port" \
    --policy="$work/policy.ckpt" --task=point_insert --config="$work/train.textproto" \
    --out="$work/run" --actors=1 > "$work/learner.log" 2>&1) &
pids+=($!)
wait_for 20 "$dehp" status --learner="$addr" || fail "learner did not come up"
grep -q "open file limit raised 64 -> 256" "$work/learner.log" || fail "the soft fd limit was not raised"
"$actor" --learner="$addr" --policy="$work/policy.ckpt" --task=point_insert --actor_id=a \
    --threads=1 --give_up_seconds=120 > "$work/actor.log" 2>&1 &
pids+=($!)
wait_for 60 version_at_least 3 || fail "training did not start"

# 400 idle connections for 8 s: more than the learner has descriptors
/usr/bin/python3 - "$port" > "$work/hog.log" 2>&1 << 'PY' &
import socket, sys, time
socks = []
for i in range(400):
    s = socket.socket()
    s.settimeout(2)
    try:
        s.connect(("127.0.0.1", int(sys.argv[1])))
    except OSError as e:
        print("connect", i, e)
        continue
    socks.append(s)
print("holding", len(socks), flush=True)
time.sleep(8)
for s in socks:
    s.close()
print("released", flush=True)
PY
hog=$!
pids+=($hog)
wait "$hog" || fail "the connection hog failed"
grep -q "Too many open files" "$work/learner.log" || fail "the learner never ran out of descriptors"
# after the pressure: the watchdog rebuilds the server within ~10 s
wait_for 60 grep -q "listening again on port $port" "$work/learner.log" ||
  fail "the learner did not rebuild its listener"
wait_for 30 "$dehp" status --learner="$addr" || fail "dehp status cannot connect after the pressure"
v=$(status_field version)
wait_for 60 version_at_least $((v + 3)) || fail "training did not go on after the rebuild"
[[ $(status_field listener_restarts) -ge 1 ]] || fail "listener_restarts not counted"
failures=$(status_field checkpoint_failures)
echo "checkpoint failures during the pressure: $failures"
if [[ ${failures:-0} -gt 0 ]]; then
  grep -q "written after earlier failures" "$work/learner.log" || fail "a failed checkpoint was not retried"
fi
echo "PASS: fd exhaustion survived (listener rebuilt, status reachable, training on)"
