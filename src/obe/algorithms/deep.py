"""Population-batched DQN, BDQN and ODQN in torch.

A *population* is a block of P seeds, each with an ensemble of M members. All
weights carry leading ``(seeds, members)`` axes (``(seeds,)`` for a shared
torso), every layer is one batched matmul over the population, and one Adam
step updates everything. Seeds never interact:

* the loss is a **sum** over seeds of each seed's loss, so each seed's gradient
  is exactly the gradient it would get alone (no ``1/P`` factor);
* Adam is elementwise, so each seed's update only reads its own gradients;
* each seed owns its random streams (:func:`seed_streams`): network init,
  replay sampling, bootstrap masks, exploration, environment, evaluation. A
  stream is consumed in fixed-size per-seed chunks, so seed k draws the same
  numbers whether it runs alone or in a block.

Bit-identity alone vs in a block (float32, CPU, fixed thread count) is tested
on whole runs (tables and final weights). What it took: every layer is a
``bmm`` whose per-seed matrices have the same shape for any block size (MKL
computes them independently; measured invariant); biases are folded into the
matmuls (:func:`_weights_with_bias`) because a broadcast bias's gradient is a
reduction whose summation order depends on the block size; and Adam is our
:class:`PopulationAdam` because torch's fused/foreach CPU Adam rounds the SIMD
tail of a tensor differently from its body. Elementwise transcendental ops
(``expm1``, ``log1p``, ``exp``) were measured position-invariant.

Algorithms (section II.B of the paper)
--------------------------------------
* ``dqn``: one member, epsilon-greedy behaviour, target network.
* ``bdqn`` (Osband et al. 2016): M members, a member sampled uniformly per
  episode and followed greedily, bootstrap masks stored in the replay memory,
  loss L_B summed over members, evaluation by majority vote over all members.
* ``odqn`` (Algorithm 1): member 1 (index 0 here) is Q_E, its output layer
  initialised near 0; members 2..M follow L_B; Q_E regresses on the optimistic
  target of eq. 13 (see :func:`optimistic_qe_target`); behaviour: at each
  episode start i ~ U{2..M} and psi = 1 w.p. chi, action
  argmax_a Q_i(s,a) + psi Q_1(s,a); eta adapted every C steps (each target
  update) by eq. 15 from the fraction rho of violated eq.-14 constraints over
  all mini-batch samples of the period; evaluation by majority vote over 2..M.

The three variants differ in two named methods: ``targets`` (regression
targets and weights) and ``behaviour_action``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .. import torch_ops
from . import deep_kernels
from ..environments.tabular import TabularMDP

__all__ = [
    "ALGOS",
    "STREAMS",
    "DeepHyper",
    "seed_streams",
    "UniformStream",
    "MLPEnsemble",
    "ConvHeads",
    "taxi_images",
    "ReferenceMLP",
    "ReferenceConvHeads",
    "PopulationAdam",
    "PopulationReplay",
    "bootstrap_target",
    "optimistic_qe_target",
    "eta_update",
    "vote_counts",
    "vote_policy",
    "vote_actions",
    "finite_horizon_return",
    "PopulationAgent",
    "DQN",
    "BDQN",
    "ODQN",
    "make_agent",
]

ALGOS = ("dqn", "bdqn", "odqn")

#: Per-seed random streams, spawned from ``np.random.SeedSequence(seed)`` in this order.
STREAMS = ("init", "replay", "mask", "explore", "env", "eval")

#: Steps of per-seed uniforms pre-drawn at once (a constant, so that the draws of
#: a seed never depend on the block it runs in).
NOISE_CHUNK = 100


# =============================================================================== config
@dataclass(frozen=True)
class DeepHyper:
    """Validated deep hyper-parameters (sources: the ``deep:`` block of ``config/config.yaml``)."""

    n_steps: int            #: environment steps per seed (training budget)
    n_members: int          #: ensemble size M (dqn: must be 1)
    hidden: int             #: hidden units per member (Acrobot MLP) / per head (Taxi)
    bootstrap: bool         #: bootstrap masks on (Bernoulli(mask_prob)) or off (all ones)
    mask_prob: float        #: P(mask = 1) when bootstrapping
    batch_size: int         #: mini-batch size B
    initial_replay: int     #: transitions collected with uniform-random actions before learning
    replay_capacity: int    #: replay memory size (FIFO)
    target_update: int      #: C: gradient steps between target updates (and eta updates)
    lr: float               #: Adam learning rate
    adam_eps: float         #: Adam epsilon
    gamma: float            #: discount
    eval_every: int         #: environment steps between evaluations
    eps_start: float        #: dqn epsilon at step 0
    eps_end: float          #: dqn epsilon after decay
    eps_decay_fraction: float  #: fraction of n_steps over which epsilon decays linearly
    chi: float              #: odqn: probability of the optimistic policy per episode
    iota_max: float         #: odqn: KL bound of eq. 14
    eta_init: float         #: odqn: initial eta
    eta_min: float          #: odqn: lower clip of eta (float32 range guard)
    eta_max: float          #: odqn: upper clip of eta (float32 range guard)
    qe_init_scale: float    #: odqn: Q_E output-layer init = Glorot * this

    def __post_init__(self):
        checks = {
            "n_steps": self.n_steps >= 1, "n_members": self.n_members >= 1,
            "hidden": self.hidden >= 1, "mask_prob": 0.0 < self.mask_prob <= 1.0,
            "batch_size": self.batch_size >= 1,
            "initial_replay": self.initial_replay >= self.batch_size,
            "replay_capacity": self.replay_capacity >= self.initial_replay,
            "target_update": self.target_update >= 1, "lr": self.lr > 0,
            "adam_eps": self.adam_eps > 0, "gamma": 0.0 <= self.gamma < 1.0,
            "eval_every": self.eval_every >= 1 and self.n_steps % self.eval_every == 0,
            "eps_start": 0.0 <= self.eps_start <= 1.0, "eps_end": 0.0 <= self.eps_end <= 1.0,
            "eps_decay_fraction": 0.0 < self.eps_decay_fraction <= 1.0,
            "chi": 0.0 <= self.chi <= 1.0, "iota_max": self.iota_max > 0,
            "eta_min": 0.0 < self.eta_min <= self.eta_init,
            "eta_max": self.eta_init <= self.eta_max < math.inf,
            "qe_init_scale": self.qe_init_scale >= 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"invalid deep hyper-parameter value(s): "
                             + ", ".join(f"{k}={getattr(self, k)!r}" for k in bad))


# =============================================================================== randomness
def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """One generator per purpose in :data:`STREAMS`, spawned from ``SeedSequence(seed)``."""
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return {name: np.random.Generator(np.random.PCG64(ss)) for name, ss in zip(STREAMS, children)}


class UniformStream:
    """Per-seed U[0, 1) numbers, ``width`` per step, pre-drawn ``NOISE_CHUNK`` steps at a time.

    ``next()`` returns a (P, width) float64 array; seed k's rows come from
    ``rngs[k]`` only, in a fixed order, so they do not depend on the block.
    """

    def __init__(self, rngs: list[np.random.Generator], width: int):
        self.rngs, self.width = rngs, int(width)
        self._buf = np.empty((len(rngs), NOISE_CHUNK, self.width))
        self._i = NOISE_CHUNK

    def next(self) -> np.ndarray:
        if self._i == NOISE_CHUNK:
            for k, rng in enumerate(self.rngs):
                self._buf[k] = rng.random((NOISE_CHUNK, self.width))
            self._i = 0
        out = self._buf[:, self._i]
        self._i += 1
        return out


def _glorot(rng: np.random.Generator, shape: tuple[int, ...], fan_in: int,
            fan_out: int) -> np.ndarray:
    """Glorot-uniform (the authors' ``tf.glorot_uniform_initializer``), float32."""
    limit = math.sqrt(6.0 / (fan_in + fan_out))
    return rng.uniform(-limit, limit, size=shape).astype(np.float32)


# =============================================================================== networks
def _append_ones(x: torch.Tensor, dim: int) -> torch.Tensor:
    """``x`` with a constant-1 slice appended along ``dim`` (the bias input)."""
    shape = list(x.shape)
    shape[dim] = 1
    return torch.cat([x, torch.ones(shape, dtype=x.dtype, device=x.device)], dim=dim)


def _weights_with_bias(w: np.ndarray) -> np.ndarray:
    """(..., out, in) weights -> (..., out, in + 1) with a zero bias column appended.

    Layers whose input has a constant-1 row store ``[W | b]`` as one parameter, so
    the bias gradient comes out of the per-seed ``bmm``. A separately broadcast
    bias gets its gradient from a reduction over the batch whose summation order
    torch picks from the whole tensor's shape -- which includes the number of
    seeds -- and that broke bit-identity between a seed alone and in a block
    (found by ``test_seed_results_identical_alone_or_in_a_block``).
    """
    return np.concatenate([w, np.zeros(w.shape[:-1] + (1,), w.dtype)], axis=-1)


class MLPEnsemble:
    """Acrobot: M independent one-hidden-layer MLPs per seed (paper: "each component of
    the ensemble corresponds to a one-layer neural network").

    Parameters (P seeds, M members, D inputs, H hidden, A actions), weights in
    ``nn.Linear``'s (out, in) convention::

        l1 (P, M, H, D+1) = [W1 | b1]   w2 (P, M, A, H)   b2 (P, M, A)

    Compute: on CPU, forward passes without autograd and the training
    gradient come from the fused numba kernels of
    :mod:`obe.algorithms.deep_kernels` (2-3x faster per training step at
    P = 100, M = 10: ``benchmarks/deep_step.py``); :meth:`forward_bmm` is the torch path
    (CUDA, and autograd when a caller needs it).

    ``forward_bmm`` layout: activations are kept transposed, ``h^T`` (P, M*H, N), so layer 1
    is one ``bmm`` per seed over all its members at once (against the input
    with a constant-1 row, see :func:`_weights_with_bias`) and layer 2 one
    ``baddbmm`` per member without any copy; the ReLU is applied in place.
    (Measured here: ~3x faster than the (N, H) layout at P = 100, M = 10.)
    """

    def __init__(self, obs_dim: int, n_actions: int, n_members: int, hidden: int):
        self.D, self.A, self.M, self.H = obs_dim, n_actions, n_members, hidden
        self._grads = None  # loss_grad's output arrays, allocated on first use

    def init_params(self, rngs: list[np.random.Generator], qe_scale: float | None,
                    device: torch.device) -> dict[str, torch.Tensor]:
        """Glorot weights, zero biases; member 0's output weights times ``qe_scale`` (ODQN)."""
        D, A, M, H = self.D, self.A, self.M, self.H
        l1, w2 = [], []
        for rng in rngs:
            l1.append(_weights_with_bias(_glorot(rng, (M, H, D), D, H)))
            w2_k = _glorot(rng, (M, A, H), H, A)
            if qe_scale is not None:
                w2_k[0] *= np.float32(qe_scale)  # Q_E ~ 0 at init (section III.a)
            w2.append(w2_k)
        P = len(rngs)
        p = {"l1": np.stack(l1), "w2": np.stack(w2), "b2": np.zeros((P, M, A), np.float32)}
        return {k: torch.from_numpy(v).to(device) for k, v in p.items()}

    @staticmethod
    def uses_kernels(params: dict[str, torch.Tensor]) -> bool:
        """Whether the fused numba kernels (:mod:`obe.algorithms.deep_kernels`) compute this
        population: on CPU with the kernels' (inputs, actions) = Acrobot's (6, 3); otherwise
        the ``bmm`` path (:meth:`forward_bmm`)."""
        l1, w2 = params["l1"], params["w2"]
        return (l1.device.type == "cpu" and l1.shape[3] - 1 == deep_kernels.D
                and w2.shape[2] == deep_kernels.A)

    def forward(self, params: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """``obs`` (P, N, D) float32 -> Q (P, M, N, A).

        Without autograd on CPU: the fused kernel; otherwise :meth:`forward_bmm`
        (differentiable; the two agree to float32 rounding).
        """
        needs_grad = torch.is_grad_enabled() and any(p.requires_grad for p in params.values())
        if needs_grad or not self.uses_kernels(params):
            return self.forward_bmm(params, obs)
        l1, w2, b2 = (params[k].detach().numpy() for k in ("l1", "w2", "b2"))
        return torch.from_numpy(deep_kernels.mlp_forward(l1, w2, b2, obs.contiguous().numpy()))

    def loss_grad(self, params: dict[str, torch.Tensor], obs: torch.Tensor, action: torch.Tensor,
                  y: torch.Tensor, mask: torch.Tensor) -> dict[str, torch.Tensor]:
        """Gradients of the agents' loss ``sum_p sum_m mean_b mask (y - Q_m(obs_b, action_b))^2``
        by the fused CPU kernel (no autograd graph). ``obs`` (P, B, D), ``action`` (P, B),
        ``y`` and ``mask`` (P, M, B). The returned tensors are reused by the next call."""
        names = ("l1", "w2", "b2")
        arrays = [params[k].detach().numpy() for k in names]
        if self._grads is None or self._grads[0].shape != arrays[0].shape:
            self._grads = tuple(np.empty_like(a) for a in arrays)
        deep_kernels.mlp_loss_grad(*arrays, obs.contiguous().numpy(), action.numpy(),
                                   y.contiguous().numpy(), mask.contiguous().numpy(), self._grads)
        return {k: torch.from_numpy(g) for k, g in zip(names, self._grads)}

    def forward_bmm(self, params: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """The torch path: ``obs`` (P, N, D) float32 -> Q (P, M, N, A) (a transposed view)."""
        P, N, D = obs.shape
        M, H, A = self.M, self.H, self.A
        x_aug = _append_ones(obs, dim=2)  # (P, N, D+1)
        h_t = torch.bmm(params["l1"].view(P, M * H, D + 1), x_aug.transpose(1, 2)).relu_()
        q_t = torch.baddbmm(params["b2"].reshape(P * M, A, 1), params["w2"].reshape(P * M, A, H),
                            h_t.view(P * M, H, N))  # (P*M, A, N); h_t (P, M*H, N)
        return q_t.view(P, M, A, N).transpose(2, 3)


def taxi_images(model: TabularMDP) -> np.ndarray:
    """The observation image of every Taxi state: (S, 4, rows, cols) float32.

    Channels: 0 walls (``#`` cells), 1 the taxi's cell, 2 the cells of the
    passengers not yet collected, 3 the goal cell. Each state index
    ``cell + n_cells * flag_index`` of :func:`obe.environments.tabular.taxi`
    maps to exactly one image, so the network sees the same MDP as the
    tabular learners. (The wall channel is the same in every state; it lets a
    translation-equivariant convolution see the walls around the taxi.)
    """
    info = model.info
    grid, cells, passengers, flags = info["grid"], info["cells"], info["passengers"], info["flags"]
    n_rows, n_cols = len(grid), len(grid[0])
    n_cells = len(cells)
    if model.n_states != n_cells * len(flags):
        raise ValueError("taxi_images: model does not have the cell + n_cells * flag layout")
    img = np.zeros((model.n_states, 4, n_rows, n_cols), np.float32)
    walls = np.array([[ch == "#" for ch in row] for row in grid], np.float32)
    goal = np.array([[ch == "G" for ch in row] for row in grid], np.float32)
    for f_idx, f in enumerate(flags):
        for c_idx, (r, c) in enumerate(cells):
            s = c_idx + n_cells * f_idx
            img[s, 0] = walls
            img[s, 1, r, c] = 1.0
            for (pr, pc), got in zip(passengers, f):
                if not got:
                    img[s, 2, pr, pc] = 1.0
            img[s, 3] = goal
    return img


class ConvHeads:
    """Taxi: a shared convolutional layer with M heads (Osband et al. 2016 style; paper III.a).

    Torso: one 3x3 convolution (``channels`` filters, zero padding 1, stride
    ``stride``) + ReLU on the state image (:func:`taxi_images`), flattened to
    F = L * channels features (L output positions). Head m: Linear(F, H) +
    ReLU + Linear(H, A).

    The convolution is computed exactly but cheaply through linearity. Every
    state image is a fixed combination of J basis images, ``img(s) = sum_j
    phi[s, j] basis_j``: basis 0 is the part common to all states (walls, goal),
    the others are the unit images of the pixels that vary between states (the
    taxi's 33 cells, the 3 passenger cells), so J = 37 and ``phi`` (S, J) is a
    fixed 0/1 table. Hence ``conv(img(s)) = phi[s] @ U`` with ``U = conv(basis)``
    (J, F) computed once per forward from the weights (the bias rides on basis
    0, whose coefficient is always 1). A batch gathers J numbers per state
    instead of an im2col patch matrix (L x 37 numbers): measured ~20% of a
    Taxi training step. :class:`ReferenceConvHeads` uses ``nn.Conv2d`` on the
    images, and the tests check both agree.

    Parameters, weights in (out, in) convention, biases as a last input column
    (see :func:`_weights_with_bias`)::

        conv (P, C, K+1) = [Wc | bc]     l1 (P, M, H, F+1) = [W1 | b1]
        w2 (P, M, A, H)                  b2 (P, M, A)

    K = 4 * 9. Feature order: position-major, channel-minor (``conv(N, C, h, w)``
    permuted to ``(N, h, w, C)`` and flattened), as in :class:`ReferenceConvHeads`.
    Head activations are kept transposed as in :class:`MLPEnsemble`.
    """

    def __init__(self, images: np.ndarray, n_actions: int, n_members: int, hidden: int,
                 channels: int, stride: int, device: torch.device):
        img = np.ascontiguousarray(images, np.float32)  # (S, Cin, R, Cc)
        self.S, self.Cin, self.R, self.Cc = img.shape
        self.stride, self.C = int(stride), int(channels)
        flat = img.reshape(self.S, -1)  # (S, Q) pixels
        varying = np.flatnonzero((flat != flat[0]).any(axis=0))  # pixels that differ somewhere
        static = flat[0].copy()
        static[varying] = 0.0
        basis = np.zeros((1 + len(varying), flat.shape[1]), np.float32)  # (J, Q)
        basis[0] = static
        basis[np.arange(1, len(basis)), varying] = 1.0
        phi = np.concatenate([np.ones((self.S, 1), np.float32), flat[:, varying]], axis=1)  # (S, J)
        if not np.array_equal(phi @ basis, flat):
            raise ValueError("ConvHeads: state images are not sums of the basis images")
        basis_img = torch.from_numpy(basis.reshape(-1, self.Cin, self.R, self.Cc))
        patches = F.unfold(basis_img, kernel_size=3, padding=1, stride=self.stride)  # (J, K, L)
        self.K, self.L = patches.shape[1], patches.shape[2]
        self.J = basis.shape[0]
        bias_input = torch.zeros(self.J, self.L, 1)
        bias_input[0] = 1.0  # the constant-1 bias input, once per state (phi[:, 0] = 1)
        basis_patches = torch.cat([patches.transpose(1, 2), bias_input], dim=2)  # (J, L, K+1)
        self.basis_patches = basis_patches.reshape(self.J * self.L, self.K + 1).to(device)
        self.phi = torch.from_numpy(phi).to(device)  # (S, J)
        self.A, self.M, self.H = n_actions, n_members, hidden
        self.F = self.L * self.C

    def init_params(self, rngs: list[np.random.Generator], qe_scale: float | None,
                    device: torch.device) -> dict[str, torch.Tensor]:
        K, C, Fd, M, H, A = self.K, self.C, self.F, self.M, self.H, self.A
        conv, l1, w2 = [], [], []
        for rng in rngs:
            conv.append(_weights_with_bias(_glorot(rng, (C, K), K, 9 * C)))  # TF fans 9Cin, 9C
            l1.append(_weights_with_bias(_glorot(rng, (M, H, Fd), Fd, H)))
            w2_k = _glorot(rng, (M, A, H), H, A)
            if qe_scale is not None:
                w2_k[0] *= np.float32(qe_scale)  # Q_E ~ 0 at init (section III.a)
            w2.append(w2_k)
        P = len(rngs)
        p = {"conv": np.stack(conv), "l1": np.stack(l1), "w2": np.stack(w2),
             "b2": np.zeros((P, M, A), np.float32)}
        return {k: torch.from_numpy(v).to(device) for k, v in p.items()}

    def forward(self, params: dict[str, torch.Tensor], states: torch.Tensor) -> torch.Tensor:
        """``states`` (P, N) int64 state indices -> Q (P, M, N, A) (a transposed view)."""
        P, N = states.shape
        L, K, Fd, M, H, A = self.L, self.K, self.F, self.M, self.H, self.A
        J = self.J
        basis = self.basis_patches.expand(P, J * L, K + 1)  # (P, J*L, K+1), shared
        u = torch.bmm(basis, params["conv"].transpose(1, 2)).view(P, J, Fd)  # (P, J, F) conv(basis)
        coef = torch.index_select(self.phi, 0, states.reshape(-1)).view(P, N, J)  # (P, N, J)
        feat = torch.bmm(coef, u).relu_()  # (P, N, F) = relu(conv(img(s)))
        feat_aug = _append_ones(feat.view(P, N, Fd).transpose(1, 2), dim=1)  # (P, F+1, N)
        h_t = torch.bmm(params["l1"].view(P, M * H, Fd + 1), feat_aug).relu_()  # (P, M*H, N)
        q_t = torch.baddbmm(params["b2"].reshape(P * M, A, 1), params["w2"].reshape(P * M, A, H),
                            h_t.view(P * M, H, N))  # (P*M, A, N)
        return q_t.view(P, M, A, N).transpose(2, 3)

    def forward_all(self, params: dict[str, torch.Tensor]) -> torch.Tensor:
        """Q of every state: (P, M, S, A)."""
        P = params["conv"].shape[0]
        states = torch.arange(self.S, device=self.phi.device).expand(P, self.S)
        return self.forward(params, states)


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


# =============================================================================== optimiser
#: Added to Adam's second moment before the square root (see PopulationAdam.step).
SQRT_FLOOR = 1e-30


class PopulationAdam:
    """Adam (Kingma & Ba 2015; torch.optim.Adam's update order) built from IEEE-exact ops.

    Adam is elementwise, so one step over the stacked population parameters
    updates each seed from its own gradients only. We do not use
    ``torch.optim.Adam`` because its fused and foreach CPU kernels process the
    SIMD body of a tensor with fused multiply-adds and the tail without, so an
    element's rounding depends on its offset in the tensor -- i.e. on where the
    seed sits in the block (measured: 1 in 20 random 3x33 tensors differs
    after 30 fused steps). Here every operation is a single ``mul``, ``add``,
    ``div`` or ``sqrt``, each correctly rounded in both paths. On CPU the step
    is one numba pass (:func:`obe.algorithms.deep_kernels.adam_update`, no
    FMA contraction); elsewhere the torch ops below.
    """

    def __init__(self, params: list[torch.Tensor], lr: float, eps: float,
                 betas: tuple[float, float] = (0.9, 0.999)):
        self.params, self.lr, self.eps = list(params), float(lr), float(eps)
        self.beta1, self.beta2 = (float(b) for b in betas)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self._buf = [torch.empty_like(p) for p in self.params]  # scratch, no allocation per step
        self.t = 0

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        self.t += 1
        b1, b2 = self.beta1, self.beta2
        step_size = self.lr / (1.0 - b1 ** self.t)
        bias_correction2_sqrt = math.sqrt(1.0 - b2 ** self.t)
        for p, m, v, buf in zip(self.params, self.exp_avg, self.exp_avg_sq, self._buf):
            g = p.grad
            if p.device.type == "cpu":  # the same update in one fused pass
                deep_kernels.adam_update(
                    p.detach().view(-1).numpy(), g.contiguous().view(-1).numpy(),
                    m.view(-1).numpy(), v.view(-1).numpy(), beta1=b1, beta2=b2,
                    floor=SQRT_FLOOR, bias_correction2_sqrt=bias_correction2_sqrt,
                    eps=self.eps, step_size=step_size)
                continue
            m.mul_(b1).add_(torch.mul(g, 1.0 - b1, out=buf))  # m = b1 m + (1 - b1) g
            v.mul_(b2).add_(torch.mul(g, g, out=buf).mul_(1.0 - b2))  # v = b2 v + (1 - b2) g^2
            # + SQRT_FLOOR: torch's CPU sqrt is ~10x slower on exact zeros (parameters that
            # never got a gradient); 1e-30 moves sqrt(v) by < 1e-15, far below eps
            denom = torch.add(v, SQRT_FLOOR, out=buf).sqrt_().div_(bias_correction2_sqrt)
            denom.add_(self.eps)
            p.sub_(torch.div(m, denom, out=buf).mul_(step_size))  # p -= step * m / denom


# =============================================================================== replay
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
        rows = torch.gather(self.data, 1, idx.unsqueeze(-1).expand(-1, -1, self.width))  # (P, B, W)
        D = self.D
        obs, next_obs = rows[..., :D], rows[..., D:2 * D]
        if self.obs_dtype != torch.float32:  # state indices: (P, B)
            obs, next_obs = obs[..., 0].to(self.obs_dtype), next_obs[..., 0].to(self.obs_dtype)
        return Batch(obs, rows[..., 2 * D].long(), rows[..., 2 * D + 1], next_obs,
                     rows[..., 2 * D + 2] > 0.5, rows[..., 2 * D + 3:].transpose(1, 2))


# =============================================================================== targets
def bootstrap_target(reward: torch.Tensor, q_next: torch.Tensor, terminated: torch.Tensor,
                     gamma: float) -> torch.Tensor:
    """BDQN target per member ``r + gamma max_a' Q_k^T(s', a')`` (L_B, section II.B.b).

    ``reward`` (P, B), ``q_next`` (P, K, B, A) target-network values at s',
    ``terminated`` (P, B) -> (P, K, B); no bootstrap from absorbing s'.
    """
    v_next = q_next.amax(dim=-1)  # (P, K, B)
    live = (~terminated).to(q_next.dtype).unsqueeze(1)  # (P, 1, B)
    return reward.unsqueeze(1) + gamma * live * v_next


def optimistic_qe_target(q_next: torch.Tensor, terminated: torch.Tensor, eta: torch.Tensor,
                         gamma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Q_E target of eq. 13 and the eq.-14 KL of its beliefs.

    ``q_next`` (P, M, B, A): target-network values at s', member 0 = Q_E^T,
    members 1..M-1 = the unbiased Q~_k^T (the paper's k = 2..M). ``eta`` (P,).

    With Q_k = Q~_k + Q_E (the decomposition of eqs. 9-11), the OBE value of
    member k at s' is ``V'_k = max_a' [Q~_k^T(s', a') + Q_E^T(s', a')]`` and

        target_E = (1/eta) log( (1/(M-1)) sum_{k=2..M} exp(eta gamma V'_k) )
                   - gamma (1/(M-1)) sum_{k=2..M} max_a' Q~_k^T(s', a'),

    i.e. Q_E = Q - Q~ with Q from the OBE (eq. 4) and Q~ from eq. 9, both
    averaged over the M-1 unbiased members. Erratum: eq. 13 prints ``/M``
    under sums of M-1 terms; with ``/M`` the first term is biased by
    ``-(1/eta) log(M/(M-1))`` and the second scaled by (M-1)/M, so Q_E would
    not vanish even for identical members. We use the mean over the M-1
    members, so that ``target_E = U(V') + gamma mean_k [V'_k - max_a' Q~_k^T(s', a')]``:
    the eq.-7 bonus of the optimistic values (>= 0) plus the discounted
    exploration value Q_E carries at s'; it is 0 when the members agree and
    Q_E^T = 0. A terminal s' has no future: target 0.

    Returns ``(target_E (P, B), kl (P, B))`` where ``kl = KL(b || u)`` of the
    beliefs ``b_k ∝ exp(eta gamma V'_k)`` (eq. 3, left side of eq. 14).
    """
    q_tilde = q_next[:, 1:]  # (P, M-1, B, A)
    q_e = q_next[:, :1]  # (P, 1, B, A)
    x_opt = gamma * (q_tilde + q_e).amax(dim=-1)  # (P, M-1, B)  gamma V'_k
    x_unb = gamma * q_tilde.amax(dim=-1)  # (P, M-1, B)   gamma max_a' Q~_k^T
    eta_b = eta.to(q_next.dtype).view(-1, 1, 1)  # (P, 1, 1)
    lme = torch_ops.log_mean_exp(x_opt, eta_b, dim=1)  # (P, B)  eq. 4 / 13
    live = (~terminated).to(q_next.dtype)  # (P, B)
    target = live * (lme - x_unb.mean(dim=1))  # (P, B)  eq. 13 (erratum: mean over M-1)
    kl = torch_ops.kl_to_uniform(torch_ops.beliefs(x_opt, eta_b, dim=1), dim=1)  # (P, B) eq. 14
    return target, live * kl


def eta_update(eta: torch.Tensor, rho: torch.Tensor, eta_min: float,
               eta_max: float) -> torch.Tensor:
    """Eq. 15: ``eta <- eta / (0.5 + 10 rho)``, clipped to [eta_min, eta_max].

    rho = 0 doubles eta, rho = 0.05 keeps it, rho = 1 divides it by 10.5. The
    clip is ours: it only keeps ``eta * gamma * Q`` inside float32 range.
    """
    return torch.clamp(eta / (0.5 + 10.0 * rho), eta_min, eta_max)


# =============================================================================== evaluation
#: Vote totals within this of the best count as tied (as the tabular greedy_policy).
VOTE_TIE_TOL = 1e-9


def vote_counts(q: torch.Tensor) -> torch.Tensor:
    """Majority-vote totals (P, N, A) of ``q`` (P, M, N, A): each member gives one vote,
    split equally among its maximising actions (as ``obe.algorithms.tabular.greedy_policy``)."""
    best = (q == q.amax(dim=-1, keepdim=True)).to(torch.float64)  # (P, M, N, A)
    return (best / best.sum(dim=-1, keepdim=True)).sum(dim=1)  # (P, N, A)


def _top_actions(q: torch.Tensor) -> torch.Tensor:
    votes = vote_counts(q)
    return votes >= votes.amax(dim=-1, keepdim=True) - VOTE_TIE_TOL  # (P, N, A) bool


def vote_policy(q: torch.Tensor) -> torch.Tensor:
    """Stochastic vote policy (P, N, A): uniform over the actions with the most votes."""
    top = _top_actions(q).to(torch.float64)
    return top / top.sum(dim=-1, keepdim=True)


def vote_actions(q: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Sample the vote policy: ``u`` (P, N) uniforms pick among the top-voted actions."""
    top = _top_actions(q)  # (P, N, A)
    n_top = top.sum(dim=-1)  # (P, N)
    pick = torch.minimum((u * n_top).long(), n_top - 1)  # (P, N) index among the top actions
    rank = torch.cumsum(top.long(), dim=-1) - 1  # (P, N, A)
    return (top & (rank == pick.unsqueeze(-1))).long().argmax(dim=-1)


def finite_horizon_return(model: TabularMDP, policy: np.ndarray) -> np.ndarray:
    """Exact expected undiscounted return of ``policy`` (P, S, A) over ``model.horizon``
    steps from ``model.start``:
    V_0 = 0, V_t = sum_a pi sum_k p [r + (1 - terminal(s')) V_{t-1}(s')].
    Returns (P,). Same definition as the tabular learners' eval_return.
    """
    pi = np.asarray(policy, np.float64)
    ns, pr, rw = model.next_state, model.prob, model.reward  # (S, A, K)
    live = (~model.terminal).astype(np.float64)[ns]  # (S, A, K)
    r_sa = (pr * rw).sum(-1)  # (S, A)
    v = np.zeros((pi.shape[0], model.n_states))  # (P, S)
    for _ in range(model.horizon):
        q = r_sa[None] + (pr[None] * live[None] * v[:, ns]).sum(-1)  # (P, S, A)
        v = (pi * q).sum(-1)
    return v @ model.start


# =============================================================================== agents
class PopulationAgent:
    """Common machinery of the three algorithms for a block of P seeds.

    ``net`` is an :class:`MLPEnsemble` or :class:`ConvHeads` with ``M`` members;
    observations are (P, D) float32 arrays (Acrobot) or (P,) state indices
    (Taxi). Subclasses define :meth:`targets` and :meth:`behaviour_action`.
    """

    name = "base"
    #: members used by evaluation's majority vote (slice over the member axis)
    eval_members = slice(None)
    #: ODQN: member 0 is Q_E (small output init, no bootstrap mask)
    has_qe = False

    def __init__(self, net, hyper: DeepHyper, streams: list[dict[str, np.random.Generator]],
                 obs_shape: tuple[int, ...], obs_dtype, device: torch.device):
        self.net, self.hp, self.device = net, hyper, device
        self.P = len(streams)
        self.M = net.M
        self.params = net.init_params([s["init"] for s in streams],
                                      hyper.qe_init_scale if self.has_qe else None, device)
        for p in self.params.values():
            p.requires_grad_(True)
        self.target = {k: v.detach().clone() for k, v in self.params.items()}
        self.target_table = None
        self._refresh_target_table()
        self.opt = PopulationAdam(list(self.params.values()), lr=hyper.lr, eps=hyper.adam_eps)
        self.replay = PopulationReplay(self.P, hyper.replay_capacity, int(np.prod(obs_shape)),
                                       obs_dtype, self.M, device)
        self.replay_noise = UniformStream([s["replay"] for s in streams], hyper.batch_size)
        self.mask_noise = UniformStream([s["mask"] for s in streams], self.M)
        # explore: [epsilon coin, random action, member draw, psi coin] each step
        self.explore_noise = UniformStream([s["explore"] for s in streams], 4)
        self.member = torch.zeros(self.P, dtype=torch.int64, device=device)  # (P,) followed member
        self.psi = torch.zeros(self.P, dtype=torch.float32, device=device)  # (P,) ODQN optimism
        self.new_episode = np.ones(self.P, dtype=bool)
        self.n_updates = 0
        self.t = 0

    # -------------------------------------------------------------- helpers
    def _obs_tensor(self, obs: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(obs, device=self.device)

    def q_values(self, params, obs: torch.Tensor) -> torch.Tensor:
        """(P, N, ...) observations -> (P, M, N, A)."""
        return self.net.forward(params, obs)

    def _target_q_next(self, batch: Batch) -> torch.Tensor:
        """Target-network Q at s' (P, M, B, A).

        With finitely many states (Taxi) the target network's Q of every state
        is tabulated at each target update (:meth:`_refresh_target_table`) and
        looked up; otherwise it is evaluated on the batch.
        """
        if self.target_table is None:
            return self.net.forward(self.target, batch.next_obs)
        P, B = batch.next_obs.shape
        idx = batch.next_obs.unsqueeze(-1).expand(P, B, self.target_table.shape[-1])
        q = torch.gather(self.target_table, 1, idx)  # (P, B, M*A)
        return q.view(P, B, self.M, -1).permute(0, 2, 1, 3)  # (P, M, B, A)

    @torch.no_grad()
    def _refresh_target_table(self) -> None:
        if hasattr(self.net, "forward_all"):
            q = self.net.forward_all(self.target)  # (P, M, S, A)
            self.target_table = q.permute(0, 2, 1, 3).reshape(self.P, q.shape[2], -1)  # (P, S, M*A)

    # -------------------------------------------------------------- acting
    def start_episodes(self, u_member: np.ndarray, u_psi: np.ndarray) -> None:
        """Draw the followed member (and psi) for seeds starting an episode. BDQN: U{0..M-1}."""
        new = torch.from_numpy(self.new_episode).to(self.device)
        draw = torch.from_numpy(np.minimum((u_member * self.M).astype(np.int64), self.M - 1))
        self.member = torch.where(new, draw.to(self.device), self.member)

    def behaviour_action(self, q: torch.Tensor, u: np.ndarray) -> torch.Tensor:
        """Greedy action of each seed's followed member; ``q`` (P, M, A) -> (P,)."""
        rows = torch.arange(self.P, device=self.device)
        return q[rows, self.member].argmax(dim=-1)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """(P,) actions for the current observations; uniform-random while filling the replay."""
        u = self.explore_noise.next()  # (P, 4)
        self.start_episodes(u[:, 2], u[:, 3])
        self.new_episode[:] = False
        if self.t < self.hp.initial_replay:
            return np.minimum((u[:, 1] * self.net.A).astype(np.int64), self.net.A - 1)
        q = self.q_values(self.params, self._obs_tensor(obs).unsqueeze(1))  # (P, M, 1, A)
        q = q[:, :, 0].contiguous()  # (P, M, A)
        return self.behaviour_action(q, u).cpu().numpy()

    # -------------------------------------------------------------- learning
    def observe(self, obs, action, reward, next_obs, terminated, episode_end) -> None:
        """Store one transition per seed (with fresh bootstrap masks) and learn one step."""
        u = self.mask_noise.next()  # (P, M)
        if self.hp.bootstrap:
            mask = (u < self.hp.mask_prob).astype(np.float32)
        else:
            mask = np.ones_like(u, dtype=np.float32)
        if self.has_qe:
            mask[:, 0] = 1.0  # Q_E sees every sample (eq. 13 has no mask)
        self.replay.add(obs, action, reward, next_obs, terminated, mask)
        self.new_episode |= np.asarray(episode_end, bool)
        self.t += 1
        if self.replay.size >= self.hp.initial_replay:
            self.train_step()

    def targets(self, batch: Batch, q_next: torch.Tensor) -> torch.Tensor:
        """Regression targets (P, M, B) for every member: L_B."""
        return bootstrap_target(batch.reward, q_next, batch.terminated, self.hp.gamma)

    def train_step(self) -> None:
        """One Adam step on the population loss sum_seeds sum_k mean_b m (y - Q_k(s, a))^2."""
        batch = self.replay.sample(self.replay_noise.next())
        with torch.no_grad():
            y = self.targets(batch, self._target_q_next(batch))  # (P, M, B)
        if hasattr(self.net, "loss_grad") and self.net.uses_kernels(self.params):
            grads = self.net.loss_grad(self.params, batch.obs, batch.action, y, batch.mask)
            for k, p in self.params.items():
                p.grad = grads[k]
        else:
            q = self.q_values(self.params, batch.obs)  # (P, M, B, A)
            idx = batch.action.unsqueeze(1).unsqueeze(-1).expand(-1, self.M, -1, 1)  # (P, M, B, 1)
            q_sa = torch.gather(q, 3, idx).squeeze(-1)  # (P, M, B)
            loss = (batch.mask * (y - q_sa) ** 2).mean(dim=2).sum()  # sum over seeds, members
            self.opt.zero_grad()
            loss.backward()
        self.opt.step()
        self.n_updates += 1
        if self.n_updates % self.hp.target_update == 0:
            self.end_period()

    def end_period(self) -> None:
        """Every C updates: copy the online weights into the target network."""
        with torch.no_grad():
            for k, v in self.params.items():
                self.target[k].copy_(v)
        self._refresh_target_table()

    # -------------------------------------------------------------- evaluation
    @torch.no_grad()
    def eval_q(self, obs: torch.Tensor) -> torch.Tensor:
        """Q of the voting members: (P, N, ...) -> (P, M_eval, N, A)."""
        return self.q_values(self.params, obs)[:, self.eval_members].contiguous()


class BDQN(PopulationAgent):
    """Bootstrapped DQN (Osband et al. 2016): the base machinery as is."""

    name = "bdqn"


class DQN(PopulationAgent):
    """DQN: one member, epsilon-greedy with linear decay, target network."""

    name = "dqn"

    def __init__(self, net, hyper, *args, **kwargs):
        if net.M != 1:
            raise ValueError(f"dqn needs n_members = 1, got {net.M}")
        super().__init__(net, hyper, *args, **kwargs)

    def epsilon(self) -> float:
        """Linear from eps_start to eps_end over eps_decay_fraction * n_steps steps."""
        frac = min(1.0, self.t / (self.hp.eps_decay_fraction * self.hp.n_steps))
        return self.hp.eps_start + frac * (self.hp.eps_end - self.hp.eps_start)

    def behaviour_action(self, q, u):
        greedy = q[:, 0].argmax(dim=-1)  # (P,)
        rand = torch.from_numpy(np.minimum((u[:, 1] * self.net.A).astype(np.int64), self.net.A - 1))
        explore = torch.from_numpy(u[:, 0] < self.epsilon())
        return torch.where(explore.to(q.device), rand.to(q.device), greedy)


class ODQN(PopulationAgent):
    """Optimistic DQN (Algorithm 1): member 0 = Q_E, members 1..M-1 = BDQN members."""

    name = "odqn"
    eval_members = slice(1, None)
    has_qe = True

    def __init__(self, net, hyper, *args, **kwargs):
        if net.M < 3:
            raise ValueError(f"odqn needs n_members >= 3 (Q_E + at least 2 unbiased), got {net.M}")
        super().__init__(net, hyper, *args, **kwargs)
        self.eta = torch.full((self.P,), hyper.eta_init, dtype=torch.float64, device=self.device)
        self.violations = torch.zeros(self.P, dtype=torch.float64, device=self.device)  # V
        self.n_constraints = 0  # samples seen this period (the same for every seed)

    def start_episodes(self, u_member, u_psi):
        """i ~ U{2..M} (indices 1..M-1) and psi = 1 w.p. chi (Algorithm 1)."""
        new = torch.from_numpy(self.new_episode).to(self.device)
        K = self.M - 1
        draw = 1 + torch.from_numpy(np.minimum((u_member * K).astype(np.int64), K - 1))
        self.member = torch.where(new, draw.to(self.device), self.member)
        psi = torch.from_numpy((u_psi < self.hp.chi).astype(np.float32)).to(self.device)
        self.psi = torch.where(new, psi, self.psi)

    def behaviour_action(self, q, u):
        """argmax_a Q_i(s, a) + psi Q_1(s, a)."""
        rows = torch.arange(self.P, device=self.device)
        return (q[rows, self.member] + self.psi.unsqueeze(1) * q[:, 0]).argmax(dim=-1)

    def targets(self, batch, q_next):
        y = bootstrap_target(batch.reward, q_next, batch.terminated, self.hp.gamma)  # (P, M, B)
        y_e, kl = optimistic_qe_target(q_next, batch.terminated, self.eta, self.hp.gamma)
        self.violations += (kl > self.hp.iota_max).sum(dim=1).to(torch.float64)  # eq. 14
        self.n_constraints += kl.shape[1]
        return torch.cat([y_e.unsqueeze(1), y[:, 1:]], dim=1)

    def end_period(self):
        """Target update, then eq. 15 with rho = V / (C * batch_size) of this period."""
        super().end_period()
        rho = self.violations / self.n_constraints
        self.eta = eta_update(self.eta, rho, self.hp.eta_min, self.hp.eta_max)
        self.violations.zero_()
        self.n_constraints = 0


AGENTS = {"dqn": DQN, "bdqn": BDQN, "odqn": ODQN}


def make_agent(algo: str, net, hyper: DeepHyper, streams, obs_shape, obs_dtype,
               device: torch.device) -> PopulationAgent:
    if algo not in AGENTS:
        raise ValueError(f"unknown deep algorithm {algo!r}; known: {list(AGENTS)}")
    return AGENTS[algo](net, hyper, streams, obs_shape, obs_dtype, device)
