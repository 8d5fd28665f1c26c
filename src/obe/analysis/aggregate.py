"""Run tables -> summary tables (analysis only; plotting lives in :mod:`obe.plots`).

* :func:`curves`: per (algo, metric, step) the mean over seeds with a
  Student-t 95% confidence interval (the paper's "95% confidence intervals").
* :func:`per_seed_scores`: one row per (algo, seed): final return, area under
  the curve (mean evaluation return over all evaluation points, the paper's
  grid-search criterion), steps to the maximum reward and whether it was reached.
* :func:`summary_table`: per (env, algo) the paper's statistics plus rliable's
  IQM with a stratified-bootstrap CI and the probability that OQL/ODQN improves
  on each baseline, and the Kaplan-Meier median of the steps to the maximum
  reward (censored seeds right-censored at the budget; :func:`obe.analysis.statistics.km_median`).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe import catalog, results
from obe.analysis.statistics import format_steps, km_median, t_interval

#: The paper's method in each half; probability of improvement is reported against it.
METHOD = {"tabular": catalog.method(catalog.TABULAR), "deep": catalog.method(catalog.DEEP)}


def curves(runs: pd.DataFrame, ci: float = 0.95) -> pd.DataFrame:
    """Learning curves with confidence bands, from the concatenated run tables of one env."""
    keep = runs[runs.metric.isin([results.EVAL_RETURN, results.TRAIN_RETURN])]
    rows = []
    for (env, algo, metric, step), g in keep.groupby(["env", "algo", "metric", "step"], sort=True):
        mean, lo, hi = t_interval(g.value.to_numpy(), ci)
        rows.append((env, algo, metric, int(step), int(g.value.notna().sum()), mean, lo, hi))
    return pd.DataFrame(rows, columns=["env", "algo", "metric", "step", "n", "mean", "ci_low",
                                       "ci_high"])


def per_seed_scores(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (env, algo, seed) with the scalar scores of that seed."""
    ev = runs[runs.metric == results.EVAL_RETURN]
    last = ev.loc[ev.groupby(["env", "algo", "seed"]).step.idxmax()]
    out = last[["env", "algo", "seed", "value"]].rename(columns={"value": "final_return"})
    auc = ev.groupby(["env", "algo", "seed"]).value.mean().rename("auc").reset_index()
    out = out.merge(auc, on=["env", "algo", "seed"])
    for metric, col in ((results.STEPS_TO_MAX, "steps_to_max"), (results.MAX_REACHED, "reached")):
        m = runs[runs.metric == metric][["env", "algo", "seed", "value", "step"]]
        m = m.rename(columns={"value": col, "step": "budget" if col == "steps_to_max" else "_b"})
        out = out.merge(m.drop(columns=[c for c in m.columns if c == "_b"]),
                        on=["env", "algo", "seed"])
    out["reached"] = out["reached"].astype(bool)
    return out.sort_values(["env", "algo", "seed"]).reset_index(drop=True)


def _rs(seed: int, *names: str) -> np.random.RandomState:
    """A bootstrap stream keyed by the base seed and names (stable across runs and platforms).

    rliable 1.2.0's ``StratifiedBootstrap.update_indices`` draws from the *global* numpy RNG
    and ignores ``random_state`` (so its "seeded" intervals change from run to run). We
    therefore also seed the global RNG with the same key, inside :func:`_global_seed`.
    """
    import zlib

    return np.random.RandomState([seed, zlib.crc32("/".join(names).encode())])


class _global_seed:
    """Seed numpy's global RNG for the duration of a rliable call, then restore it."""

    def __init__(self, seed: int, *names: str):
        import zlib

        self.key = [seed, zlib.crc32("/".join(names).encode())]

    def __enter__(self):
        self.saved = np.random.get_state()
        np.random.seed(self.key)

    def __exit__(self, *exc):
        np.random.set_state(self.saved)


def interquartile_mean(scores: np.ndarray) -> float:
    """rliable's ``aggregate_iqm`` (scipy's 25% ``trim_mean`` over every entry), bit for bit,
    without scipy's per-call argument machinery (issue 37: the bootstrap calls it 2,000 times
    per interval; ~150 us each through scipy, ~10 us here). Same partition, same slice, same
    ``np.mean``, so the same float; NaN input goes to rliable itself."""
    a = np.asarray(scores, dtype=float).ravel()
    if a.size == 0 or np.isnan(a).any():
        import rliable.metrics as rm

        return rm.aggregate_iqm(scores)
    low = int(0.25 * a.size)
    high = a.size - low
    return np.mean(np.partition(a, (low, high - 1))[low:high])


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """rliable's ``probability_of_improvement`` (per task P(X > Y) + P(X = Y) / 2, the
    Mann-Whitney U over n_x n_y, averaged over tasks; 0.5 where the columns are equal), bit for
    bit: U counted directly is the same float as scipy's rank-sum U (both are sums of halves,
    exact in float64), divided and averaged as rliable does. NaN input goes to rliable."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if np.isnan(x).any() or np.isnan(y).any():
        import rliable.metrics as rm

        return rm.probability_of_improvement(x, y)
    probs = []
    for task in range(x.shape[1]):
        a, b = x[:, task], y[:, task]
        if np.array_equal(a, b):
            probs.append(0.5)
            continue
        u = (np.count_nonzero(a[:, None] > b[None, :])
             + 0.5 * np.count_nonzero(a[:, None] == b[None, :]))
        probs.append(np.float64(u) / (x.shape[0] * y.shape[0]))
    return np.mean(probs)


def summary_table(scores: pd.DataFrame, half: str, ci: float, reps: int, seed: int) -> pd.DataFrame:
    """Per (env, algo): final return [CI], AUC [CI], median steps-to-max, fraction reached,
    Kaplan-Meier median steps-to-max [CI] (NaN: not reached), IQM [stratified bootstrap CI]
    and P(method > algo) [CI] of the final return and of the AUC."""
    import warnings

    import rliable.library as rly

    method = METHOD[half]
    rows = []
    for env, g_env in scores.groupby("env", sort=True):
        # IQM and P(improvement) of the final return (the streams keyed as before: these
        # columns are unchanged) and of the AUC, the verdicts' score (issue 35 item 4)
        iqm, iqm_ci, poi, poi_ci = {}, {}, {}, {}
        for col, tag in (("final_return", ()), ("auc", ("auc",))):
            values = {a: g.sort_values("seed")[col].to_numpy()[:, None]
                      for a, g in g_env.groupby("algo")}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FutureWarning)
                # one bootstrap stream per (env, algo) / (env, pair): an interval never depends
                # on which other algorithms are in the table
                for a, x in values.items():
                    with _global_seed(seed, env, a, *tag):
                        pe, ci_ = rly.get_interval_estimates(
                            {a: x}, lambda v: np.array([interquartile_mean(v)]), reps=reps,
                            confidence_interval_size=ci, random_state=_rs(seed, env, a, *tag))
                    iqm[col, a], iqm_ci[col, a] = pe[a], ci_[a]
                for a in values:
                    if method in values and a != method:
                        key = f"{method},{a}"
                        with _global_seed(seed, env, key, *tag):
                            pe, ci_ = rly.get_interval_estimates(
                                {key: (values[method], values[a])},
                                probability_of_improvement, reps=reps,
                                confidence_interval_size=ci,
                                random_state=_rs(seed, env, key, *tag))
                        poi[col, key], poi_ci[col, key] = pe[key], ci_[key]
        for algo, g in g_env.groupby("algo", sort=False):
            f_mean, f_lo, f_hi = t_interval(g.final_return.to_numpy(), ci)
            a_mean, a_lo, a_hi = t_interval(g.auc.to_numpy(), ci)
            key = f"{method},{algo}"
            km = km_median(g.steps_to_max.to_numpy(), g.reached.to_numpy(), ci)
            rows.append({
                "env": env, "algo": algo, "n": len(g),
                "final_return": f_mean, "final_ci_low": f_lo, "final_ci_high": f_hi,
                "auc": a_mean, "auc_ci_low": a_lo, "auc_ci_high": a_hi,
                "median_steps_to_max": float(np.median(g.steps_to_max)),
                "km_median_steps_to_max": km.median, "km_ci_low": km.ci_low,
                "km_ci_high": km.ci_high,
                "fraction_reached": float(g.reached.mean()),
                "budget": int(g.budget.iloc[0]),
                **_bootstrap_columns(iqm, iqm_ci, poi, poi_ci, algo, key),
            })
    order = {a: i for i, a in enumerate(catalog.ALGORITHMS)}  # the registry's order
    df = pd.DataFrame(rows)
    df["_o"] = df.algo.map(order).fillna(99)
    return df.sort_values(["env", "_o"]).drop(columns="_o").reset_index(drop=True)


def _bootstrap_columns(iqm, iqm_ci, poi, poi_ci, algo: str, key: str) -> dict:
    """A row's IQM and P(improvement) columns: the final return's (``iqm_final``,
    ``p_improve``, as before) and the AUC's (``iqm_auc``, ``p_improve_auc``)."""
    out = {}
    for col, iq, pi in (("final_return", "iqm_final", "p_improve"), ("auc", "iqm_auc",
                                                                      "p_improve_auc")):
        lo_hi = ("iqm_ci_low", "iqm_ci_high") if col == "final_return" else (
            "iqm_auc_ci_low", "iqm_auc_ci_high")
        out[iq] = float(iqm[col, algo][0])
        out[lo_hi[0]], out[lo_hi[1]] = (float(iqm_ci[col, algo][0][0]),
                                        float(iqm_ci[col, algo][1][0]))
        have = (col, key) in poi
        out[pi] = float(np.ravel(poi[col, key])[0]) if have else np.nan
        out[f"{pi}_ci_low"] = float(np.ravel(poi_ci[col, key])[0]) if have else np.nan
        out[f"{pi}_ci_high"] = float(np.ravel(poi_ci[col, key])[1]) if have else np.nan
    return out


#: ``half`` of the table that joins both halves' rows (:func:`joined_summary`).
BOTH = "both"


def joined_summary(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The halves' summary tables (``{"tabular": df, "deep": df}``) as one, with a first column
    ``half``: the same rows and numbers, read from the per-half tables (nothing recomputed)."""
    unknown = sorted(set(tables) - set(METHOD))
    if unknown:
        raise ValueError(f"joined_summary: unknown half(s) {unknown}; known: {list(METHOD)}")
    cols = [list(df.columns) for df in tables.values()]
    if any(c != cols[0] for c in cols):
        raise ValueError("joined_summary: the halves' tables have different columns")
    return pd.concat([df.assign(half=h)[["half", *df.columns]] for h, df in tables.items()],
                     ignore_index=True)


def summary_markdown(df: pd.DataFrame, half: str, ci: float, reps: int) -> str:
    """The summary table as Markdown with a caption stating n and the CI methods.
    ``half`` is ``"tabular"``, ``"deep"`` or :data:`BOTH` (rows of both halves, as from
    :func:`joined_summary`: "method" is each row's half's method, the paper's OQL or ODQN;
    not "ours", which marks this artifact's own choices: issue 35)."""
    method = "method" if half == BOTH else METHOD[half]
    pct = int(round(ci * 100))
    lines = [
        f"| env | algo | n | final return [{pct}% CI] | AUC [{pct}% CI] | median steps to max "
        f"| KM median steps to max [{pct}% CI] | reached | IQM final [{pct}% CI] "
        f"| P({method} > algo) final [{pct}% CI] | IQM AUC [{pct}% CI] "
        f"| P({method} > algo) AUC [{pct}% CI] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in df.itertuples():
        poi = ("—" if np.isnan(r.p_improve) else
               f"{r.p_improve:.2f} [{r.p_improve_ci_low:.2f}, {r.p_improve_ci_high:.2f}]")
        poi_auc = ("—" if np.isnan(r.p_improve_auc) else
                   f"{r.p_improve_auc:.2f} [{r.p_improve_auc_ci_low:.2f}, "
                   f"{r.p_improve_auc_ci_high:.2f}]")
        # more than half censored: the median is the budget, not a time (issue 35 item 4)
        med = "not reached" if r.fraction_reached < 0.5 else f"{r.median_steps_to_max:,.0f}"
        km = (f"{format_steps(r.km_median_steps_to_max)} [{format_steps(r.km_ci_low)}, "
              f"{format_steps(r.km_ci_high)}]")
        lines.append(
            f"| {r.env} | {r.algo.upper()} | {r.n} | {r.final_return:.3f} [{r.final_ci_low:.3f}, "
            f"{r.final_ci_high:.3f}] | {r.auc:.3f} [{r.auc_ci_low:.3f}, {r.auc_ci_high:.3f}] | "
            f"{med} | {km} | {r.fraction_reached:.0%} | {r.iqm_final:.3f} [{r.iqm_ci_low:.3f}, "
            f"{r.iqm_ci_high:.3f}] | {poi} | {r.iqm_auc:.3f} [{r.iqm_auc_ci_low:.3f}, "
            f"{r.iqm_auc_ci_high:.3f}] | {poi_auc} |")
    episodes = ("on Acrobot the mean return of the evaluation episodes "
                "(deep.envs.acrobot.eval_episodes per seed)")
    evaluation = {"tabular": "computed exactly from the model",
                  "deep": f"on Taxi computed exactly from the model, {episodes}",
                  BOTH: f"on the tabular MDPs and deep Taxi computed exactly from the model, "
                        f"{episodes}"}[half]
    ours = (" P(method > algo) compares each row with its half's method, the paper's: OQL "
            "(tabular rows), ODQN (deep rows)." if half == BOTH else "")
    caption = (
        f"\n*n seeds per row. Final return: expected undiscounted return of the greedy (majority-"
        f"vote) policy at the end of the budget, {evaluation}; mean with a "
        f"Student-t {pct}% CI over seeds. AUC: mean evaluation return over all evaluation points "
        f"(unsmoothed), Student-t CI. Median steps to max: training steps until the MDP's largest "
        f"reward was first observed; seeds that never saw it count as the budget (censored), and "
        f"when they are more than half the median is that budget, printed \"not reached\". "
        f"KM median: the Kaplan-Meier median of the same times with those seeds right-censored "
        f"at the budget, {pct}% CI from the log-log band of the survival function "
        f"(Brookmeyer-Crowley); \"not reached\": the survival function (for a CI end, its band) "
        f"stays above 1/2 within the budget, e.g. the median when more than half the seeds are "
        f"censored. "
        f"IQM and P({method} > algo): rliable, stratified bootstrap with {reps} resamples, "
        f"percentile {pct}% CI, fixed bootstrap seed, of the final return and of the AUC (the "
        f"verdicts' score).{ours}*\n")
    return "\n".join(lines) + "\n" + caption
