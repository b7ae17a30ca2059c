# Helpers shared by the two-process test scripts (source it; needs $dehp).

# Polls `cmd` (every 0.2 s) until it succeeds or `secs` pass.
wait_for() {
  local secs=$1; shift
  local end=$((SECONDS + secs))
  until "$@" > /dev/null 2>&1; do
    ((SECONDS < end)) || return 1
    sleep 0.2
  done
}

# A free loopback TCP port.
free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# make_tiny_policy DIR: 20 point_insert expert demos and the tiny test
# policy pretrained on them, DIR/policy.ckpt (a few seconds).
make_tiny_policy() {
  "$dehp" collect --task=point_insert --episodes=20 --out="$1/demos.h5" > "$1/collect.log" 2>&1 ||
    { echo "FAIL: dehp collect"; cat "$1/collect.log"; return 1; }
  "$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
      --demos="$1/demos.h5" --out="$1/policy.ckpt" --threads=1 > "$1/pretrain.out" 2>&1 ||
    { echo "FAIL: dehp pretrain"; cat "$1/pretrain.out"; return 1; }
}
