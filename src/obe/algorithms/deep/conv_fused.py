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

    Layout: the distinct states of every seed of the block in one sorted list (seed-major:
    ``torch.unique`` of ``p * S + s``), seed p's U_p states at rows ``[a_p, a_p + U_p)``. The
    per-seed work is only the products with a seed's own weights (eight); everything
    elementwise or scattered (ReLU and its backward, the loss gradient, ``index_add_``) runs
    once over the block's flat buffers, where each element's value depends on its own seed only.
    """
    conv, l1, w2, b2 = (params[k].detach() for k in ("conv", "l1", "w2", "b2"))
    own = "conv_e" in params  # issue 23, qe_torso "own": member 0 (Q_E) on a conv of its own
    P, B = states.shape
    J, L, C, Fd, S = net.J, net.L, net.C, net.F, net.S
    M, H, A = net.M, net.H, net.A
    K1 = conv.shape[2]
    dev, dt = conv.device, conv.dtype
    if out is None:
        out = {k: torch.empty_like(v) for k, v in (("conv", conv), ("l1", l1), ("w2", w2),
                                                   ("b2", b2))}
    if own and "conv_e" not in out:
        out["conv_e"] = torch.empty_like(conv)
    g_conv, g_l1, g_w2, g_b2 = out["conv"], out["l1"], out["w2"], out["b2"]
    # --- the block's distinct states, seed-major
    seed = torch.arange(P, device=dev)
    uniq, inv = torch.unique(states + (seed * S).unsqueeze(1), sorted=True, return_inverse=True)
    counts = torch.bincount(torch.div(uniq, S, rounding_mode="floor"), minlength=P)  # (P,) U_p
    starts = torch.cumsum(counts, 0) - counts  # (P,) a_p
    cnt, st = counts.tolist(), starts.tolist()
    n_u = uniq.shape[0]
    coef = net.phi.index_select(0, uniq - torch.repeat_interleave(seed * S, counts))  # (Utot, J)
    basis = net.basis_patches  # (J*L, K+1)
    u_all = torch.bmm(basis.expand(P, J * L, K1), conv.transpose(1, 2)).view(P, J, Fd)
    if own:
        conv_e = params["conv_e"].detach()
        u_e = torch.bmm(basis.expand(P, J * L, K1), conv_e.transpose(1, 2)).view(P, J, Fd)
        feat_e = torch.empty(n_u, Fd + 1, dtype=dt, device=dev)
        feat_e[:, Fd] = 1.0
    # --- forward: features (Utot, F+1) with the bias input, hidden units (seed blocks (M*H, U_p))
    feat_aug = torch.empty(n_u, Fd + 1, dtype=dt, device=dev)
    feat_aug[:, Fd] = 1.0
    w1 = l1.view(P, M * H, Fd + 1)
    h_buf = torch.empty(M * H * n_u, dtype=dt, device=dev)
    h_p = [h_buf[M * H * a:M * H * (a + u)].view(M * H, u) for a, u in zip(st, cnt)]
    for p in range(P):
        a, u = st[p], cnt[p]
        torch.mm(coef[a:a + u], u_all[p], out=feat_aug[a:a + u, :Fd])
        if own:
            torch.mm(coef[a:a + u], u_e[p], out=feat_e[a:a + u, :Fd])
    feat_aug[:, :Fd].relu_()
    if own:
        feat_e[:, :Fd].relu_()
    for p in range(P):
        a, u = st[p], cnt[p]
        if own:  # rows [0, H) are member 0's hidden units, on its own features
            torch.mm(w1[p, :H], feat_e[a:a + u].t(), out=h_p[p][:H])
            torch.mm(w1[p, H:], feat_aug[a:a + u].t(), out=h_p[p][H:])
        else:
            torch.mm(w1[p], feat_aug[a:a + u].t(), out=h_p[p])
    h_buf.relu_()
    # --- Q of every (member, action, distinct state): seed blocks (M, A, U_p)
    q_buf = torch.empty(M * A * n_u, dtype=dt, device=dev)
    q_p = [q_buf[M * A * a:M * A * (a + u)].view(M, A, u) for a, u in zip(st, cnt)]
    for p in range(P):
        torch.baddbmm(b2[p].unsqueeze(2), w2[p], h_p[p].view(M, H, cnt[p]), out=q_p[p])
    # flat index of Q_m(s_b, a_b) in q_buf: M*A*a_p + m*A*U_p + a_b*U_p + u_b
    inv_loc = inv - starts.unsqueeze(1)  # (P, B) seed-local distinct-state index
    idx = ((M * A) * starts).view(P, 1, 1) + torch.arange(M, device=dev).view(1, M, 1) * (
        A * counts).view(P, 1, 1) + (action * counts.unsqueeze(1) + inv_loc).unsqueeze(1)
    idx = idx.view(-1)  # (P*M*B,)
    g = (q_buf.index_select(0, idx).view(P, M, B) - y).mul_(mask).mul_(2.0 / B)  # dL/dQ
    G_buf = torch.zeros(M * A * n_u, dtype=dt, device=dev).index_add_(0, idx, g.view(-1))
    # db2[p, m, a] = sum_b g[p, m, b] [a_b = a], in sample order
    b_idx = (((seed * M).view(P, 1, 1) + torch.arange(M, device=dev).view(1, M, 1)) * A
             + action.unsqueeze(1)).view(-1)
    g_b2.zero_().view(-1).index_add_(0, b_idx, g.view(-1))
    # --- backward through the heads: dW2, dh (seed blocks like h_buf), ReLU'
    w2t = w2.transpose(2, 3).contiguous()  # (P, M, H, A)
    dh_buf = torch.empty_like(h_buf)
    for p in range(P):
        a, u = st[p], cnt[p]
        G = G_buf[M * A * a:M * A * (a + u)].view(M, A, u)
        hp = h_p[p].view(M, H, u)
        torch.bmm(G, hp.transpose(1, 2), out=g_w2[p])  # (M, A, H)
        torch.bmm(w2t[p], G, out=dh_buf[M * H * a:M * H * (a + u)].view(M, H, u))
    dh_buf = _relu_bw(dh_buf, h_buf)
    # --- first layer and the features: dW1 = dh [feat; 1]^T, dfeat = W1^T dh, ReLU'
    dfeat = torch.empty(n_u, Fd, dtype=dt, device=dev)
    if own:
        dfeat_e = torch.empty(n_u, Fd, dtype=dt, device=dev)
    for p in range(P):
        a, u = st[p], cnt[p]
        dh = dh_buf[M * H * a:M * H * (a + u)].view(M * H, u)
        if own:  # member 0 <- its own features; the others <- the shared torso's
            torch.mm(dh[:H], feat_e[a:a + u], out=g_l1[p, 0])
            torch.mm(dh[H:], feat_aug[a:a + u], out=g_l1[p, 1:].view((M - 1) * H, Fd + 1))
            torch.mm(dh[:H].t(), w1[p, :H, :Fd], out=dfeat_e[a:a + u])
            torch.mm(dh[H:].t(), w1[p, H:, :Fd], out=dfeat[a:a + u])
        else:
            torch.mm(dh, feat_aug[a:a + u], out=g_l1[p].view(M * H, Fd + 1))
            torch.mm(dh.t(), w1[p, :, :Fd], out=dfeat[a:a + u])  # (U_p, F)
    # --- the conv layer through the fixed basis: du = coef^T dfeat, then the basis patches
    du = torch.empty(P, J, Fd, dtype=dt, device=dev)

    def conv_grad(dfeat_pre, feat, g):  # ReLU' of the features, then into the conv weights
        d = _relu_bw(dfeat_pre, feat[:, :Fd])
        for p in range(P):
            a, u = st[p], cnt[p]
            torch.mm(coef[a:a + u].t(), d[a:a + u], out=du[p])
        torch.bmm(du.view(P, J * L, C).transpose(1, 2), basis.expand(P, J * L, K1), out=g)

    conv_grad(dfeat, feat_aug, g_conv)
    if own:
        conv_grad(dfeat_e, feat_e, out["conv_e"])
    return out
