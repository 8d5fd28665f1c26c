"""Per-seed FIFO replay memories (with bootstrap masks), filled in lockstep."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

__all__ = ["Batch", "PopulationReplay"]


class Batch(NamedTuple):
    obs: torch.Tensor         # (P, B, ...) observations (Acrobot) or state indices (Taxi)
    action: torch.Tensor      # (P, B) int64
    reward: torch.Tensor      # (P, B) float32
    next_obs: torch.Tensor    # (P, B, ...)
    terminated: torch.Tensor  # (P, B) bool: s' is absorbing (time-limit ends are not)
    mask: torch.Tensor        # (P, M, B) float32 bootstrap masks


class PopulationReplay:
    """One FIFO replay memory per seed, filled in lockstep (all seeds add one transition
    per step, so the write position and the size are shared; the samples are not).

    A transition is one float32 row ``[obs (D), next_obs (D), action, reward,
    terminated, mask (M)]`` so that sampling is a single gather; Taxi's state
    indices (< 2^24) and the actions are exact in float32.
    """

    def __init__(self, n_seeds: int, capacity: int, obs_dim: int, obs_dtype, n_members: int,
                 device: torch.device):
        self.capacity, self.size, self.pos = capacity, 0, 0
        self.D, self.M, self.obs_dtype = obs_dim, n_members, obs_dtype
        self.width = 2 * obs_dim + 3 + n_members
        self.data = torch.zeros((n_seeds, capacity, self.width), dtype=torch.float32, device=device)

    def add(self, obs, action, reward, next_obs, terminated, mask) -> None:
        """Arrays with a leading (P,) axis; ``obs``, ``next_obs``: (P, D), or (P,) state indices."""
        P, D = self.data.shape[0], self.D
        row = np.empty((P, self.width), np.float32)
        row[:, :D] = np.asarray(obs).reshape(P, D)
        row[:, D:2 * D] = np.asarray(next_obs).reshape(P, D)
        row[:, 2 * D] = action
        row[:, 2 * D + 1] = reward
        row[:, 2 * D + 2] = terminated
        row[:, 2 * D + 3:] = mask
        self.data[:, self.pos] = torch.from_numpy(row)
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, u: np.ndarray) -> Batch:
        """``u`` (P, B) uniforms -> the batch at indices ``floor(u * size)`` (with replacement)."""
        idx = torch.from_numpy(np.minimum((u * self.size).astype(np.int64), self.size - 1))
        idx = idx.to(self.data.device)  # (P, B)
        # row copies: index_select on the flattened (P * capacity, W) memory, a plain copy of
        # whole rows instead of an elementwise gather with an expanded index (same values)
        P, B = idx.shape
        offsets = torch.arange(P, device=idx.device).unsqueeze(1) * self.capacity
        rows = torch.index_select(self.data.view(P * self.capacity, self.width), 0,
                                  (idx + offsets).view(-1)).view(P, B, self.width)  # (P, B, W)
        D = self.D
        obs, next_obs = rows[..., :D], rows[..., D:2 * D]
        if self.obs_dtype != torch.float32:  # state indices: (P, B)
            obs, next_obs = obs[..., 0].to(self.obs_dtype), next_obs[..., 0].to(self.obs_dtype)
        return Batch(obs, rows[..., 2 * D].long(), rows[..., 2 * D + 1], next_obs,
                     rows[..., 2 * D + 2] > 0.5, rows[..., 2 * D + 3:].transpose(1, 2))
