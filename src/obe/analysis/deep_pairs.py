"""The deep finals' verdicts as tests of a difference (issue 35): the paper's method (ODQN)
against each baseline on the final seeds, one paired difference per seed, instead of asking
whether two confidence intervals overlap (overlap shows only that no difference was detected;
it cannot show that two curves are alike).

Per (env, baseline, score): the mean of ODQN - baseline over the seeds both ran (every
algorithm's finals run the same seeds, each from its own seed, so the pairs are independent
across seeds and the paired Student-t interval is valid whatever their correlation), its CI, the
two one-sided tests' interval and the verdict at the env's equivalence margin
(:func:`obe.analysis.statistics.equivalence`; config ``deep_width.margin``, the same margin as
the width table's, on the same scale of returns). Scores: the curve mean (AUC, the paper's and
the grid's criterion) and the final return. Tables in, tables out.
"""
from __future__ import annotations

import pandas as pd

from obe.analysis.aggregate import METHOD
from obe.analysis.statistics import equivalence
from obe.analysis.width import verdict_class

#: The scores compared, per-seed columns of :func:`obe.analysis.aggregate.per_seed_scores`,
#: with their names in the table.
SCORES = {"auc": "curve mean (AUC)", "final_return": "final return"}

COLUMNS = ["env", "method", "baseline", "score", "n", "delta", "delta_low", "delta_high",
           "tost_low", "tost_high", "p_tost", "min_margin", "margin", "verdict", "outcome"]
#: ``outcome``: the verdict's class for the report (:data:`obe.analysis.width.CLASSES`: the
#: method beats the baseline, is equivalent, not shown either way, or is worse).


def pairs_table(scores: pd.DataFrame, margins: dict, ci: float) -> pd.DataFrame:
    """``scores``: per-seed scores of the deep finals (env, algo, seed, auc, final_return, ...),
    one or more envs; ``margins``: env (as in ``scores.env``) -> equivalence margin > 0."""
    method = METHOD["deep"]
    rows = []
    for env, g in scores.groupby("env", sort=True):
        if env not in margins:
            raise ValueError(f"no equivalence margin for {env!r} (margins: {sorted(margins)})")
        by_algo = {a: s.set_index("seed") for a, s in g.groupby("algo")}
        if method not in by_algo:
            raise ValueError(f"{env}: no {method} scores to compare (algos: {sorted(by_algo)})")
        mine = by_algo[method]
        for base in sorted(a for a in by_algo if a != method):
            other = by_algo[base]
            if set(other.index) != set(mine.index):
                raise ValueError(f"{env}: {method} ran seeds {sorted(mine.index)[:3]}..., "
                                 f"{base} {sorted(other.index)[:3]}...: a paired difference "
                                 "needs the same seeds")
            other = other.reindex(mine.index)
            for col in SCORES:
                e = equivalence((mine[col] - other[col]).to_numpy(), float(margins[env]), ci)
                rows.append([env, method, base, col, len(mine), e.mean, e.low, e.high,
                             e.tost_low, e.tost_high, e.p_tost, e.min_margin, e.margin,
                             e.verdict, verdict_class(e.verdict)])
    return pd.DataFrame(rows, columns=COLUMNS)


def pairs_markdown(table: pd.DataFrame, ci: float) -> str:
    pct, tpct = int(round(ci * 100)), int(round((2 * ci - 1) * 100))
    lines = [f"| env | difference | score | n | mean [{pct}% CI] | [{tpct}% CI] "
             "| smallest margin shown | verdict (margin) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        d = 3 if abs(r.margin) < 5 else 1
        lines.append(
            f"| {r.env} | {r.method.upper()} - {r.baseline.upper()} | {SCORES[r.score]} | {r.n} "
            f"| {r.delta:+.{d}f} [{r.delta_low:.{d}f}, {r.delta_high:.{d}f}] "
            f"| [{r.tost_low:.{d}f}, {r.tost_high:.{d}f}] | {r.min_margin:.{d}f} "
            f"| {r.verdict} |")
    caption = (
        f"\n*The deep finals, paired by seed: the paper's method minus each baseline, per seed, on "
        f"the curve mean (AUC) and the final return; mean with its {pct}% Student-t CI, the "
        f"{tpct}% interval of the two one-sided tests (Schuirmann's TOST), the smallest margin "
        f"that interval shows, and the verdict at the env's margin (config `deep_width.margin`, "
        f"5% of the env's range of returns): \"different\" when the {pct}% CI excludes 0, "
        f"\"equivalent\" when the {tpct}% interval lies inside +-margin, otherwise no difference "
        f"detected and no equivalence shown. Each row is one comparison at {pct}%, uncorrected "
        f"for the table's {len(table)}.*\n")
    return "\n".join(lines) + "\n" + caption
