"""The OBE operator as pure array functions (numpy; torch twins in ``obe.torch_ops``).

Notation of the paper: an ensemble of M estimates ``x_m`` (for the OBE,
``x_m = gamma * V'_m(s, a)``) along ``axis``. All functions are numerically
stable for large ``eta * x`` (they shift by the maximum before exponentiating).
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "check_eta",
    "log_mean_exp",
    "beliefs",
    "kl_to_uniform",
    "bonus",
    "central_moment",
]


def check_eta(eta) -> float:
    """Validate the optimism coefficient: finite and >= 0 (eta = 0 is the mean)."""
    eta_f = float(eta)
    if not np.isfinite(eta_f) or eta_f < 0:
        raise ValueError(f"eta must be a finite number >= 0, got {eta!r}")
    return eta_f


def log_mean_exp(x, eta: float, axis: int = -1):
    """Entropic map ``(1/eta) log( (1/M) sum_m exp(eta x_m) )`` (eq. 4).

    ``eta -> 0`` gives the mean (the paper's second case of eq. 4, footnote 1);
    ``eta -> inf`` tends to ``max_m x_m``. Shift-by-max keeps it finite for
    ``eta * x`` of order 1e6 and beyond.
    """
    eta = check_eta(eta)
    x = np.asarray(x, dtype=float)
    if eta == 0.0:
        return x.mean(axis=axis)
    m = x.max(axis=axis, keepdims=True)
    z = np.exp(eta * (x - m)).mean(axis=axis, keepdims=True)
    return np.squeeze(m + np.log(z) / eta, axis=axis)


def beliefs(x, eta: float, axis: int = -1):
    """Beliefs ``b_m = exp(eta x_m) / sum_k exp(eta x_k)`` (eq. 3): a softmax over members."""
    eta = check_eta(eta)
    x = np.asarray(x, dtype=float)
    z = eta * (x - x.max(axis=axis, keepdims=True))
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


def kl_to_uniform(b, axis: int = -1):
    """``KL(b || u) = sum_m b_m (log b_m + log M)`` (left side of eq. 14), with 0 log 0 = 0."""
    b = np.asarray(b, dtype=float)
    M = b.shape[axis]
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(b > 0, b * (np.log(b) + np.log(M)), 0.0)
    return terms.sum(axis=axis)


def bonus(x, eta: float, axis: int = -1):
    """Implicit exploration bonus ``U = LME_eta(x) - mean(x)`` (eq. 7), always >= 0.

    With ``x_m = gamma V'_m`` this is exactly eq. 7 of the paper.
    """
    u = log_mean_exp(x, eta, axis) - np.asarray(x, dtype=float).mean(axis=axis)
    # Jensen: U >= 0 exactly; clip round-off of order 1e-16 * |x|
    return np.maximum(u, 0.0)


def central_moment(x, n: int, axis: int = -1):
    """``M_n = (1/M) sum_m (x_m - mean x)^n`` (the paper's eq. 12 / eq. 8 moments)."""
    x = np.asarray(x, dtype=float)
    return ((x - x.mean(axis=axis, keepdims=True)) ** n).mean(axis=axis)
