"""Beyond the paper: time to the far reward of the N-Chain against its length N (issue 12).

The deep-exploration test of Osband et al. (2016, the paper's ref. [25]): an agent that explores
deeply finds the far reward in a time polynomial in N, a dithering one in a time exponential in
N. The runs are the main chain runs at other lengths (:func:`obe.workflow.specs.scaling_spec`); this
module turns their per-seed scores into statistics, a table and a figure (the report section:
:mod:`obe.analysis.scaling_section`).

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

from obe import catalog
from obe.analysis import aggregate
from obe.analysis.statistics import format_steps, km_median, t_interval

#: The paper's method: the conclusion compares every other algorithm's exponent with its one.
METHOD = catalog.method(catalog.TABULAR)
ALGO_ORDER = catalog.names(catalog.TABULAR)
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


def fitted(df: pd.DataFrame) -> pd.DataFrame:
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
    for algo, r in fitted(df).iterrows():
        rss = ("—" if not np.isfinite(r.power_rss) else f"{r.power_rss:.3f} / {r.exp_rss:.3f}")
        span = (f" (N = {int(r.fit_n_min)}-{int(r.fit_n_max)})" if r.fit_lengths else "")
        lines.append(f"| {algo.upper()} | {r.fit_lengths}{span} | {_exponent(r)} | "
                     + (f"{_boot_exponent(r)} | " if boot else "")
                     + f"{rss} | {r.growth} | {r.not_reached or '—'} |")
    if "crossover_kind" in df.columns:
        lines += ["", f"| pair | crossover N of the medians [{pct}% CI] | how | sign changes "
                      f"of log(median ratio) over N | {algo_label(METHOD)} faster at "
                      f"N = {int(df.n_states.max())} |", "|---|---|---|---|---|"]
        fits = fitted(df)
        for algo in ordered_algos(fits.index):
            r = fits.loc[algo]
            if not isinstance(r.crossover_kind, str):
                continue
            lines.append(f"| {algo_label(METHOD)} vs {algo_label(algo)} | {crossover_value(r)} | "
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
                       for a, r in fitted(df).iterrows() if np.isfinite(r.exponent_boot_low))
           + ")." if boot else "")
        + (f" Crossover: the N where {algo_label(METHOD)}'s median stops being the larger: between "
           f"the two measured lengths where the log of the ratio of the medians changes sign, "
           f"log-linearly interpolated (a median not reached counts as the budget); where it "
           f"never changes sign, where the two power-law fits meet (an extrapolation, only if "
           f"{algo_label(METHOD)}'s exponent is the smaller); its CI is the same statistic over "
           f"the bootstrap replicates (\"> N\": in more than {(1 - ci) / 2:.1%} of them it does "
           f"not happen)." if "crossover_kind" in df.columns else "")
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


def crossover_value(r) -> str:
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


def algo_label(algo: str) -> str:
    return catalog.label(algo)


def ordered_algos(index) -> list[str]:
    return [a for a in ALGO_ORDER if a in index] + sorted(set(index) - set(ALGO_ORDER))


# --------------------------------------------------------------------------- figure
def figure_chain_scaling(df: pd.DataFrame, path, ci: float = 0.95) -> None:
    """Log-log: KM median steps to the far reward against N per algorithm with its CI band,
    medians not reached marked at the budget, the budget, reference slopes N^2 and 2^N, and a
    vertical line where OQL's median crosses another's between measured lengths."""
    import matplotlib.pyplot as plt

    from obe.plots import _style, algo_order, color, label, save

    _style()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    budget = df.drop_duplicates("n_states").sort_values("n_states")
    top = budget.budget.max() * 4
    algos = algo_order(df.algo)  # a name ALGO_ORDER does not know is drawn too
    for i, algo in enumerate(algos):
        g = df[df.algo == algo].sort_values("n_states")
        x = g.n_states.to_numpy(float) * 10 ** (0.012 * (i - (len(algos) - 1) / 2))  # dodge
        med = g.km_median.to_numpy()
        ok = np.isfinite(med)
        lo = np.where(np.isfinite(g.km_ci_low), g.km_ci_low, np.nan)
        hi = np.where(np.isfinite(g.km_ci_high), g.km_ci_high, g.budget)  # open end: to the budget
        band = np.isfinite(lo)
        ax.fill_between(x, np.where(band, lo, np.nan), np.where(band, hi, np.nan),
                        color=color(algo), alpha=0.18, lw=0)
        ax.plot(x[ok], med[ok], "o-", color=color(algo), ms=4, lw=1.4,
                label=label(algo))
        if (~ok).any():
            ax.plot(x[~ok], g.budget.to_numpy()[~ok], "^", color=color(algo), ms=7, mfc="none",
                    mew=1.2)
    if "crossover_kind" in df.columns:  # issue 24: where OQL's median crosses another's
        for algo, r in fitted(df).iterrows():
            if r.crossover_kind == "measured":
                ax.axvline(r.crossover_n, color=color(algo), ls="--", lw=0.8,
                           alpha=0.8, label=f"{algo_label(METHOD)} = {algo_label(algo)}, "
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
