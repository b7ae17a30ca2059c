"""Reading and writing parity dump directories (layout in tools/reference/parity.py)."""
import json
import os

import numpy as np

from .diffusion import Config, DiffusionPolicy


class DumpError(Exception):
    """Malformed or incomplete dump directory (parity.py exits 2)."""


def save(path, array):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.save(path, np.ascontiguousarray(array))


def load(path, kind="float32", shape=None):
    """kind: 'float32' or 'int' (any integer dtype, returned as int64)."""
    if not os.path.isfile(path):
        raise DumpError(f"missing file: {path}")
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - any unreadable file is malformed input
        raise DumpError(f"cannot read {path}: {e}") from e
    if kind == "float32" and a.dtype != np.float32:
        raise DumpError(f"{path}: dtype {a.dtype}, expected float32")
    if kind == "int":
        if not np.issubdtype(a.dtype, np.integer):
            raise DumpError(f"{path}: dtype {a.dtype}, expected an integer type")
        a = a.astype(np.int64)
    if shape is not None and tuple(a.shape) != tuple(shape):
        raise DumpError(f"{path}: shape {a.shape}, expected {tuple(shape)}")
    return a


def load_config(directory):
    path = os.path.join(directory, "config.json")
    if not os.path.isfile(path):
        raise DumpError(f"missing file: {path}")
    try:
        with open(path) as f:
            return Config.from_dict(json.load(f))
    except (ValueError, TypeError) as e:
        raise DumpError(f"{path}: {e}") from e


def save_config(directory, cfg):
    """Writes config.json, plus policy.textproto (dehp.v1 text format) for the C++ importer."""
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, "config.json"), "w") as f:
        json.dump(cfg.to_dict(), f, indent=2)
        f.write("\n")
    lines = ["# written by tools/reference; read by `dehp import-weights`", "model {",
             f"  shape {{ obs_dim: {cfg.obs_dim} action_dim: {cfg.action_dim} horizon: {cfg.horizon} }}",
             f"  time_dim: {cfg.time_dim}"]
    lines += [f"  mlp_dims: {w}" for w in cfg.mlp_dims]
    lines += [f"  cond_mlp_dims: {w}" for w in (cfg.cond_mlp_dims or [])]
    lines.append(f"  use_layernorm: {'true' if cfg.use_layernorm else 'false'}")
    lines.append(f"  denoising_steps: {cfg.denoising_steps}")
    lines += ["}", "sampler {", f"  ddim_steps: {cfg.ddim_steps}", f"  eta: {cfg.eta!r}",
              f"  denoised_clip: {cfg.denoised_clip!r}", f"  randn_clip: {cfg.randn_clip!r}", "}"]
    with open(os.path.join(directory, "policy.textproto"), "w") as f:
        f.write("\n".join(lines) + "\n")


def expected_weight_shapes(cfg):
    """'network.*' key -> shape, from a freshly built reference model."""
    return {k: tuple(v.shape) for k, v in DiffusionPolicy(cfg).state_dict().items()}


def load_weights(directory, cfg):
    wdir = os.path.join(directory, "weights")
    shapes = expected_weight_shapes(cfg)
    present = {f[:-4] for f in os.listdir(wdir) if f.endswith(".npy")} if os.path.isdir(wdir) else set()
    missing = sorted(set(shapes) - present)
    unexpected = sorted(present - set(shapes))
    if missing or unexpected:
        raise DumpError(f"{wdir}: weight keys do not match the config; "
                        f"missing files: {[k + '.npy' for k in missing]}; unexpected: {unexpected}")
    return {k: load(os.path.join(wdir, k + ".npy"), "float32", s) for k, s in shapes.items()}


def save_weights(directory, weights):
    for k, v in weights.items():
        save(os.path.join(directory, "weights", k + ".npy"), np.asarray(v, dtype=np.float32))


def load_dump(directory):
    """-> (cfg, weights, norm, inputs); raises DumpError naming the first bad file."""
    if not os.path.isdir(directory):
        raise DumpError(f"not a directory: {directory}")
    cfg = load_config(directory)
    weights = load_weights(directory, cfg)
    p = lambda *parts: os.path.join(directory, *parts)  # noqa: E731
    O, A, H, T, K = cfg.obs_dim, cfg.action_dim, cfg.horizon, cfg.denoising_steps, cfg.ddim_steps
    norm = {"obs_min": load(p("norm", "obs_min.npy"), shape=(O,)),
            "obs_max": load(p("norm", "obs_max.npy"), shape=(O,)),
            "action_min": load(p("norm", "action_min.npy"), shape=(A,)),
            "action_max": load(p("norm", "action_max.npy"), shape=(A,))}
    obs_raw = load(p("inputs", "obs_raw.npy"))
    if obs_raw.ndim != 2 or obs_raw.shape[1] != O:
        raise DumpError(f"{p('inputs', 'obs_raw.npy')}: shape {obs_raw.shape}, expected (B, {O})")
    B = obs_raw.shape[0]
    if cfg.batch is not None and cfg.batch != B:
        raise DumpError(f"config batch {cfg.batch} != obs_raw rows {B}")
    inputs = {"obs_raw": obs_raw,
              "forward_x": load(p("inputs", "forward_x.npy"), shape=(B, H, A)),
              "forward_t": load(p("inputs", "forward_t.npy"), "int", shape=(B,)),
              "ddim_noise": load(p("inputs", "ddim_noise.npy"), shape=(K + 1, B, H, A)),
              "ddpm_noise": load(p("inputs", "ddpm_noise.npy"), shape=(T + 1, B, H, A)),
              "train_x0": load(p("inputs", "train_x0.npy"), shape=(B, H, A)),
              "train_t": load(p("inputs", "train_t.npy"), "int", shape=(B,)),
              "train_eps": load(p("inputs", "train_eps.npy"), shape=(B, H, A))}
    for name in ("forward_t", "train_t"):
        t = inputs[name]
        if t.min() < 0 or t.max() >= T:
            raise DumpError(f"inputs/{name}.npy: timesteps must lie in [0, {T})")
    return cfg, weights, norm, inputs
