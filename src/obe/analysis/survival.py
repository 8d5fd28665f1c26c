"""Time to the maximum reward as Kaplan-Meier survival curves (issue 35 item 4).

Fig. 3's bottom row draws the steps before each seed first saw the maximum reward as box plots;
a seed that never saw it within its budget has no such step (a right-censored time), and a box
drawn over censored times at the budget mixes two things. The survival curve does not: S(t) is
the share of seeds that have not yet seen the maximum reward by step t (Kaplan-Meier, censored
seeds counted as at risk up to the budget), with its pointwise 95% band (log-log, the band
:func:`obe.analysis.statistics.km_median` reads its median interval from). The KM median is
where the curve crosses 1/2; a curve that ends above 1/2 has no median ("not reached").
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe.analysis.statistics import km_survival
from obe.report import KM_BAND  # the band's level, named once (the report's caption says it)


def survival_panel(ax, scores: pd.DataFrame, env: str, ci: float = KM_BAND, legend: bool = False):
    """One env: every algorithm's S(t) with its band, to the env's budget."""
    from obe.plots import ENV_TITLE, algo_order, color, label

    budget = float(scores.budget.max())
    for algo in algo_order(scores.algo):
        g = scores[scores.algo == algo]
        t, s, lo, hi = km_survival(g.steps_to_max.to_numpy(), g.reached.to_numpy(), ci)
        x = np.concatenate([[0.0], t, [budget]])
        y, ylo, yhi = (np.concatenate([[1.0], v, [v[-1] if len(v) else 1.0]])
                       for v in (s, lo, hi))
        c = color(algo)
        ax.step(x, y, where="post", color=c, lw=1.3, label=f"{label(algo)} (n={len(g)})")
        ax.fill_between(x, ylo, yhi, step="post", color=c, alpha=0.15, lw=0)
    ax.axhline(0.5, color="0.5", ls=":", lw=0.8)
    ax.set_xlim(0, budget)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{ENV_TITLE.get(env, env)}", fontsize=9)
    ax.set_xlabel("training steps")
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
    if legend:
        # below the axis: a survival curve can run through any corner of it
        ax.legend(frameon=False, fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.3),
                  ncol=2)


def figure_time_to_max_km(scores: dict[str, pd.DataFrame], envs: list[str], path,
                          ci: float = KM_BAND) -> None:
    """One panel per env: the share of seeds that have not yet seen the maximum reward."""
    from obe.plots import _style, save  # matplotlib (Agg) only where a figure is drawn

    import matplotlib.pyplot as plt

    _style()
    fig, axes = plt.subplots(1, len(envs), figsize=(3.2 * len(envs), 3.4), squeeze=False)
    for j, env in enumerate(envs):
        survival_panel(axes[0, j], scores[env], env, ci, legend=True)
    axes[0, 0].set_ylabel("seeds not yet at max reward")
    fig.suptitle(f"Time to the maximum reward: Kaplan-Meier survival, {ci:.0%} band (dotted: "
                 "the median's level)", fontsize=9)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
