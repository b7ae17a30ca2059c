#!/usr/bin/env bash
# tools/python/dehp_status.py against a real dehp-learner with one dehp-actor
# on loopback. Checks: the Python stubs are generated into a fresh cache;
# --json gives the learner's version/iteration (>= what `dehp status` showed
# just before) and the one actor; the text output, --watch/--count and the
# importable get_status() work; an unreachable learner exits 2 with a one-line
# message, no traceback. Where the learner has --token_file (and openssl is
# there for --tls_*), a second learner that wants a token over mutual TLS:
# --token_file --ca --cert --key succeed, a missing or wrong token exits 1
# (UNAUTHENTICATED), plaintext to it exits 2.
# Skips (exit 0, "SKIPPED: ...") when python3's grpc/protobuf modules are missing.
#
#   python_status_test.sh DEHP DEHP_LEARNER DEHP_ACTOR     (from the repository root)
set -euo pipefail
dehp=$1 learner=$2 actor=$3
py=${PYTHON:-/usr/bin/python3}
client=tools/python/dehp_status.py
skip() { echo "SKIPPED: $*"; exit 0; }
"$py" -c 'import grpc, google.protobuf' 2> /dev/null ||
  skip "$py has no grpc/protobuf modules (tools/setup.sh installs python3-grpcio python3-protobuf)"

work=$(mktemp -d)
export XDG_CACHE_HOME=$work/cache  # generate the stubs afresh, leave no cache behind
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/*.log "$work"/*.txt "$work"/*.json; do
    [[ -e $f ]] && { echo "== $f"; tail -n 20 "$f"; }
  done
  exit 1
}
source "$(dirname "$0")/lib.sh"  # wait_for, free_port
# json_field FILE EXPR: evaluates EXPR on the JSON object `d` in FILE
json_field() { "$py" -c 'import json, sys; d = json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$@"; }

"$dehp" collect --task=point_insert --episodes=20 --out="$work/demos.h5" > "$work/collect.log" 2>&1 ||
  fail "dehp collect failed"
"$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/demos.h5" --out="$work/policy.ckpt" --threads=1 > "$work/pretrain.log" 2>&1 ||
  fail "dehp pretrain failed"
# enough iterations that the run is still going when the checks end
sed 's/^iterations: .*/iterations: 100000/' tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"
port=$(free_port)
addr=127.0.0.1:$port

"$learner" --host=127.0.0.1 --port="$port" --policy="$work/policy.ckpt" --task=point_insert \
    --config="$work/train.textproto" --out="$work/run" --actors=1 > "$work/learner.log" 2>&1 &
pids+=($!)
wait_for 20 "$dehp" status --learner="$addr" || fail "learner did not come up"
status_field() { "$dehp" status --learner="$addr" | sed -n "s/^$1: //p"; }
version_at_least() { local v; v=$(status_field version) && [[ -n $v && $v -ge $1 ]]; }

"$actor" --learner="$addr" --policy="$work/policy.ckpt" --task=point_insert --actor_id=a \
    --config="$work/train.textproto" --threads=1 --give_up_seconds=60 > "$work/actor.log" 2>&1 &
pids+=($!)
wait_for 60 version_at_least 2 || fail "version did not reach 2"

# --json against `dehp status` taken just before (the learner only moves forward)
"$dehp" status --learner="$addr" > "$work/dehp_status.txt"
"$py" "$client" --learner="$addr" --json > "$work/status.json" 2> "$work/client.log" ||
  fail "dehp_status.py --json failed"
[[ -n $(ls "$XDG_CACHE_HOME"/dehp/python-stubs-*/dehp/v1/service_pb2_grpc.py) ]] ||
  fail "no stubs in the cache dir"
cv=$(sed -n 's/^version: //p' "$work/dehp_status.txt")
ci=$(sed -n 's/^iteration: \([0-9]*\) of .*/\1/p' "$work/dehp_status.txt")
pv=$(json_field "$work/status.json" 'd["version"]')
pi=$(json_field "$work/status.json" 'd["iteration"]')
[[ $pv -ge $cv && $pi -ge $ci ]] ||
  fail "python version/iteration $pv/$pi behind dehp status $cv/$ci"
[[ $(json_field "$work/status.json" 'type(d["version"]).__name__') == int ]] ||
  fail "version is not a JSON number"
[[ $(json_field "$work/status.json" 'd["mode"]') == sync ]] || fail "mode not sync"
[[ $(json_field "$work/status.json" 'len(d["actors"])') -eq 1 ]] || fail "want one actor"
[[ $(json_field "$work/status.json" 'd["actors"][0]["actor_id"]') == a ]] || fail "actor id not a"
echo "python --json: version $pv iteration $pi (dehp status: $cv $ci), actors: a"
# dehp status --json: numbers as numbers, the same keys as the Python client
"$dehp" status --learner="$addr" --json > "$work/dehp_status.json" || fail "dehp status --json failed"
[[ $(json_field "$work/dehp_status.json" 'type(d["version"]).__name__') == int ]] ||
  fail "dehp status --json: version is not a JSON number"
[[ $(json_field "$work/dehp_status.json" 'type(d["env_steps"]).__name__') == int ]] ||
  fail "dehp status --json: env_steps is not a JSON number"
[[ $(json_field "$work/dehp_status.json" 'all(type(a["chunks"]).__name__ == "int" for a in d["actors"])') == True ]] ||
  fail "dehp status --json: actor chunks are not JSON numbers"
[[ "$(json_field "$work/dehp_status.json" 'sorted(d)')" == "$(json_field "$work/status.json" 'sorted(d)')" ]] ||
  fail "dehp status --json and dehp_status.py --json have different keys"
echo "dehp status --json: the same keys as dehp_status.py, 64-bit counts as numbers"

# text output: the `dehp status` keys
"$py" "$client" --learner="$addr" > "$work/status_text.txt" || fail "text output failed"
for k in version iteration mode env_steps chunks actors; do
  grep -q "^$k: " "$work/status_text.txt" || fail "text output lacks '$k: '"
done
grep -q "^actor a: alive, address " "$work/status_text.txt" || fail "text output lacks actor a"
# the same keys, in the same order, as `dehp status`
"$dehp" status --learner="$addr" > "$work/dehp_status2.txt" || fail "dehp status failed"
keys() { sed -n 's/^\([a-z_]*\):.*/\1/p; s/^actor \([^:]*\):.*/actor \1/p' "$1"; }
diff <(keys "$work/dehp_status2.txt") <(keys "$work/status_text.txt") > "$work/keys.diff" ||
  fail "dehp_status.py's text keys differ from dehp status': $(cat "$work/keys.diff")"
echo "text: the same $(keys "$work/status_text.txt" | wc -l) keys in the same order as dehp status"
[[ $(sed -n 's/^version: //p' "$work/status_text.txt") -ge $pv ]] || fail "text version went back"

# --watch --count 2: two JSON lines
timeout 30 "$py" "$client" --learner="$addr" --json --watch 0.5 --count 2 \
    > "$work/watch.txt" || fail "--watch failed"
[[ $(wc -l < "$work/watch.txt") -eq 2 ]] || fail "--watch --count 2 did not print 2 lines"

# importable: get_status returns a dict with int fields
(cd "$work" && PYTHONPATH="$OLDPWD/tools/python" "$py" -c '
import sys
from dehp_status import get_status
s = get_status(sys.argv[1])
assert isinstance(s, dict) and isinstance(s["version"], int) and s["version"] >= int(sys.argv[2]), s
assert [a["actor_id"] for a in s["actors"]] == ["a"], s["actors"]
print("get_status(): version", s["version"])
' "$addr" "$pv") || fail "get_status() import check failed"

# unreachable: exit 2, one line naming the address, no traceback
dead=127.0.0.1:$(free_port)
rc=0; timeout 30 "$py" "$client" --learner="$dead" --json > "$work/dead.out" 2> "$work/dead.err" || rc=$?
[[ $rc -eq 2 ]] || fail "unreachable learner: exit $rc, want 2"
[[ ! -s $work/dead.out ]] || fail "unreachable learner printed to stdout"
[[ $(wc -l < "$work/dead.err") -eq 1 ]] || fail "unreachable learner: not a one-line message"
grep -q "learner $dead unreachable" "$work/dead.err" || fail "unclear unreachable message"
! grep -q Traceback "$work/dead.err" || fail "traceback for an unreachable learner"
echo "unreachable: $(cat "$work/dead.err")"
rc=0; "$dehp" status --learner="$dead" > /dev/null 2>&1 || rc=$?
[[ $rc -eq 2 ]] || fail "dehp status of an unreachable learner: exit $rc, want 2 (as the Python client)"

# bearer token over mutual TLS, against a learner that wants both
help=$({ timeout 20 "$learner" --helpfull 2>&1 || true; })
if ! grep -q -- '--token_file' <<< "$help" || ! grep -q -- '--tls_client_ca' <<< "$help"; then
  echo "note: $learner has no --token_file/--tls_client_ca; token and TLS not checked"
elif ! command -v openssl > /dev/null 2>&1; then
  echo "note: no openssl to make test certificates; token and TLS not checked"
else
  pki=$work/pki
  mkdir "$pki"
  pem() {  # pem NAME CN [SAN]: a key and a certificate signed by the test CA
    openssl req -new -newkey rsa:2048 -nodes -subj "/CN=$2" -keyout "$pki/$1.key" \
        -out "$pki/$1.csr" 2> /dev/null
    openssl x509 -req -in "$pki/$1.csr" -CA "$pki/ca.pem" -CAkey "$pki/ca.key" \
        -CAcreateserial -days 2 -out "$pki/$1.pem" \
        ${3:+-extfile <(printf 'subjectAltName=%s\n' "$3")} 2> /dev/null
  }
  openssl req -x509 -newkey rsa:2048 -nodes -subj "/CN=dehp test CA" -days 2 \
      -keyout "$pki/ca.key" -out "$pki/ca.pem" 2> /dev/null || fail "openssl: no CA"
  pem server localhost "DNS:localhost,IP:127.0.0.1" || fail "openssl: no server certificate"
  pem client status-client || fail "openssl: no client certificate"
  printf ' s3cret-%s\n' "$$" > "$work/token"
  printf 'wrong\n' > "$work/wrong_token"
  port2=$(free_port)
  addr2=127.0.0.1:$port2
  "$learner" --host=127.0.0.1 --port="$port2" --policy="$work/policy.ckpt" --task=point_insert \
      --config="$work/train.textproto" --out="$work/run2" --actors=1 \
      --token_file="$work/token" --tls_cert="$pki/server.pem" --tls_key="$pki/server.key" \
      --tls_client_ca="$pki/ca.pem" > "$work/learner2.log" 2>&1 &
  pids+=($!)
  tls=(--ca="$pki/ca.pem" --cert="$pki/client.pem" --key="$pki/client.key")
  wait_for 20 "$py" "$client" --learner="$addr2" --token_file="$work/token" "${tls[@]}" ||
    fail "no status over TLS with a token"
  "$py" "$client" --learner="$addr2" --json --token_file="$work/token" "${tls[@]}" \
      > "$work/tls.json" || fail "dehp_status.py over TLS failed"
  [[ $(json_field "$work/tls.json" 'd["mode"]') == sync ]] || fail "TLS status: mode not sync"
  # the flag names of `dehp status` work for the Python client too
  "$py" "$client" --learner="$addr2" --token_file="$work/token" --tls_ca="$pki/ca.pem" \
      --tls_cert="$pki/client.pem" --tls_key="$pki/client.key" > /dev/null ||
    fail "dehp_status.py with dehp status' --tls_* flag names failed"
  expect_rc() {  # expect_rc RC TEXT args...: the client exits RC, stderr has TEXT
    local want=$1 text=$2 rc=0; shift 2
    timeout 30 "$py" "$client" --learner="$addr2" "$@" > /dev/null 2> "$work/err.txt" || rc=$?
    [[ $rc -eq $want ]] || fail "dehp_status.py $*: exit $rc, want $want"
    grep -q "$text" "$work/err.txt" || fail "dehp_status.py $*: no '$text' in $(cat "$work/err.txt")"
    ! grep -q Traceback "$work/err.txt" || fail "dehp_status.py $*: traceback"
  }
  expect_rc 1 UNAUTHENTICATED "${tls[@]}"
  expect_rc 1 UNAUTHENTICATED --token_file="$work/wrong_token" "${tls[@]}"
  expect_rc 2 unreachable --token_file="$work/token"
  echo "token + mutual TLS: ok; no or wrong token: UNAUTHENTICATED; plaintext: unreachable"
fi
echo "python status client test passed"
