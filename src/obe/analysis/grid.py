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
from collections import Counter

import numpy as np
import pandas as pd

from obe import results
from obe.analysis.statistics import t_interval
from obe.catalog import DEEP_NETWORKS, SETTING


def seed_scores(runs: pd.DataFrame) -> pd.Series:
    """Each grid seed's score, its mean evaluation return over the curve, indexed by (env,
    algo, network, hidden, bootstrap, seed)."""
    ev = runs[runs.metric == results.EVAL_RETURN].copy()
    cfg = ev.config.map(json.loads)
    # a deep run table's config: the hyper-parameters under "hyper", the env's settings (the
    # network among them) at the top level (obe.training.deep.run_deep_block)
    ev["network"] = cfg.map(lambda c: c["network"])
    for key in ("hidden", "bootstrap"):
        ev[key] = cfg.map(lambda c, k=key: c["hyper"][k])
    return ev.groupby(["env", "algo", *SETTING, "seed"]).value.mean()


def score_grid(runs: pd.DataFrame, ci: float) -> pd.DataFrame:
    """One row per grid point: mean of the per-seed curve means, with a Student-t CI."""
    per_seed = seed_scores(runs)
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


def grid_markdown(scores: pd.DataFrame, choices: dict, ci: float,
                  shares: dict | None = None) -> str:
    """The grid table; ``shares`` (``{env: pick_shares(...)}``, with its ``reps``) adds how often
    the rule picks each point on bootstrap resamples of the grid seeds."""
    pct = int(round(ci * 100))
    extra = " picked in (seed resamples) |" if shares else ""
    lines = [f"| env | algo | network | hidden units | bootstrapping | n | score [{pct}% CI] "
             "| chosen |" + extra,
             "|---|---|---|---|---|---|---|---|" + ("---|" if shares else "")]
    order = _ranked(scores).sort_values(["env", "algo", "net_rank", "hidden", "bootstrap"])
    widest = scores.groupby(["env", "algo", "network"]).hidden.max()
    edge = False
    for r in order.itertuples():
        ch = choices[r.env].get(r.algo, {})
        point = {"network": r.network, "hidden": r.hidden, "bootstrap": r.bootstrap}
        mark = "**yes**" if ch == point else ""
        if mark and r.hidden == widest[(r.env, r.algo, r.network)]:
            mark, edge = "**yes** (widest searched)", True
        row = (f"| {r.env} | {r.algo.upper()} | {r.network} | {r.hidden} "
               f"| {'on' if r.bootstrap else 'off'}"
               f" | {r.n} | {r.score:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}] | {mark} |")
        if shares:
            share = shares[r.env]["shares"].get(r.algo, {}).get(
                setting_label(r.network, r.hidden, r.bootstrap), 0.0)
            row += (f" {share:.0%} |" if share >= 0.005 else " <1% |") if share else " |"
        lines.append(row)
    caption = (f"\n*Grid search of the deep half (the paper's protocol): score = mean evaluation "
               f"return over the whole learning curve, averaged over n grid seeds (disjoint from "
               f"the final seeds), Student-t {pct}% CI. The chosen BDQN setting is used by BDQN "
               f"and ODQN in the final runs, DQN's by DQN. Ties: the "
               f"network listed first in the config, smaller width, then bootstrapping off."
               + (' "Widest searched": the chosen width is the largest the grid tried for that '
                  "algorithm and network, so the scores show no peak there and a wider network "
                  "might score higher (config `deep.grid.extend`)." if edge else "")
               + (" Picked in: the share of bootstrap resamples of the grid seeds (" +
                  ", ".join(f"{e} {v['reps']:,}" for e, v in sorted(shares.items()))
                  + " replicates, one draw for every point) in which the selection rule picks "
                  "the point: how much the final runs' setting rests on the grid's noise "
                  "(config `deep.grid.stability`)." if shares else "")
               + "*\n")
    return "\n".join(lines) + "\n" + caption


def is_finite_scores(scores: pd.DataFrame) -> bool:
    return bool(np.isfinite(scores.score).all())


def setting_label(network: str, hidden: int, bootstrap: bool) -> str:
    """A grid point's name in :func:`pick_shares`: ``"<network> <hidden> boot|noboot"``."""
    return f"{network} {int(hidden)} {'boot' if bootstrap else 'noboot'}"


def pick_shares(per_seed: pd.Series, reps: int, seed: int) -> dict:
    """How stable the pick is: :func:`choose` on ``reps`` bootstrap resamples of the grid seeds
    (one draw of seeds for every point, since the points share them; each point scored as the
    mean of the drawn seeds' scores). ``per_seed`` as :func:`seed_scores` gives it. Returns
    ``{algo: {"<network> <hidden> boot|noboot": share of replicates}}``, most picked first."""
    wide = per_seed.unstack("seed")  # rows: (env, algo, network, hidden, bootstrap)
    if wide.isna().any().any():
        raise ValueError("pick_shares: the grid points do not share their seeds")
    points = wide.index.to_frame(index=False)
    values = wide.to_numpy()
    rng = np.random.default_rng(seed)
    counts = {algo: Counter() for algo in points.algo.unique()}
    for _ in range(reps):
        draw = rng.integers(0, values.shape[1], values.shape[1])
        for algo, c in choose(points.assign(score=values[:, draw].mean(axis=1))).items():
            if algo in counts:
                counts[algo][setting_label(c["network"], c["hidden"], c["bootstrap"])] += 1
    return {algo: {k: round(v / reps, 4) for k, v in c.most_common()}
            for algo, c in counts.items()}

