#!/usr/bin/python3
"""Single-thread PyTorch baseline throughput for the diffusion chunk policy.

  bench_torch.py --config CFG [--batches 1,16,64,256] [--seconds 2] [--train-batch 256]

CFG: JSON string or file with obs_dim, action_dim, horizon, time_dim, mlp_dims, cond_mlp_dims,
use_layernorm (other Config fields optional).  Random weights.  Sampling = normalise obs,
DDIM 5 steps eta 0, unnormalise; training step = forward + epsilon MSE + backward + AdamW
(lr 1e-4, wd 1e-6), t ~ U[0, T).  Prints one JSON object:
{"torch_version", "num_threads", "sample": {"<batch>": chunks_per_s}, "train_samples_per_s"}.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dehp_reference.diffusion import (Config, Normalizer, build_policy, cosine_schedule,  # noqa: E402
                                      ddim_sample, epsilon_loss)


def timed(fn, seconds, warmup=2):
    """Run fn repeatedly for >= seconds after warm-up; -> calls per second."""
    for _ in range(warmup):
        fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return n / elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True, help="JSON string or file")
    ap.add_argument("--batches", default="1,16,64,256")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--train-batch", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if os.path.isfile(args.config):
        with open(args.config) as f:
            cfg = Config.from_dict(json.load(f))
    else:
        cfg = Config.from_dict(json.loads(args.config))
    cfg.ddim_steps, cfg.eta = 5, 0.0

    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    policy = build_policy(cfg)                      # torch default init, float32
    sched = cosine_schedule(cfg.denoising_steps)
    O, A, H, T = cfg.obs_dim, cfg.action_dim, cfg.horizon, cfg.denoising_steps
    obs_norm = Normalizer(-np.ones(O), np.ones(O))
    act_norm = Normalizer(-np.ones(A), np.ones(A))

    # --- sampling: no autograd at all
    torch.set_grad_enabled(False)
    sample = {}
    for B in [int(b) for b in args.batches.split(",") if b]:
        obs = torch.rand(B, O) * 2 - 1                  # (B, O) raw obs
        noise = torch.randn(cfg.ddim_steps + 1, B, H, A)

        def sample_once():
            with torch.inference_mode():
                x = ddim_sample(policy, sched, obs_norm.normalize(obs), noise, cfg.ddim_steps, 0.0,
                                cfg.denoised_clip, cfg.randn_clip)
                return act_norm.unnormalize(x)          # (B, H, A)
        sample[str(B)] = timed(sample_once, args.seconds) * B

    # --- training step
    torch.set_grad_enabled(True)
    opt = torch.optim.AdamW(policy.parameters(), lr=1e-4, weight_decay=1e-6)
    Bt = args.train_batch
    obs_n = torch.rand(Bt, O) * 2 - 1                   # (Bt, O) normalised obs
    x0 = torch.rand(Bt, H, A) * 2 - 1                   # (Bt, H, A) clean normalised chunk

    def train_once():
        t = torch.randint(0, T, (Bt,))                  # (Bt,) int64
        eps = torch.randn(Bt, H, A)
        loss = epsilon_loss(policy, sched, x0, t, eps, obs_n)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    train = timed(train_once, args.seconds) * Bt

    print(json.dumps({"torch_version": torch.__version__, "num_threads": torch.get_num_threads(),
                      "sample": sample, "train_samples_per_s": train}))


if __name__ == "__main__":
    main()
