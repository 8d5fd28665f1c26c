"""The deep verdicts as a function of the grid point (issue 34, config ``deep_width:``): ODQN at
every (network, hidden, bootstrap) point that the grid trained for BDQN, on the same grid seeds,
against BDQN's grid run at that point.

Per point: both algorithms' curve mean (the grid's score, Sec. III-b) with a Student-t CI, the
paired difference ODQN - BDQN per seed (both runs start from the same seed, so the pairs are
independent across seeds and the paired interval is valid whatever their correlation) with its
equivalence verdict (:func:`obe.analysis.statistics.equivalence`, the config's margin), and the
difference in the fraction of seeds that saw the maximum reward (paired by seed the same way).
Tables in, tables out; the figure only draws (:func:`obe.plots.figure_deep_width`).
"""
from __future__ import annotations

import json

import pandas as pd

from obe.analysis.aggregate import per_seed_scores
from obe.analysis.statistics import (BETTER, NOT_SHOWN, WORSE, Equivalence, equivalence,
                                     t_interval)

#: The table's columns, in order (``picked``: the point is BDQN's grid choice, which the finals
#: and ODQN's finals run at; ``outcome``: the verdict's class, :data:`CLASSES`).
COLUMNS = ["env", "network", "hidden", "bootstrap", "picked", "n", "odqn", "odqn_low",
           "odqn_high", "bdqn", "bdqn_low", "bdqn_high", "delta", "delta_low", "delta_high",
           "tost_low", "tost_high", "p_tost", "min_margin", "margin", "verdict", "outcome",
           "odqn_saw_max",
           "bdqn_saw_max", "delta_saw_max", "delta_saw_max_low", "delta_saw_max_high"]

#: The envs' names in the tables and the report.
ENV_NAME = {"taxi": "Taxi", "acrobot": "Acrobot"}

#: The verdict classes the report counts, in its order.
CLASSES = ("beats", "equivalent", "not shown", "worse")


def verdict_class(verdict: str) -> str:
    """The report's class of a verdict word: ODQN beats BDQN, is equivalent, is
    indistinguishable without equivalence, or is worse."""
    if verdict == BETTER:
        return "beats"
    if verdict == WORSE:
        return "worse"
    if verdict == NOT_SHOWN:
        return "not shown"
    return "equivalent"


def point_of(run: pd.DataFrame) -> dict:
    """The (algo, network, hidden, bootstrap) a one-job deep run table ran at."""
    cfg = json.loads(run.config.iloc[0])
    return {"algo": str(run.algo.iloc[0]), "network": cfg["network"],
            "hidden": int(cfg["hyper"]["hidden"]), "bootstrap": bool(cfg["hyper"]["bootstrap"])}


def width_row(env: str, odqn: pd.DataFrame, bdqn: pd.DataFrame, margin: float, ci: float,
              picked: bool) -> list:
    """One point's row: ``odqn`` and ``bdqn`` are the two run tables at the same point and
    seeds."""
    a, b = point_of(odqn), point_of(bdqn)
    if {k: a[k] for k in ("network", "hidden", "bootstrap")} != \
            {k: b[k] for k in ("network", "hidden", "bootstrap")}:
        raise ValueError(f"the width point {a} is compared with a run at another point: {b}")
    so, sb = per_seed_scores(odqn).set_index("seed"), per_seed_scores(bdqn).set_index("seed")
    if set(so.index) != set(sb.index):
        raise ValueError(f"width point {env} {a}: ODQN ran on seeds {sorted(so.index)}, BDQN on "
                         f"{sorted(sb.index)}: the difference pairs the same seeds")
    sb = sb.reindex(so.index)
    e: Equivalence = equivalence((so.auc - sb.auc).to_numpy(), margin, ci)
    ds = t_interval((so.reached.astype(float) - sb.reached.astype(float)).to_numpy(), ci)
    return [env, a["network"], a["hidden"], a["bootstrap"], bool(picked), len(so),
            *t_interval(so.auc.to_numpy(), ci), *t_interval(sb.auc.to_numpy(), ci),
            e.mean, e.low, e.high, e.tost_low, e.tost_high, e.p_tost, e.min_margin, e.margin,
            e.verdict, verdict_class(e.verdict), float(so.reached.mean()),
            float(sb.reached.mean()), *ds]


def width_table(pairs: list[tuple[str, pd.DataFrame, pd.DataFrame]], margins: dict,
                ci: float, picks: dict) -> pd.DataFrame:
    """One row per (env, ODQN run, BDQN run) of ``pairs`` (in their order); ``margins``: env ->
    equivalence margin on the curve mean; ``picks``: env -> BDQN's chosen (network, hidden,
    bootstrap) dict or None."""
    rows = []
    for env, odqn, bdqn in pairs:
        p = point_of(odqn)
        pick = picks.get(env)
        picked = bool(pick) and all(pick[k] == p[k] for k in ("network", "hidden", "bootstrap"))
        rows.append(width_row(env, odqn, bdqn, float(margins[env]), ci, picked))
    return pd.DataFrame(rows, columns=COLUMNS)


def _ci(m, lo, hi, digits: int) -> str:
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _digits(env: str) -> int:
    """Decimals of an env's returns in the tables: Taxi's are a few units, Acrobot's hundreds."""
    return 3 if env == "taxi" else 1


def table_markdown(table: pd.DataFrame, ci: float, budget: int) -> str:
    pct, tpct = int(round(ci * 100)), int(round((2 * ci - 1) * 100))
    lines = [f"| env | network | hidden | bootstrap | n | ODQN curve mean [{pct}% CI] "
             f"| BDQN curve mean [{pct}% CI] | ODQN - BDQN [{pct}% CI] | [{tpct}% CI] "
             f"| smallest margin | verdict (margin) | saw max: ODQN / BDQN "
             f"| ODQN - BDQN, saw max [{pct}% CI] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        d = _digits(r.env)
        pick = " (BDQN's pick)" if r.picked else ""
        lines.append(
            f"| {ENV_NAME.get(r.env, r.env)} | {r.network} | {r.hidden}{pick} "
            f"| {'on' if r.bootstrap else 'off'} | {r.n} "
            f"| {_ci(r.odqn, r.odqn_low, r.odqn_high, d)} | {_ci(r.bdqn, r.bdqn_low, r.bdqn_high, d)} "
            f"| {_ci(r.delta, r.delta_low, r.delta_high, d)} "
            f"| [{r.tost_low:.{d}f}, {r.tost_high:.{d}f}] | {r.min_margin:.{d}f} "
            f"| {r.verdict} | {r.odqn_saw_max:.0%} / {r.bdqn_saw_max:.0%} "
            f"| {_ci(r.delta_saw_max, r.delta_saw_max_low, r.delta_saw_max_high, 2)} |")
    caption = (
        f"\n*ODQN at every grid point BDQN was trained at (config `deep_width:`), on the n grid "
        f"seeds at the grid's budget ({budget:,} steps). Curve mean: the mean evaluation return "
        f"over the whole curve (the grid's score, Sec. III-b), Student-t {pct}% CI over seeds. "
        f"ODQN - BDQN: paired by seed (both runs start from the same seed, so the pairs are "
        f"independent across seeds), Student-t {pct}% CI; [{tpct}% CI]: the interval of the two "
        f"one-sided tests (TOST); smallest margin: the smallest equivalence margin this point's "
        f"TOST accepts, each one-sided test at {1 - ci:.0%} (a "
        f"reader's own margin above it shows equivalence). Verdict: `{BETTER}` / `{WORSE}` when "
        f"the {pct}% CI excludes 0; else `equivalent within +-m` when the {tpct}% CI lies inside "
        f"(-m, m), m the env's margin (config `deep_width.margin`); else `{NOT_SHOWN}`. Saw "
        f"max: the fraction of seeds that received the maximum reward at least once in training; "
        f"its difference paired by seed the same way.*\n")
    return "\n".join(lines) + "\n" + caption


def verdict_counts(table: pd.DataFrame) -> pd.DataFrame:
    """Per env and network, how many points fall in each verdict class (:data:`CLASSES`)."""
    out = (pd.crosstab([table.env, table.network], table.outcome)
           .reindex(columns=list(CLASSES), fill_value=0))
    return out


def section_markdown(table: pd.DataFrame, ci: float, figure: str | None) -> str:
    """The report section "The deep verdicts, point by point of the grid": every sentence from
    the table."""
    pct = int(round(ci * 100))
    counts = verdict_counts(table)
    out = []
    for env in dict.fromkeys(table.env):
        t = table[table.env == env]
        label = ENV_NAME.get(env, env)
        c = counts.loc[env].sum()  # over the env's networks
        margin = float(t.margin.iloc[0])
        parts = [f"beats BDQN at {int(c['beats'])}", f"is equivalent (within +-{margin:g}) at "
                 f"{int(c['equivalent'])}", f"is indistinguishable without equivalence at "
                 f"{int(c['not shown'])}", f"is worse at {int(c['worse'])}"]
        nets = ", ".join(f"{n} {net}" for net, n in t.network.value_counts(sort=False).items())
        line = (f"**{label}** ({len(t)} points: {nets}): ODQN " + "; ".join(parts)
                + f" of them (curve mean, paired by seed, {pct}% CI; TOST at the env's margin).")
        pick = t[t.picked]
        if len(pick):
            r = pick.iloc[0]
            d = _digits(env)
            line += (f" At BDQN's pick ({r.network} {r.hidden}, bootstrap "
                     f"{'on' if r.bootstrap else 'off'}) ODQN - BDQN is "
                     f"{_ci(r.delta, r.delta_low, r.delta_high, d)}: {r.verdict} (smallest "
                     f"margin that shows equivalence: {r.min_margin:.{d}f}).")
        best = t.sort_values("delta", ascending=False).iloc[0]
        worst = t.sort_values("delta").iloc[0]
        d = _digits(env)
        line += (f" The difference ranges from {worst.delta:.{d}f} ({worst.network} "
                 f"{worst.hidden}, bootstrap {'on' if worst.bootstrap else 'off'}) to "
                 f"{best.delta:.{d}f} ({best.network} {best.hidden}, bootstrap "
                 f"{'on' if best.bootstrap else 'off'}).")
        out += [line, ""]
    if figure:
        out += [f"![ODQN - BDQN against the width]({figure})", "",
                "*ODQN - BDQN on the curve mean against the width (log scale), one panel per env "
                "and network, bootstrapping on and off as two series; bars: the paired "
                f"{pct}% CI, band: the env's equivalence margin.*", ""]
    return "\n".join(out)
