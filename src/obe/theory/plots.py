"""Figures of the theory checks. They only draw tables made by :mod:`obe.theory`."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from obe.plots import ENV_TITLE, _style, save  # noqa: E402

ENV_COLOR = dict(zip(["chain", "taxi", "frozenlake"], sns.color_palette("colorblind", 3)))
#: values below this are drawn on the floor of a log axis (float64 rounding of a squared spread)
LOG_FLOOR = 1e-34


def _env_color(env: str):
    return ENV_COLOR.get(env, "0.3")


def figure_moment_scaling(points: pd.DataFrame, path) -> None:
    """Eq. 12: measured M_n(after)/M_n(before) against (1 - alpha)^n, and the errors.

    ``points``: :func:`obe.theory.moments.moment_points` (quantity Q~ only is drawn; Q is identical
    up to rounding and is in the table).
    """
    _style()
    pts = points[points.quantity == "qtilde"]
    orders = sorted(pts.n.unique())
    fig, axes = plt.subplots(1, len(orders) + 1, figsize=(3.0 * (len(orders) + 1), 3.0))
    chk = pts[pts.checked]
    for ax, n in zip(axes, orders):
        g = chk[chk.n == n]
        for env in g.env.unique():
            e = g[g.env == env]
            ax.scatter(e.predicted_factor, e.measured_factor, s=5, alpha=0.5, lw=0,
                       color=_env_color(env), label=ENV_TITLE.get(env, env))
        ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls="--", label="eq. 12: $(1-\\alpha)^n$")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_title(f"$n = {n}$ ({len(g)} updates, $\\alpha<1$)")
        ax.set_xlabel("predicted factor $(1-\\alpha_t)^n$")
        ax.set_ylabel("measured $\\mathcal{M}_{n,t+1} / \\mathcal{M}_{n,t}$")
    axes[0].legend(frameon=False, fontsize=6, loc="upper left")
    # alpha = 1 updates (the config schedule's first visits): collapse to rounding
    coll = pts[pts.informative & (pts.alpha >= 1.0) & (pts.n == orders[0])]
    if len(coll):
        resid = coll.measured_factor.abs().max()
        axes[0].text(0.98, 0.02, f"$\\alpha=1$ updates ({len(coll)}):\nmeasured factor "
                     f"$\\leq$ {resid:.0e}\n(predicted 0)", transform=axes[0].transAxes,
                     ha="right", va="bottom", fontsize=6)
    ax = axes[-1]
    for n in orders:
        e = chk[chk.n == n].std_error.to_numpy()
        e = np.log10(np.maximum(e, 1e-18))
        ax.hist(e, bins=40, histtype="step", label=f"$n={n}$", lw=1.1)
    ax.set_xlabel("$\\log_{10}$ |error| / predicted spread$^n$ (exact 0 at $-18$)")
    ax.set_ylabel("updates")
    ax.set_title("deviation from eq. 12 (rounding)")
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def figure_bonus_vs_visits(m2_points: pd.DataFrame, bins: pd.DataFrame, path) -> None:
    """Top: M_2 after N visits / M_2 at t=0 vs N with prod(1 - alpha_i)^2; bottom: U vs n(s, a)."""
    from obe.theory.moments import predicted_moment_ratio

    _style()
    scheds = list(dict.fromkeys(m2_points.schedule))
    fig, axes = plt.subplots(2, len(scheds), figsize=(3.2 * len(scheds), 5.8), squeeze=False)
    for j, sch in enumerate(scheds):
        ax = axes[0, j]
        g = m2_points[m2_points.schedule == sch]
        a_init, a_exp = g.alpha_init.iloc[0], g.alpha_exponent.iloc[0]
        for env in g.env.unique():
            e = g[g.env == env]
            ax.scatter(e.n, np.maximum(e.measured_ratio, LOG_FLOOR), s=5, lw=0, alpha=0.5,
                       color=_env_color(env), label=ENV_TITLE.get(env, env))
        nmax = max(int(g.n.max()), 2)
        nn = np.arange(1, nmax + 1)
        ax.plot(nn, np.maximum(predicted_moment_ratio(nn, a_init, a_exp, 2), LOG_FLOOR), "k--",
                lw=0.9, label="$\\prod_i (1-\\alpha_i)^2$")
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.set_ylim(LOG_FLOOR / 3, 10)
        ax.axhspan(LOG_FLOOR / 3, 1e-29, color="0.9", lw=0, zorder=0)
        ax.text(1.1, 3e-29, "float64 rounding (exact 0 on the floor)", fontsize=6, color="0.4")
        ax.set_title(f"$\\alpha_n = {a_init:g}\\,n^{{-{a_exp:g}}}$ ({sch})", fontsize=9)
        ax.set_xlabel("visits $N$ of the cell")
        ax.set_ylabel("$\\mathcal{M}_2$ after $N$ visits / $\\mathcal{M}_2$ at $t=0$")
        if j == 0:
            ax.legend(frameon=True, fontsize=6, loc="upper right")
        ax = axes[1, j]
        b = bins[bins.schedule == sch]
        for env in b.env.unique():
            e = b[b.env == env].sort_values("bin")
            x = e.n_mid + 1
            ax.plot(x, e.u_median, marker="o", ms=3, color=_env_color(env),
                    label=ENV_TITLE.get(env, env))
            ax.fill_between(x, e.u_q25, e.u_q75, color=_env_color(env), alpha=0.2, lw=0)
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1e-4)
        ax.set_ylim(0, 5)
        ax.set_xlabel("visits $n(s,a)$ + 1 (log$_2$ bins)")
        ax.set_ylabel("bonus $U(s,a)$ (eq. 7), median, IQR")
        if j == 0:
            ax.legend(frameon=False, fontsize=6)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def figure_bonus_taylor(data: pd.DataFrame, fit: pd.DataFrame, path) -> None:
    """Eq. 8: U against eta gamma M_2 (paper), eta gamma^2 M_2 / 2 and the 2nd-order expansion."""
    _style()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.2))
    g_max = data.gamma.max()
    e0 = data[(data.gamma == g_max) & (data.ensemble == 0)].sort_values("eta")
    a1.plot(e0.eta, e0.u, "k-", lw=1.6, label="$U$ (eq. 7), exact")
    a1.plot(e0.eta, e0.paper_pred, ls="--", color="C3",
            label="eq. 8 as printed: $\\eta\\gamma\\mathcal{M}_2$")
    a1.plot(e0.eta, e0.first_order, ls="--", color="C0", label="$\\eta\\gamma^2\\mathcal{M}_2/2$")
    a1.plot(e0.eta, np.where(e0.second_order > 0, e0.second_order, np.nan), ls=":", color="C2",
            label="$+\\,\\eta^2\\gamma^3\\mathcal{M}_3/6$")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_xlabel("$\\eta$")
    a1.set_ylabel("bonus $U$")
    a1.set_title(f"one random ensemble, $M={int(data.n_members.iloc[0])}$, $\\gamma={g_max:g}$",
                 fontsize=9)
    a1.legend(frameon=False, fontsize=6)
    cols = sns.color_palette("viridis", data.gamma.nunique())
    for c, (gamma, g) in zip(cols, data.groupby("gamma")):
        r = (g.u / (g.eta * gamma ** 2 * g.m2)).groupby(g.eta)
        med, lo, hi = r.median(), r.min(), r.max()
        a2.plot(med.index, med.values, color=c, lw=1.4, label=f"$\\gamma={gamma:g}$")
        a2.fill_between(med.index, lo.values, hi.values, color=c, alpha=0.2, lw=0)
        a2.axhline(1 / gamma, color=c, ls=":", lw=0.9)
    a2.axhline(0.5, color="k", ls="--", lw=0.9, label="expansion: $1/2$")
    a2.plot([], [], color="0.4", ls=":", label="eq. 8 as printed: $1/\\gamma$")
    a2.set_xscale("log")
    a2.set_xlabel("$\\eta$")
    a2.set_ylabel("$U / (\\eta\\gamma^2\\mathcal{M}_2)$")
    c1 = ", ".join(f"{r.c1_mean:.5f}" for r in fit.itertuples())
    a2.set_title(f"fitted $c_1$ ($\\eta\\leq${fit.eta_fit_max.iloc[0]:g}, by $\\gamma$): {c1}",
                 fontsize=8)
    a2.legend(frameon=True, fontsize=6, loc="center left")
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
