"""Beyond the paper: time to the far reward of the N-Chain against its length N (issue 12).

The deep-exploration test of Osband et al. (2016, the paper's ref. [25]): an agent that explores
deeply finds the far reward in a time polynomial in N, a dithering one in a time exponential in
N. The runs are the main chain runs at other lengths (:func:`obe.workflow.specs.scaling_spec`); this
module turns their per-seed scores into statistics, a table, a figure and the report section.

Statistics (every one respects censoring: a seed that never saw the far reward within its budget
is right-censored at the budget, never counted as a time):

* :func:`km_median`: the Kaplan-Meier estimate of the survival function S(t) = P(T > t) of the
  time T to the far reward (``scipy.stats.ecdf`` on ``scipy.stats.CensoredData``); the median is
  the smallest observed time with S(t) <= 1/2 (the usual KM median, as R's ``survfit``). Its 95%
  CI inverts scipy's pointwise log-log band of S (Brookmeyer and Crowley 1982): the low end is
  the first time the band's lower curve is <= 1/2, the high end the first time its upper curve
  is. Where S never reaches 1/2 (half the seeds or more censored) the median is "not reached"
  (NaN); likewise either end of the CI.
* :func:`fit_growth`: least squares of log(median) on log(N) over the lengths with a reached
  median (``scipy.stats.linregress``); the exponent's CI is the regression's Student-t interval
  (n - 2 degrees of freedom), so it reflects the scatter of the log-medians about the power law
  (curvature included), not the seeds' sampling error separately. The same points are also fitted
  by an exponential, log(median) on N; the model with the smaller residual sum of squares (both
  have two parameters) names the growth.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
from scipy import stats

from obe.analysis import aggregate
from obe.analysis.statistics import format_steps, km_median, t_interval

#: The paper's method: the conclusion compares every other algorithm's exponent with its one.
METHOD = "oql"
ALGO_ORDER = ("ql", "oiql", "bql", "oql")
#: Issue 24: the algorithms whose median time METHOD's is compared with, length by length.
CROSSOVER_WITH = ("ql", "oiql")
GROWTH = ("power law", "exponential", "too few lengths")


def fit_growth(lengths, medians, ci: float = 0.95, min_points: int = 3) -> dict:
    """Growth of the median time with N (see the module docstring): the power-law exponent with
    its t-interval, the exponential rate, both fits' residual sums of squares (log scale) and
    ``growth``, one of :data:`GROWTH`. NaN medians (not reached) are left out of the fit."""
    n = np.asarray(lengths, float)
    m = np.asarray(medians, float)
    ok = np.isfinite(m) & (m > 0)
    n, m = n[ok], m[ok]
    out = {"fit_lengths": int(n.size), "fit_n_min": float(n.min()) if n.size else math.nan,
           "fit_n_max": float(n.max()) if n.size else math.nan, "exponent": math.nan,
           "exponent_ci_low": math.nan, "exponent_ci_high": math.nan, "power_rss": math.nan,
           "exp_rate": math.nan, "exp_rss": math.nan, "growth": GROWTH[2]}
    if n.size < max(3, min_points):
        return out
    y = np.log(m)
    power = stats.linregress(np.log(n), y)
    expo = stats.linregress(n, y)
    half = stats.t.ppf(0.5 + ci / 2, n.size - 2) * power.stderr
    rss = lambda fit, x: float(np.sum((y - fit.intercept - fit.slope * x) ** 2))  # noqa: E731
    out.update(exponent=float(power.slope), exponent_ci_low=float(power.slope - half),
               exponent_ci_high=float(power.slope + half), power_rss=rss(power, np.log(n)),
               exp_rate=float(expo.slope), exp_rss=rss(expo, n))
    out["growth"] = GROWTH[0] if out["power_rss"] <= out["exp_rss"] else GROWTH[1]
    return out


# --------------------------------------------------------------------------- data
def chain_scores(paths) -> pd.DataFrame:
    """Per-seed scores (:func:`obe.analysis.aggregate.per_seed_scores`) of chain run tables at any
    lengths, with ``n_states`` read from each table's own run spec."""
    from obe.results.contract import read_run_tables

    frames = []
    for p in paths:
        runs = read_run_tables([p])
        spec = json.loads(runs.config.iloc[0])
        if spec.get("env") != "chain" or runs.config.nunique() != 1:
            raise ValueError(f"{p}: not a single chain run (env {spec.get('env')!r})")
        frames.append(aggregate.per_seed_scores(runs).assign(
            n_states=int(spec["model"]["n_states"])))
    if not frames:
        raise ValueError("chain_scores: no run tables given")
    df = pd.concat(frames, ignore_index=True)
    dup = df.duplicated(["n_states", "algo", "seed"])
    if dup.any():
        r = df[dup].iloc[0]
        raise ValueError(f"chain_scores: seed {r.seed} of {r.algo} at N = {r.n_states} twice")
    return df.sort_values(["n_states", "algo", "seed"]).reset_index(drop=True)


def scaling_table(scores: pd.DataFrame, ci: float, min_fit: int, resamples: int = 0,
                  seed: int = 0) -> pd.DataFrame:
    """Per (N, algo): seeds, budget, fraction reached/censored, KM median [CI], final return
    [Student-t CI]; per algorithm (repeated on its rows) the growth fit of :func:`fit_growth`
    and the lengths where the median was not reached; with ``resamples`` > 0 also the
    bootstrap over seeds (:mod:`obe.analysis.scaling_bootstrap`): the exponent's percentile CI
    and, on the rows of each of :data:`CROSSOVER_WITH`, its crossover with :data:`METHOD`."""
    rows = []
    for (n, algo), g in scores.groupby(["n_states", "algo"], sort=True):
        if g.budget.nunique() != 1:
            raise ValueError(f"N = {n}, {algo}: seeds with different budgets")
        km = km_median(g.steps_to_max.to_numpy(), g.reached.to_numpy(), ci)
        f, f_lo, f_hi = t_interval(g.final_return.to_numpy(), ci)
        rows.append({"n_states": int(n), "algo": algo, "n": km.n, "budget": int(g.budget.iloc[0]),
                     "fraction_reached": 1 - km.fraction_censored,
                     "fraction_censored": km.fraction_censored, "km_median": km.median,
                     "km_ci_low": km.ci_low, "km_ci_high": km.ci_high, "final_return": f,
                     "final_ci_low": f_lo, "final_ci_high": f_hi})
    df = pd.DataFrame(rows)
    fits = []
    for algo, g in df.groupby("algo"):
        fit = fit_growth(g.n_states, g.km_median, ci, min_fit)
        fit["not_reached"] = " ".join(str(n) for n in g.n_states[g.km_median.isna()])
        fits.append({"algo": algo, **fit})
    df = df.merge(pd.DataFrame(fits), on="algo")
    if resamples:
        df = df.merge(_bootstrap_columns(scores, df, ci, resamples, seed), on="algo", how="left")
    order = {a: i for i, a in enumerate(ALGO_ORDER)}
    df["_o"] = df.algo.map(order).fillna(99)
    return df.sort_values(["_o", "n_states"]).drop(columns="_o").reset_index(drop=True)


def _bootstrap_columns(scores: pd.DataFrame, df: pd.DataFrame, ci: float, resamples: int,
                       seed: int) -> pd.DataFrame:
    """Per algo: the bootstrap exponent interval and the crossover columns (issue 24)."""
    from obe.analysis import scaling_bootstrap as sb

    boot = sb.resample_medians(scores, resamples, seed)
    fit_lengths = {}
    for algo, g in df.groupby("algo"):
        lengths, point, _, _ = boot[algo]
        km = g.set_index("n_states").km_median.reindex(lengths).to_numpy()
        if not np.array_equal(point, km, equal_nan=True):  # the fast median must be KM's
            raise ValueError(f"{algo}: bootstrap medians {point} differ from the KM medians {km}")
        if g.growth.iloc[0] != GROWTH[2]:
            fit_lengths[algo] = g.n_states[g.km_median.notna()].tolist()
    out = sb.bootstrap_exponents(boot, fit_lengths, ci).assign(exponent_boot_resamples=resamples)
    cross = sb.crossovers(boot, METHOD, CROSSOVER_WITH, fit_lengths, ci)
    return out.merge(cross, on="algo", how="left") if len(cross) else out


def _fits(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop_duplicates("algo").set_index("algo")


def _exponent(r) -> str:
    if not np.isfinite(r.exponent):
        return "—"
    return f"{r.exponent:.2f} [{r.exponent_ci_low:.2f}, {r.exponent_ci_high:.2f}]"


def scaling_markdown(df: pd.DataFrame, ci: float) -> str:
    """The table as Markdown: per (N, algo) rows, then one row per algorithm's growth fit."""
    pct = int(round(ci * 100))
    lines = [f"| N | budget | algo | n | reached | KM median steps to far reward [{pct}% CI] | "
             f"final return [{pct}% CI] |", "|---|---|---|---|---|---|---|"]
    rank = df.algo.map({a: i for i, a in enumerate(ALGO_ORDER)}).fillna(99)
    for r in df.assign(_o=rank).sort_values(["n_states", "_o"]).itertuples():
        km = (f"{format_steps(r.km_median)} [{format_steps(r.km_ci_low)}, "
              f"{format_steps(r.km_ci_high)}]")
        lines.append(f"| {r.n_states} | {r.budget:,} | {r.algo.upper()} | {r.n} | "
                     f"{r.fraction_reached:.0%} | {km} | {r.final_return:.3f} "
                     f"[{r.final_ci_low:.3f}, {r.final_ci_high:.3f}] |")
    boot = "exponent_boot_low" in df.columns
    lines += ["", f"| algo | lengths fitted | exponent k, median ~ N^k [{pct}% CI] | "
                  + (f"k: bootstrap over seeds, {pct}% CI | " if boot else "")
                  + "RSS power law / exponential | growth | median not reached at N |",
              "|---|---|---|---|---|---|" + ("---|" if boot else "")]
    for algo, r in _fits(df).iterrows():
        rss = ("—" if not np.isfinite(r.power_rss) else f"{r.power_rss:.3f} / {r.exp_rss:.3f}")
        span = (f" (N = {int(r.fit_n_min)}-{int(r.fit_n_max)})" if r.fit_lengths else "")
        lines.append(f"| {algo.upper()} | {r.fit_lengths}{span} | {_exponent(r)} | "
                     + (f"{_boot_exponent(r)} | " if boot else "")
                     + f"{rss} | {r.growth} | {r.not_reached or '—'} |")
    if "crossover_kind" in df.columns:
        lines += ["", f"| pair | crossover N of the medians [{pct}% CI] | how | sign changes "
                      f"of log(median ratio) over N | {_label(METHOD)} faster at "
                      f"N = {int(df.n_states.max())} |", "|---|---|---|---|---|"]
        fits = _fits(df)
        for algo in _algos(fits.index):
            r = fits.loc[algo]
            if not isinstance(r.crossover_kind, str):
                continue
            lines.append(f"| {_label(METHOD)} vs {_label(algo)} | {_crossover_value(r)} | "
                         f"{_CROSS_HOW[r.crossover_kind]} | {int(r.crossover_sign_changes)} | "
                         f"{_faster_at_max(df, algo, r)} |")
    caption = (
        f"\n*Steps to the far reward: training steps until s_N's reward 1 was first observed. "
        f"Seeds that never observed it within the budget are right-censored at the budget; the "
        f"median and its {pct}% CI are Kaplan-Meier estimates (scipy.stats.ecdf on CensoredData; "
        f"the CI inverts the pointwise log-log band of the survival function, Brookmeyer-"
        f"Crowley). \"not reached\": the survival function (or its band) stays above 1/2 within "
        f"the budget (for the median: more than half the seeds censored); no time is reported "
        f"then. "
        f"Final return: expected undiscounted return of the greedy (majority-vote) policy at the "
        f"end of the budget, exact from the model, Student-t {pct}% CI over seeds. Exponent k: "
        f"least squares of log(median) on log(N) over the lengths with a reached median, with the "
        f"regression's Student-t {pct}% CI (n - 2 dof: scatter about the power law, not the "
        f"seeds' sampling error); growth: the better fit (smaller residual sum of squares of "
        f"log(median)) of a power law and an exponential, log(median) on N."
        + (f" Bootstrap over seeds: the seeds of every (N, algo) resampled with replacement, "
           f"independently, {int(df.exponent_boot_resamples.iloc[0]):,} times (seeded), the KM "
           f"medians and the fit redone on each; percentile {pct}% CI (replicates with a median "
           f"not reached at a fitted length left out: "
           + ", ".join(f"{a.upper()} {int(r.exponent_boot_dropped)}"
                       for a, r in _fits(df).iterrows() if np.isfinite(r.exponent_boot_low))
           + ")." if boot else "")
        + (f" Crossover: the N where {_label(METHOD)}'s median stops being the larger: between "
           f"the two measured lengths where the log of the ratio of the medians changes sign, "
           f"log-linearly interpolated (a median not reached counts as the budget); where it "
           f"never changes sign, where the two power-law fits meet (an extrapolation, only if "
           f"{_label(METHOD)}'s exponent is the smaller); its CI is the same statistic over the "
           f"bootstrap replicates (\"> N\": in more than {(1 - ci) / 2:.1%} of them it does not "
           f"happen)." if "crossover_kind" in df.columns else "")
        + "*\n")
    return "\n".join(lines) + "\n" + caption


def _faster_at_max(df: pd.DataFrame, algo: str, r) -> str:
    top = df[df.n_states == df.n_states.max()].set_index("algo").km_median
    if not (np.isfinite(top.get(METHOD, np.nan)) or np.isfinite(top.get(algo, np.nan))):
        return "— (neither median reached)"
    return "yes" if r.crossover_faster_at_max else "no"


def _boot_exponent(r) -> str:
    if not np.isfinite(r.exponent_boot_low):
        return "—"
    return f"[{r.exponent_boot_low:.2f}, {r.exponent_boot_high:.2f}]"


_CROSS_HOW = {"measured": "measured (the medians cross between measured lengths)",
              "extrapolated": "no crossover within the lengths; where the power-law fits meet",
              "none": "no crossover within the lengths; the fits do not converge",
              "always faster": "none to find: not slower at the shortest length"}


def _crossover_value(r) -> str:
    """``N [low, high]``; an open end: "> longest length" (measured: no crossing within the
    lengths in that many replicates), "never" (extrapolated: the replicates' fits diverge),
    "< shortest length" (not slower there already)."""
    if not np.isfinite(r.crossover_n):
        return "—"

    def end(x):
        if np.isposinf(x):
            return f"> {int(r.crossover_n_max)}" if r.crossover_kind == "measured" else "never"
        if np.isneginf(x):
            return f"< {int(r.crossover_n_min)}"
        return f"{x:,.0f}"

    return f"{r.crossover_n:,.0f} [{end(r.crossover_ci_low)}, {end(r.crossover_ci_high)}]"


def _label(algo: str) -> str:
    return algo.upper()


def _algos(index) -> list[str]:
    return [a for a in ALGO_ORDER if a in index] + sorted(set(index) - set(ALGO_ORDER))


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
    return f"- **{_label(algo)}**: {text}.", poly


def _method_comparison(fits: pd.DataFrame) -> str:
    """OQL's exponent against every other fitted one (CI overlap)."""
    if METHOD not in fits.index or not np.isfinite(fits.loc[METHOD].exponent_ci_low):
        return ""
    o = fits.loc[METHOD]
    cmp = []
    for algo in _algos(fits.index):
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
        cmp.append(f"{word} {_label(algo)}'s {r.exponent:.2f}{note}")
    if not cmp:
        return ""
    return (f" {_label(METHOD)}'s exponent {o.exponent:.2f} [{o.exponent_ci_low:.2f}, "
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
        return f" The smallest median at every length with one is {_label(winners[0])}'s."
    return (" The smallest median per length: "
            + ", ".join(f"N = {n}: {_label(a)}" for n, a in best.items()) + ".")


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
            none.append(f"N = {int(n)} (" + (f"{_label(r.algo)}'s {r.fraction_reached:.0%} of "
                                             "the seeds at most" if r.fraction_reached > 0 else
                                             "no seed saw the far reward") + ")")
    text = ""
    if fracs:
        f, n, r = max(fracs, key=lambda x: x[0])
        word = "well inside" if f <= WELL_INSIDE else "inside"
        text = (f"the fastest median stays {word} each budget where one is reached: at most "
                f"{f:.0%} of it (N = {n}: {_label(r.algo)}'s {r.km_median:,.0f} of "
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
    fits = _fits(df)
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
    for algo in _algos(fits.index):
        line, is_poly = _verdict_line(algo, fits.loc[algo], pct)
        bullets.append(line)
        (poly if is_poly else other).append(algo)
    summary = []
    if poly:
        summary.append("polynomial growth (power law, median reached at every length): "
                       + ", ".join(f"{_label(a)} (k = {fits.loc[a].exponent:.2f})" for a in poly))
    if other:
        summary.append("not shown polynomial: " + ", ".join(map(_label, other)))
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
    short = [f"{_label(a)} (up to N = {int(last[a])} only, `scaling.max_n`)"
             for a in _algos(last.index) if last[a] < top]
    return (", except " + ", ".join(short)) if short else ""


def _crossover_text(df: pd.DataFrame, pct: int) -> str:
    """One sentence per pair of :data:`CROSSOVER_WITH` (issue 24), from the crossover columns."""
    if "crossover_kind" not in df.columns:
        return ""
    fits, a = _fits(df), _label(METHOD)
    n_max = int(df.n_states.max())
    med = df.pivot(index="n_states", columns="algo", values="km_median").sort_index()
    out = []
    for algo in _algos(fits.index):
        r = fits.loc[algo]
        if not isinstance(r.crossover_kind, str):
            continue
        b, ci = _label(algo), _crossover_value(r)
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


# --------------------------------------------------------------------------- figure
def figure_chain_scaling(df: pd.DataFrame, path, ci: float = 0.95) -> None:
    """Log-log: KM median steps to the far reward against N per algorithm with its CI band,
    medians not reached marked at the budget, the budget, reference slopes N^2 and 2^N, and a
    vertical line where OQL's median crosses another's between measured lengths."""
    import matplotlib.pyplot as plt

    from obe.plots import LABEL, PALETTE, _style, save

    _style()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    budget = df.drop_duplicates("n_states").sort_values("n_states")
    top = budget.budget.max() * 4
    algos = [a for a in ALGO_ORDER if a in set(df.algo)]
    for i, algo in enumerate(algos):
        g = df[df.algo == algo].sort_values("n_states")
        x = g.n_states.to_numpy(float) * 10 ** (0.012 * (i - (len(algos) - 1) / 2))  # dodge
        med = g.km_median.to_numpy()
        ok = np.isfinite(med)
        lo = np.where(np.isfinite(g.km_ci_low), g.km_ci_low, np.nan)
        hi = np.where(np.isfinite(g.km_ci_high), g.km_ci_high, g.budget)  # open end: to the budget
        band = np.isfinite(lo)
        ax.fill_between(x, np.where(band, lo, np.nan), np.where(band, hi, np.nan),
                        color=PALETTE[algo], alpha=0.18, lw=0)
        ax.plot(x[ok], med[ok], "o-", color=PALETTE[algo], ms=4, lw=1.4,
                label=LABEL.get(algo, algo))
        if (~ok).any():
            ax.plot(x[~ok], g.budget.to_numpy()[~ok], "^", color=PALETTE[algo], ms=7, mfc="none",
                    mew=1.2)
    if "crossover_kind" in df.columns:  # issue 24: where OQL's median crosses another's
        for algo, r in _fits(df).iterrows():
            if r.crossover_kind == "measured":
                ax.axvline(r.crossover_n, color=PALETTE.get(algo, "0.3"), ls="--", lw=0.8,
                           alpha=0.8, label=f"{_label(METHOD)} = {_label(algo)}, "
                                            f"N = {r.crossover_n:,.0f}")
    ax.plot(budget.n_states, budget.budget, ":", color="0.4", lw=1, label="budget")
    ax.plot([], [], "^", color="0.3", mfc="none", label="median not reached (> budget)")
    reached = df[df.km_median.notna()]
    if len(reached):
        n0 = reached.n_states.min()
        t0 = reached[reached.n_states == n0].km_median.min()
        grid = np.linspace(budget.n_states.min(), budget.n_states.max(), 200)
        ax.plot(grid, t0 * (grid / n0) ** 2, "--", color="0.55", lw=0.9, label=r"$\propto N^2$")
        with np.errstate(over="ignore"):
            expo = t0 * 2.0 ** (grid - n0)
        ax.plot(grid[expo < top * 10], expo[expo < top * 10], "-.", color="0.55", lw=0.9,
                label=r"$\propto 2^N$")
        ax.set_ylim(max(t0 / 5, 1), top)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(budget.n_states)
    ax.set_xticklabels([str(n) for n in budget.n_states])
    ax.minorticks_off()
    ax.set_xlabel("chain length N")
    ax.set_ylabel("steps to the far reward (KM median)")
    ax.set_title(f"N-Chain: time to the far reward (n={int(df.n.min())} seeds, "
                 f"{int(round(ci * 100))}% CI)")
    ax.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1))
    save(fig, path)
    plt.close(fig)
