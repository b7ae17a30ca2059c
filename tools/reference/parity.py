#!/usr/bin/python3
"""Parity check of the C++ diffusion policy against the independent PyTorch reference.

  parity.py --dir DIR [--tol-scale X] [--json OUT]
      Load DIR (config.json, weights/, norm/, inputs/), recompute everything in float32 and
      compare with DIR/cpp/.  Exit 0 all PASS, 1 any FAIL (a missing cpp file is a FAIL),
      2 malformed input (the message names the bad file).
  parity.py --make-selftest DIR --config small|ln3|JSON|FILE [--seed N] [--tol-scale X] [--json OUT]
      Write a dump with random weights/inputs/noise whose cpp/ holds the reference's own
      outputs computed in float64 (cast to float32), then compare it as --dir does.

Dump layout: config.json; weights/<network.key>.npy; norm/{obs,action}_{min,max}.npy;
inputs/{obs_raw, forward_x, forward_t, ddim_noise, ddpm_noise, train_x0, train_t, train_eps}.npy;
cpp/layers/<name>.npy, cpp/{ddim_chunk_eta0, ddim_chunk_eta, ddpm_chunk, loss}.npy,
cpp/grad/<network.key>.npy.
"""
import argparse
import json
import math
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dehp_reference import npy_io  # noqa: E402
from dehp_reference.diffusion import (Config, Normalizer, build_policy, cosine_schedule,  # noqa: E402
                                      ddim_sample, ddpm_sample, epsilon_loss)

# kind -> base tolerance; the metric for each kind is described in compare_one.
TOLERANCES = {"layer": 1e-5, "chunk": 1e-4, "loss": 1e-4, "grad": 1e-4}

PRESETS = {
    "small": dict(obs_dim=5, action_dim=2, horizon=4, time_dim=16, mlp_dims=[64, 64, 64],
                  cond_mlp_dims=[512, 64], use_layernorm=False, eta=1.0, batch=3),
    "ln3": dict(obs_dim=5, action_dim=2, horizon=4, time_dim=16, mlp_dims=[64] * 7,
                cond_mlp_dims=None, use_layernorm=True, eta=1.0, batch=3),
}


# --------------------------------------------------------------------------- reference

def compute_reference(cfg, weights, norm, inputs, dtype):
    """-> list of (name, kind, array) with name = path under cpp/ without '.npy'."""
    policy = build_policy(cfg, weights, dtype)
    sched = cosine_schedule(cfg.denoising_steps)
    T = lambda a: torch.as_tensor(a).to(dtype)  # noqa: E731 - float inputs in working dtype
    obs_norm = Normalizer(norm["obs_min"], norm["obs_max"])
    act_norm = Normalizer(norm["action_min"], norm["action_max"])
    obs_n = obs_norm.normalize(T(inputs["obs_raw"]))                        # (B, O)
    out = []
    with torch.no_grad():
        trace = {"obs_normalized": obs_n}
        policy(T(inputs["forward_x"]), torch.as_tensor(inputs["forward_t"]), obs_n, trace)
        out += [("layers/" + k, "layer", v) for k, v in trace.items()]
        for name, eta in (("ddim_chunk_eta0", 0.0), ("ddim_chunk_eta", cfg.eta)):
            x = ddim_sample(policy, sched, obs_n, T(inputs["ddim_noise"]), cfg.ddim_steps, eta,
                            cfg.denoised_clip, cfg.randn_clip)
            out.append((name, "chunk", act_norm.unnormalize(x)))            # (B, H, A)
        x = ddpm_sample(policy, sched, obs_n, T(inputs["ddpm_noise"]), cfg.denoised_clip,
                        cfg.randn_clip)
        out.append(("ddpm_chunk", "chunk", act_norm.unnormalize(x)))
    with torch.enable_grad():
        loss = epsilon_loss(policy, sched, T(inputs["train_x0"]),
                            torch.as_tensor(inputs["train_t"]), T(inputs["train_eps"]), obs_n)
        policy.zero_grad()
        loss.backward()
    out.append(("loss", "loss", loss.detach()))
    out += [("grad/" + k, "grad", p.grad) for k, p in policy.named_parameters()]
    return [(n, k, v.detach().cpu().numpy()) for n, k, v in out]


# --------------------------------------------------------------------------- compare

def compare_one(name, kind, ref, path, tol_scale):
    tol = TOLERANCES[kind] * tol_scale
    item = {"name": name, "kind": kind, "max_abs_diff": None, "metric": None, "tol": tol,
            "status": "FAIL", "reason": ""}
    if not os.path.isfile(path):
        item["reason"] = "missing"
        return item
    try:
        c = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001
        item["reason"] = f"unreadable: {e}"
        return item
    if c.dtype != np.float32:
        item["reason"] = f"dtype {c.dtype}, expected float32"
        return item
    r = ref.astype(np.float64)
    c = c.astype(np.float64)
    if kind == "loss":
        c, r = c.reshape(-1), r.reshape(-1)
        if c.shape != (1,):
            item["reason"] = f"shape {c.shape}, expected () or (1,)"
            return item
    elif c.shape != r.shape:
        item["reason"] = f"shape {c.shape}, expected {r.shape}"
        return item
    if not np.all(np.isfinite(c)):
        item["reason"] = "non-finite values"
        return item
    diff = float(np.max(np.abs(c - r))) if r.size else 0.0
    rmax = float(np.max(np.abs(r))) if r.size else 0.0
    scale = {"layer": max(1.0, rmax),           # max|c-r| <= 1e-5 * max(1, max|r|)
             "chunk": max(rmax, 1e-6),          # max|c-r| / max(max|r|, 1e-6) <= 1e-4
             "loss": max(rmax, 1e-30),          # |c-r| / |r| <= 1e-4
             "grad": max(rmax, 1e-8)}[kind]     # max|c-r| <= 1e-4 * max(max|r|, 1e-8)
    item["max_abs_diff"] = diff
    item["metric"] = diff / scale
    item["status"] = "PASS" if item["metric"] <= tol else "FAIL"
    return item


def run_compare(directory, tol_scale, json_out):
    try:
        cfg, weights, norm, inputs = npy_io.load_dump(directory)
    except npy_io.DumpError as e:
        print(f"parity: malformed input: {e}", file=sys.stderr)
        return 2
    refs = compute_reference(cfg, weights, norm, inputs, torch.float32)
    items = [compare_one(n, k, r, os.path.join(directory, "cpp", n + ".npy"), tol_scale)
             for n, k, r in refs]
    fmt = lambda v: "        -" if v is None else f"{v:9.2e}"  # noqa: E731
    print(f"{'status':6} {'name':52} {'max|c-r|':>9} {'metric':>9} {'tol':>9}")
    for it in items:
        extra = f"  ({it['reason']})" if it["reason"] else ""
        print(f"{it['status']:6} {it['name']:52} {fmt(it['max_abs_diff'])} {fmt(it['metric'])} "
              f"{it['tol']:9.1e}{extra}")
    n_fail = sum(it["status"] != "PASS" for it in items)
    print(f"{len(items) - n_fail}/{len(items)} PASS" + (f", {n_fail} FAIL" if n_fail else ""))
    if json_out:
        with open(json_out, "w") as f:
            json.dump({"dir": directory, "tol_scale": tol_scale, "all_pass": n_fail == 0,
                       "items": items}, f, indent=2)
    return 0 if n_fail == 0 else 1


# --------------------------------------------------------------------------- self-test dump

def parse_config_arg(arg):
    if arg in PRESETS:
        d = dict(PRESETS[arg])
    elif os.path.isfile(arg):
        with open(arg) as f:
            d = json.load(f)
    else:
        d = json.loads(arg)
    return Config.from_dict(d)


def make_selftest(directory, cfg, seed):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if cfg.batch is None:
        cfg.batch = 3
    B, O, A, H = cfg.batch, cfg.obs_dim, cfg.action_dim, cfg.horizon
    T, K = cfg.denoising_steps, cfg.ddim_steps
    f32 = lambda a: np.asarray(a, dtype=np.float32)  # noqa: E731

    policy = build_policy(cfg)  # torch default init
    with torch.no_grad():       # perturb LayerNorm affine so norm1/norm2 layouts matter
        for k, p in policy.named_parameters():
            if ".norm" in k:
                p.add_(0.1 * torch.randn_like(p))
    weights = {k: v.numpy() for k, v in policy.state_dict().items()}

    def stats(D):  # column 0 constant, to exercise the degenerate-range rule
        lo = rng.uniform(-2, 0, D)
        hi = lo + rng.uniform(0.5, 3, D)
        hi[0] = lo[0]
        return f32(lo), f32(hi)
    obs_min, obs_max = stats(O)
    act_min, act_max = stats(A)
    norm = {"obs_min": obs_min, "obs_max": obs_max, "action_min": act_min, "action_max": act_max}
    span = np.maximum(obs_max - obs_min, 0.1)
    t_fwd = rng.integers(0, T, B)
    t_fwd[0], t_fwd[-1] = 0, T - 1  # both ends of the schedule
    inputs = {
        "obs_raw": f32(obs_min + rng.uniform(-0.1, 1.1, (B, O)) * span),  # a little out of range
        "forward_x": f32(rng.standard_normal((B, H, A))),
        "forward_t": t_fwd.astype(np.int64),
        "ddim_noise": f32(rng.standard_normal((K + 1, B, H, A)) * 1.3),   # some beyond +-3
        "ddpm_noise": f32(rng.standard_normal((T + 1, B, H, A)) * 1.3),
        "train_x0": f32(rng.uniform(-1, 1, (B, H, A))),
        "train_t": rng.integers(0, T, B).astype(np.int64),
        "train_eps": f32(rng.standard_normal((B, H, A))),
    }
    npy_io.save_config(directory, cfg)
    npy_io.save_weights(directory, weights)
    for k, v in norm.items():
        npy_io.save(os.path.join(directory, "norm", k + ".npy"), v)
    for k, v in inputs.items():
        npy_io.save(os.path.join(directory, "inputs", k + ".npy"), v)
    for name, _, v in compute_reference(cfg, weights, norm, inputs, torch.float64):
        npy_io.save(os.path.join(directory, "cpp", name + ".npy"), v.astype(np.float32))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--dir", help="dump directory to check")
    g.add_argument("--make-selftest", metavar="DIR", help="write a self-test dump to DIR, then check it")
    ap.add_argument("--config", default="small", help="self-test config: small, ln3, JSON string or file")
    ap.add_argument("--seed", type=int, default=0, help="self-test seed")
    ap.add_argument("--tol-scale", type=float, default=1.0, help="multiply every tolerance")
    ap.add_argument("--json", metavar="OUT", help="also write the report as JSON")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.make_selftest:
        try:
            cfg = parse_config_arg(args.config)
        except (ValueError, TypeError) as e:
            print(f"parity: bad --config: {e}", file=sys.stderr)
            return 2
        make_selftest(args.make_selftest, cfg, args.seed)
        print(f"wrote self-test dump {args.make_selftest} (config {args.config}, seed {args.seed})")
        return run_compare(args.make_selftest, args.tol_scale, args.json)
    return run_compare(args.dir, args.tol_scale, args.json)


if __name__ == "__main__":
    sys.exit(main())
