"""Chain scaling, part 2 (issue 24): a bootstrap over seeds for the growth exponents, and the
chain length at which two algorithms' median times to the far reward cross.

Resampling. Within each (algorithm, N) the seeds are drawn with replacement, as many as there
are, independently of every other (algorithm, N) (a stratified bootstrap: the runs at different
lengths are different experiments). Each stratum has its own generator, keyed by the base seed
(``stats.bootstrap_seed``), the algorithm and N (:func:`_rng`), so the draws of one stratum do
not change when a length or an algorithm is added, and the tables are bit-reproducible.
``scipy.stats.bootstrap`` (multi-sample, ``paired=False``) would resample the same way, but it
returns NaN for the whole interval as soon as one replicate is NaN (a median not reached in a
resample, a pair that never crosses), draws every sample from one stream, and its BCa default
rests on the jackknife of a median, which is unreliable; hence the few lines here.

On each replicate:

* the Kaplan-Meier median of every (algorithm, N): every seed of these runs is censored at the
  same time, the budget, which is not below any observed time, so the KM estimate is the
  empirical distribution of the observed times and its median (:func:`obe.analysis.statistics.km_median`:
  the smallest time with S(t) <= 1/2) is the ceil(n/2)-th smallest time, "not reached" where
  that is a censored one (:func:`km_median_censored_at_budget`, checked against ``km_median``);
* the power-law fit, least squares of log(median) on log(N) over the lengths the point fit used
  (:func:`obe.analysis.scaling.fit_growth`); a replicate in which one of those medians is not reached is
  left out of the exponent's interval (their number is reported, ``exponent_boot_dropped``);
* the crossover of each pair (:func:`crossing`).

Intervals are percentile intervals (the order statistics of the replicates, ``inverted_cdf``,
so an infinite replicate, "no crossing", is a value like any other: an interval may be open).

Crossover of algorithm A (OQL) with B: d(N) = log m_A(N) - log m_B(N), with a median that is not
reached replaced by the budget (a lower bound for it; both not reached: that length is skipped).
*Directly measured* where d changes sign between two measured lengths N_i < N_j from
d(N_i) > 0 (A slower) to d(N_j) <= 0: the first such change, at the N where the straight line
through (log N_i, d_i), (log N_j, d_j) is 0; its CI from the same statistic on every replicate
(a replicate with no change within the lengths counts as +inf). *From the fits* otherwise: the
N where the two power laws meet, exp((b_B - b_A) / (k_A - k_B)), when A's exponent is the
smaller (the fits converge), with the CI from the replicates' fits (a replicate whose fits
diverge counts as +inf); this extrapolates beyond the measured lengths.
"""
from __future__ import annotations

import math
import zlib

import numpy as np
import pandas as pd

#: kinds of crossover result (the ``crossover_kind`` column)
BRACKETED, EXTRAPOLATED, NONE, ALWAYS = ("measured", "extrapolated", "none", "always faster")


def _rng(seed: int, algo: str, n: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), zlib.crc32(f"scaling/{algo}/{int(n)}".encode())])


def km_median_censored_at_budget(times, reached) -> np.ndarray:
    """KM median along the last axis of samples whose censored times are all >= every observed
    time (see the module docstring): the ceil(n/2)-th smallest time, NaN where it is censored."""
    t = np.where(np.asarray(reached, bool), np.asarray(times, float), np.inf)
    k = math.ceil(t.shape[-1] / 2)
    m = np.partition(t, k - 1, axis=-1)[..., k - 1]
    return np.where(np.isfinite(m), m, np.nan)


def _check_censoring(times: np.ndarray, reached: np.ndarray, where: str) -> None:
    if reached.any() and (~reached).any() and times[reached].max() > times[~reached].min():
        raise ValueError(f"{where}: a seed is censored before another's observed time; the "
                         "bootstrap's median assumes censoring at the budget only")


def resample_medians(scores: pd.DataFrame, replicates: int, seed: int) -> dict:
    """{algo: (lengths, point medians (L,), replicate medians (replicates, L), budgets (L,))}."""
    out = {}
    for algo, ga in scores.groupby("algo", sort=True):
        lengths, point, boot, budget = [], [], [], []
        for n, g in ga.groupby("n_states", sort=True):
            t, r = g.steps_to_max.to_numpy(float), g.reached.to_numpy(bool)
            _check_censoring(t, r, f"N = {n}, {algo}")
            idx = _rng(seed, algo, n).integers(0, t.size, size=(replicates, t.size))
            lengths.append(int(n))
            point.append(km_median_censored_at_budget(t, r))
            boot.append(km_median_censored_at_budget(t[idx], r[idx]))
            budget.append(float(g.budget.iloc[0]))
        out[algo] = (np.array(lengths), np.array(point), np.stack(boot, axis=1), np.array(budget))
    return out


def percentile_ci(x, ci: float) -> tuple[float, float]:
    """Percentile interval of replicates (order statistics; +-inf allowed), NaN if none."""
    x = np.asarray(x, float)
    x = x[~np.isnan(x)]
    if not x.size:
        return math.nan, math.nan
    lo, hi = np.quantile(x, [(1 - ci) / 2, (1 + ci) / 2], method="inverted_cdf")
    return float(lo), float(hi)


def _power_fit(logn: np.ndarray, logm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slope and intercept of least squares of logm (..., L) on logn (L,), vectorised."""
    x = logn - logn.mean()
    slope = (logm * x).sum(axis=-1) / (x * x).sum()
    return slope, logm.mean(axis=-1) - slope * logn.mean()


def bootstrap_exponents(boot: dict, fit_lengths: dict, ci: float) -> pd.DataFrame:
    """Per algo: the percentile CI of the exponent over replicates, on the lengths in
    ``fit_lengths[algo]`` (those of the point fit; fewer than 3: no interval)."""
    rows = []
    for algo, (lengths, _, med, _) in boot.items():
        use = np.isin(lengths, list(fit_lengths.get(algo, ())))
        row = {"algo": algo, "exponent_boot_low": math.nan, "exponent_boot_high": math.nan,
               "exponent_boot_dropped": 0}
        if use.sum() >= 3:
            m = med[:, use]
            ok = np.isfinite(m).all(axis=1)
            slope, _ = _power_fit(np.log(lengths[use].astype(float)), np.log(m[ok]))
            lo, hi = percentile_ci(slope, ci)
            row.update(exponent_boot_low=lo, exponent_boot_high=hi,
                       exponent_boot_dropped=int((~ok).sum()))
        rows.append(row)
    return pd.DataFrame(rows)


def _log_ratio(ma, mb, budget) -> np.ndarray:
    """log m_A - log m_B, a not-reached median replaced by the budget; NaN where both are."""
    a, b = np.where(np.isnan(ma), budget, ma), np.where(np.isnan(mb), budget, mb)
    return np.where(np.isnan(ma) & np.isnan(mb), np.nan, np.log(a) - np.log(b))


def crossing(lengths, d) -> np.ndarray:
    """First N at which d (..., L) goes from > 0 to <= 0 between consecutive lengths with a
    finite d, log-linearly interpolated; +inf where it never does, -inf where d <= 0 at the
    first finite length already (A is not slower there: nothing to cross), NaN where no d is
    finite."""
    d = np.atleast_2d(np.asarray(d, float))
    logn = np.log(np.asarray(lengths, float))
    out = np.full(d.shape[0], np.inf)
    for i, row in enumerate(d):
        ok = np.flatnonzero(np.isfinite(row))
        if not ok.size:
            out[i] = math.nan
            continue
        x, y = logn[ok], row[ok]
        if y[0] <= 0:
            out[i] = -math.inf
            continue
        j = np.flatnonzero(y <= 0)
        if j.size:
            j = j[0]
            out[i] = math.exp(x[j - 1] + (x[j] - x[j - 1]) * y[j - 1] / (y[j - 1] - y[j]))
    return out


def _sign_changes(d: np.ndarray) -> int:
    s = np.sign(d[np.isfinite(d)])
    s = s[s != 0]
    return int((s[1:] != s[:-1]).sum())


def crossovers(boot: dict, method: str, others, fit_lengths: dict, ci: float) -> pd.DataFrame:
    """Per other algorithm B (a row each): the crossover of ``method`` (A) with B, see the
    module docstring. Columns: crossover_kind, crossover_n, crossover_ci_low/high,
    crossover_sign_changes (of d over the measured lengths), crossover_faster_at_max (A's
    median below B's at the longest length)."""
    rows = []
    if method not in boot:
        return pd.DataFrame(rows)
    la, pa, ba, budget = boot[method]
    for other in others:
        if other not in boot:
            continue
        lb, pb, bb, _ = boot[other]
        if not np.array_equal(la, lb):
            raise ValueError(f"crossover {method}/{other}: different lengths {la} and {lb}")
        d = _log_ratio(pa, pb, budget)
        point = float(crossing(la, d)[0])
        row = {"algo": other, "crossover_n_min": int(la.min()), "crossover_n_max": int(la.max()),
               "crossover_sign_changes": _sign_changes(d),
               "crossover_faster_at_max": bool(np.isfinite(d[-1]) and d[-1] < 0),
               "crossover_n": math.nan, "crossover_ci_low": math.nan,
               "crossover_ci_high": math.nan}
        if math.isnan(point) or point == -math.inf:
            row["crossover_kind"] = ALWAYS
        elif np.isfinite(point):
            row["crossover_kind"] = BRACKETED
            lo, hi = percentile_ci(crossing(la, _log_ratio(ba, bb, budget)), ci)
            row.update(crossover_n=point, crossover_ci_low=lo, crossover_ci_high=hi)
        else:
            # not bracketed: where the power-law fits meet, if they converge
            use_a = np.isin(la, list(fit_lengths.get(method, ())))
            use_b = np.isin(lb, list(fit_lengths.get(other, ())))
            row["crossover_kind"] = NONE
            if use_a.sum() >= 3 and use_b.sum() >= 3:
                logn = np.log(la.astype(float))

                def meet(ma, mb):
                    ka, ia = _power_fit(logn[use_a], np.log(ma[..., use_a]))
                    kb, ib = _power_fit(logn[use_b], np.log(mb[..., use_b]))
                    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                        return np.where(ka < kb, np.exp((ib - ia) / (ka - kb)), np.inf)

                n_star = float(meet(pa, pb))
                if np.isfinite(n_star):
                    ok = np.isfinite(ba[:, use_a]).all(1) & np.isfinite(bb[:, use_b]).all(1)
                    lo, hi = percentile_ci(meet(ba[ok], bb[ok]), ci)
                    row.update(crossover_kind=EXTRAPOLATED, crossover_n=n_star,
                               crossover_ci_low=lo, crossover_ci_high=hi)
        rows.append(row)
    return pd.DataFrame(rows)
