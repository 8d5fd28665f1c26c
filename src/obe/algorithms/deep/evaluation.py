"""Evaluation: majority vote over members and the exact finite-horizon return of a policy."""
from __future__ import annotations

import numpy as np
import torch

from ...environments.tabular import TabularMDP

__all__ = ["VOTE_TIE_TOL", "vote_counts", "vote_policy", "vote_actions", "finite_horizon_return"]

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
