"""Regression targets: L_B (BDQN), eq. 13's Q_E target with the eq.-14 KL, eq. 15 for eta."""
from __future__ import annotations

import torch

from ... import torch_ops

__all__ = ["bootstrap_target", "optimistic_qe_target", "eta_update", "chosen_q",
           "member_losses"]


def bootstrap_target(reward: torch.Tensor, q_next: torch.Tensor, terminated: torch.Tensor,
                     gamma: float) -> torch.Tensor:
    """BDQN target per member ``r + gamma max_a' Q_k^T(s', a')`` (L_B, section II.B.b).

    ``reward`` (P, B), ``q_next`` (P, K, B, A) target-network values at s',
    ``terminated`` (P, B) -> (P, K, B); no bootstrap from absorbing s'.
    """
    v_next = torch_ops.max_last(q_next)  # (P, K, B)
    live = (~terminated).to(q_next.dtype).unsqueeze(1)  # (P, 1, B)
    return reward.unsqueeze(1) + gamma * live * v_next


def optimistic_qe_target(q_next: torch.Tensor, terminated: torch.Tensor, eta: torch.Tensor,
                         gamma: float, q_restart: torch.Tensor | None = None
                         ) -> tuple[torch.Tensor, torch.Tensor]:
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

    ``q_restart`` (P, M, 1, A), the reading ``qe_terminal: continuing`` (issue 23): the
    target network's values at the next episode's start state. A transition into an
    absorbing state then gets eq. 13 evaluated at that state instead of 0 (the non-episodic
    exploration value of intrinsic-reward methods; its beliefs' KL counts in eq. 14 like any
    other sample's); the unbiased members' targets (:func:`bootstrap_target`) stay r.

    Returns ``(target_E (P, B), kl (P, B))`` where ``kl = KL(b || u)`` of the
    beliefs ``b_k ∝ exp(eta gamma V'_k)`` (eq. 3, left side of eq. 14).
    """
    if q_restart is not None:  # terminal s' read as the start state: the target continues
        q_next = torch.where(terminated.view(terminated.shape[0], 1, -1, 1), q_restart, q_next)
        terminated = torch.zeros_like(terminated)
    q_tilde = q_next[:, 1:]  # (P, M-1, B, A)
    q_e = q_next[:, :1]  # (P, 1, B, A)
    x_opt = gamma * torch_ops.max_last(q_tilde + q_e)  # (P, M-1, B)  gamma V'_k
    x_unb = gamma * torch_ops.max_last(q_tilde)  # (P, M-1, B)   gamma max_a' Q~_k^T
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


def chosen_q(q: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Q_k(s, a) of the taken actions: ``q`` (P, M, B, A), ``action`` (P, B) -> (P, M, B)."""
    idx = action.unsqueeze(1).unsqueeze(-1).expand(-1, q.shape[1], -1, 1)  # (P, M, B, 1)
    return torch.gather(q, 3, idx).squeeze(-1)


def member_losses(q_sa: torch.Tensor, y: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Each member's term of the training loss, ``mean_b m (y - Q_k(s, a))^2`` (P, M): the
    population loss is their sum over seeds and members (L_B; Q_E's term for ODQN's member 0)."""
    return (mask * (y - q_sa) ** 2).mean(dim=2)
