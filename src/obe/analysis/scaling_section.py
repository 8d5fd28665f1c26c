"""The report section of the chain-scaling study (issue 12): each algorithm's verdict
(polynomial or not in N), the paper's method against the others, the fastest algorithm per
length, whether the budgets were generous, and the crossover of OQL's median time with the
controls'. The statistics, the table and the figure it reads are :mod:`obe.analysis.scaling`."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from obe.analysis.scaling import (CROSSOVER_WITH, GROWTH, METHOD, algo_label, crossover_value,
                                  fitted, ordered_algos)


def _verdict_line(algo: str, r, pct: int) -> tuple[str, bool]:
    """One algorithm's conclusion, and whether it counts as polynomial (deep exploration):
    median reached at every length and the power law the better fit."""
    reached_all = not r.not_reached
    if r.growth == GROWTH[2]:
        text = f"only {int(r.fit_lengths)} length(s) with a reached median, too few for a fit"
    else:
        text = (f"on N = {int(r.fit_n_min)}-{int(r.fit_n_max)} a {r.growth} fits better "
                f"(residual sums of squares of log time: power law {r.power_rss:.3f}, exponential "
                f"{r.exp_rss:.3f}); median ~ N^{r.exponent:.2f} ({pct}% CI "
                f"[{r.exponent_ci_low:.2f}, {r.exponent_ci_high:.2f}])")
        if r.growth == GROWTH[1] and r.exp_rate > 0:
            text += (f", or ~ e^({r.exp_rate:.3f} N): doubling every "
                     f"{math.log(2) / r.exp_rate:.1f} states")
    if reached_all:
        text = f"median reached at every length; {text}"
    else:
        text = (f"median not reached (more than half the seeds never saw the far reward within "
                f"the budget) at N = {r.not_reached.replace(' ', ', ')}; {text}")
    poly = reached_all and r.growth == GROWTH[0]
    text += (": polynomial in N over these lengths (the signature of deep exploration in Osband "
             "et al.'s test)" if poly else ": not shown to be polynomial in N within these budgets")
    return f"- **{algo_label(algo)}**: {text}.", poly


def _method_comparison(fits: pd.DataFrame) -> str:
    """OQL's exponent against every other fitted one (CI overlap)."""
    if METHOD not in fits.index or not np.isfinite(fits.loc[METHOD].exponent_ci_low):
        return ""
    o = fits.loc[METHOD]
    cmp = []
    for algo in ordered_algos(fits.index):
        r = fits.loc[algo]
        if algo == METHOD or not np.isfinite(r.exponent_ci_low):
            continue
        if o.exponent_ci_high < r.exponent_ci_low:
            word = "smaller than"
        elif o.exponent_ci_low > r.exponent_ci_high:
            word = "larger than"
        else:
            word = "not distinguishable (CIs overlap) from"
        note = (f" (fitted on N <= {int(r.fit_n_max)} only: not reached at N = "
                f"{r.not_reached.replace(' ', ', ')})" if r.not_reached else "")
        cmp.append(f"{word} {algo_label(algo)}'s {r.exponent:.2f}{note}")
    if not cmp:
        return ""
    return (f" {algo_label(METHOD)}'s exponent {o.exponent:.2f} [{o.exponent_ci_low:.2f}, "
            f"{o.exponent_ci_high:.2f}] is " + "; ".join(cmp) + ".")


def _fastest(df: pd.DataFrame) -> str:
    """Which algorithm has the smallest median at each length (the exponent says how the time
    grows, not which is faster at a given N)."""
    best = {}
    for n, g in df[df.km_median.notna()].groupby("n_states", sort=True):
        best[int(n)] = g.loc[g.km_median.idxmin()].algo
    if not best:
        return ""
    winners = list(dict.fromkeys(best.values()))
    if len(winners) == 1:
        return f" The smallest median at every length with one is {algo_label(winners[0])}'s."
    return (" The smallest median per length: "
            + ", ".join(f"N = {n}: {algo_label(a)}" for n, a in best.items()) + ".")


def _budget_check(df: pd.DataFrame) -> str:
    """Issue 24: does the fastest algorithm's median stay well inside each length's budget (so
    the budget rule, not the censoring, sets the slower algorithms' medians)? Where no median is
    reached at a length, the largest share of seeds that saw the far reward there."""
    fracs, none = [], []
    for n, g in df.groupby("n_states", sort=True):
        ok = g[g.km_median.notna()]
        if len(ok):
            r = ok.loc[ok.km_median.idxmin()]
            fracs.append((float(r.km_median / r.budget), int(n), r))
        else:
            r = g.loc[g.fraction_reached.idxmax()]
            none.append(f"N = {int(n)} (" + (f"{algo_label(r.algo)}'s {r.fraction_reached:.0%} of "
                                             "the seeds at most" if r.fraction_reached > 0 else
                                             "no seed saw the far reward") + ")")
    text = ""
    if fracs:
        f, n, r = max(fracs, key=lambda x: x[0])
        word = "well inside" if f <= WELL_INSIDE else "inside"
        text = (f"the fastest median stays {word} each budget where one is reached: at most "
                f"{f:.0%} of it (N = {n}: {algo_label(r.algo)}'s {r.km_median:,.0f} of "
                f"{int(r.budget):,} steps)")
    if none:
        text += ("; " if text else "") + ("no algorithm's median is reached at "
                                          + ", ".join(none) + ", within a budget "
                                          "of the same rule")
    return text[0].upper() + text[1:] + "." if text else ""


#: Issue 24: the fastest median at most this share of its budget counts as "well inside" it.
WELL_INSIDE = 0.2


def section_markdown(df: pd.DataFrame, *, table_md: str, figure_rel: str, floor: int,
                     per_n2: float, ci: float, gamma=None) -> str:
    """The report section: question, setup, figure, table and a conclusion generated from the
    fitted exponents (nothing in it is typed by hand); with ``gamma`` = (the discount check's
    generated sentence, its table's Markdown) also the discount check
    (:func:`obe.analysis.scaling_gamma.gamma_sentence` makes the sentence)."""
    pct = int(round(ci * 100))
    fits = fitted(df)
    lengths = sorted(set(df.n_states))
    intro = (
        "The paper measures exploration on one chain length (N = 50). The test of deep "
        "exploration of Osband et al. (2016), the paper's ref. [25], is how the time to the far "
        "reward grows with N: polynomially for deep exploration, exponentially for dithering. "
        f"Here every tabular algorithm runs on the N-Chain for N = {', '.join(map(str, lengths))} "
        f"with the main hyper-parameters and seeds ({int(df.n.min())} per length and algorithm), "
        f"horizon N + 9, and a budget of max({floor:,}, {per_n2:g} N^2) steps (a length whose "
        "runs equal the main chain runs reads them)" + _shorter(df) + ". Seeds that never see "
        "the far reward are "
        f"right-censored at the budget (Kaplan-Meier medians, {pct}% CIs); a median that is not "
        "reached is reported as such, never as the budget.\n")
    bullets, poly, other = [], [], []
    for algo in ordered_algos(fits.index):
        line, is_poly = _verdict_line(algo, fits.loc[algo], pct)
        bullets.append(line)
        (poly if is_poly else other).append(algo)
    summary = []
    if poly:
        summary.append("polynomial growth (power law, median reached at every length): "
                       + ", ".join(f"{algo_label(a)} (k = {fits.loc[a].exponent:.2f})"
                                   for a in poly))
    if other:
        summary.append("not shown polynomial: " + ", ".join(map(algo_label, other)))
    cross = _crossover_text(df, pct)
    budget = _budget_check(df)
    extra = []
    if gamma is not None:
        sentence, g_md = gamma
        extra = ["**Discount check** (generated from the table below): " + sentence, "", g_md]
    return "\n".join([
        intro, f"![chain_scaling]({figure_rel})\n", table_md,
        "**Conclusion** (generated from the fits above):\n", *bullets, "",
        "In short, " + "; ".join(summary) + "." + _method_comparison(fits) + _fastest(df), "",
        *([f"**Crossover** (generated from the table above): {cross}", ""] if cross else []),
        *([f"**Budget** (generated from the table above): {budget}", ""] if budget else []),
        *extra])


def _local_exponent(med: pd.DataFrame, algo: str):
    """(N_i, N_j, k): the slope of log(median) on log(N) between the two longest lengths,
    if both medians are reached; else None."""
    m = med[algo].iloc[-2:]
    if len(m) < 2 or not np.isfinite(m).all():
        return None
    n0, n1 = (int(x) for x in m.index)
    return n0, n1, float(np.log(m.iloc[1] / m.iloc[0]) / np.log(n1 / n0))


def _shorter(df: pd.DataFrame) -> str:
    """", except X (up to N = n only)" for algorithms not run at every length (scaling.max_n)."""
    top = int(df.n_states.max())
    last = df.groupby("algo").n_states.max()
    short = [f"{algo_label(a)} (up to N = {int(last[a])} only, `scaling.max_n`)"
             for a in ordered_algos(last.index) if last[a] < top]
    return (", except " + ", ".join(short)) if short else ""


def _crossover_text(df: pd.DataFrame, pct: int) -> str:
    """One sentence per pair of :data:`CROSSOVER_WITH` (issue 24), from the crossover columns."""
    if "crossover_kind" not in df.columns:
        return ""
    fits, a = fitted(df), algo_label(METHOD)
    n_max = int(df.n_states.max())
    med = df.pivot(index="n_states", columns="algo", values="km_median").sort_index()
    out = []
    for algo in ordered_algos(fits.index):
        r = fits.loc[algo]
        if not isinstance(r.crossover_kind, str):
            continue
        b, ci = algo_label(algo), crossover_value(r)
        ci = ci[ci.index("["):] if "[" in ci else ""
        if r.crossover_kind == "measured":
            lo = max(n for n in med.index if n < r.crossover_n)
            hi = min(n for n in med.index if n > r.crossover_n)
            text = (f"{a} overtakes {b}: {a}'s median time falls below {b}'s between N = {lo} "
                    f"and N = {hi}, crossing at N = {r.crossover_n:,.0f} ({pct}% CI "
                    f"{ci}, bootstrap over seeds)")
            if int(r.crossover_sign_changes) > 1:
                text += (f"; the ratio of the medians changes sign {int(r.crossover_sign_changes)} "
                         "times over the lengths, so the crossing is not clean")
            x, y = med.loc[n_max, METHOD], med.loc[n_max, algo]
            if not (np.isfinite(x) or np.isfinite(y)):
                text += f"; at N = {n_max} neither median is reached within the budget"
            else:
                text += (f"; {a} is faster at N = {n_max}" if r.crossover_faster_at_max else
                         f"; {b} is faster again at N = {n_max}")
        elif r.crossover_kind == "always faster":
            text = f"{a}'s median is not above {b}'s at N = {int(med.index.min())} already"
        else:
            x, y = med.loc[n_max, METHOD], med.loc[n_max, algo]
            ratio = (f" ({a}'s median {x / y:.1f} times {b}'s at N = {n_max})"
                     if np.isfinite(x) and np.isfinite(y) else "")
            if not (np.isfinite(x) or np.isfinite(y)):
                ratio = f" (at N = {n_max} neither median is reached within the budget)"
            text = f"no crossover of {a} with {b} within N <= {n_max}{ratio}"
            if r.crossover_kind == "extrapolated":
                where = ("beyond the measured lengths (an extrapolation)"
                         if r.crossover_n > n_max else
                         "inside the measured lengths, where the medians themselves do not "
                         "cross: the power laws do not describe both there")
                text += (f"; the two power-law fits meet at N = {r.crossover_n:,.0f} ({pct}% CI "
                         f"{ci}, bootstrap over seeds), {where}")
            else:
                text += f"; the power-law fits do not converge ({a}'s exponent is not the smaller)"
            local = [_local_exponent(med, x) for x in (METHOD, algo)]
            if all(local) and local[0][:2] == local[1][:2]:
                text += (f"; between the two longest lengths, N = {local[0][0]}-{local[0][1]}, "
                         f"the medians grow as N^{local[0][2]:.2f} ({a}) and N^{local[1][2]:.2f} "
                         f"({b})")
        out.append(text + ".")
    return " ".join(s[0].upper() + s[1:] for s in out)
