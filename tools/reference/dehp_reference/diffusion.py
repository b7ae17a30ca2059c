"""DPPO-compatible MLP diffusion chunk policy, written for clarity rather than speed.

Shape letters: B batch, H horizon, A action dim, O obs dim, d time dim, w residual width,
C cond dim (last of cond_mlp_dims, or O when there is no cond encoder), I = H*A + d + C.

Precision rule: the noise schedule, the derived per-step coefficients and the sinusoidal
time features are computed in float64 and cast to the working dtype where applied; everything
else runs in the dtype of the model (float32 for parity, float64 for the self-test "truth").
"""
import math
from collections import OrderedDict
from dataclasses import asdict, dataclass, field
from typing import List, Optional

import numpy as np
import torch
from torch import nn

LAYERNORM_EPS = 1e-6


# --------------------------------------------------------------------------- config

@dataclass
class Config:
    obs_dim: int
    action_dim: int
    horizon: int
    time_dim: int = 16
    mlp_dims: List[int] = field(default_factory=lambda: [1024, 1024, 1024])
    cond_mlp_dims: Optional[List[int]] = field(default_factory=lambda: [512, 64])
    use_layernorm: bool = False
    denoising_steps: int = 100   # T
    ddim_steps: int = 5          # K
    eta: float = 0.0             # used for the second DDIM run in parity dumps
    denoised_clip: float = 1.0
    randn_clip: float = 3.0
    batch: Optional[int] = None  # only meaningful in dumps

    @staticmethod
    def from_dict(d):
        known = set(Config.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"config: unknown field(s) {unknown}")
        for req in ("obs_dim", "action_dim", "horizon"):
            if req not in d:
                raise ValueError(f"config: missing required field '{req}'")
        cfg = Config(**d)
        cfg.validate()
        return cfg

    def to_dict(self):
        return asdict(self)

    def validate(self):
        pos = ("obs_dim", "action_dim", "horizon", "time_dim", "denoising_steps", "ddim_steps")
        for k in pos:
            if int(getattr(self, k)) <= 0:
                raise ValueError(f"config: {k} must be positive")
        if self.time_dim % 2 or self.time_dim < 4:
            raise ValueError("config: time_dim must be even and >= 4")
        if not self.mlp_dims or len(set(self.mlp_dims)) != 1 or len(self.mlp_dims) % 2 == 0:
            raise ValueError("config: mlp_dims must be an odd-length list of one repeated width")
        if self.cond_mlp_dims is not None and len(self.cond_mlp_dims) == 0:
            raise ValueError("config: cond_mlp_dims must be null or a non-empty list")
        if self.denoising_steps // self.ddim_steps == 0:
            raise ValueError("config: ddim_steps must be <= denoising_steps")

    @property
    def chunk_dim(self):  # H*A
        return self.horizon * self.action_dim

    @property
    def cond_dim(self):  # C
        return self.cond_mlp_dims[-1] if self.cond_mlp_dims else self.obs_dim

    @property
    def num_blocks(self):
        return (len(self.mlp_dims) - 1) // 2


# --------------------------------------------------------------------------- network

class SinusoidalPosEmb(nn.Module):
    """(B,) integer timesteps -> (B, d) float64 [sin(t*f), cos(t*f)], f_j = 10000^(-j/(half-1))."""

    def __init__(self, dim):
        super().__init__()
        self.dim = dim

    def forward(self, t):
        half = self.dim // 2
        j = torch.arange(half, dtype=torch.float64)
        freq = torch.exp(-j * math.log(10000.0) / (half - 1))    # (half,)
        e = t.to(torch.float64)[:, None] * freq[None, :]          # (B, half)
        return torch.cat([e.sin(), e.cos()], dim=-1)              # (B, d)


class CondMLP(nn.Module):
    """Linear(O, c0) -> Mish -> ... -> Linear(., c_last); keys moduleList.i.linear_1.*"""

    def __init__(self, dims):  # dims = [O] + cond_mlp_dims
        super().__init__()
        layers = []
        for i in range(len(dims) - 1):
            last = i == len(dims) - 2
            layers.append(nn.Sequential(OrderedDict(
                linear_1=nn.Linear(dims[i], dims[i + 1]),
                act_1=nn.Identity() if last else nn.Mish())))
        self.moduleList = nn.ModuleList(layers)

    def forward(self, x):  # (B, O) -> (B, C)
        for layer in self.moduleList:
            x = layer(x)
        return x


class ResidualBlock(nn.Module):
    """y = x + l2(Mish(LN2(l1(Mish(LN1(x)))))), LN only when enabled. (B, w) -> (B, w)"""

    def __init__(self, w, use_layernorm):
        super().__init__()
        self.use_layernorm = use_layernorm
        if use_layernorm:
            self.norm1 = nn.LayerNorm(w, eps=LAYERNORM_EPS)
            self.norm2 = nn.LayerNorm(w, eps=LAYERNORM_EPS)
        self.l1 = nn.Linear(w, w)
        self.l2 = nn.Linear(w, w)
        self.act = nn.Mish()

    def forward(self, x):
        h = self.norm1(x) if self.use_layernorm else x
        h = self.l1(self.act(h))
        if self.use_layernorm:
            h = self.norm2(h)
        h = self.l2(self.act(h))
        return x + h


class ResidualMLP(nn.Module):
    """layers.0 = Linear(I, w); layers.1..nb = blocks; layers.nb+1 = Linear(w, H*A)."""

    def __init__(self, in_dim, w, num_blocks, out_dim, use_layernorm):
        super().__init__()
        self.layers = nn.ModuleList(
            [nn.Linear(in_dim, w)]
            + [ResidualBlock(w, use_layernorm) for _ in range(num_blocks)]
            + [nn.Linear(w, out_dim)])

    def forward(self, x, trace=None):  # (B, I) -> (B, H*A)
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if trace is not None and i < len(self.layers) - 1:
                trace[f"mlp_mean.layers.{i}"] = x
        return x


class DiffusionMLP(nn.Module):
    """eps = net(x (B,H,A) noisy normalised chunk, t (B,) int, obs_n (B,O)) -> (B,H,A)."""

    def __init__(self, cfg: Config):
        super().__init__()
        self.cfg = cfg
        d = cfg.time_dim
        self.time_embedding = nn.Sequential(
            SinusoidalPosEmb(d), nn.Linear(d, 2 * d), nn.Mish(), nn.Linear(2 * d, d))
        if cfg.cond_mlp_dims is not None:
            self.cond_mlp = CondMLP([cfg.obs_dim] + list(cfg.cond_mlp_dims))
        in_dim = cfg.chunk_dim + d + cfg.cond_dim
        self.mlp_mean = ResidualMLP(in_dim, cfg.mlp_dims[0], cfg.num_blocks, cfg.chunk_dim,
                                    cfg.use_layernorm)

    def forward(self, x, t, obs_n, trace=None):
        B = x.shape[0]
        dtype = self.mlp_mean.layers[0].weight.dtype
        sin = self.time_embedding[0](t).to(dtype)                      # (B, d)
        temb = self.time_embedding[3](self.time_embedding[2](self.time_embedding[1](sin)))
        cond = self.cond_mlp(obs_n) if self.cfg.cond_mlp_dims is not None else obs_n  # (B, C)
        inp = torch.cat([x.reshape(B, -1), temb, cond], dim=-1)        # (B, I)
        if trace is not None:
            trace["time_sinusoid"] = sin
            trace["time_embedding"] = temb
            if self.cfg.cond_mlp_dims is not None:
                trace["cond_encoding"] = cond
            trace["mlp_input"] = inp
        out = self.mlp_mean(inp, trace)                                # (B, H*A)
        eps = out.reshape(B, self.cfg.horizon, self.cfg.action_dim)
        if trace is not None:
            trace["eps"] = eps
        return eps


class DiffusionPolicy(nn.Module):
    """Holds the net as `.network`, so state_dict keys carry DPPO's 'network.' prefix."""

    def __init__(self, cfg: Config):
        super().__init__()
        self.network = DiffusionMLP(cfg)

    def forward(self, x, t, obs_n, trace=None):
        return self.network(x, t, obs_n, trace)


def build_policy(cfg, weights=None, dtype=torch.float32):
    """weights: dict 'network.*' -> array; loaded with strict=True."""
    policy = DiffusionPolicy(cfg)
    if weights is not None:
        sd = {k: torch.as_tensor(np.asarray(v)) for k, v in weights.items()}
        policy.load_state_dict(sd, strict=True)
    return policy.to(dtype)


# --------------------------------------------------------------------------- schedule

@dataclass
class Schedule:  # all float64 numpy arrays of length T
    beta: np.ndarray
    alpha: np.ndarray
    abar: np.ndarray
    abar_prev: np.ndarray


def cosine_schedule(T, s=0.008):
    i = np.arange(T + 1, dtype=np.float64)
    abar_raw = np.cos(((i / T) + s) / (1 + s) * np.pi / 2) ** 2     # (T+1,)
    abar_raw = abar_raw / abar_raw[0]
    beta = np.clip(1.0 - abar_raw[1:] / abar_raw[:-1], 0.0, 0.999)  # (T,)
    alpha = 1.0 - beta
    abar = np.cumprod(alpha)
    abar_prev = np.concatenate([[1.0], abar[:-1]])
    return Schedule(beta, alpha, abar, abar_prev)


# --------------------------------------------------------------------------- normaliser

class Normalizer:
    """Per-column min/max to [-1, 1]; columns with hi - lo < 1e-6 use [lo-1, hi+1]."""

    def __init__(self, lo, hi):
        lo = np.asarray(lo, dtype=np.float64).copy()
        hi = np.asarray(hi, dtype=np.float64).copy()
        const = (hi - lo) < 1e-6
        lo[const] -= 1.0
        hi[const] += 1.0
        self.lo, self.hi = lo, hi

    def _lohi(self, like):
        return (torch.as_tensor(self.lo, dtype=like.dtype), torch.as_tensor(self.hi, dtype=like.dtype))

    def normalize(self, x):  # (..., D)
        lo, hi = self._lohi(x)
        return 2 * (x - lo) / (hi - lo) - 1

    def unnormalize(self, y):  # (..., D)
        lo, hi = self._lohi(y)
        return (y + 1) / 2 * (hi - lo) + lo


# --------------------------------------------------------------------------- samplers
# Python floats multiply tensors in the tensor's dtype, i.e. the float64 coefficient is cast.

def ddim_timesteps(T, K):
    return [(K - 1 - i) * (T // K) for i in range(K)]  # T=100, K=5 -> [80, 60, 40, 20, 0]


def ddim_sample(policy, sched, obs_n, noise, K, eta, denoised_clip=1.0, randn_clip=3.0):
    """noise (K+1, B, H, A) -> normalised chunk (B, H, A) clipped to [-1, 1]."""
    tau = ddim_timesteps(len(sched.abar), K)
    B = obs_n.shape[0]
    x = noise[0].clamp(-randn_clip, randn_clip)
    for i, t in enumerate(tau):
        a = float(sched.abar[t])
        a_prev = float(sched.abar[tau[i + 1]]) if i < K - 1 else 1.0
        eps = policy(x, torch.full((B,), t, dtype=torch.int64), obs_n)
        x0 = ((x - math.sqrt(1 - a) * eps) / math.sqrt(a)).clamp(-denoised_clip, denoised_clip)
        eps = (x - math.sqrt(a) * x0) / math.sqrt(1 - a)
        sigma = eta * math.sqrt((1 - a_prev) / (1 - a) * (1 - a / a_prev))
        x = (math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev - sigma ** 2) * eps
             + sigma * noise[i + 1].clamp(-randn_clip, randn_clip))
    return x.clamp(-1, 1)


def ddpm_sample(policy, sched, obs_n, noise, denoised_clip=1.0, randn_clip=3.0):
    """noise (T+1, B, H, A) -> normalised chunk (B, H, A) clipped to [-1, 1]."""
    T = len(sched.abar)
    B = obs_n.shape[0]
    x = noise[0].clamp(-randn_clip, randn_clip)
    for j in range(1, T + 1):
        t = T - j
        ab, ab_prev = float(sched.abar[t]), float(sched.abar_prev[t])
        beta, alpha = float(sched.beta[t]), float(sched.alpha[t])
        eps = policy(x, torch.full((B,), t, dtype=torch.int64), obs_n)
        x0 = (math.sqrt(1 / ab) * x - math.sqrt(1 / ab - 1) * eps).clamp(-denoised_clip, denoised_clip)
        c1 = beta * math.sqrt(ab_prev) / (1 - ab)
        c2 = (1 - ab_prev) * math.sqrt(alpha) / (1 - ab)
        var = beta * (1 - ab_prev) / (1 - ab)
        std = max(math.exp(0.5 * math.log(max(var, 1e-20))), 1e-3) if t > 0 else 0.0
        x = c1 * x0 + c2 * x + std * noise[j].clamp(-randn_clip, randn_clip)
    return x.clamp(-1, 1)


# --------------------------------------------------------------------------- loss

def epsilon_loss(policy, sched, x0, t, eps, obs_n):
    """x0, eps (B,H,A); t (B,) int64 -> scalar mean((net(x_t, t, obs_n) - eps)^2)."""
    idx = t.numpy()
    sa = torch.as_tensor(np.sqrt(sched.abar[idx]), dtype=x0.dtype)[:, None, None]       # (B,1,1)
    sb = torch.as_tensor(np.sqrt(1 - sched.abar[idx]), dtype=x0.dtype)[:, None, None]   # (B,1,1)
    x_t = sa * x0 + sb * eps
    return ((policy(x_t, t, obs_n) - eps) ** 2).mean()
