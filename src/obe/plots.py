"""Figures. These functions only draw what the summary tables already contain."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from obe import catalog  # noqa: E402
from obe.results import atomic_write_bytes  # noqa: E402

#: Labels, order and colours from the registry (obe.catalog). Plain names: the paper's methods
#: (OQL, ODQN) are not marked "(ours)", which in this artifact marks its own choices (issue 35).
LABEL = {a.name: a.label for a in catalog.ALGORITHMS.values()}
ORDER = list(catalog.ALGORITHMS)
_PAL = sns.color_palette("colorblind", 10)
_INDEX = {a.name: a.colour for a in catalog.ALGORITHMS.values() if isinstance(a.colour, int)}
#: A registry colour is a palette index, or the algorithm whose colour it takes (DQN~QL, ...).
PALETTE = {a.name: _PAL[_INDEX[a.colour] if isinstance(a.colour, str) else a.colour]
           for a in catalog.ALGORITHMS.values()}
#: Colours for an algorithm PALETTE does not know (the palette's entries no registered one has).
_FALLBACK = [c for i, c in enumerate(_PAL) if i not in set(_INDEX.values())]


def algo_order(algos) -> list[str]:
    """The algorithms a figure draws, in ORDER, then any that ORDER does not know (by name):
    a new algorithm is drawn with :func:`label` and :func:`color`'s fallbacks, never dropped."""
    present = set(algos)
    return [a for a in ORDER if a in present] + sorted(present - set(ORDER))


def label(algo: str) -> str:
    """An algorithm's name in figures: the registry's label, else its name in capitals."""
    return catalog.label(algo)


def color(algo: str):
    """An algorithm's colour: PALETTE's, else one of the palette's unused colours, chosen by its
    name (the same name keeps its colour whatever else a figure draws)."""
    if algo in PALETTE:
        return PALETTE[algo]
    import zlib

    return _FALLBACK[zlib.crc32(algo.encode()) % len(_FALLBACK)]


ENV_TITLE = {"chain": "50-Chain", "taxi": "Taxi", "frozenlake": "Frozen Lake 8x8",
             "taxi_deep": "Taxi (deep)", "acrobot": "Acrobot"}


def _style():
    sns.set_theme(context="paper", style="whitegrid", font_scale=1.0)


def save(fig, path: str | Path) -> None:
    """Save with fixed metadata (no timestamps) so identical data give identical files."""
    import io

    path = Path(path)
    buf = io.BytesIO()
    meta = {"CreationDate": None} if path.suffix == ".pdf" else {"Software": None}
    fig.savefig(buf, format=path.suffix[1:], bbox_inches="tight", dpi=150, metadata=meta)
    atomic_write_bytes(path, buf.getvalue())


def returns_panel(ax, curves: pd.DataFrame, env: str, legend: bool = True) -> None:
    ev = curves[curves.metric == "eval_return"]
    for algo in algo_order(ev.algo):
        g = ev[ev.algo == algo].sort_values("step")
        ax.plot(g.step, g["mean"], color=color(algo), label=label(algo), lw=1.4)
        ax.fill_between(g.step, g.ci_low, g.ci_high, color=color(algo), alpha=0.2, lw=0)
    n = int(ev.n.max()) if len(ev) else 0
    ax.set_title(f"{ENV_TITLE.get(env, env)} (n={n})")
    ax.set_xlabel("training steps")
    ax.set_ylabel("average return")
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
    if legend:
        ax.legend(frameon=False, fontsize=7)


def time_to_max_panel(ax, scores: pd.DataFrame, env: str) -> None:
    algos = algo_order(scores.algo)
    data = [scores[scores.algo == a].steps_to_max.to_numpy() for a in algos]
    ax.boxplot(data, tick_labels=[label(a) for a in algos],
               showfliers=False, widths=0.6, medianprops={"color": "k"})
    rng = np.random.default_rng(0)  # jitter only, fixed
    for i, a in enumerate(algos):
        g = scores[scores.algo == a]
        x = i + 1 + rng.uniform(-0.18, 0.18, len(g))
        hit = g.reached.to_numpy()
        ax.scatter(x[hit], g.steps_to_max[hit], s=6, color=color(a), alpha=0.7, lw=0)
        ax.scatter(x[~hit], g.steps_to_max[~hit], s=14, marker="x", color="0.3", lw=0.7,
                   label="never reached (censored at budget)" if i == 0 or not hit.all() else None)
    budget = scores.budget.max()
    ax.axhline(budget, color="0.5", ls=":", lw=0.8)
    ax.set_title(f"{ENV_TITLE.get(env, env)}: steps to max reward")
    ax.set_ylabel("steps before max reward")
    ax.set_ylim(bottom=0, top=budget * 1.04)
    ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 3))
    handles, labels = ax.get_legend_handles_labels()
    if handles:  # below the axis, clear of the boxes
        ax.legend(handles[:1], labels[:1], frameon=False, fontsize=6, loc="upper center",
                  bbox_to_anchor=(0.5, -0.1))


def figure_returns(curves: pd.DataFrame, env: str, path) -> None:
    _style()
    fig, ax = plt.subplots(figsize=(4, 3))
    returns_panel(ax, curves, env)
    save(fig, path)
    plt.close(fig)


def figure_time_to_max(scores: pd.DataFrame, env: str, path) -> None:
    _style()
    fig, ax = plt.subplots(figsize=(4, 3))
    time_to_max_panel(ax, scores, env)
    save(fig, path)
    plt.close(fig)


def figure_fig3(curves: dict, scores: dict, envs: list, path) -> None:
    """The paper's Fig. 3: returns (top row) and steps-to-max boxes (bottom row)."""
    _style()
    fig, axes = plt.subplots(2, len(envs), figsize=(3.2 * len(envs), 5.6), squeeze=False)
    for j, env in enumerate(envs):
        returns_panel(axes[0, j], curves[env], env, legend=True)
        time_to_max_panel(axes[1, j], scores[env], env)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def figure_deep_readings(curves: pd.DataFrame, path, env_label: str = "Taxi") -> None:
    """The deep readings on Taxi (issue 23) or ``env_label`` (issue 34 item 3): each reading's mean evaluation return with its CI
    band, one panel per algorithm (the readings of one algorithm side by side, each in its own
    colour of the colorblind palette, so no two bands share a hue within a panel); the
    baseline (the first reading) black, and drawn in every panel as the common reference."""
    _style()
    names = list(dict.fromkeys(curves.reading))
    algo_of = {n: curves[curves.reading == n].algo.iloc[0] for n in names}
    algos = algo_order(algo_of.values())
    fig, axes = plt.subplots(1, len(algos), figsize=(4.2 * len(algos), 3.6), squeeze=False,
                             sharey=True)
    palette = sns.color_palette("colorblind", 10)
    n = int(curves.n.max()) if len(curves) else 0
    for ax, algo in zip(axes[0], algos):
        mine = [m for m in names if algo_of[m] == algo]
        shown = ([names[0]] if names and names[0] not in mine else []) + mine
        for i, name in enumerate(shown):
            g = curves[curves.reading == name].sort_values("step")
            c = "k" if name == names[0] else palette[i % len(palette)]
            ax.plot(g.step, g["mean"], color=c, lw=1.3, label=f"{name} ({label(algo_of[name])})")
            ax.fill_between(g.step, g.ci_low, g.ci_high, color=c, alpha=0.12, lw=0)
        ax.set_title(f"{label(algo)} readings on {env_label} (n={n} grid seeds)", fontsize=9)
        ax.set_xlabel("training steps")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
        ax.legend(frameon=False, fontsize=6, loc="upper left")
    axes[0, 0].set_ylabel("average return")
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def figure_deep_width(table: pd.DataFrame, path) -> None:
    """ODQN - BDQN on the curve mean against the width (issue 34, the width table): one panel per
    (env, network), bootstrapping on and off as two series with their paired CIs as bars, the
    env's equivalence margin as a grey band, BDQN's pick ringed."""
    _style()
    panels = list(dict.fromkeys(zip(table.env, table.network)))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels) + 0.4, 2.9),
                             squeeze=False)
    series = {True: ("bootstrap on", "o", "-", PALETTE["odqn"]),
              False: ("bootstrap off", "s", "--", "0.3")}
    for ax, (env, network) in zip(axes[0], panels):
        t = table[(table.env == env) & (table.network == network)]
        margin = float(t.margin.iloc[0])
        ax.axhspan(-margin, margin, color="0.88", lw=0, zorder=0,
                   label="equivalence margin (the env's)")
        ax.axhline(0.0, color="k", lw=0.6, zorder=1)
        for k, (boot, (label, marker, ls, color)) in enumerate(series.items()):
            g = t[t.bootstrap == boot].sort_values("hidden")
            if not len(g):
                continue
            x = g.hidden.to_numpy(float) * (1.06 if k else 1 / 1.06)  # side by side
            ax.errorbar(x, g.delta, yerr=[g.delta - g.delta_low, g.delta_high - g.delta],
                        marker=marker, ls=ls, color=color, ms=4, lw=1.1, capsize=2, label=label)
            pick = g[g.picked]
            if len(pick):
                ax.plot(pick.hidden.to_numpy(float) * (1.06 if k else 1 / 1.06), pick.delta,
                        marker="o", ms=11, mfc="none", mec="k", ls="none", label="BDQN's pick")
        ax.set_xscale("log", base=2)
        widths = sorted(set(t.hidden))
        ax.set_xticks(widths, [str(w) for w in widths])
        ax.set_xlim(widths[0] / 1.5, widths[-1] * 1.5)
        ax.minorticks_off()
        ax.set_title(f"{ENV_TITLE.get(env, env)}, {network}")
        ax.set_xlabel("hidden units")
    axes[0][0].set_ylabel("ODQN - BDQN, curve mean")
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:  # a series or the pick may be missing from the first panel
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, frameon=False, fontsize=7, loc="lower center",
               ncol=len(labels), bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    save(fig, path)
    plt.close(fig)


def figure_entropic_map(path, etas=(0.0, 1.0, 3.0, 10.0), n_estimates: int = 5, seed: int = 0):
    """Fig. 1: function estimates (left) and their entropic-map combination (right)."""
    from obe.operators import log_mean_exp

    _style()
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, 400)
    truth = np.sin(2 * np.pi * x) * 0.5 + x
    # estimates: the truth plus smooth random perturbations (random Fourier features)
    freqs = rng.uniform(1, 4, (n_estimates, 3))
    phases = rng.uniform(0, 2 * np.pi, (n_estimates, 3))
    amps = rng.normal(0, 0.25, (n_estimates, 3))
    est = truth + (amps[:, :, None] * np.sin(2 * np.pi * freqs[:, :, None] * x + phases[:, :, None])).sum(1)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(7, 2.8), sharey=True)
    for m in range(n_estimates):
        a1.plot(x, est[m], lw=1, color=sns.color_palette("Greys", n_estimates + 2)[m + 2])
    a1.set_title("function estimates $Q_m$")
    cols = sns.color_palette("viridis", len(etas))
    for eta, c in zip(etas, cols):
        a2.plot(x, log_mean_exp(est, eta, axis=0), color=c, lw=1.4,
                label=rf"$\eta={eta:g}$" + (" (mean)" if eta == 0 else ""))
    a2.plot(x, est.max(0), color="k", ls="--", lw=0.8, label=r"max ($\eta\to\infty$)")
    a2.set_title(r"entropic map $\frac{1}{\eta}\log\frac{1}{M}\sum_m e^{\eta Q_m}$")
    a2.legend(frameon=False, fontsize=7)
    for a in (a1, a2):
        a.set_xlabel("x")
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
