"""Independent PyTorch reference for DEHP's DPPO-compatible MLP diffusion chunk policy.

diffusion: config, DiffusionMLP (DPPO key names), cosine schedule, normaliser, DDIM/DDPM
samplers and the epsilon-MSE loss.  npy_io: reading and writing parity dump directories.
"""
from .diffusion import (Config, DiffusionMLP, DiffusionPolicy, Normalizer, Schedule,
                        cosine_schedule, ddim_sample, ddpm_sample, epsilon_loss, ddim_timesteps)

__all__ = ["Config", "DiffusionMLP", "DiffusionPolicy", "Normalizer", "Schedule",
           "cosine_schedule", "ddim_sample", "ddpm_sample", "epsilon_loss", "ddim_timesteps"]
