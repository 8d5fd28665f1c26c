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
(``tests/test_conv_fused.py``).

Batch invariance and determinism: every per-seed operation has shapes that depend on that
seed's batch only (U is its own count of distinct states; the loop over seeds calls torch
once per seed), and the only batched op, ``conv(basis)``, is a ``bmm`` whose per-seed matrices
have the same shape for any block size (as in the autograd path). ``torch.unique`` sorts, and
CPU ``index_add_`` accumulates in index order, so the same seed gives the same bits.
"""
from __future__ import annotations

import torch

__all__ = ["conv_loss_grad"]

#: ReLU's backward, autograd's own kernel: ``grad`` where ``out > 0``, else 0 (one pass; a
#: ``masked_fill_`` with a boolean mask was measured ~10x slower here).
_relu_backward = torch.ops.aten.threshold_backward.default


def _relu_bw(grad: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    return _relu_backward(grad, out, 0.0)


@torch.no_grad()
def conv_loss_grad(net, params: dict[str, torch.Tensor], states: torch.Tensor,
                   action: torch.Tensor, y: torch.Tensor, mask: torch.Tensor,
                   out: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
    """Gradients of ``sum_p sum_m mean_b mask (y - Q_m(s_b, a_b))^2`` for :class:`ConvHeads`.

    ``states``, ``action`` (P, B) int64; ``y``, ``mask`` (P, M, B) float32. ``out``: tensors
    shaped like the parameters to write into (reused between steps), else new ones.
    """
    conv, l1, w2, b2 = (params[k].detach() for k in ("conv", "l1", "w2", "b2"))
    P, B = states.shape
    J, L, C, Fd = net.J, net.L, net.C, net.F
    M, H, A = net.M, net.H, net.A
    K1 = conv.shape[2]
    if out is None:
        out = {k: torch.empty_like(v) for k, v in (("conv", conv), ("l1", l1), ("w2", w2),
                                                   ("b2", b2))}
    g_conv, g_l1, g_w2, g_b2 = out["conv"], out["l1"], out["w2"], out["b2"]
    basis = net.basis_patches  # (J*L, K+1)
    u_all = torch.bmm(basis.expand(P, J * L, K1), conv.transpose(1, 2)).view(P, J, Fd)
    scale = 2.0 / B
    l1_p, w2_p, b2_p = l1.unbind(0), w2.unbind(0), b2.unbind(0)
    g_conv_p, g_l1_p, g_w2_p, g_b2_p = (g_conv.unbind(0), g_l1.unbind(0), g_w2.unbind(0),
                                        g_b2.unbind(0))
    u_p, s_p, a_p = u_all.unbind(0), states.unbind(0), action.unbind(0)
    y_p, m_p = y.unbind(0), mask.unbind(0)
    for p in range(P):
        uniq, inv = torch.unique(s_p[p], sorted=True, return_inverse=True)
        U = uniq.shape[0]
        coef = net.phi.index_select(0, uniq)  # (U, J)
        feat_aug = torch.empty(Fd + 1, U, dtype=conv.dtype, device=conv.device)
        torch.mm(u_p[p].t(), coef.t(), out=feat_aug[:Fd])  # (F, U) pre-activation
        feat_aug[:Fd].relu_()
        feat_aug[Fd] = 1.0  # the bias input
        w1 = l1_p[p].view(M * H, Fd + 1)
        h = torch.mm(w1, feat_aug)  # (M*H, U) pre-activation
        h.relu_()
        h3 = h.view(M, H, U)
        q_all = torch.baddbmm(b2_p[p].unsqueeze(2), w2_p[p], h3)  # (M, A, U)
        idx = a_p[p] * U + inv  # (B,) flat (action, distinct state)
        q = q_all.view(M, A * U).index_select(1, idx)  # (M, B) = Q_m(s_b, a_b)
        g = (q - y_p[p]).mul_(m_p[p]).mul_(scale)  # dL/dQ
        G = torch.zeros(M, A * U, dtype=g.dtype, device=g.device).index_add_(1, idx, g)
        G = G.view(M, A, U)
        torch.sum(G, dim=2, out=g_b2_p[p])
        torch.bmm(G, h3.transpose(1, 2), out=g_w2_p[p])  # (M, A, H)
        dh = torch.bmm(w2_p[p].transpose(1, 2), G).view(M * H, U)  # (M*H, U)
        dh = _relu_bw(dh, h)
        torch.mm(dh, feat_aug.t(), out=g_l1_p[p].view(M * H, Fd + 1))
        dfeat = torch.mm(w1[:, :Fd].t(), dh)  # (F, U)
        dfeat = _relu_bw(dfeat, feat_aug[:Fd])
        du = torch.mm(coef.t(), dfeat.t())  # (J, F)
        torch.mm(du.view(J * L, C).t(), basis, out=g_conv_p[p])  # (C, K+1)
    return out
