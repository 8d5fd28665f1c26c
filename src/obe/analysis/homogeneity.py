"""Are 20-seed groups of one algorithm's runs samples of one distribution? (issue 34 item 2: the
Taxi grid-seed/final-seed gap of ODQN).

Each group is one job's seeds (a final block, a grid point's run, a reading's control) at one
spec; the groups differ by seed range and by the machine that trained them. Two permutation
tests over the seeds, each with group labels shuffled across all seeds of the algorithm
(``scipy.stats.permutation_test``, independent samples, seeded): the chi-square statistic of the
groups x {saw the maximum reward, did not} table (a Monte Carlo Freeman-Halton test: exact in
distribution, not in the p value's last digits) and the Kruskal-Wallis H of the per-seed curve
means. A small p says the groups are not exchangeable: the seed range, the machine or a defect
moves the distribution, not chance alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from obe.analysis.aggregate import per_seed_scores


@dataclass(frozen=True)
class Homogeneity:
    """Per group: seeds, seeds that saw the maximum reward, curve mean; the two tests' p."""

    groups: pd.DataFrame
    p_saw_max: float
    p_curve: float
    n_resamples: int


def group_scores(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per (group, seed): ``curve`` (the mean evaluation return over the curve) and
    ``saw_max`` (the seed received the maximum reward in training), for run tables of one
    algorithm each."""
    frames = []
    for name, df in tables.items():
        algos = sorted(set(df.algo))
        if len(algos) != 1:
            raise ValueError(f"group {name}: one algorithm per group, got {algos}")
        s = per_seed_scores(df)
        frames.append(pd.DataFrame({"group": name, "algo": algos[0], "seed": s.seed,
                                    "curve": s.auc, "saw_max": s.reached.astype(bool)}))
    out = pd.concat(frames, ignore_index=True)
    if len(set(out.algo)) != 1:
        raise ValueError(f"the groups mix algorithms: {sorted(set(out.algo))}")
    return out


def _chi2(*samples, axis=-1):
    """Pearson's chi-square of the groups x {saw, not} table (0 where a margin is empty);
    vectorized over the last axis, as permutation_test calls it."""
    samples = [np.moveaxis(s, axis, -1) for s in samples]
    saw = np.stack([s.sum(axis=-1) for s in samples], axis=-1).astype(float)
    n = np.array([s.shape[-1] for s in samples], float)
    total = saw.sum(axis=-1, keepdims=True)
    p = total / n.sum()
    exp_saw, exp_not = n * p, n * (1 - p)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = (np.where(exp_saw > 0, (saw - exp_saw) ** 2 / exp_saw, 0.0)
                 + np.where(exp_not > 0, ((n - saw) - exp_not) ** 2 / exp_not, 0.0))
    return terms.sum(axis=-1)


def _kruskal(*samples):
    return stats.kruskal(*samples).statistic


def homogeneity(scores: pd.DataFrame, n_resamples: int, seed: int) -> Homogeneity:
    """The two permutation tests on :func:`group_scores`' rows (at least two groups)."""
    names = list(dict.fromkeys(scores.group))
    if len(names) < 2:
        raise ValueError("a homogeneity test needs at least two groups")
    saw = [scores.saw_max[scores.group == g].to_numpy(float) for g in names]
    curve = [scores.curve[scores.group == g].to_numpy(float) for g in names]
    rng = np.random.default_rng(seed)
    p_saw = stats.permutation_test(saw, _chi2, permutation_type="independent", vectorized=True,
                                   n_resamples=n_resamples, alternative="greater",
                                   random_state=rng).pvalue
    p_curve = stats.permutation_test(curve, _kruskal, permutation_type="independent",
                                     vectorized=False, n_resamples=n_resamples,
                                     alternative="greater", random_state=rng).pvalue
    groups = (scores.groupby("group", sort=False)
              .agg(n=("seed", "size"), first_seed=("seed", "min"), last_seed=("seed", "max"),
                   saw_max=("saw_max", "sum"), curve=("curve", "mean"))
              .reset_index())
    return Homogeneity(groups, float(p_saw), float(p_curve), int(n_resamples))


def fisher_2x2(a_saw: int, a_n: int, b_saw: int, b_n: int) -> float:
    """Two-sided Fisher exact p of one group's saw-max count against another's."""
    return float(stats.fisher_exact([[a_saw, a_n - a_saw], [b_saw, b_n - b_saw]]).pvalue)
