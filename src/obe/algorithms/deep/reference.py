"""Plain per-seed ``nn.Module`` versions of the population networks (test/benchmark references)."""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

__all__ = ["ReferenceMLP", "ReferenceConvHeads", "ReferenceOneHotHeads"]


class ReferenceMLP(nn.Module):
    """One seed's Acrobot ensemble as plain ``nn.Linear`` modules (the test/benchmark reference)."""

    def __init__(self, obs_dim: int, n_actions: int, n_members: int, hidden: int):
        super().__init__()
        self.members = nn.ModuleList(
            nn.Sequential(nn.Linear(obs_dim, hidden), nn.ReLU(), nn.Linear(hidden, n_actions))
            for _ in range(n_members))

    @torch.no_grad()
    def load_population(self, params: dict[str, torch.Tensor], k: int) -> "ReferenceMLP":
        for m, net in enumerate(self.members):
            net[0].weight.copy_(params["l1"][k, m, :, :-1])
            net[0].bias.copy_(params["l1"][k, m, :, -1])
            net[2].weight.copy_(params["w2"][k, m])
            net[2].bias.copy_(params["b2"][k, m])
        return self

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """(N, D) -> (M, N, A)."""
        return torch.stack([net(obs) for net in self.members])


class ReferenceConvHeads(nn.Module):
    """One seed's Taxi network with ``nn.Conv2d`` on the images (the reference for ConvHeads)."""

    def __init__(self, images: np.ndarray, n_actions: int, n_members: int, hidden: int,
                 channels: int, stride: int):
        super().__init__()
        self.register_buffer("images", torch.from_numpy(np.asarray(images, np.float32)))
        cin, rows, cols = images.shape[1:]
        self.conv = nn.Conv2d(cin, channels, 3, stride=stride, padding=1)
        ho, wo = (rows - 1) // stride + 1, (cols - 1) // stride + 1
        self.heads = nn.ModuleList(
            nn.Sequential(nn.Linear(ho * wo * channels, hidden), nn.ReLU(),
                          nn.Linear(hidden, n_actions))
            for _ in range(n_members))

    @torch.no_grad()
    def load_population(self, params: dict[str, torch.Tensor], k: int) -> "ReferenceConvHeads":
        c = self.conv.weight.shape[0]
        self.conv.weight.copy_(params["conv"][k, :, :-1].reshape(c, *self.conv.weight.shape[1:]))
        self.conv.bias.copy_(params["conv"][k, :, -1])
        for m, head in enumerate(self.heads):
            head[0].weight.copy_(params["l1"][k, m, :, :-1])
            head[0].bias.copy_(params["l1"][k, m, :, -1])
            head[2].weight.copy_(params["w2"][k, m])
            head[2].bias.copy_(params["b2"][k, m])
        return self

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        """(N,) state indices -> (M, N, A)."""
        z = torch.relu(self.conv(self.images[states]))  # (N, C, h, w)
        feat = z.permute(0, 2, 3, 1).flatten(1)  # (N, h*w*C), position-major
        return torch.stack([head(feat) for head in self.heads])


class ReferenceOneHotHeads(ReferenceMLP):
    """One seed's one-hot Taxi heads as plain ``nn.Linear`` modules on one-hot state rows
    (the reference for :class:`obe.algorithms.deep.OneHotHeads`)."""

    def __init__(self, n_states: int, n_actions: int, n_members: int, hidden: int):
        super().__init__(n_states, n_actions, n_members, hidden)
        self.register_buffer("eye", torch.eye(n_states))

    @torch.no_grad()
    def load_population(self, params: dict[str, torch.Tensor], k: int) -> "ReferenceOneHotHeads":
        for m, net in enumerate(self.members):
            net[0].weight.copy_(params["emb"][k, m, :-1].T)
            net[0].bias.copy_(params["emb"][k, m, -1])
            net[2].weight.copy_(params["w2"][k, m])
            net[2].bias.copy_(params["b2"][k, m])
        return self

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        """(N,) state indices -> (M, N, A)."""
        return super().forward(self.eye[states])
