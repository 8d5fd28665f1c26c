"""The statistics both halves and the scaling study share: the Student-t interval of a mean
(:func:`t_interval`) and the Kaplan-Meier median of a right-censored time to the maximum reward
(:func:`km_median`: ``scipy.stats.ecdf`` on ``scipy.stats.CensoredData``; the median is the
smallest observed time with S(t) <= 1/2, as R's ``survfit``; its CI inverts scipy's pointwise
log-log band of S, Brookmeyer and Crowley 1982; "not reached" is NaN), and how a step count is
printed (:func:`format_steps`)."""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats


def t_interval(values: np.ndarray, ci: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high) of a Student-t confidence interval; NaNs are dropped."""
    v = np.asarray(values, float)
    v = v[~np.isnan(v)]
    n = v.size
    if n == 0:
        return np.nan, np.nan, np.nan
    mean = v.mean()
    if n == 1:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + ci / 2, n - 1) * v.std(ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


#: S(t) <= 1/2 up to float rounding of the KM product (e.g. 32 of 64 seeds reached).
_HALF = 0.5 + 1e-9


@dataclass(frozen=True)
class KMMedian:
    """Kaplan-Meier median of a right-censored sample; NaN where not reached."""

    median: float
    ci_low: float
    ci_high: float
    n: int
    fraction_censored: float


def _first_below_half(times: np.ndarray, surv: np.ndarray) -> float:
    idx = np.flatnonzero(surv <= _HALF)
    return float(times[idx[0]]) if idx.size else math.nan


def km_survival(times, reached, ci: float = 0.95):
    """The Kaplan-Meier survival function of the time to the max reward, for drawing: (t, S, lo,
    hi) at the event times (S(t): the share of seeds that have not seen it by step t; lo, hi:
    its pointwise ``ci`` band, log-log, as :func:`km_median` uses). Checks as km_median."""
    t, r = _km_input(times, reached, ci)
    return _km(t, r, ci)


def _km_input(times, reached, ci):
    t = np.asarray(times, float)
    r = np.asarray(reached, bool)
    if t.ndim != 1 or t.shape != r.shape:
        raise ValueError(f"km_median: times and reached must be 1-d of one length, got "
                         f"{t.shape} and {r.shape}")
    if t.size == 0:
        raise ValueError("km_median: empty sample")
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError("km_median: times must be finite and >= 0")
    if not 0 < ci < 1:
        raise ValueError(f"km_median: ci must be in (0, 1), got {ci}")
    return t, r


def _km(t, r, ci):
    sf = stats.ecdf(stats.CensoredData(uncensored=t[r], right=t[~r])).sf
    q, s = sf.quantiles, sf.probabilities
    with warnings.catch_warnings():
        # scipy warns that the log-log band is undefined where S is 0 or 1; there the band
        # collapses onto the estimate (S = 0 after the last event is known exactly)
        warnings.simplefilter("ignore", RuntimeWarning)
        band = sf.confidence_interval(confidence_level=ci, method="log-log")
        lo, hi = band.low.evaluate(q), band.high.evaluate(q)
    lo, hi = np.where(np.isnan(lo), s, lo), np.where(np.isnan(hi), s, hi)
    return q, s, lo, hi


def km_median(times, reached, ci: float = 0.95) -> KMMedian:
    """Kaplan-Meier median and its ``ci`` interval (see the module docstring for the method).

    ``times``: per seed the step the far reward was first seen, or the budget (censoring time)
    where ``reached`` is false.
    """
    t, r = _km_input(times, reached, ci)
    q, s, lo, hi = _km(t, r, ci)
    return KMMedian(median=_first_below_half(q, s), ci_low=_first_below_half(q, lo),
                    ci_high=_first_below_half(q, hi), n=int(t.size),
                    fraction_censored=float(1 - r.mean()))


# --------------------------------------------------------------------------- text
def format_steps(x: float) -> str:
    """A number of steps, or "not reached" for a Kaplan-Meier quantile that was not (NaN)."""
    return f"{x:,.0f}" if np.isfinite(x) else "not reached"


# --------------------------------------------------------------------------- equivalence
#: The verdict words of a difference (issue 35 item 1; used by the deep width table, issue 34):
#: DIFFERENT_* when its two-sided CI at the report's level excludes 0; else EQUIVALENT when the
#: two one-sided tests (TOST, each at 1 - level over 2, i.e. the CI at 2 level - 1 inside
#: (-margin, margin)) reject a difference of at least the margin; else NOT_SHOWN.
BETTER, WORSE = "different: better", "different: worse"
EQUIVALENT = "equivalent within +-{margin:g}"
NOT_SHOWN = "no difference detected, equivalence not shown"


@dataclass(frozen=True)
class Equivalence:
    """A paired difference's mean, its two-sided CI at ``ci`` (``low``, ``high``), the TOST
    interval at ``2 ci - 1`` (``tost_low``, ``tost_high``; 90% for a 95% report), the TOST p
    value against ``margin`` (the larger of the two one-sided p values), the smallest margin at
    which equivalence holds at that level (``min_margin``: a reader's own margin m shows
    equivalence when m > min_margin), and the verdict word."""

    mean: float
    low: float
    high: float
    tost_low: float
    tost_high: float
    p_tost: float
    min_margin: float
    margin: float
    verdict: str


def equivalence(diff: np.ndarray, margin: float, ci: float = 0.95) -> Equivalence:
    """The verdict on a paired difference ``diff`` (one value per seed, NaNs dropped) with the
    equivalence margin ``margin`` > 0: Student-t intervals over the n values (Schuirmann's
    TOST, 1987, on the paired differences)."""
    if not margin > 0:
        raise ValueError(f"equivalence margin must be > 0, got {margin}")
    v = np.asarray(diff, float)
    v = v[~np.isnan(v)]
    m, lo, hi = t_interval(v, ci)
    _, tlo, thi = t_interval(v, 2 * ci - 1)
    n = v.size
    if n < 2:
        p = np.nan
    else:
        se = v.std(ddof=1) / np.sqrt(n)
        if se == 0:
            p = 0.0 if abs(m) < margin else 1.0
        else:
            p = float(max(stats.t.sf((m + margin) / se, n - 1),
                          stats.t.cdf((m - margin) / se, n - 1)))
    if lo > 0:
        verdict = BETTER
    elif hi < 0:
        verdict = WORSE
    elif -margin < tlo and thi < margin:
        verdict = EQUIVALENT.format(margin=margin)
    else:
        verdict = NOT_SHOWN
    return Equivalence(m, lo, hi, tlo, thi, p, float(max(abs(tlo), abs(thi))), float(margin),
                       verdict)


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p values of one family of tests (in the input's order): the
    family-wise error rate is at most alpha when each test rejects at adjusted p <= alpha."""
    p = np.asarray(pvalues, dtype=float)
    if p.ndim != 1 or np.isnan(p).any() or ((p < 0) | (p > 1)).any():
        raise ValueError(f"holm: p values in [0, 1] expected, got {p.tolist()}")
    order = np.argsort(p, kind="stable")
    m = len(p)
    adjusted = np.maximum.accumulate((m - np.arange(m)) * p[order])
    out = np.empty(m)
    out[order] = np.minimum(adjusted, 1.0)
    return out
