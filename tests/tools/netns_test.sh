#!/usr/bin/env bash
# Three "hosts" on one LAN: dehp-learner in one network namespace, a dehp-actor
# in each of two others, all joined by veth pairs to a bridge in a fourth
# ("switch") namespace, addresses 10.213.0.0/24. The learner listens on its LAN
# address only (with --insecure where the binary has it: no TLS, no token),
# so everything crosses the veths. Checks: where --insecure exists, the learner
# refuses that address without it; both actors register (status in the learner
# namespace lists 2 actors); the version advances by >= 3; `dehp status` (and
# tools/python/dehp_status.py when python3 has grpc) works from an actor namespace.
# Skips (exit 0, "SKIPPED: ...") only when `ip netns add` fails (not root, no
# CAP_SYS_ADMIN, no iproute2).
#
#   netns_test.sh DEHP DEHP_LEARNER DEHP_ACTOR     (from the repository root)
set -euo pipefail
dehp=$1 learner=$2 actor=$3
py=${PYTHON:-/usr/bin/python3}
skip() { echo "SKIPPED: $*"; exit 0; }

tag=$$
ns_l=dehp-l-$tag ns_a=dehp-a-$tag ns_b=dehp-b-$tag ns_sw=dehp-sw-$tag
# shellcheck disable=SC2034  # ip_a, ip_b are read through ${!ip}
ip_l=10.213.0.1 ip_a=10.213.0.2 ip_b=10.213.0.3
port=50051
addr=$ip_l:$port
work=$(mktemp -d)
pids=()
namespaces=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
  for n in "${namespaces[@]}"; do ip netns del "$n" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for n in "${namespaces[@]}"; do
    echo "== netns $n"; ip -n "$n" -brief addr 2> /dev/null || true
  done
  for f in "$work"/*.log "$work"/*.txt; do [[ -e $f ]] && { echo "== $f"; tail -n 20 "$f"; }; done
  exit 1
}
source "$(dirname "$0")/lib.sh"  # wait_for, free_port
# Background processes are started with `ip netns exec` itself (it execs, so $!
# is the process); in_ns is for foreground commands.
in_ns() { local n=$1; shift; ip netns exec "$n" "$@"; }

if ! err=$(ip netns add "$ns_l" 2>&1); then
  skip "cannot create network namespaces ($(echo "$err" | head -n 1))"
fi
namespaces+=("$ns_l")
# namespaces that an earlier, killed run (its pid is gone) could not remove
for n in $(ip netns list | sed -n 's/^\(dehp-\(l\|a\|b\|sw\)-[0-9][0-9]*\)\( .*\)\?$/\1/p'); do
  kill -0 "${n##*-}" 2> /dev/null || ip netns del "$n" 2> /dev/null || true
done
for n in "$ns_a" "$ns_b" "$ns_sw"; do
  ip netns add "$n" || fail "ip netns add $n"
  namespaces+=("$n")
done

# the LAN: a bridge in the switch namespace, one veth pair per host (created
# straight into the namespaces, so no interface ever appears in the caller's)
ip -n "$ns_sw" link add br0 type bridge || fail "cannot create a bridge"
ip -n "$ns_sw" link set br0 up
for h in l a b; do
  n=ns_$h ip=ip_$h
  ip link add eth0 netns "${!n}" type veth peer name "p-$h" netns "$ns_sw" ||
    fail "cannot create a veth pair for ${!n}"
  ip -n "$ns_sw" link set "p-$h" master br0 up
  ip -n "${!n}" addr add "${!ip}/24" dev eth0
  ip -n "${!n}" link set eth0 up
  ip -n "${!n}" link set lo up
done
if command -v ping > /dev/null 2>&1; then
  for h in a b; do
    ip=ip_$h
    wait_for 10 in_ns "$ns_l" ping -c 1 -W 1 "${!ip}" || fail "no ping from the learner to $h"
  done
fi
# the namespaces really are separate hosts: the learner's address is not local to an actor
! in_ns "$ns_a" ip -brief addr | grep -q "$ip_l/" || fail "actor namespace has the learner address"

"$dehp" collect --task=point_insert --episodes=20 --out="$work/demos.h5" > "$work/collect.log" 2>&1 ||
  fail "dehp collect failed"
"$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/demos.h5" --out="$work/policy.ckpt" --threads=1 > "$work/pretrain.log" 2>&1 ||
  fail "dehp pretrain failed"
# enough iterations that the run is still going when the checks end
sed 's/^iterations: .*/iterations: 100000/' tests/data/point_insert_tiny_train.textproto \
    > "$work/train.textproto"

learner_args=(--host="$ip_l" --port="$port" --policy="$work/policy.ckpt" --task=point_insert
              --config="$work/train.textproto" --out="$work/run" --actors=2)
# --helpfull exits non-zero with some absl versions; only its text matters
if { timeout 20 "$learner" --helpfull 2>&1 || true; } | grep -q -- '--insecure'; then
  # a LAN address without TLS or a token is refused unless --insecure says so
  rc=0
  timeout 20 ip netns exec "$ns_l" "$learner" "${learner_args[@]}" --out="$work/refused" \
      > "$work/refused.log" 2>&1 || rc=$?
  [[ $rc -ne 0 && $rc -ne 124 ]] ||
    fail "learner on $ip_l without --insecure: exit $rc, want a refusal"
  echo "without --insecure: refused (exit $rc): $(tail -n 1 "$work/refused.log")"
  learner_args+=(--insecure)
else
  echo "note: $learner has no --insecure flag; starting it without"
fi

ip netns exec "$ns_l" "$learner" "${learner_args[@]}" > "$work/learner.log" 2>&1 &
pids+=($!)
st() {  # st NAMESPACE: dehp status from that namespace
  timeout 15 ip netns exec "$1" "$dehp" status --learner="$addr"
}
wait_for 30 st "$ns_l" || fail "learner did not come up on $addr"

for h in a b; do
  n=ns_$h
  ip netns exec "${!n}" "$actor" --learner="$addr" --policy="$work/policy.ckpt" \
      --task=point_insert --actor_id="$h" --config="$work/train.textproto" --threads=1 \
      --give_up_seconds=60 > "$work/actor_$h.log" 2>&1 &
  pids+=($!)
done
# it listens on its LAN address only, not on the namespace's loopback
! timeout 15 ip netns exec "$ns_l" "$dehp" status --learner=127.0.0.1:$port > /dev/null 2>&1 ||
  fail "learner answers on loopback, want $ip_l only"
field() { sed -n "s/^$1: //p"; }
two_actors() { [[ $(st "$ns_l" | field actors) -eq 2 ]]; }
wait_for 60 two_actors || fail "the learner does not list 2 actors"
v0=$(st "$ns_l" | field version)
version_at_least() { local v; v=$(st "$ns_l" | field version) && [[ -n $v && $v -ge $1 ]]; }
wait_for 75 version_at_least $((v0 + 3)) || fail "version did not advance by 3 from $v0"

st "$ns_l" | tee "$work/status_l.txt"
grep -q "^actor a: " "$work/status_l.txt" || fail "actor a missing from status"
grep -q "^actor b: " "$work/status_l.txt" || fail "actor b missing from status"
[[ $(field actors < "$work/status_l.txt") -eq 2 ]] || fail "want 2 actors"
v1=$(field version < "$work/status_l.txt")
[[ $v1 -ge $((v0 + 3)) ]] || fail "version $v1, want >= $((v0 + 3))"
if grep -q '^actor a: .*address ' "$work/status_l.txt"; then  # the peers are the other hosts
  grep -q "^actor a: .*address ipv4:$ip_a:" "$work/status_l.txt" || fail "actor a not from $ip_a"
  grep -q "^actor b: .*address ipv4:$ip_b:" "$work/status_l.txt" || fail "actor b not from $ip_b"
fi

# status across the veth, from an actor's namespace
st "$ns_b" > "$work/status_b.txt" || fail "dehp status from $ns_b failed"
[[ $(field version < "$work/status_b.txt") -ge $v1 ]] || fail "status from $ns_b is behind"
[[ $(field actors < "$work/status_b.txt") -eq 2 ]] || fail "status from $ns_b: want 2 actors"
if "$py" -c 'import grpc, google.protobuf' 2> /dev/null; then
  XDG_CACHE_HOME=$work/cache timeout 30 ip netns exec "$ns_a" "$py" tools/python/dehp_status.py \
      --learner="$addr" --json > "$work/status_a.json" || fail "dehp_status.py from $ns_a failed"
  n=$("$py" -c 'import json, sys; print(len(json.load(open(sys.argv[1]))["actors"]))' \
      "$work/status_a.json")
  [[ $n -eq 2 ]] || fail "dehp_status.py from $ns_a: $n actors, want 2"
  echo "tools/python/dehp_status.py from $ns_a: 2 actors"
fi
if [[ " ${learner_args[*]} " == *" --insecure "* ]]; then
  # no client authentication: a Shutdown from another host is refused, the run goes on
  if timeout 15 ip netns exec "$ns_a" "$dehp" shutdown --learner="$addr" > "$work/shutdown_a.txt" 2>&1; then
    fail "a remote Shutdown without client authentication was accepted"
  fi
  grep -q "needs client authentication" "$work/shutdown_a.txt" ||
    fail "no clear refusal of a remote Shutdown: $(cat "$work/shutdown_a.txt")"
  st "$ns_l" > /dev/null || fail "the learner stopped after a refused remote Shutdown"
  echo "remote Shutdown without client authentication: refused"
fi
echo "netns test passed: version $v0 -> $v1 with actors in $ns_a and $ns_b over $addr"
