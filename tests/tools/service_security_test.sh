#!/usr/bin/env bash
# Credentials on the learner: without any it refuses a non-loopback address;
# with a bearer token every call without it (or with a wrong one) gets
# UNAUTHENTICATED, dehp status and an actor with --token_file work, and
# --status_open leaves only GetStatus open; with mTLS (certificates made
# here with openssl) a client without a certificate, with one from another
# CA, or in plaintext is refused, and an actor with the right certificate
# and token trains.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
dehp=$1 learner=$2 actor=$3 probe=$4
command -v openssl > /dev/null || { echo "SKIPPED: openssl not installed"; exit 0; }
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
sed 's/^iterations: .*/iterations: 100000/; s/^checkpoint_every: .*/checkpoint_every: 50/' \
    tests/data/point_insert_tiny_train.textproto > "$work/train.textproto"
common=(--policy="$work/policy.ckpt" --task=point_insert --config="$work/train.textproto")

# 1. no credentials: loopback only
if "$learner" "${common[@]}" --host=0.0.0.0 --port=0 --out="$work/r0" > "$work/open.log" 2>&1; then
  fail "learner listened on 0.0.0.0 without credentials"
fi
grep -q "refusing to listen on '0.0.0.0' without client authentication" "$work/open.log" ||
  fail "no clear error for an unauthenticated public address"

# a port outside 0..65535 is refused (it used to wrap modulo 65536)
if "$learner" "${common[@]}" --host=127.0.0.1 --port=115587 --out="$work/r_port" \
    > "$work/port.log" 2>&1; then
  fail "learner accepted --port=115587"
fi
grep -q "port must be in 0..65535" "$work/port.log" || fail "unclear refusal of a bad port"

# 2. bearer token
head -c 24 /dev/urandom | base64 > "$work/token"
port=$(free_port)
addr=127.0.0.1:$port
"$learner" "${common[@]}" --host=127.0.0.1 --port="$port" --out="$work/r1" \
    --token_file="$work/token" > "$work/learner_token.log" 2>&1 &
pids+=($!)
token_pid=$!
wait_for 20 "$dehp" status --learner="$addr" --token_file="$work/token" ||
  fail "token learner did not come up"
grep -q "plaintext + token" "$work/learner_token.log" || fail "start-up line lacks the security mode"
if [[ $(( 0$(stat -c %a "$work/token") & 077 )) -ne 0 ]]; then  # made with the default umask
  grep -q "token file '$work/token' is readable by group or others" "$work/learner_token.log" ||
    fail "no warning for a world-readable token file"
fi
"$probe" "$addr" "$work/policy.ckpt" auth "$(cat "$work/token")" | tee "$work/probe_auth.txt" ||
  fail "token checks gave the wrong codes"
if "$dehp" status --learner="$addr" > "$work/status_noauth.txt" 2>&1; then
  fail "status answered without the token"
fi
grep -q "UNAUTHENTICATED\|missing 'authorization" "$work/status_noauth.txt" ||
  grep -q "authorization" "$work/status_noauth.txt" || fail "unclear refusal: $(cat "$work/status_noauth.txt")"
"$actor" --learner="$addr" "${common[@]}" --actor_id=t --threads=1 --token_file="$work/token" \
    > "$work/actor_token.log" 2>&1 &
pids+=($!)
version_at_least() {  # version_at_least N STATUS-ARGS...
  local n=$1; shift
  local v; v=$("$dehp" status "$@" | sed -n 's/^version: //p') && [[ -n $v && $v -ge $n ]]
}
wait_for 60 version_at_least 2 --learner="$addr" --token_file="$work/token" ||
  fail "actor with the token did not train"
"$dehp" shutdown --learner="$addr" --token_file="$work/token" > /dev/null
wait "$token_pid" || fail "token learner did not exit 0"

# 3. --status_open: status without the token, everything else still closed
port=$(free_port)
addr=127.0.0.1:$port
"$learner" "${common[@]}" --host=127.0.0.1 --port="$port" --out="$work/r2" \
    --token_file="$work/token" --status_open > "$work/learner_open.log" 2>&1 &
pids+=($!)
open_pid=$!
wait_for 20 "$dehp" status --learner="$addr" || fail "--status_open status needs a token"
if "$dehp" shutdown --learner="$addr" > /dev/null 2>&1; then fail "Shutdown without a token"; fi
"$dehp" shutdown --learner="$addr" --token_file="$work/token" > /dev/null
wait "$open_pid" || fail "status_open learner did not exit 0"

# 4. mTLS: a CA, a server certificate for localhost/127.0.0.1, a client
# certificate, and a client certificate from another CA
cd "$work"
mkcert() {  # mkcert NAME CA SUBJ [EXT]
  openssl req -newkey rsa:2048 -nodes -keyout "$1.key" -subj "$3" -out "$1.csr" 2> /dev/null
  if [[ -n ${4:-} ]]; then printf '%s\n' "$4" > "$1.ext"; else : > "$1.ext"; fi
  openssl x509 -req -in "$1.csr" -CA "$2.pem" -CAkey "$2.key" -CAcreateserial -days 2 \
      -extfile "$1.ext" -out "$1.pem" 2> /dev/null
}
for ca in ca rogue_ca; do
  openssl req -x509 -newkey rsa:2048 -nodes -keyout $ca.key -subj "/CN=dehp test $ca" \
      -days 2 -out $ca.pem 2> /dev/null
done
mkcert server ca "/CN=localhost" "subjectAltName=DNS:localhost,IP:127.0.0.1"
mkcert client ca "/CN=dehp-actor"
mkcert rogue rogue_ca "/CN=intruder"
cd - > /dev/null
# server TLS alone authenticates the server, not its clients: not enough for 0.0.0.0
if "$learner" "${common[@]}" --host=0.0.0.0 --port=0 --out="$work/r_tls_only" \
    --tls_cert="$work/server.pem" --tls_key="$work/server.key" > "$work/tls_only.log" 2>&1; then
  fail "learner listened on 0.0.0.0 with server-only TLS"
fi
grep -q "authenticate the server, not its clients" "$work/tls_only.log" ||
  fail "no clear error for server-only TLS on a public address: $(cat "$work/tls_only.log")"
port=$(free_port)
addr=localhost:$port
"$learner" "${common[@]}" --host=0.0.0.0 --port="$port" --out="$work/r3" \
    --tls_cert="$work/server.pem" --tls_key="$work/server.key" --tls_client_ca="$work/ca.pem" \
    --token_file="$work/token" > "$work/learner_tls.log" 2>&1 &
pids+=($!)
tls_pid=$!
tls=(--tls_ca="$work/ca.pem" --tls_cert="$work/client.pem" --tls_key="$work/client.key"
     --token_file="$work/token")
wait_for 20 "$dehp" status --learner="$addr" "${tls[@]}" || fail "mTLS learner did not come up"
grep -q "mTLS + token" "$work/learner_tls.log" || fail "start-up line lacks mTLS"
if "$dehp" status --learner="$addr" --tls_ca="$work/ca.pem" --token_file="$work/token" \
    > /dev/null 2>&1; then
  fail "a client without a certificate was let in"
fi
if "$dehp" status --learner="$addr" --tls_ca="$work/ca.pem" --tls_cert="$work/rogue.pem" \
    --tls_key="$work/rogue.key" --token_file="$work/token" > /dev/null 2>&1; then
  fail "a certificate from another CA was accepted"
fi
if "$dehp" status --learner="$addr" --token_file="$work/token" > /dev/null 2>&1; then
  fail "a plaintext client was let in"
fi
"$actor" --learner="$addr" "${common[@]}" --actor_id=m --threads=1 "${tls[@]}" \
    > "$work/actor_tls.log" 2>&1 &
pids+=($!)
wait_for 60 version_at_least 2 --learner="$addr" "${tls[@]}" || fail "mTLS actor did not train"
"$dehp" shutdown --learner="$addr" "${tls[@]}" > /dev/null
wait "$tls_pid" || fail "mTLS learner did not exit 0"
echo "service security test passed"
