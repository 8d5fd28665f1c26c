"""Torch twins of :mod:`obe.operators` (the OBE operator as pure tensor functions).

Same notation and semantics as the numpy module: an ensemble of M estimates
``x_m`` (for the OBE ``x_m = gamma * V'_m``) along ``dim``. Every function is
stable in float32 for any ``eta >= 0``:

* large ``eta * x``: the spread is shifted by the maximum before exponentiating,
  so nothing overflows (``exp`` only ever sees arguments <= 0);
* small ``eta``: ``log(mean(exp(z)))`` is computed as ``log1p(mean(expm1(z)))``.
  With ``z = eta * (x - max) <= 0`` the mean of ``exp(z)`` lies in ``[1/M, 1]``,
  so ``log1p`` of ``mean(expm1(z))`` (in ``[1/M - 1, 0]``) keeps full relative
  precision in both regimes. The textbook ``logsumexp(z) - log M`` loses
  everything for small ``eta``: ``logsumexp`` returns ``log M + mean(z)`` rounded
  to ``~1e-7 * log M`` in float32, and dividing the rounding error by ``eta``
  (e.g. 1e-6) gives errors of order 0.1-1 -- the max instead of the mean. The
  numpy twin has the same issue at ``eta`` below ~1e-15 * spread (``exp(z)``
  rounds to 1); see the report.

``eta`` may be a Python number or a tensor that broadcasts against ``x`` with
the reduced ``dim`` kept as size 1 (e.g. one eta per seed for ``x`` of shape
``(seeds, batch, members)``: ``eta`` of shape ``(seeds, 1, 1)``); ``eta == 0``
gives the mean exactly (the paper's second case of eq. 4).
"""
from __future__ import annotations

import math

import torch

__all__ = ["check_eta", "log_mean_exp", "beliefs", "kl_to_uniform", "bonus"]


def check_eta(eta) -> torch.Tensor | float:
    """Validate eta (finite and >= 0); returns it unchanged."""
    if isinstance(eta, torch.Tensor):
        if not bool(torch.isfinite(eta).all()) or bool((eta < 0).any()):
            raise ValueError("eta must be finite and >= 0 everywhere")
        return eta
    eta_f = float(eta)
    if not math.isfinite(eta_f) or eta_f < 0:
        raise ValueError(f"eta must be a finite number >= 0, got {eta!r}")
    return eta_f


def _eta_like(eta, x: torch.Tensor) -> torch.Tensor:
    """``eta`` as a tensor of x's dtype (broadcasting is the caller's: see module doc)."""
    eta = check_eta(eta)
    if not isinstance(eta, torch.Tensor):
        return torch.tensor(eta, dtype=x.dtype, device=x.device)
    return eta.to(dtype=x.dtype, device=x.device)


def max_last(x: torch.Tensor) -> torch.Tensor:
    """``x.amax(dim=-1)``, as a chain of elementwise ``torch.maximum`` when the last axis is
    short (the deep agents' 3-4 actions): the same values (a maximum is exact; NaN propagates
    in both), measured 1.5x faster on (100, 10, 100, 3) than the reduction kernel."""
    n = x.shape[-1]
    if n == 0 or n > 8:
        return x.amax(dim=-1)
    out = x[..., 0]
    for a in range(1, n):
        out = torch.maximum(out, x[..., a])
    # contiguous, as amax's result: elementwise ops keep a strided input's layout, and a later
    # reduction's summation order (hence its rounding) follows the layout
    return out.contiguous()


def log_mean_exp(x: torch.Tensor, eta, dim: int = -1) -> torch.Tensor:
    """Entropic map ``(1/eta) log((1/M) sum_m exp(eta x_m))`` along ``dim`` (eq. 4).

    ``eta = 0`` gives ``mean(x)``; ``eta -> inf`` tends to ``max(x)``.
    """
    dim = dim % x.dim()
    eta_t = _eta_like(eta, x)  # broadcasts like x.amax(dim, keepdim=True)
    x_max = x.amax(dim=dim, keepdim=True)
    d = x - x_max  # <= 0
    z = eta_t * d  # (eq. 4) exponent, shifted: exp(z) in (0, 1]
    log_mean = torch.log1p(torch.expm1(z).mean(dim=dim, keepdim=True))
    safe_eta = torch.where(eta_t > 0, eta_t, torch.ones_like(eta_t))
    shifted = torch.where(eta_t > 0, log_mean / safe_eta, d.mean(dim=dim, keepdim=True))
    return (x_max + shifted).squeeze(dim)


def beliefs(x: torch.Tensor, eta, dim: int = -1) -> torch.Tensor:
    """Beliefs ``b_m = exp(eta x_m) / sum_k exp(eta x_k)`` (eq. 3): a softmax over members."""
    dim = dim % x.dim()
    eta_t = _eta_like(eta, x)
    return torch.softmax(eta_t * (x - x.amax(dim=dim, keepdim=True)), dim=dim)


def kl_to_uniform(b: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """``KL(b || u) = sum_m b_m (log b_m + log M)`` (left side of eq. 14), with 0 log 0 = 0."""
    M = b.shape[dim]
    safe_b = torch.where(b > 0, b, torch.ones_like(b))
    terms = torch.where(b > 0, b * (torch.log(safe_b) + math.log(M)), torch.zeros_like(b))
    return terms.sum(dim=dim)


def bonus(x: torch.Tensor, eta, dim: int = -1) -> torch.Tensor:
    """Implicit exploration bonus ``U = LME_eta(x) - mean(x)`` (eq. 7), clipped at 0 (Jensen)."""
    return torch.clamp_min(log_mean_exp(x, eta, dim) - x.mean(dim=dim), 0.0)
