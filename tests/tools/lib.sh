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

# start_munge DIR: a munged of its own under DIR/munge (own key and socket, so a system
# munge is left alone). munged wants the key and its state in owner-only dirs but the
# socket's dir open to everyone (clients connect). Sets munge_sock, appends the pid file
# to daemon_pidfiles, calls fail (the caller's) when it cannot start.
start_munge() {
  local m=$1/munge
  mkdir -p "$m/run" "$m/key"
  chown -R munge: "$m"
  chmod 755 "$m" "$m/run"
  chmod 700 "$m/key"
  munge_sock=$m/run/munge.socket
  local key=$m/key/munge.key
  runuser -u munge -- mungekey --create --keyfile="$key" > /dev/null 2>&1 ||
    runuser -u munge -- dd if=/dev/urandom of="$key" bs=1 count=1024 2> /dev/null
  chmod 600 "$key"
  daemon_pidfiles+=("$m/run/munged.pid")
  runuser -u munge -- munged --socket="$munge_sock" --key-file="$key" \
    --pid-file="$m/run/munged.pid" --log-file="$m/key/munged.log" \
    --seed-file="$m/key/munged.seed" ||
    fail "munged did not start: $(tail -n 3 "$m/key/munged.log" 2> /dev/null)"
  wait_for 10 test -S "$munge_sock" || fail "no munge socket"
}

# toy_policy_config SRC OUT: the policy config SRC at toy size (every hidden layer 32
# wide, the conditioning MLP [32, 16], batch 16, 5 warm-up steps), for end-to-end
# runs of the experiment scripts in seconds.
toy_policy_config() {
  sed -E -e '/^  mlp_dims:/s/[0-9]+/32/g' -e 's/cond_mlp_dims: \[512, 64\]/cond_mlp_dims: [32, 16]/' \
    -e 's/warmup_steps: [0-9]+/warmup_steps: 5/' -e 's/batch_size: [0-9]+/batch_size: 16/' "$1" > "$2"
  grep -q "^  mlp_dims: \[32" "$2" && grep -q "batch_size: 16$" "$2" ||
    { echo "FAIL: toy_policy_config: $1 has no mlp_dims or batch_size line" >&2; return 1; }
}

# toy_train_config SRC OUT: the DEHP train config SRC at toy size (2 envs, 2
# evaluation episodes, minibatch 16).
toy_train_config() {
  sed -e 's/^envs: .*/envs: 2/' -e 's/^eval_episodes: .*/eval_episodes: 2/' \
    -e 's/minibatch_size: .*/minibatch_size: 16/' "$1" > "$2"
  grep -q "^envs: 2$" "$2" || { echo "FAIL: toy_train_config: $1 has no envs line" >&2; return 1; }
}
