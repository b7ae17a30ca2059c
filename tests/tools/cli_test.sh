#!/usr/bin/env bash
# End-to-end: the quick-start demo trains and beats its baseline; checkpoints
# survive export -> PyTorch state dict (DPPO key names) -> import; bad files
# and bad configs are refused with clear messages.
set -euo pipefail
dehp=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

expect_fail() {  # expect_fail "<text the error must contain>" cmd...
  local want=$1; shift
  if "$@" > "$work/out.txt" 2>&1; then echo "expected failure: $*"; cat "$work/out.txt"; exit 1; fi
  grep -q -- "$want" "$work/out.txt" || { echo "missing '$want' in:"; cat "$work/out.txt"; exit 1; }
}

"$dehp" --help | grep -q "commands:"
"$dehp" demo --help | grep -q "synthetic reach"
expect_fail "unknown command" "$dehp" frobnicate

# quick start, shortened
"$dehp" demo --steps=1500 --out="$work/demo.ckpt"
"$dehp" inspect --policy="$work/demo.ckpt" | grep -q "checksum ok"

# DPPO-style round trip: our checkpoint -> npy dir -> torch .pt -> npy dir -> our checkpoint
"$dehp" export-weights --policy="$work/demo.ckpt" --out="$work/w"
/usr/bin/python3 tools/reference/dppo_weights.py export --dir "$work/w" --out "$work/model.pt"
/usr/bin/python3 tools/reference/dppo_weights.py import --pt "$work/model.pt" --out "$work/w2" \
    --action-dim 2 --horizon 8
cp -r "$work/w/norm" "$work/w2/norm"
"$dehp" import-weights --dir="$work/w2" --out="$work/back.ckpt"
expect_fail "exists" "$dehp" import-weights --dir="$work/w2" --out="$work/back.ckpt"
"$dehp" export-weights --policy="$work/back.ckpt" --out="$work/w3"
same_weights() {  # every tensor bit-identical between two weight dirs
  /usr/bin/python3 - "$1" "$2" <<'PY'
import glob, os, sys, numpy as np
a, b = sys.argv[1], sys.argv[2]
files = sorted(glob.glob(a + "/weights/*.npy"))
assert len(files) == len(glob.glob(b + "/weights/*.npy")) > 0
for f in files:
    x, y = np.load(f), np.load(os.path.join(b, "weights", os.path.basename(f)))
    assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), f
PY
}
same_weights "$work/w" "$work/w2"
same_weights "$work/w" "$work/w3"

# broken checkpoints: truncated, flipped byte, empty
head -c 5000 "$work/demo.ckpt" > "$work/trunc.ckpt"
expect_fail "trunc.ckpt" "$dehp" inspect --policy="$work/trunc.ckpt"
cp "$work/demo.ckpt" "$work/flip.ckpt"
printf '\xff' | dd of="$work/flip.ckpt" bs=1 seek=30000 conv=notrunc status=none
expect_fail "checksum mismatch" "$dehp" inspect --policy="$work/flip.ckpt"
: > "$work/empty.ckpt"
expect_fail "empty" "$dehp" inspect --policy="$work/empty.ckpt"

# broken weights dir: one tensor with a wrong shape
/usr/bin/python3 -c "import numpy as np; np.save('$work/w2/weights/network.mlp_mean.layers.0.weight.npy', np.zeros((3, 3), np.float32))"
expect_fail "shape" "$dehp" import-weights --dir="$work/w2" --out="$work/bad.ckpt"
test ! -e "$work/bad.ckpt"

# bad config: unknown field, with its line
printf 'model {\n  obs_dim: 4\n  widths: 3\n}\n' > "$work/bad.textproto"
expect_fail "line 3" "$dehp" demo --config="$work/bad.textproto"
# flags are per command: another command's flag, or a typo, is refused
expect_fail "--hs is not a flag of this command" "$dehp" collect --hs=1 --episodes=1 --out="$work/x.h5"
expect_fail "did you mean --episodes?" "$dehp" collect --episods=1 --out="$work/x.h5"
expect_fail "--episodes is not a flag of this command" "$dehp" status --episodes=5
expect_fail "--episodes must be >= 1, got 0" "$dehp" collect --episodes=0 --out="$work/x.h5"
[[ ! -e $work/x.h5 ]] || { echo "a refused collect wrote its file"; exit 1; }

# bench records: JSON with the CPU, the commit and the figures; compare.py
# prints ratios (1.00x against itself) and exits 0
"$dehp" bench envs --tasks=point_insert --seconds=0.2 --record="$work/bench.json" > "$work/bench.txt"
/usr/bin/python3 - "$work/bench.json" << 'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["cpu_model"] and "--record=" in r["command"], r
# the commit the binary was built from (cmake/build_info.cmake), or "unknown" outside a checkout
import re
assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", r["git_commit"]), r["git_commit"]
names = {f["name"] for f in r["figures"]}
assert "envs/point_insert/runner_1t_ctl_per_s" in names, names
assert all(f["value"] > 0 for f in r["figures"]), r["figures"]
PY
/usr/bin/python3 tools/bench/compare.py "$work/bench.json" "$work/bench.json" > "$work/compare.txt"
grep -q "envs/point_insert/runner_1t_ctl_per_s .* 1.00x" "$work/compare.txt" ||
  { echo "compare.py output:"; cat "$work/compare.txt"; exit 1; }
# bench policy pairs its rounds: medians per figure, and a bad --rounds is refused
expect_fail "--rounds must be 1 to 20" "$dehp" bench policy --rounds=0
"$dehp" bench policy --configs=configs/policy_512x3.textproto --batches=1,2 --seconds=0.05 \
  --rounds=2 --torch=off --record="$work/bench_policy.json" > "$work/bench_policy.txt"
grep -q "2 paired round(s)" "$work/bench_policy.txt" ||
  { echo "bench policy output:"; cat "$work/bench_policy.txt"; exit 1; }
/usr/bin/python3 - "$work/bench_policy.json" << 'PY'
import json, sys
names = {f["name"]: f["value"] for f in json.load(open(sys.argv[1]))["figures"]}
for key in ["policy/configs/policy_512x3.textproto/batch1/ours_chunks_per_s",
            "policy/configs/policy_512x3.textproto/batch2/of_sgemm",
            "policy/configs/policy_512x3.textproto/sgemm_1024_gflops"]:
    assert names.get(key, 0) > 0, (key, names)
PY
# With torch, each round pairs ours with torch at the same batch: the ratio of the
# two medians (over 2 rounds, the mediant of the two rounds' ratios) lies within the
# recorded range of the per-round ratios, batch by batch.
"$dehp" bench policy --configs=configs/policy_512x3.textproto --batches=1,4 --seconds=0.05 \
  --rounds=2 --torch=auto --record="$work/bench_torch.json" > "$work/bench_torch.txt"
if grep -q "torch ran in\|torch: not measured" "$work/bench_torch.txt"; then
  echo "bench policy ran without torch in some round:"; cat "$work/bench_torch.txt"; exit 1
fi
/usr/bin/python3 - "$work/bench_torch.json" << 'PY'
import json, sys
f = {x["name"]: x["value"] for x in json.load(open(sys.argv[1]))["figures"]}
p = "policy/configs/policy_512x3.textproto"
for b in (1, 4):
    k = f"{p}/batch{b}"
    ours, torch = f[f"{k}/ours_chunks_per_s"], f[f"{k}/torch_chunks_per_s"]
    lo, mid, hi = (f[f"{k}/ratio_to_torch{s}"] for s in ("_min", "", "_max"))
    assert torch > 0 and lo <= mid <= hi, (b, lo, mid, hi)
    assert lo * (1 - 1e-4) <= ours / torch <= hi * (1 + 1e-4), (b, ours / torch, lo, hi)
assert f[f"{p}/train_ratio_to_torch"] > 0
PY
echo "cli_test: OK"
