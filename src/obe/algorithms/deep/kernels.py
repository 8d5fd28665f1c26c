"""Fused CPU kernels (numba): the Acrobot ensemble :class:`obe.algorithms.deep.MLPEnsemble`, the
one-hot Taxi heads :class:`obe.algorithms.deep.OneHotHeads` and the population's Adam step.

Why: at the paper's sizes (P = 100 seeds, M = 10 members, H = 32-64 hidden
units, batch B = 100, D = 6 inputs, A = 3 actions) torch's batched ``bmm``
formulation runs at ~15 GFLOP/s: the first layer has an inner dimension of 7,
so every ``bmm`` is dominated by writing its (P, M*H, B) output, and the
ReLU, its backward and the next layer each make one more pass over it
(measured: 32 ms per training step at H = 64). Here one (seed, member) is
computed at a time with its (H, B) activation tile in L1/L2:

* the first layer is one pass over the tile (the D-term dot product is
  unrolled, because D is a compile-time constant of the kernel, and the loop
  over samples is vectorised), the ReLU folded in;
* the gradient of the loss the agents minimise,

      L = sum_p sum_m (1/B) sum_b mask[p,m,b] (y[p,m,b] - Q_m(s_b, a_b))^2,

  is fused with a recomputed forward pass, one sample at a time (every loop runs
  over the H hidden units, vectorised; the gradients are accumulated in sample
  order in (D+1, H) and (A, H) tiles that stay in L1): only Q(s_b, a_b) is
  computed, since ``dL/dQ`` is one-hot in the action, and a masked-out sample
  is skipped, its gradient being exactly zero (with bootstrapping, 1/3 of the
  (member, sample) pairs). Measured against the earlier tile-over-samples
  version (reductions over the batch for every hidden unit): 1.5x faster
  without masks and 1.9x with p = 2/3 masks at P = 100, M = 10, H = 64.

Determinism: each seed is computed by the same loops over the same shapes
whatever the block size, so its results are bit-identical alone or in a block
(the ``prange`` over seeds writes disjoint slices; the thread count changes no
seed's arithmetic). ``fastmath`` is restricted to ``reassoc`` and ``contract``
(vectorised sums and FMAs; their order depends on the shapes only; NaN and inf
propagate as IEEE says). The summation order differs from the ``bmm`` path
(kept for CUDA devices), so the two paths agree to float32 rounding, not bit
for bit (``tests/test_deep.py`` checks both against autograd and per-seed
``nn.Module``s). The reassociated sums' lanes follow numba's target CPU, which
``obe.numba_target`` pins on every AVX-512 host (Intel or AMD alike give the
same bits); a CPU without AVX-512 compiles for its own target and may round
differently.
"""
from __future__ import annotations

import numba
import numpy as np
from numba import prange

__all__ = ["D", "A", "mlp_forward", "mlp_loss_grad", "onehot_forward", "onehot_loss_grad",
           "adam_update"]

#: LLVM fast-math flags: reassociation (vectorised reductions) and FMA contraction only.
_FASTMATH = {"reassoc", "contract"}


#: The shapes the kernels are compiled for (compile-time constants, so the D-term dot product
#: and the A-action loops unroll): Acrobot-v1's observation size and number of actions.
#: :meth:`obe.algorithms.deep.MLPEnsemble.uses_kernels` falls back to torch for other shapes.
D = 6
A = 3


@numba.njit(cache=True, fastmath=_FASTMATH)
def _hidden(w1, xt, h):
    """h (H, N) = relu(W1 x + b1) for one member: ``w1`` (H, D+1) = [W1 | b1], ``xt`` (D, N)."""
    H = w1.shape[0]
    N = xt.shape[1]
    for j in range(H):
        wj = w1[j]
        b = wj[D]
        for n in range(N):
            acc = b
            for d in range(D):
                acc += wj[d] * xt[d, n]
            h[j, n] = max(acc, np.float32(0.0))


@numba.njit(cache=True, fastmath=_FASTMATH)
def _output(w2, b2, h, q):
    """q (A, N) = W2 h + b2 for one member."""
    H, N = h.shape
    for a in range(A):
        for n in range(N):
            q[a, n] = b2[a]
        for j in range(H):
            w = w2[a, j]
            for n in range(N):
                q[a, n] += w * h[j, n]


@numba.njit(cache=True, fastmath=_FASTMATH)
def _member_q(w1, w2, b2, xt, h, q):
    """One member on one seed's batch: h = relu(W1 x + b1) (H, N), then q = W2 h + b2 (A, N)."""
    _hidden(w1, xt, h)
    _output(w2, b2, h, q)


@numba.njit(cache=True)
def _tiles(x_p, H):
    """One seed's scratch: its inputs transposed (D, N), the hidden tile (H, N), q (A, N)."""
    N = x_p.shape[0]
    return (np.ascontiguousarray(x_p.T), np.empty((H, N), np.float32),
            np.empty((A, N), np.float32))


@numba.njit(cache=True, fastmath=_FASTMATH, parallel=True)
def _forward(l1, w2, b2, x, out):
    P, M, H, _ = l1.shape
    N = x.shape[1]
    for p in prange(P):
        xt, h, q = _tiles(x[p], H)
        for m in range(M):
            _member_q(l1[p, m], w2[p, m], b2[p, m], xt, h, q)
            for n in range(N):
                for a in range(A):
                    out[p, m, n, a] = q[a, n]


@numba.njit(cache=True, fastmath=_FASTMATH, parallel=True)
def _loss_grad(l1, w2, b2, x, action, y, mask, scale, g_l1, g_w2, g_b2):
    # Sample-major: one sample at a time, every loop over the H hidden units (vectorised, no
    # tail for H a multiple of the SIMD width), the gradients accumulated in sample order in
    # (D+1, H) / (A, H) tiles that stay in L1. Only Q(s_n, a_n) is computed (the loss reads
    # no other action), and a masked-out sample is skipped: its gradient is exactly zero.
    P, M, H, _ = l1.shape
    N = x.shape[1]
    for p in prange(P):
        w1t = np.empty((D + 1, H), np.float32)  # [W1 | b1] transposed: row d = input d
        gw1t = np.empty((D + 1, H), np.float32)
        h = np.empty(H, np.float32)
        xn = np.empty(D, np.float32)
        for m in range(M):
            l1m, w2m = l1[p, m], w2[p, m]
            gw2, gb2 = g_w2[p, m], g_b2[p, m]
            for d in range(D + 1):
                for j in range(H):
                    w1t[d, j] = l1m[j, d]
                    gw1t[d, j] = 0.0
            gw2[:, :] = 0.0
            gb2[:] = 0.0
            for n in range(N):
                mk = mask[p, m, n]
                if mk == 0.0:
                    continue  # masked out: its gradient is exactly zero
                a = action[p, n]
                for d in range(D):
                    xn[d] = x[p, n, d]
                for j in range(H):
                    acc = w1t[D, j]
                    for d in range(D):
                        acc += xn[d] * w1t[d, j]
                    h[j] = max(acc, np.float32(0.0))
                q = np.float32(0.0)
                for j in range(H):
                    q += w2m[a, j] * h[j]
                q += b2[p, m, a]
                g = scale * mk * (q - y[p, m, n])  # dL/dQ(s_n, a_n)
                gb2[a] += g
                for j in range(H):
                    hj = h[j]
                    gw2[a, j] += g * hj
                    v = w2m[a, j] * g if hj > 0.0 else np.float32(0.0)  # dL/dpre-activation
                    for d in range(D):
                        gw1t[d, j] += xn[d] * v
                    gw1t[D, j] += v
            for j in range(H):
                for d in range(D + 1):
                    g_l1[p, m, j, d] = gw1t[d, j]


def _check_shape(d: int, a: int, d_x: int) -> None:
    if (d, a, d_x) != (D, A, D):
        raise ValueError(f"the deep kernels are compiled for {D} inputs and {A} actions; got "
                         f"weights for {d} inputs and {a} actions and {d_x}-dimensional "
                         "observations")


def _f32(a: np.ndarray, name: str) -> np.ndarray:
    if a.dtype != np.float32 or not a.flags.c_contiguous:
        raise TypeError(f"{name}: expected a C-contiguous float32 array, got {a.dtype} "
                        f"(contiguous: {a.flags.c_contiguous})")
    return a


def mlp_forward(l1: np.ndarray, w2: np.ndarray, b2: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Q of every member: ``l1`` (P, M, H, D+1) = [W1 | b1], ``w2`` (P, M, A, H), ``b2`` (P, M, A),
    ``x`` (P, N, D) -> (P, M, N, A) float32."""
    P, M, _, D1 = l1.shape
    out = np.empty((P, M, x.shape[1], w2.shape[2]), np.float32)
    _check_shape(D1 - 1, w2.shape[2], x.shape[2])
    _forward(_f32(l1, "l1"), _f32(w2, "w2"), _f32(b2, "b2"), _f32(x, "x"), out)
    return out


def mlp_loss_grad(l1, w2, b2, x, action, y, mask, grads) -> None:
    """Gradient of ``L = sum_p sum_m mean_b mask (y - Q_m(x_b, action_b))^2`` into ``grads``.

    ``x`` (P, B, D), ``action`` (P, B) int64, ``y`` and ``mask`` (P, M, B) float32;
    ``grads`` the preallocated (``g_l1``, ``g_w2``, ``g_b2``) float32 arrays shaped like
    the parameters (overwritten).
    """
    g_l1, g_w2, g_b2 = grads
    _check_shape(l1.shape[3] - 1, w2.shape[2], x.shape[2])
    scale = np.float32(2.0 / x.shape[1])
    _loss_grad(_f32(l1, "l1"), _f32(w2, "w2"), _f32(b2, "b2"), _f32(x, "x"),
               np.ascontiguousarray(action, np.int64), _f32(y, "y"), _f32(mask, "mask"), scale,
               _f32(g_l1, "g_l1"), _f32(g_w2, "g_w2"), _f32(g_b2, "g_b2"))



# =============================================================================== one-hot heads
# OneHotHeads (Taxi on a one-hot state input): member m of seed p is Linear(S, H) + ReLU +
# Linear(H, A). Its first layer on a one-hot input is a row lookup, so the parameters are
# stored state-major, ``emb`` (P, M, S+1, H): row s = the hidden pre-activation contribution
# W1[:, s] of state s, row S = the bias b1. A sample costs O(H * A) instead of O(H * S).
# Every sum over samples is accumulated in sample order (vectorised over the hidden units),
# and the only sums over hidden units are the A-action output dots, whose order depends on H
# alone: a seed's results do not depend on the block it runs in.


@numba.njit(cache=True, fastmath=_FASTMATH)
def _onehot_hidden(emb_m, s, h):
    """h (H,) = relu(W1[:, s] + b1) for one member and one state."""
    S = emb_m.shape[0] - 1
    row, bias = emb_m[s], emb_m[S]
    for j in range(h.shape[0]):
        h[j] = max(row[j] + bias[j], np.float32(0.0))


@numba.njit(cache=True, fastmath=_FASTMATH, parallel=True)
def _onehot_forward(emb, w2, b2, states, out):
    P, M, _, H = emb.shape
    N = states.shape[1]
    n_act = w2.shape[2]
    for p in prange(P):
        h = np.empty(H, np.float32)
        for m in range(M):
            for n in range(N):
                _onehot_hidden(emb[p, m], states[p, n], h)
                for a in range(n_act):
                    acc = np.float32(0.0)
                    for j in range(H):
                        acc += w2[p, m, a, j] * h[j]
                    out[p, m, n, a] = acc + b2[p, m, a]


@numba.njit(cache=True, fastmath=_FASTMATH, parallel=True)
def _onehot_loss_grad(emb, w2, b2, states, action, y, mask, scale, prev_states, g_emb, g_w2,
                      g_b2):
    P, M, S1, H = emb.shape
    N = states.shape[1]
    n_act = w2.shape[2]
    for p in prange(P):
        h = np.empty(H, np.float32)
        for m in range(M):
            ge = g_emb[p, m]
            # g_emb is kept all-zero between calls except the rows the last call wrote
            for n in range(prev_states.shape[1]):
                ge[prev_states[p, n]] = 0.0
            ge[S1 - 1] = 0.0
            g_w2[p, m] = 0.0
            g_b2[p, m] = 0.0
            for n in range(N):
                if mask[p, m, n] == 0.0:
                    continue  # masked out: its gradient is exactly zero
                s, a = states[p, n], action[p, n]
                _onehot_hidden(emb[p, m], s, h)
                q = np.float32(0.0)
                for j in range(H):
                    q += w2[p, m, a, j] * h[j]
                q += b2[p, m, a]
                g = scale * mask[p, m, n] * (q - y[p, m, n])  # dL/dQ(s_n, a_n)
                g_b2[p, m, a] += g
                for j in range(H):
                    g_w2[p, m, a, j] += g * h[j]
                    dh = w2[p, m, a, j] * g if h[j] > 0.0 else np.float32(0.0)  # ReLU'
                    ge[s, j] += dh
                    ge[S1 - 1, j] += dh


def onehot_forward(emb: np.ndarray, w2: np.ndarray, b2: np.ndarray,
                   states: np.ndarray) -> np.ndarray:
    """Q of every member: ``emb`` (P, M, S+1, H), ``w2`` (P, M, A, H), ``b2`` (P, M, A),
    ``states`` (P, N) int64 -> (P, M, N, A) float32."""
    P, M = emb.shape[:2]
    out = np.empty((P, M, states.shape[1], w2.shape[2]), np.float32)
    _onehot_forward(_f32(emb, "emb"), _f32(w2, "w2"), _f32(b2, "b2"),
                    np.ascontiguousarray(states, np.int64), out)
    return out


def onehot_loss_grad(emb, w2, b2, states, action, y, mask, prev_states, grads) -> None:
    """Gradient of ``L = sum_p sum_m mean_b mask (y - Q_m(s_b, action_b))^2`` into ``grads``.

    ``grads`` = (``g_emb``, ``g_w2``, ``g_b2``) shaped like the parameters, where ``g_emb``
    must be all zero except the rows of ``prev_states`` (P, N') and the bias row: the rows
    the previous call wrote (a fresh zero array and an empty (P, 0) ``prev_states`` at
    first). Only those rows are cleared, instead of the whole (P, M, S+1, H) array.
    """
    g_emb, g_w2, g_b2 = grads
    scale = np.float32(2.0 / states.shape[1])
    _onehot_loss_grad(_f32(emb, "emb"), _f32(w2, "w2"), _f32(b2, "b2"),
                      np.ascontiguousarray(states, np.int64),
                      np.ascontiguousarray(action, np.int64), _f32(y, "y"), _f32(mask, "mask"),
                      scale, np.ascontiguousarray(prev_states, np.int64), _f32(g_emb, "g_emb"),
                      _f32(g_w2, "g_w2"), _f32(g_b2, "g_b2"))


# =============================================================================== Adam
@numba.njit(cache=True, error_model="numpy")
def _adam(p, g, m, v, b1, c1, b2, c2, floor, bc2_sqrt, eps, step_size):  # pragma: no cover
    # No fastmath: each operation is one correctly rounded float32 mul, add, div or sqrt (no
    # FMA contraction), so an element's result does not depend on whether it falls in the
    # vectorised body or the scalar tail, i.e. on where its seed sits in the block.
    # error_model="numpy": no ZeroDivisionError branch, so the loop vectorises.
    for i in range(p.shape[0]):
        gi = g[i]
        mi = m[i] * b1 + gi * c1
        vi = v[i] * b2 + (gi * gi) * c2
        m[i] = mi
        v[i] = vi
        p[i] = p[i] - (mi / (np.sqrt(vi + floor) / bc2_sqrt + eps)) * step_size


def adam_update(p: np.ndarray, g: np.ndarray, m: np.ndarray, v: np.ndarray, *, beta1: float,
                beta2: float, floor: float, bias_correction2_sqrt: float, eps: float,
                step_size: float) -> None:
    """One in-place Adam step on flat float32 arrays in a single pass (torch's op-by-op
    version makes ~13 passes over the population's parameters; measured 2.3 ms against
    6.5 ms for 3.1 M parameters). Scalars are rounded to float32 first."""
    f = np.float32
    _adam(_f32(p, "p"), _f32(g, "g"), _f32(m, "m"), _f32(v, "v"), f(beta1), f(1.0 - beta1),
          f(beta2), f(1.0 - beta2), f(floor), f(bias_correction2_sqrt), f(eps), f(step_size))
