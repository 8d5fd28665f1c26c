"""The deep grid search: score every grid point, pick the best setting per algorithm.

Score (the paper's criterion, Sec. III-b): the mean evaluation return over the whole
learning curve, averaged over the grid seeds. BDQN's and DQN's best settings are chosen
separately; ODQN takes BDQN's, as the paper does. A point is (network, hidden units,
bootstrapping); the network is Taxi's conv or one-hot heads (Acrobot: its MLPs). Ties go to the
network listed first in the config, then to the smaller width, then to bootstrapping off (the
simpler setting), so the choice is deterministic.
"""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from obe import results
from obe.analysis.statistics import t_interval
from obe.catalog import DEEP_NETWORKS, SETTING


def score_grid(runs: pd.DataFrame, ci: float) -> pd.DataFrame:
    """One row per grid point: mean of the per-seed curve means, with a Student-t CI."""
    ev = runs[runs.metric == results.EVAL_RETURN].copy()
    cfg = ev.config.map(json.loads)
    # a deep run table's config: the hyper-parameters under "hyper", the env's settings (the
    # network among them) at the top level (obe.training.deep.run_deep_block)
    ev["network"] = cfg.map(lambda c: c["network"])
    for key in ("hidden", "bootstrap"):
        ev[key] = cfg.map(lambda c, k=key: c["hyper"][k])
    per_seed = ev.groupby(["env", "algo", *SETTING, "seed"]).value.mean()
    rows = []
    for (env, algo, network, hidden, boot), g in per_seed.groupby(level=[0, 1, 2, 3, 4]):
        m, lo, hi = t_interval(g.to_numpy(), ci)
        rows.append({"env": env, "algo": algo, "network": network, "hidden": int(hidden),
                     "bootstrap": bool(boot), "n": len(g), "score": m, "ci_low": lo,
                     "ci_high": hi})
    return pd.DataFrame(rows)


def _ranked(scores: pd.DataFrame) -> pd.DataFrame:
    """``scores`` with ``net_rank``: the network's position in its env's list (ties go to the
    first)."""
    return scores.assign(net_rank=[DEEP_NETWORKS[e].index(n)
                                   for e, n in zip(scores.env, scores.network)])


def choose(scores: pd.DataFrame) -> dict:
    """{algo: {network, hidden, bootstrap}} for bdqn, dqn (best score), and odqn (= bdqn's)."""
    choice = {}
    for algo, g in scores.groupby("algo"):
        g = _ranked(g).sort_values(["score", "net_rank", "hidden", "bootstrap"],
                          ascending=[False, True, True, True])
        best = g.iloc[0]
        choice[algo] = {"network": str(best.network), "hidden": int(best.hidden),
                        "bootstrap": bool(best.bootstrap)}
    if "bdqn" in choice:
        choice["odqn"] = dict(choice["bdqn"])
    return choice


def grid_markdown(scores: pd.DataFrame, choices: dict, ci: float) -> str:
    pct = int(round(ci * 100))
    lines = [f"| env | algo | network | hidden units | bootstrapping | n | score [{pct}% CI] "
             "| chosen |",
             "|---|---|---|---|---|---|---|---|"]
    order = _ranked(scores).sort_values(["env", "algo", "net_rank", "hidden", "bootstrap"])
    widest = scores.groupby(["env", "algo", "network"]).hidden.max()
    edge = False
    for r in order.itertuples():
        ch = choices[r.env].get(r.algo, {})
        point = {"network": r.network, "hidden": r.hidden, "bootstrap": r.bootstrap}
        mark = "**yes**" if ch == point else ""
        if mark and r.hidden == widest[(r.env, r.algo, r.network)]:
            mark, edge = "**yes** (widest searched)", True
        lines.append(f"| {r.env} | {r.algo.upper()} | {r.network} | {r.hidden} "
                     f"| {'on' if r.bootstrap else 'off'}"
                     f" | {r.n} | {r.score:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}] | {mark} |")
    caption = (f"\n*Grid search of the deep half (the paper's protocol): score = mean evaluation "
               f"return over the whole learning curve, averaged over n grid seeds (disjoint from "
               f"the final seeds), Student-t {pct}% CI. The chosen BDQN setting is used by BDQN "
               f"and ODQN in the final runs, DQN's by DQN. Ties: the "
               f"network listed first in the config, smaller width, then bootstrapping off."
               + (' "Widest searched": the chosen width is the largest the grid tried for that '
                  "algorithm and network, so the scores show no peak there and a wider network "
                  "might score higher (config `deep.grid.extend`)." if edge else "")
               + "*\n")
    return "\n".join(lines) + "\n" + caption


def is_finite_scores(scores: pd.DataFrame) -> bool:
    return bool(np.isfinite(scores.score).all())
