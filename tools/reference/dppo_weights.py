#!/usr/bin/python3
"""Convert DiffusionMLP weights between DPPO checkpoints (.pt) and npy directories.

  dppo_weights.py import --pt FILE.pt --out DIR --action-dim A --horizon H [--use-ema]
                         [--prefix network.] [--normalization FILE.npz]
      Read a DPPO checkpoint (state dict at top level, or under "model" / "ema"), check that the
      keys form a DiffusionMLP, write DIR/weights/<network.key>.npy (float32) and DIR/config.json
      (architecture inferred from shapes; sampler fields get DESIGN.md defaults).  With
      --normalization (DPPO's normalization.npz with obs_min/obs_max/action_min/action_max),
      also write DIR/norm/*.npy.
  dppo_weights.py export --dir DIR --out FILE.pt
      Build the reference DiffusionMLP from DIR/config.json + DIR/weights/*.npy (strict load)
      and save {"model": state_dict} with "network."-prefixed keys.
Exit status: 0 ok, 2 bad input (message says what).
"""
import argparse
import os
import re
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dehp_reference import npy_io  # noqa: E402
from dehp_reference.diffusion import Config, build_policy  # noqa: E402

PREFIX = "network."


class CheckpointError(Exception):
    pass


def extract_state_dict(ckpt, use_ema, prefix):
    """-> {'network.*': tensor}; keys under `prefix` are renamed to 'network.*'."""
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"checkpoint is a {type(ckpt).__name__}, expected a dict")
    key = "ema" if use_ema else "model"
    if key in ckpt:
        sd = ckpt[key]
    elif use_ema:
        raise CheckpointError(f"--use-ema given but the checkpoint has no 'ema' entry (has {sorted(ckpt)[:10]})")
    else:
        sd = ckpt
    sd = {k: v for k, v in sd.items() if torch.is_tensor(v)}
    if any(k.startswith(prefix) for k in sd):
        ignored = sorted(k for k in sd if not k.startswith(prefix))
        if ignored:
            print(f"note: ignoring {len(ignored)} key(s) outside '{prefix}', e.g. {ignored[:3]}",
                  file=sys.stderr)
        return {PREFIX + k[len(prefix):]: v for k, v in sd.items() if k.startswith(prefix)}
    return {PREFIX + k: v for k, v in sd.items()}  # unprefixed keys


def infer_config(sd, action_dim, horizon):
    """Architecture from shapes.  sd: {'network.*': tensor}."""
    def shape(k):
        if k not in sd:
            raise CheckpointError(f"missing key {k}")
        return tuple(sd[k].shape)
    d = shape("network.time_embedding.1.weight")[1]
    cond_idx = sorted(int(m.group(1)) for k in sd
                      if (m := re.fullmatch(r"network\.cond_mlp\.moduleList\.(\d+)\.linear_1\.weight", k)))
    cond_dims = [shape(f"network.cond_mlp.moduleList.{i}.linear_1.weight")[0]
                 for i in range(len(cond_idx))] or None
    layer_idx = sorted({int(m.group(1)) for k in sd
                        if (m := re.fullmatch(r"network\.mlp_mean\.layers\.(\d+)\..*", k))})
    if len(layer_idx) < 2:
        raise CheckpointError("mlp_mean needs at least an input and an output Linear")
    nb = layer_idx[-1] - 1
    w, in_dim = shape("network.mlp_mean.layers.0.weight")
    out_dim = shape(f"network.mlp_mean.layers.{nb + 1}.weight")[0]
    if out_dim != horizon * action_dim:
        raise CheckpointError(f"output dim {out_dim} != horizon {horizon} * action_dim {action_dim}")
    cond_dim = in_dim - out_dim - d
    if cond_dims is not None:
        obs_dim = shape("network.cond_mlp.moduleList.0.linear_1.weight")[1]
        if cond_dims[-1] != cond_dim:
            raise CheckpointError(f"mlp input {in_dim} != H*A {out_dim} + time {d} + cond {cond_dims[-1]}")
    else:
        obs_dim = cond_dim
        if obs_dim <= 0:
            raise CheckpointError(f"mlp input {in_dim} leaves no room for obs (H*A {out_dim}, time {d})")
    use_ln = "network.mlp_mean.layers.1.norm1.weight" in sd
    try:
        return Config(obs_dim=obs_dim, action_dim=action_dim, horizon=horizon, time_dim=d,
                      mlp_dims=[w] * (2 * nb + 1), cond_mlp_dims=cond_dims, use_layernorm=use_ln,
                      denoising_steps=100, ddim_steps=5, eta=0.0, denoised_clip=1.0, randn_clip=3.0)
    except ValueError as e:
        raise CheckpointError(str(e)) from e


def check_keys(sd, cfg):
    expected = npy_io.expected_weight_shapes(cfg)
    missing = sorted(set(expected) - set(sd))
    unexpected = sorted(set(sd) - set(expected))
    wrong = [f"{k}: {tuple(sd[k].shape)} != {s}" for k, s in expected.items()
             if k in sd and tuple(sd[k].shape) != s]
    if missing or unexpected or wrong:
        msg = ["keys do not form a DiffusionMLP for the inferred config " + str(cfg.to_dict())]
        msg += [f"  missing: {k}" for k in missing] + [f"  unexpected: {k}" for k in unexpected]
        msg += [f"  shape: {m}" for m in wrong]
        raise CheckpointError("\n".join(msg))


def cmd_import(args):
    ckpt = torch.load(args.pt, map_location="cpu")
    sd = extract_state_dict(ckpt, args.use_ema, args.prefix)
    cfg = infer_config(sd, args.action_dim, args.horizon)
    check_keys(sd, cfg)
    npy_io.save_config(args.out, cfg)
    npy_io.save_weights(args.out, {k: v.detach().float().numpy() for k, v in sd.items()})
    if args.normalization:
        stats = np.load(args.normalization)
        for k in ("obs_min", "obs_max", "action_min", "action_max"):
            if k not in stats:
                raise CheckpointError(f"{args.normalization}: no '{k}'")
            npy_io.save(os.path.join(args.out, "norm", k + ".npy"),
                        np.asarray(stats[k], dtype=np.float32).reshape(-1))
    print(f"imported {len(sd)} tensors into {args.out}: {cfg.to_dict()}")


def cmd_export(args):
    cfg = npy_io.load_config(args.dir)
    weights = npy_io.load_weights(args.dir, cfg)
    policy = build_policy(cfg, weights, torch.float32)  # strict=True inside
    torch.save({"model": policy.state_dict()}, args.out)
    print(f"exported {len(weights)} tensors to {args.out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    im = sub.add_parser("import", help="DPPO .pt -> npy directory")
    im.add_argument("--pt", required=True)
    im.add_argument("--out", required=True)
    im.add_argument("--action-dim", type=int, required=True)
    im.add_argument("--horizon", type=int, required=True)
    im.add_argument("--use-ema", action="store_true", help="take the 'ema' state dict")
    im.add_argument("--prefix", default=PREFIX, help="key prefix of the DiffusionMLP (default network.)")
    im.add_argument("--normalization", help="DPPO normalization.npz to write norm/*.npy from")
    ex = sub.add_parser("export", help="npy directory -> DPPO-style .pt")
    ex.add_argument("--dir", required=True)
    ex.add_argument("--out", required=True)
    args = ap.parse_args()
    try:
        (cmd_import if args.cmd == "import" else cmd_export)(args)
    except (CheckpointError, npy_io.DumpError, FileNotFoundError) as e:
        print(f"dppo_weights: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
