"""The conv heads' training gradient without autograd: deduplicated states, a hand-written
backward (issue 22, item 1). Opt-in: :class:`obe.algorithms.deep.ConvHeads` with
``engine="fused"`` (the run spec's ``conv_engine``, see config/config.yaml); the default
``"autograd"`` is the path every committed table was made with.

Why it is faster (same loss, same targets, every member on its own mask)
-----------------------------------------------------------------------
The loss the agents minimise is ``L = sum_p sum_m (1/B) sum_b mask[p,m,b] (y[p,m,b] -
Q_m(s_b, a_b))^2``. On Taxi a seed's features and hidden activations are functions of the
*state* alone, and a mini-batch of B = 100 samples from a replay of 5,000 holds each state
several times (the agents do not spread over Taxi's 264 states). So for each seed

* the forward pass runs on the U <= B distinct states of its batch (``torch.unique``),
* ``dL/dQ_m(s_b, a_b) = (2/B) mask (Q - y)`` is summed per (member, action, distinct state)
  (``index_add_`` in sample order; a masked-out sample adds an exact 0), and
* the backward is written out: ``dW2 = G h^T``, ``db2 = sum_u G``, ``dh = W2^T G`` times
  ReLU', ``dW1 = dh [feat; 1]^T``, ``dfeat = W1^T dh`` times ReLU', then the conv gradient
  through the fixed basis (``u = conv(basis)``, :class:`ConvHeads`) by two small matmuls.

The three (M*H) x (F+1) x U matmuls of autograd's (forward, dW1, dfeat) become the same three
at U columns instead of B, and autograd's graph, its ReLU backward passes over (M*H, B) and
the full (M, A, B) output backward go. Summation order differs from the autograd path (sums
per distinct state first), so the two agree to float32 rounding, not bit for bit
(``tests/algorithms/test_conv_fused.py``).

Layout (the second version, issue 22): the distinct states of every seed of the block sit in
one sorted list (``torch.unique`` of ``p * S + s``: seed-major, seed p's U_p states in a row),
and every buffer (features, hidden units, Q, their gradients) holds seed p's block at the rows
of its states. What needs a seed's own weights is a product per seed (eight: the features, the
hidden units, Q, dW2, dh, dW1, dfeat, du); everything elementwise or scattered (the ReLUs and
their backward passes, the loss gradient, the ``index_add_`` sums, the bias gradients) runs
once over the block. Measured on 50 seeds this cut the Python-level torch calls per seed from
~35 to ~15 (docs/deep_speed.md).

Batch invariance and determinism: every per-seed matmul has shapes that depend on that seed's
batch only (U_p is its own count of distinct states), the block-wide operations are elementwise
(each value from its own inputs) or ``index_add_`` (CPU: a serial loop in index order, so each
sum adds its own seed's terms in sample order), and the batched ``bmm`` calls (``conv(basis)``
and the conv weight gradient) have per-seed matrices of the same shape for any block size (as
in the autograd path). ``torch.unique`` sorts, so the same seed gives the same bits.
"""
from __future__ import annotations

from typing import NamedTuple

import torch

__all__ = ["conv_loss_grad"]

#: ReLU's backward, autograd's own kernel: ``grad`` where ``out > 0``, else 0 (one pass; a
#: ``masked_fill_`` with a boolean mask was measured ~10x slower here).
_relu_backward = torch.ops.aten.threshold_backward.default


def _relu_bw(grad: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    return _relu_backward(grad, out, 0.0)


class _Blocks(NamedTuple):
    """The block's distinct states, seed-major: seed p's U_p = ``cnt[p]`` states at rows
    ``[st[p], st[p] + cnt[p])`` of every per-state buffer."""
    counts: torch.Tensor  # (P,) U_p
    starts: torch.Tensor  # (P,) a_p
    cnt: list[int]
    st: list[int]
    n_u: int  # all distinct (seed, state) pairs
    inv: torch.Tensor  # (P, B) row of each sample's state
    coef: torch.Tensor  # (Utot, J) the basis coefficients of each distinct state

    def rows(self):
        return zip(self.st, self.cnt)


def _distinct_states(net, states: torch.Tensor) -> _Blocks:
    P = states.shape[0]
    S = net.S
    seed = torch.arange(P, device=states.device)
    uniq, inv = torch.unique(states + (seed * S).unsqueeze(1), sorted=True, return_inverse=True)
    counts = torch.bincount(torch.div(uniq, S, rounding_mode="floor"), minlength=P)  # (P,) U_p
    starts = torch.cumsum(counts, 0) - counts  # (P,) a_p
    coef = net.phi.index_select(0, uniq - torch.repeat_interleave(seed * S, counts))  # (Utot, J)
    return _Blocks(counts, starts, counts.tolist(), starts.tolist(), uniq.shape[0], inv, coef)


def _features(net, conv: torch.Tensor, blk: _Blocks) -> torch.Tensor:
    """ReLU features of every distinct state, (Utot, F+1) with the bias input 1 in column F:
    ``coef @ conv(basis)`` per seed."""
    P, K1 = conv.shape[0], conv.shape[2]
    J, L, Fd = net.J, net.L, net.F
    u_all = torch.bmm(net.basis_patches.expand(P, J * L, K1), conv.transpose(1, 2)).view(P, J, Fd)
    feat = torch.empty(blk.n_u, Fd + 1, dtype=conv.dtype, device=conv.device)
    feat[:, Fd] = 1.0
    coef = blk.coef
    for p, (a, u) in enumerate(blk.rows()):
        torch.mm(coef[a:a + u], u_all[p], out=feat[a:a + u, :Fd])
    feat[:, :Fd].relu_()
    return feat


def _conv_grad(net, dfeat_pre: torch.Tensor, feat: torch.Tensor, blk: _Blocks,
               g: torch.Tensor) -> None:
    """ReLU' of the features, then into the conv weights through the fixed basis:
    ``du = coef^T dfeat`` per seed, then the basis patches (writes ``g``)."""
    P, K1 = g.shape[0], g.shape[2]
    J, L, C, Fd = net.J, net.L, net.C, net.F
    d = _relu_bw(dfeat_pre, feat[:, :Fd])
    du = torch.empty(P, J, Fd, dtype=g.dtype, device=g.device)
    coef = blk.coef
    for p, (a, u) in enumerate(blk.rows()):
        torch.mm(coef[a:a + u].t(), d[a:a + u], out=du[p])
    torch.bmm(du.view(P, J * L, C).transpose(1, 2), net.basis_patches.expand(P, J * L, K1), out=g)


def _sample_index(net, blk: _Blocks, action: torch.Tensor) -> torch.Tensor:
    """Flat index of Q_m(s_b, a_b) in the Q buffer (seed blocks (M, A, U_p)):
    ``M*A*a_p + m*A*U_p + a_b*U_p + u_b``, (P*M*B,)."""
    P = action.shape[0]
    M, A = net.M, net.A
    dev = action.device
    inv_loc = blk.inv - blk.starts.unsqueeze(1)  # (P, B) seed-local distinct-state index
    idx = ((M * A) * blk.starts).view(P, 1, 1) + torch.arange(M, device=dev).view(1, M, 1) * (
        A * blk.counts).view(P, 1, 1) + (action * blk.counts.unsqueeze(1) + inv_loc).unsqueeze(1)
    return idx.view(-1)


@torch.no_grad()
def conv_loss_grad(net, params: dict[str, torch.Tensor], states: torch.Tensor,
                   action: torch.Tensor, y: torch.Tensor, mask: torch.Tensor,
                   out: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
    """Gradients of ``sum_p sum_m mean_b mask (y - Q_m(s_b, a_b))^2`` for :class:`ConvHeads`.

    ``states``, ``action`` (P, B) int64; ``y``, ``mask`` (P, M, B) float32. ``out``: tensors
    shaped like the parameters to write into (reused between steps), else new ones.

    Layout: the distinct states of every seed of the block in one sorted list (seed-major:
    ``torch.unique`` of ``p * S + s``), seed p's U_p states at rows ``[a_p, a_p + U_p)``. The
    per-seed work is only the products with a seed's own weights (eight); everything
    elementwise or scattered (ReLU and its backward, the loss gradient, ``index_add_``) runs
    once over the block's flat buffers, where each element's value depends on its own seed only.
    """
    conv, l1, w2, b2 = (params[k].detach() for k in ("conv", "l1", "w2", "b2"))
    own = "conv_e" in params  # issue 23, qe_torso "own": member 0 (Q_E) on a conv of its own
    P, B = states.shape
    Fd, M, H, A = net.F, net.M, net.H, net.A
    dev, dt = conv.device, conv.dtype
    if out is None:
        out = {k: torch.empty_like(v) for k, v in (("conv", conv), ("l1", l1), ("w2", w2),
                                                   ("b2", b2))}
    if own and "conv_e" not in out:
        out["conv_e"] = torch.empty_like(conv)
    g_l1, g_w2, g_b2 = out["l1"], out["w2"], out["b2"]
    blk = _distinct_states(net, states)
    # --- forward: features (Utot, F+1), hidden units (seed blocks (M*H, U_p)), Q (M, A, U_p)
    feat_aug = _features(net, conv, blk)
    feat_e = _features(net, params["conv_e"].detach(), blk) if own else None
    w1 = l1.view(P, M * H, Fd + 1)
    h_buf = torch.empty(M * H * blk.n_u, dtype=dt, device=dev)
    h_p = [h_buf[M * H * a:M * H * (a + u)].view(M * H, u) for a, u in blk.rows()]
    for p, (a, u) in enumerate(blk.rows()):
        if own:  # rows [0, H) are member 0's hidden units, on its own features
            torch.mm(w1[p, :H], feat_e[a:a + u].t(), out=h_p[p][:H])
            torch.mm(w1[p, H:], feat_aug[a:a + u].t(), out=h_p[p][H:])
        else:
            torch.mm(w1[p], feat_aug[a:a + u].t(), out=h_p[p])
    h_buf.relu_()
    q_buf = torch.empty(M * A * blk.n_u, dtype=dt, device=dev)
    for p, (a, u) in enumerate(blk.rows()):
        torch.baddbmm(b2[p].unsqueeze(2), w2[p], h_p[p].view(M, H, u),
                      out=q_buf[M * A * a:M * A * (a + u)].view(M, A, u))
    # --- dL/dQ per sample, summed per (member, action, distinct state) in sample order
    idx = _sample_index(net, blk, action)
    g = (q_buf.index_select(0, idx).view(P, M, B) - y).mul_(mask).mul_(2.0 / B)
    G_buf = torch.zeros(M * A * blk.n_u, dtype=dt, device=dev).index_add_(0, idx, g.view(-1))
    # db2[p, m, a] = sum_b g[p, m, b] [a_b = a], in sample order
    seed = torch.arange(P, device=dev)
    b_idx = (((seed * M).view(P, 1, 1) + torch.arange(M, device=dev).view(1, M, 1)) * A
             + action.unsqueeze(1)).view(-1)
    g_b2.zero_().view(-1).index_add_(0, b_idx, g.view(-1))
    # --- backward through the heads: dW2, dh (seed blocks like h_buf), ReLU'
    w2t = w2.transpose(2, 3).contiguous()  # (P, M, H, A)
    dh_buf = torch.empty_like(h_buf)
    for p, (a, u) in enumerate(blk.rows()):
        G = G_buf[M * A * a:M * A * (a + u)].view(M, A, u)
        torch.bmm(G, h_p[p].view(M, H, u).transpose(1, 2), out=g_w2[p])  # (M, A, H)
        torch.bmm(w2t[p], G, out=dh_buf[M * H * a:M * H * (a + u)].view(M, H, u))
    dh_buf = _relu_bw(dh_buf, h_buf)
    # --- first layer and the features: dW1 = dh [feat; 1]^T, dfeat = W1^T dh
    dfeat = torch.empty(blk.n_u, Fd, dtype=dt, device=dev)
    dfeat_e = torch.empty(blk.n_u, Fd, dtype=dt, device=dev) if own else None
    for p, (a, u) in enumerate(blk.rows()):
        dh = dh_buf[M * H * a:M * H * (a + u)].view(M * H, u)
        if own:  # member 0 <- its own features; the others <- the shared torso's
            torch.mm(dh[:H], feat_e[a:a + u], out=g_l1[p, 0])
            torch.mm(dh[H:], feat_aug[a:a + u], out=g_l1[p, 1:].view((M - 1) * H, Fd + 1))
            torch.mm(dh[:H].t(), w1[p, :H, :Fd], out=dfeat_e[a:a + u])
            torch.mm(dh[H:].t(), w1[p, H:, :Fd], out=dfeat[a:a + u])
        else:
            torch.mm(dh, feat_aug[a:a + u], out=g_l1[p].view(M * H, Fd + 1))
            torch.mm(dh.t(), w1[p, :, :Fd], out=dfeat[a:a + u])  # (U_p, F)
    # --- the conv layer(s) through the fixed basis
    _conv_grad(net, dfeat, feat_aug, blk, out["conv"])
    if own:
        _conv_grad(net, dfeat_e, feat_e, blk, out["conv_e"])
    return out
