"""The deep grid search: score every grid point, pick the best setting per algorithm.

Score (the paper's criterion, Sec. III-b): the mean evaluation return over the whole
learning curve, averaged over the grid seeds. BDQN's and DQN's best settings are chosen
separately; ODQN takes BDQN's, as the paper does. Ties go to the smaller network, then to
bootstrapping off (the simpler setting), so the choice is deterministic.
"""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from . import results
from .aggregate import t_interval


def score_grid(runs: pd.DataFrame, ci: float) -> pd.DataFrame:
    """One row per grid point: mean of the per-seed curve means, with a Student-t CI."""
    ev = runs[runs.metric == results.EVAL_RETURN].copy()
    cfg = ev.config.map(json.loads)
    ev["hidden"] = cfg.map(lambda c: c["hyper"]["hidden"])
    ev["bootstrap"] = cfg.map(lambda c: c["hyper"]["bootstrap"])
    per_seed = ev.groupby(["env", "algo", "hidden", "bootstrap", "seed"]).value.mean()
    rows = []
    for (env, algo, hidden, boot), g in per_seed.groupby(level=[0, 1, 2, 3]):
        m, lo, hi = t_interval(g.to_numpy(), ci)
        rows.append({"env": env, "algo": algo, "hidden": int(hidden), "bootstrap": bool(boot),
                     "n": len(g), "score": m, "ci_low": lo, "ci_high": hi})
    return pd.DataFrame(rows)


def choose(scores: pd.DataFrame) -> dict:
    """{algo: {hidden, bootstrap}} for bdqn, dqn (best score), and odqn (= bdqn's)."""
    choice = {}
    for algo, g in scores.groupby("algo"):
        g = g.sort_values(["score", "hidden", "bootstrap"], ascending=[False, True, True])
        best = g.iloc[0]
        choice[algo] = {"hidden": int(best.hidden), "bootstrap": bool(best.bootstrap)}
    if "bdqn" in choice:
        choice["odqn"] = dict(choice["bdqn"])
    return choice


def grid_markdown(scores: pd.DataFrame, choices: dict, ci: float) -> str:
    pct = int(round(ci * 100))
    lines = [f"| env | algo | hidden units | bootstrapping | n | score [{pct}% CI] | chosen |",
             "|---|---|---|---|---|---|---|"]
    for r in scores.sort_values(["env", "algo", "hidden", "bootstrap"]).itertuples():
        ch = choices[r.env].get(r.algo, {})
        mark = "**yes**" if ch == {"hidden": r.hidden, "bootstrap": r.bootstrap} else ""
        lines.append(f"| {r.env} | {r.algo.upper()} | {r.hidden} | {'on' if r.bootstrap else 'off'}"
                     f" | {r.n} | {r.score:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}] | {mark} |")
    caption = (f"\n*Grid search of the deep half (the paper's protocol): score = mean evaluation "
               f"return over the whole learning curve, averaged over n grid seeds (disjoint from "
               f"the final seeds), Student-t {pct}% CI. The chosen BDQN setting is used by BDQN "
               f"and ODQN in the final runs, DQN's by DQN. Ties: smaller network, then "
               f"bootstrapping off.*\n")
    return "\n".join(lines) + "\n" + caption


def merge_choice(hyper: dict, choice: dict, algo: str) -> dict:
    """The final run's hyper dict with (hidden, bootstrap) from the grid's choice."""
    if algo not in choice:
        raise ValueError(f"grid choice file has no setting for {algo!r}: {sorted(choice)}")
    if "hidden" in hyper or "bootstrap" in hyper:
        raise ValueError("final-run spec already fixes hidden/bootstrap; use_grid must be false")
    return {**hyper, **choice[algo]}


def is_finite_scores(scores: pd.DataFrame) -> bool:
    return bool(np.isfinite(scores.score).all())
