"""Beyond the paper, issue 24: the discount check of the chain-scaling study.

At N >= 300 no algorithm's median time to the far reward is reached with the chain's discount
0.99. The hypothesis (config/config.yaml, ``scaling.gamma_check``): for OIQL, an untried action
is worth its initial value v (1 on the chain) and a frontier d states away is worth v gamma^d at
s_1, where staying pays the near reward r = 0.001 each step, worth r / (1 - gamma); the greedy
agent stops pushing the frontier once v gamma^d < r / (1 - gamma), at

    d* = ln(v (1 - gamma) / r) / -ln(gamma)     (229 states at gamma = 0.99),

so it reaches s_N (N - 1 states from s_1) only if d* > N - 1. The check reruns the same jobs
(seeds, budget, evaluation period) with ``gamma = 1 - c / N`` and sets the two side by side:
share of seeds that saw the far reward, Kaplan-Meier median [CI] (the same estimator as
:mod:`obe.analysis.scaling`), final return (undiscounted, so comparable across discounts), and
OIQL's predicted d*. Everything is read from the run tables' own specs: N, gamma, the OIQL
initial value.
"""
from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pandas as pd

from obe.analysis.scaling import ALGO_ORDER, chain_scores
from obe.analysis.statistics import format_steps, km_median, t_interval


def _near_reward() -> float:
    """The chain's near reward (s_1), as the environment defines it."""
    from obe.environments.tabular import chain

    return float(inspect.signature(chain).parameters["small_reward"].default)


def frontier_reach(gamma: float, init_value: float, near_reward: float) -> float:
    """d*: the farthest frontier (in states from s_1) whose optimism ``init_value gamma^d``
    still beats staying at s_1, ``near_reward / (1 - gamma)``; -inf if none does (staying pays
    more than the optimism itself)."""
    if not 0.0 < gamma < 1.0 or init_value <= 0 or near_reward <= 0:
        raise ValueError(f"frontier_reach: need 0 < gamma < 1 and positive values, got "
                         f"gamma={gamma!r}, init_value={init_value!r}, near={near_reward!r}")
    ratio = init_value * (1.0 - gamma) / near_reward
    return math.log(ratio) / -math.log(gamma) if ratio > 1 else -math.inf


def gamma_scores(paths) -> pd.DataFrame:
    """Per-seed scores of chain run tables (:func:`chain_scores`) with each table's discount
    ``gamma`` and OIQL initial value ``init_value`` (NaN for the others) read from its spec."""
    from obe.results.contract import read_run_tables

    frames = []
    for p in paths:
        spec = json.loads(read_run_tables([p]).config.iloc[0])
        frames.append(chain_scores([p]).assign(
            gamma=float(spec["model"]["gamma"]),
            init_value=float(spec["hyper"].get("init_value", math.nan))))
    if not frames:
        raise ValueError("gamma_scores: no run tables given")
    df = pd.concat(frames, ignore_index=True)
    dup = df.duplicated(["n_states", "gamma", "algo", "seed"])
    if dup.any():
        r = df[dup].iloc[0]
        raise ValueError(f"gamma_scores: seed {r.seed} of {r.algo} at N = {r.n_states}, "
                         f"gamma = {r.gamma} twice")
    return df


def gamma_table(scores: pd.DataFrame, ci: float) -> pd.DataFrame:
    """One row per (N, algo, gamma): seeds, budget, share reached, KM median [CI], final
    return [Student-t CI], and for OIQL the frontier reach d* of :func:`frontier_reach` and
    whether it predicts s_N reached (``oiql_predicted``: 1.0 if d* > N - 1, else 0.0; NaN for
    the others). Every (N, algo) must have exactly two discounts (the chain's and the
    check's) with the same seeds and budget."""
    near = _near_reward()
    rows = []
    for (n, algo), g in scores.groupby(["n_states", "algo"], sort=True):
        gammas = sorted(g.gamma.unique())
        if len(gammas) != 2:
            raise ValueError(f"N = {n}, {algo}: expected two discounts, got {gammas}")
        seeds = [sorted(g[g.gamma == x].seed) for x in gammas]
        if seeds[0] != seeds[1] or g.budget.nunique() != 1:
            raise ValueError(f"N = {n}, {algo}: the two discounts' seeds or budgets differ")
        for gamma in gammas:
            h = g[g.gamma == gamma]
            km = km_median(h.steps_to_max.to_numpy(), h.reached.to_numpy(), ci)
            f, f_lo, f_hi = t_interval(h.final_return.to_numpy(), ci)
            v = float(h.init_value.iloc[0])
            reach = frontier_reach(gamma, v, near) if algo == "oiql" else math.nan
            rows.append({"n_states": int(n), "algo": algo, "gamma": float(gamma), "n": km.n,
                         "budget": int(h.budget.iloc[0]),
                         "fraction_reached": 1 - km.fraction_censored, "km_median": km.median,
                         "km_ci_low": km.ci_low, "km_ci_high": km.ci_high, "final_return": f,
                         "final_ci_low": f_lo, "final_ci_high": f_hi, "oiql_reach": reach,
                         "oiql_predicted": (float(reach > n - 1) if algo == "oiql"
                                            else math.nan)})
    if not rows:
        raise ValueError("gamma_table: no scores")
    df = pd.DataFrame(rows)
    order = {a: i for i, a in enumerate(ALGO_ORDER)}
    df["_o"] = df.algo.map(order).fillna(99)
    # the chain's discount (the larger, 0.99 < 1 - c/N for the check's c) is not assumed:
    # rows keep ascending gamma within (N, algo)
    return df.sort_values(["n_states", "_o", "gamma"]).drop(columns="_o").reset_index(drop=True)


def _gamma(x: float) -> str:
    return f"{x:.6g}"


def _reach(r) -> str:
    if r.algo != "oiql":
        return "—"
    if np.isneginf(r.oiql_reach):
        return "none (staying pays more) : no"
    return f"{r.oiql_reach:,.0f} : {'yes' if r.oiql_predicted == 1 else 'no'}"


def gamma_markdown(df: pd.DataFrame, ci: float, main_gamma: float) -> str:
    """The check as Markdown: per (N, algo) the chain's discount and the check's side by side."""
    pct = int(round(ci * 100))
    lines = [f"| N | budget | algo | gamma | n | reached | KM median steps to far reward "
             f"[{pct}% CI] | final return [{pct}% CI] | OIQL frontier reach d* : predicted to "
             "reach s_N (d* > N - 1) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in df.itertuples():
        km = (f"{format_steps(r.km_median)} [{format_steps(r.km_ci_low)}, "
              f"{format_steps(r.km_ci_high)}]")
        lines.append(f"| {r.n_states} | {r.budget:,} | {r.algo.upper()} | {_gamma(r.gamma)} | "
                     f"{r.n} | {r.fraction_reached:.0%} | {km} | {r.final_return:.3f} "
                     f"[{r.final_ci_low:.3f}, {r.final_ci_high:.3f}] | {_reach(r)} |")
    caption = (
        f"\n*Discount check (issue 24): the chain-scaling runs at each N (same seeds, budget and "
        f"evaluation period) with the chain's gamma = {_gamma(main_gamma)} and with gamma = "
        f"1 - c / N (`scaling.gamma_check`). Steps to the far reward, Kaplan-Meier median and "
        f"its {pct}% CI, \"not reached\" and the final return (undiscounted, so comparable "
        f"across discounts) as in the chain-scaling table. d*: the farthest frontier, in states "
        f"from s_1, whose optimism (an untried action's initial value v, seen d states away: "
        f"v gamma^d) beats staying at s_1 (the near reward r per step: r / (1 - gamma)), "
        f"d* = ln(v (1 - gamma) / r) / -ln(gamma); greedy OIQL is predicted to reach s_N only "
        f"if d* > N - 1 (QL, BQL and OQL explore by other means: no such bound).*\n")
    return "\n".join(lines) + "\n" + caption


def _median_text(r) -> str:
    if np.isfinite(r.km_median):
        return f"median {r.km_median:,.0f}"
    return "median not reached"


def gamma_sentence(df: pd.DataFrame, main_gamma: float) -> str:
    """The check's outcome in words, generated from :func:`gamma_table`'s rows."""
    parts, fixed, still, oiql = {}, [], [], []
    for (n, algo), g in df.groupby(["n_states", "algo"], sort=False):
        base = g[g.gamma == main_gamma]
        other = g[g.gamma != main_gamma]
        if len(base) != 1 or len(other) != 1:
            raise ValueError(f"N = {n}, {algo}: need the chain's gamma {main_gamma} and one other")
        b, o = base.iloc[0], other.iloc[0]
        parts.setdefault(int(n), []).append(
            f"{algo.upper()} {b.fraction_reached:.0%} -> {o.fraction_reached:.0%}")
        if np.isfinite(o.km_median) and not np.isfinite(b.km_median):
            fixed.append(f"{algo.upper()} at N = {n} ({_median_text(o)}, "
                         f"{o.km_median / o.budget:.0%} of the budget; final return "
                         f"{o.final_return:.3f}, against {b.final_return:.3f} at "
                         f"{_gamma(main_gamma)})")
        elif not np.isfinite(o.km_median):
            still.append(f"{algo.upper()} at N = {n}")
        if algo == "oiql":
            seen = o.fraction_reached > 0.5
            oiql.append(f"N = {n}: d* = "
                        + ("none" if np.isneginf(o.oiql_reach) else f"{o.oiql_reach:,.0f}")
                        + f", predicted {'to reach' if o.oiql_predicted == 1 else 'not to reach'}"
                        f" s_N, {o.fraction_reached:.0%} of the seeds did ("
                        + ("as predicted" if seen == (o.oiql_predicted == 1) else
                           "against the prediction") + ")")
    gammas = ", ".join(f"{_gamma(x)} at N = {n}"
                       for n, x in df[df.gamma != main_gamma].groupby("n_states").gamma.first()
                       .items())
    text = (f"With gamma = 1 - c / N ({gammas}) instead of {_gamma(main_gamma)}, the share of "
            "seeds that saw the far reward goes "
            + "; ".join(f"at N = {n}: " + ", ".join(p) for n, p in parts.items()) + ". ")
    text += ("A median is reached with the check's discount where none was at "
             f"{_gamma(main_gamma)}: " + "; ".join(fixed) + ". " if fixed else
             f"No median is reached with the check's discount where none was at "
             f"{_gamma(main_gamma)}. ")
    if still:
        text += "Still not reached: " + ", ".join(still) + ". "
    if oiql:
        text += "OIQL's frontier bound: " + "; ".join(oiql) + "."
    return text.strip()
