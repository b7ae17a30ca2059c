#!/usr/bin/env bash
# Parity of our DiffusionMLP, DDIM/DDPM samplers, epsilon-MSE loss and its
# gradients with the independent PyTorch reference (tools/reference/), on
# the paper's [1024]x3 policy and on a [1024]x7 layer-norm policy.
# Tolerances (float32): layers 1e-5, chunks 1e-4 relative, loss and
# gradients 1e-4 relative (see tools/reference/parity.py).
set -euo pipefail
dehp=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
/usr/bin/python3 -c 'import torch' || { echo "python3-torch missing: run tools/setup.sh"; exit 1; }

"$dehp" parity-dump --out="$work/a" --config=configs/policy_1024x3.textproto --batch=8 --seed=1
/usr/bin/python3 tools/reference/parity.py --dir "$work/a"

"$dehp" parity-dump --out="$work/b" --config=configs/policy_ln7.textproto --batch=4 --seed=2 --eta=1.0
/usr/bin/python3 tools/reference/parity.py --dir "$work/b"

# The comparison must be able to fail: perturb one output and expect FAIL.
/usr/bin/python3 - "$work/a" <<'PY'
import sys, numpy as np
p = sys.argv[1] + "/cpp/ddim_chunk_eta0.npy"
a = np.load(p); a.flat[0] += 1e-2; np.save(p, a)
PY
if /usr/bin/python3 tools/reference/parity.py --dir "$work/a" > "$work/perturbed.txt"; then
  echo "parity.py accepted a perturbed chunk"; exit 1
fi
grep -q "FAIL   ddim_chunk_eta0" "$work/perturbed.txt"
echo "parity_test: OK"
