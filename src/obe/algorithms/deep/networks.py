"""The population networks: Acrobot's MLP ensemble; Taxi's state images, conv heads and one-hot heads."""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from . import kernels
from .conv_fused import conv_loss_grad
from .hyper import CONV_ENGINES
from ...environments.tabular import TabularMDP

__all__ = ["MLPEnsemble", "taxi_images", "ConvHeads", "OneHotHeads", "TAXI_NETWORKS",
           "CONV_ENGINES", "QE_TORSOS"]

#: Where :class:`ConvHeads` puts member 0 (ODQN's Q_E): on the shared torso ("shared", the
#: paper) or on a conv layer of its own ("own"; the run spec's ``qe_torso``, issue 23).
QE_TORSOS = ("shared", "own")


def _glorot(rng: np.random.Generator, shape: tuple[int, ...], fan_in: int,
            fan_out: int) -> np.ndarray:
    """Glorot-uniform (the authors' ``tf.glorot_uniform_initializer``), float32."""
    limit = math.sqrt(6.0 / (fan_in + fan_out))
    return rng.uniform(-limit, limit, size=shape).astype(np.float32)


def _append_ones(x: torch.Tensor, dim: int) -> torch.Tensor:
    """``x`` with a constant-1 slice appended along ``dim`` (the bias input)."""
    shape = list(x.shape)
    shape[dim] = 1
    return torch.cat([x, torch.ones(shape, dtype=x.dtype, device=x.device)], dim=dim)


def _output_layer(rng: np.random.Generator, M: int, A: int, H: int,
                  qe_scale: float | None) -> np.ndarray:
    """The members' output weights (M, A, H), Glorot; member 0's times ``qe_scale`` (ODQN's
    Q_E, "initialized to small values", section III.a)."""
    w2 = _glorot(rng, (M, A, H), H, A)
    if qe_scale is not None:
        w2[0] *= np.float32(qe_scale)
    return w2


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
    :mod:`obe.algorithms.deep.kernels` (2-3x faster per training step at
    P = 100, M = 10: ``benchmarks/deep_step.py``); :meth:`forward_bmm` is the torch path
    (CUDA, and autograd when a caller needs it).

    ``forward_bmm`` layout: activations are kept transposed, ``h^T`` (P, M*H, N), so layer 1
    is one ``bmm`` per seed over all its members at once (against the input
    with a constant-1 row, see :func:`_weights_with_bias`) and layer 2 one
    ``baddbmm`` per member without any copy; the ReLU is applied in place.
    (Measured here: ~3x faster than the (N, H) layout at P = 100, M = 10.)
    """

    def __init__(self, obs_dim: int, n_actions: int, n_members: int, hidden: int,
                 use_kernels: bool = True):
        self.D, self.A, self.M, self.H = obs_dim, n_actions, n_members, hidden
        self.use_kernels = bool(use_kernels)  # False: always the bmm path (benchmark baseline)
        self._grads = None  # loss_grad's output arrays, allocated on first use

    def init_params(self, rngs: list[np.random.Generator], qe_scale: float | None,
                    device: torch.device) -> dict[str, torch.Tensor]:
        """Glorot weights, zero biases; member 0's output weights times ``qe_scale`` (ODQN)."""
        D, A, M, H = self.D, self.A, self.M, self.H
        l1, w2 = [], []
        for rng in rngs:
            l1.append(_weights_with_bias(_glorot(rng, (M, H, D), D, H)))
            w2.append(_output_layer(rng, M, A, H, qe_scale))
        P = len(rngs)
        p = {"l1": np.stack(l1), "w2": np.stack(w2), "b2": np.zeros((P, M, A), np.float32)}
        return {k: torch.from_numpy(v).to(device) for k, v in p.items()}

    def uses_kernels(self, params: dict[str, torch.Tensor]) -> bool:
        """Whether the fused numba kernels (:mod:`obe.algorithms.deep.kernels`) compute this
        population: on CPU with the kernels' (inputs, actions) = Acrobot's (6, 3), unless
        ``use_kernels=False``; otherwise the ``bmm`` path (:meth:`forward_bmm`)."""
        l1, w2 = params["l1"], params["w2"]
        return (self.use_kernels and l1.device.type == "cpu" and l1.shape[3] - 1 == kernels.D
                and w2.shape[2] == kernels.A)

    def forward(self, params: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """``obs`` (P, N, D) float32 -> Q (P, M, N, A).

        Without autograd on CPU: the fused kernel; otherwise :meth:`forward_bmm`
        (differentiable; the two agree to float32 rounding).
        """
        needs_grad = torch.is_grad_enabled() and any(p.requires_grad for p in params.values())
        if needs_grad or not self.uses_kernels(params):
            return self.forward_bmm(params, obs)
        l1, w2, b2 = (params[k].detach().numpy() for k in ("l1", "w2", "b2"))
        return torch.from_numpy(kernels.mlp_forward(l1, w2, b2, obs.contiguous().numpy()))

    def loss_grad(self, params: dict[str, torch.Tensor], obs: torch.Tensor, action: torch.Tensor,
                  y: torch.Tensor, mask: torch.Tensor) -> dict[str, torch.Tensor]:
        """Gradients of the agents' loss ``sum_p sum_m mean_b mask (y - Q_m(obs_b, action_b))^2``
        by the fused CPU kernel (no autograd graph). ``obs`` (P, B, D), ``action`` (P, B),
        ``y`` and ``mask`` (P, M, B). The returned tensors are reused by the next call."""
        names = ("l1", "w2", "b2")
        arrays = [params[k].detach().numpy() for k in names]
        if self._grads is None or self._grads[0].shape != arrays[0].shape:
            self._grads = tuple(np.empty_like(a) for a in arrays)
        kernels.mlp_loss_grad(*arrays, obs.contiguous().numpy(), action.numpy(),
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
                 channels: int, stride: int, device: torch.device, engine: str = "autograd",
                 qe_torso: str = "shared"):
        if engine not in CONV_ENGINES:
            raise ValueError(f"ConvHeads: engine must be one of {list(CONV_ENGINES)}, "
                             f"got {engine!r}")
        if qe_torso not in QE_TORSOS:
            raise ValueError(f"ConvHeads: qe_torso must be one of {list(QE_TORSOS)}, "
                             f"got {qe_torso!r}")
        self.engine = engine  # "autograd": today's path; "fused": conv_fused.conv_loss_grad
        #: "shared": every member reads the one conv torso (the paper); "own" (issue 23, a deep
        #: reading): member 0 (ODQN's Q_E) reads a conv layer of its own, ``conv_e``, so its
        #: gradient never reaches the shared torso
        self.qe_torso = qe_torso
        self._grads = None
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
        conv_e = []
        for rng in rngs:
            conv.append(_weights_with_bias(_glorot(rng, (C, K), K, 9 * C)))  # TF fans 9Cin, 9C
            l1.append(_weights_with_bias(_glorot(rng, (M, H, Fd), Fd, H)))
            w2.append(_output_layer(rng, M, A, H, qe_scale))
            if self.qe_torso == "own":  # drawn after every other draw: those keep their bits
                conv_e.append(_weights_with_bias(_glorot(rng, (C, K), K, 9 * C)))
        P = len(rngs)
        p = {"conv": np.stack(conv), "l1": np.stack(l1), "w2": np.stack(w2),
             "b2": np.zeros((P, M, A), np.float32)}
        if conv_e:
            p["conv_e"] = np.stack(conv_e)
        return {k: torch.from_numpy(v).to(device) for k, v in p.items()}

    def _coef(self, states: torch.Tensor) -> torch.Tensor:
        """(P, N) state indices -> (P, N, J) their basis coefficients ``phi[s]``."""
        P, N = states.shape
        return torch.index_select(self.phi, 0, states.reshape(-1)).view(P, N, self.J)

    def _features(self, conv: torch.Tensor, coef: torch.Tensor) -> torch.Tensor:
        """(P, C, K+1) conv weights, (P, N, J) coefficients -> (P, F+1, N): relu(conv(img(s)))
        and the bias input 1, through ``conv(basis)`` (see the class docstring)."""
        P, N, J = coef.shape
        basis = self.basis_patches.expand(P, J * self.L, self.K + 1)  # (P, J*L, K+1), shared
        u = torch.bmm(basis, conv.transpose(1, 2)).view(P, J, self.F)  # (P, J, F) conv(basis)
        feat = torch.bmm(coef, u).relu_()  # (P, N, F)
        return _append_ones(feat.transpose(1, 2), dim=1)

    def forward(self, params: dict[str, torch.Tensor], states: torch.Tensor) -> torch.Tensor:
        """``states`` (P, N) int64 state indices -> Q (P, M, N, A) (a transposed view)."""
        P, N = states.shape
        Fd, M, H, A = self.F, self.M, self.H, self.A
        coef = self._coef(states)
        feat_aug = self._features(params["conv"], coef)  # (P, F+1, N)
        if self.qe_torso == "own":  # member 0 on conv_e, members 1.. on the shared conv
            l1 = params["l1"]
            h_e = torch.bmm(l1[:, 0], self._features(params["conv_e"], coef))  # (P, H, N)
            h_u = torch.bmm(l1[:, 1:].reshape(P, (M - 1) * H, Fd + 1), feat_aug)
            h_t = torch.cat([h_e, h_u], dim=1).relu_()  # (P, M*H, N)
        else:
            h_t = torch.bmm(params["l1"].view(P, M * H, Fd + 1), feat_aug).relu_()  # (P, M*H, N)
        q_t = torch.baddbmm(params["b2"].reshape(P * M, A, 1), params["w2"].reshape(P * M, A, H),
                            h_t.view(P * M, H, N))  # (P*M, A, N)
        return q_t.view(P, M, A, N).transpose(2, 3)

    def forward_members(self, params: dict[str, torch.Tensor], states: torch.Tensor,
                        members: torch.Tensor) -> torch.Tensor:
        """Q of some members only: ``states`` (P, N), ``members`` (P, K) -> (P, K, N, A).

        The heads of other members are not computed (acting needs one or two of the M): the
        same products as :meth:`forward` on the gathered heads, so the same values up to float
        summation order (engine "fused" acts with it, see :meth:`uses_kernels`).
        """
        P, N = states.shape
        K = members.shape[1]
        Fd, H, A = self.F, self.H, self.A
        coef = self._coef(states)
        feat_aug = self._features(params["conv"], coef)  # (P, F+1, N)
        rows = (torch.arange(P, device=members.device).unsqueeze(1) * self.M + members).view(-1)
        l1 = params["l1"].reshape(P * self.M, H * (Fd + 1)).index_select(0, rows)
        if self.qe_torso == "own":  # member 0 reads its own conv layer (issue 23)
            feat_e = self._features(params["conv_e"], coef)
            l1 = l1.view(P, K, H, Fd + 1)
            h_t = torch.cat([torch.bmm(l1[:, k], torch.where(
                (members[:, k] == 0).view(P, 1, 1), feat_e, feat_aug)) for k in range(K)],
                dim=1).relu_()  # (P, K*H, N)
        else:
            h_t = torch.bmm(l1.view(P, K * H, Fd + 1), feat_aug).relu_()  # (P, K*H, N)
        w2 = params["w2"].reshape(P * self.M, A * H).index_select(0, rows).view(P * K, A, H)
        b2 = params["b2"].reshape(P * self.M, A).index_select(0, rows).view(P * K, A, 1)
        q_t = torch.baddbmm(b2, w2, h_t.view(P * K, H, N))  # (P*K, A, N)
        return q_t.view(P, K, A, N).transpose(2, 3)

    def uses_kernels(self, params: dict[str, torch.Tensor]) -> bool:
        """Whether training takes :meth:`loss_grad` (engine "fused") instead of autograd, and
        acting :meth:`forward_members` instead of every member's :meth:`forward`."""
        return self.engine == "fused"

    def loss_grad(self, params: dict[str, torch.Tensor], states: torch.Tensor,
                  action: torch.Tensor, y: torch.Tensor,
                  mask: torch.Tensor) -> dict[str, torch.Tensor]:
        """The training gradient by :func:`obe.algorithms.deep.conv_fused.conv_loss_grad`
        (distinct states, hand-written backward). The returned tensors are reused."""
        if self._grads is None or self._grads["l1"].shape != params["l1"].shape:
            self._grads = {k: torch.empty_like(v) for k, v in params.items()}
        return conv_loss_grad(self, params, states, action, y, mask, out=self._grads)

    def forward_all(self, params: dict[str, torch.Tensor]) -> torch.Tensor:
        """Q of every state: (P, M, S, A)."""
        P = params["conv"].shape[0]
        states = torch.arange(self.S, device=self.phi.device).expand(P, self.S)
        return self.forward(params, states)


class OneHotHeads:
    """Taxi on a one-hot state input: M independent heads, each Linear(S, H) + ReLU +
    Linear(H, A), no shared layer (the authors' lab code also feeds Taxi a one-hot state;
    the reading ``deep.envs.taxi.network: onehot``, see config/config.yaml).

    A one-hot row times the first layer is a column lookup, ``h = relu(W1[:, s] + b1)``, so
    the first layer is stored state-major::

        emb (P, M, S+1, H): emb[..., s, :] = W1[:, s], emb[..., S, :] = b1
        w2 (P, M, A, H)     b2 (P, M, A)

    Initialisation: the draws of :class:`MLPEnsemble` with D = S inputs (Glorot weights in
    (out, in) order, then stored transposed; zero biases; Q_E's output layer scaled), so a
    seed starts from the same function as ``MLPEnsemble(S, A, M, H)`` on one-hot inputs.

    Compute: on CPU the fused numba kernels (:func:`kernels.onehot_forward`,
    :func:`kernels.onehot_loss_grad`: O(H A) per member and sample, masked-out samples skipped,
    and only the gradient rows of the batch's states written); ``use_kernels=False`` or a
    CUDA device: the torch path :meth:`forward_torch` with autograd (the benchmarks'
    baseline). The two agree to float32 rounding.
    """

    def __init__(self, n_states: int, n_actions: int, n_members: int, hidden: int,
                 use_kernels: bool = True):
        self.S, self.A, self.M, self.H = int(n_states), int(n_actions), int(n_members), int(hidden)
        self.use_kernels = bool(use_kernels)
        self._grads = None
        self._prev = None  # the states whose gradient rows the last loss_grad wrote

    def init_params(self, rngs: list[np.random.Generator], qe_scale: float | None,
                    device: torch.device) -> dict[str, torch.Tensor]:
        S, A, M, H = self.S, self.A, self.M, self.H
        emb, w2 = [], []
        for rng in rngs:
            w1 = _glorot(rng, (M, H, S), S, H)  # MLPEnsemble's draw order
            emb.append(np.concatenate([w1.transpose(0, 2, 1), np.zeros((M, 1, H), np.float32)],
                                      axis=1))
            w2.append(_output_layer(rng, M, A, H, qe_scale))
        P = len(rngs)
        p = {"emb": np.ascontiguousarray(np.stack(emb)), "w2": np.stack(w2),
             "b2": np.zeros((P, M, A), np.float32)}
        return {k: torch.from_numpy(v).to(device) for k, v in p.items()}

    def uses_kernels(self, params: dict[str, torch.Tensor]) -> bool:
        """The fused kernels compute this population: on CPU unless ``use_kernels=False``."""
        return self.use_kernels and params["emb"].device.type == "cpu"

    def forward(self, params: dict[str, torch.Tensor], states: torch.Tensor) -> torch.Tensor:
        """``states`` (P, N) int64 -> Q (P, M, N, A)."""
        needs_grad = torch.is_grad_enabled() and any(p.requires_grad for p in params.values())
        if needs_grad or not self.uses_kernels(params):
            return self.forward_torch(params, states)
        emb, w2, b2 = (params[k].detach().numpy() for k in ("emb", "w2", "b2"))
        return torch.from_numpy(kernels.onehot_forward(emb, w2, b2, states.contiguous().numpy()))

    def forward_torch(self, params: dict[str, torch.Tensor], states: torch.Tensor) -> torch.Tensor:
        """The torch path (differentiable): two gathers (state row, bias row), ReLU, one
        ``baddbmm`` for the output layer."""
        P, N = states.shape
        M, H, A, S = self.M, self.H, self.A, self.S
        emb = params["emb"]
        idx = states.view(P, 1, N, 1).expand(P, M, N, H)
        bias = torch.full_like(idx, S)
        h = (torch.gather(emb, 2, idx) + torch.gather(emb, 2, bias)).relu()  # (P, M, N, H)
        q_t = torch.baddbmm(params["b2"].reshape(P * M, A, 1), params["w2"].reshape(P * M, A, H),
                            h.view(P * M, N, H).transpose(1, 2))  # (P*M, A, N)
        return q_t.view(P, M, A, N).transpose(2, 3)

    def loss_grad(self, params: dict[str, torch.Tensor], states: torch.Tensor,
                  action: torch.Tensor, y: torch.Tensor, mask: torch.Tensor
                  ) -> dict[str, torch.Tensor]:
        """Gradients of ``sum_p sum_m mean_b mask (y - Q_m(s_b, a_b))^2`` by the fused kernel.
        The returned tensors are reused (and their rows cleared) by the next call."""
        names = ("emb", "w2", "b2")
        arrays = [params[k].detach().numpy() for k in names]
        if self._grads is None or self._grads[0].shape != arrays[0].shape:
            self._grads = tuple(np.zeros_like(a) for a in arrays)
            self._prev = np.zeros((arrays[0].shape[0], 0), np.int64)
        st = states.contiguous().numpy()
        kernels.onehot_loss_grad(*arrays, st, action.numpy(), y.contiguous().numpy(),
                                 mask.contiguous().numpy(), self._prev, self._grads)
        self._prev = st.copy()
        return {k: torch.from_numpy(g) for k, g in zip(names, self._grads)}

    def forward_all(self, params: dict[str, torch.Tensor]) -> torch.Tensor:
        """Q of every state: (P, M, S, A)."""
        P = params["emb"].shape[0]
        states = torch.arange(self.S, device=params["emb"].device).expand(P, self.S).contiguous()
        return self.forward(params, states)


#: The Taxi network readings (``deep.envs.taxi.network``).
TAXI_NETWORKS = ("conv", "onehot")
