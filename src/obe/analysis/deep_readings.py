"""The deep readings on Taxi (issue 23, config ``deep_readings:``; on Acrobot, issue 34 item 3,
``deep_readings.other_envs``): per reading its final return,
its mean return over the curve (the grid's score, Sec. III-b) and the fraction of seeds that ever
saw the maximum reward (Taxi 15, Acrobot 0), each with a Student-t CI over the grid seeds, and the difference of
its curve mean against BDQN's baseline (the grid's own run at its chosen point), paired over the
seeds every reading shares, with a verdict word. Tables in, tables out; the figure only draws
(:func:`obe.plots.figure_deep_readings`).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe import results
from obe.analysis.aggregate import per_seed_scores
from obe.analysis.statistics import holm, t_interval

#: The verdict of a reading's curve-mean difference against the baseline: above / below when
#: its CI excludes 0 and the paired t-test rejects after Holm's adjustment over every difference
#: of the table (one family, issue 35 item 3); NOT_AFTER_HOLM when the CI excludes 0 but the
#: adjusted test does not reject; else no difference.
ABOVE, BELOW, NO_DIFFERENCE, BASELINE_WORD = "above", "below", "no difference", "baseline"
NOT_AFTER_HOLM = "no difference after Holm"

#: The table's columns, in order. ``control``: the reading a reading differs from by its own
#: overrides only (config ``control:``, e.g. odqn_baseline for an ODQN reading), and the paired
#: curve-mean difference against it with its verdict: what the reading's change itself does
#: (empty where the reading names none or its control is not among the readings run).
COLUMNS = ["reading", "algo", "source", "reason", "n", "final", "final_low", "final_high",
           "curve", "curve_low", "curve_high", "saw_max", "delta", "delta_low", "delta_high",
           "verdict", "control", "delta_control", "delta_control_low", "delta_control_high",
           "verdict_control", "bdqn_same", "delta_same", "delta_same_low", "delta_same_high",
           "verdict_same", "p", "p_holm", "p_control", "p_control_holm", "p_same",
           "p_same_holm"]
#: ``bdqn_same``: for an ODQN reading, the BDQN reading with the same change (the same
#: ``hyper`` overrides and ``common``), and the paired difference against it: the paper's claim
#: (ODQN beats BDQN) under that change. An ODQN reading beats BDQN only if it is above the
#: baseline and, where BDQN ran with the same change, above that too.


def reading_scores(run: pd.DataFrame) -> pd.DataFrame:
    """Per seed of one reading's run table: final return, curve mean (``auc``), reached."""
    algos = sorted(set(run.algo))
    if len(algos) != 1:
        raise ValueError(f"a deep reading's run table holds one algorithm, got {algos}")
    return per_seed_scores(run).set_index("seed")


def readings_table(runs: dict[str, pd.DataFrame], readings: dict, baseline: str,
                   ci: float) -> pd.DataFrame:
    """One row per reading (``runs``' order; ``readings``: the config's entries, source,
    reason and algo). The difference is ``curve(reading) - curve(baseline)`` per seed, then a
    Student-t CI: every reading runs on the grid seeds, so the pairs are the same seeds."""
    if baseline not in runs:
        raise ValueError(f"the baseline reading {baseline!r} is missing")
    scores = {name: reading_scores(df) for name, df in runs.items()}
    base = scores[baseline]
    rows = []
    for name, s in scores.items():
        if set(s.index) != set(base.index):
            raise ValueError(f"deep reading {name} ran on seeds {sorted(s.index)}, the baseline "
                             f"on {sorted(base.index)}: the difference pairs the same seeds")
        r = readings[name]
        f = t_interval(s.final_return.to_numpy(), ci)
        c = t_interval(s.auc.to_numpy(), ci)
        d, p = _paired(s, base, ci) if name != baseline else ((np.nan,) * 3, np.nan)
        control = r.get("control") or ""
        if control == name:
            raise ValueError(f"deep reading {name} names itself as its control")
        if control in scores:
            dc, pc = _paired(s, scores[control], ci)
        else:
            control, dc, pc = "", (np.nan, np.nan, np.nan), np.nan
        same = _same_change_bdqn(name, readings, scores)
        ds, ps = _paired(s, scores[same], ci) if same else ((np.nan,) * 3, np.nan)
        rows.append([name, r["algo"], r["source"], r["reason"], len(s), *f, *c,
                     float(s.reached.mean()), *d, "", control, *dc, "", same, *ds, "",
                     p, np.nan, pc, np.nan, ps, np.nan])
    table = pd.DataFrame(rows, columns=COLUMNS)
    # one family: every paired difference of the table (against the baseline, the control and
    # BDQN with the same change), Holm-adjusted together
    cols = [("p", "p_holm"), ("p_control", "p_control_holm"), ("p_same", "p_same_holm")]
    flat = [(i, raw, adj) for raw, adj in cols for i in table.index
            if not np.isnan(table.at[i, raw])]
    if flat:
        adjusted = holm([table.at[i, raw] for i, raw, _ in flat])
        for (i, _, adj), value in zip(flat, adjusted):
            table.at[i, adj] = value
    for prefix, verdict, adj in (("delta", "verdict", "p_holm"),
                                 ("delta_control", "verdict_control", "p_control_holm"),
                                 ("delta_same", "verdict_same", "p_same_holm")):
        table[verdict] = [
            "" if np.isnan(r[prefix]) else _verdict((r[prefix], r[f"{prefix}_low"],
                                                      r[f"{prefix}_high"]), r[adj], ci)
            for _, r in table.iterrows()]
    table.loc[table.reading == baseline, "verdict"] = BASELINE_WORD
    return table


def _paired(s: pd.DataFrame, other: pd.DataFrame, ci: float):
    """(mean, low, high) of the per-seed curve-mean difference and its two-sided paired t-test
    p (every seed the same difference: 0 or 1)."""
    from scipy import stats

    diff = (s.auc - other.auc.reindex(s.index)).to_numpy()
    if diff.std() > 0:
        p = float(stats.ttest_1samp(diff, 0.0).pvalue)
    else:
        p = 1.0 if diff.mean() == 0 else 0.0
    return t_interval(diff, ci), p


def _same_change_bdqn(name: str, readings: dict, scores: dict) -> str:
    """The BDQN reading run with ``name``'s change (same ``hyper`` and ``common``), for an ODQN
    reading; ``""`` when it is not ODQN or none was run."""
    r = readings[name]
    if r["algo"] != "odqn":
        return ""
    for other, o in readings.items():
        if other in scores and o["algo"] == "bdqn" and o.get("hyper", {}) == r.get("hyper", {}) \
                and o.get("common") == r.get("common"):
            return other
    return ""


def _verdict(d, p_holm: float = 0.0, ci: float = 0.95) -> str:
    """The verdict word of a difference's (mean, low, high) and its Holm-adjusted p."""
    if not (d[1] > 0 or d[2] < 0):
        return NO_DIFFERENCE
    if not p_holm < 1 - ci:
        return NOT_AFTER_HOLM
    return ABOVE if d[1] > 0 else BELOW


def readings_curves(runs: dict[str, pd.DataFrame], ci: float) -> pd.DataFrame:
    """Per (reading, step): the mean evaluation return over seeds with its Student-t CI."""
    rows = []
    for name, df in runs.items():
        ev = df[df.metric == results.EVAL_RETURN]
        for step, g in ev.groupby("step", sort=True):
            m, lo, hi = t_interval(g.value.to_numpy(), ci)
            rows.append((name, str(df.algo.iloc[0]), int(step), int(g.value.notna().sum()), m,
                         lo, hi))
    return pd.DataFrame(rows, columns=["reading", "algo", "step", "n", "mean", "ci_low",
                                       "ci_high"])


def _ci(m, lo, hi) -> str:
    return f"{m:.3f} [{lo:.3f}, {hi:.3f}]"


def table_markdown(table: pd.DataFrame, ci: float, budget: int, max_reward: float,
                   baseline: str, env_label: str = "Taxi") -> str:
    pct = int(round(ci * 100))
    lines = [f"| reading | algo | source | n | final return [{pct}% CI] "
             f"| curve mean [{pct}% CI] | saw {max_reward:g} "
             f"| curve mean - {baseline} [{pct}% CI] | verdict "
             f"| control: curve mean - control [{pct}% CI], verdict "
             f"| BDQN, same change: curve mean - it [{pct}% CI], verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        diff = "—" if r.verdict == BASELINE_WORD else _ci(r.delta, r.delta_low, r.delta_high)
        lines.append(f"| {r.reading} | {r.algo.upper()} | {r.source} | {r.n} "
                     f"| {_ci(r.final, r.final_low, r.final_high)} "
                     f"| {_ci(r.curve, r.curve_low, r.curve_high)} | {r.saw_max:.0%} "
                     f"| {diff} | {r.verdict} | {_pair_cell(r, 'control', 'control')} "
                     f"| {_pair_cell(r, 'bdqn_same', 'same')} |")
    caption = (
        f"\n*Deep readings on {env_label} (config `deep_readings:`): each reading is one job "
        f"of the n "
        f"grid seeds at the grid's budget ({budget:,} steps) on BDQN's grid choice (ODQN takes "
        f"it, as in the finals); {baseline} is the grid's own run at that point. Final return: "
        f"the majority-vote policy's exact expected return at the end of the budget; curve "
        f"mean: the mean evaluation return over the whole curve (the grid's score, Sec. III-b); "
        f"both Student-t {pct}% CIs over seeds. Saw {max_reward:g}: the fraction of seeds that "
        f"received the maximum reward at least once in training. The difference is paired over "
        f"the seeds every reading shares (Student-t {pct}% CI); verdict: {ABOVE} / {BELOW} when "
        f"the CI excludes 0 and the paired t-test rejects at {1 - ci:.2g} after Holm's "
        f"adjustment over all {_family(table)} differences of the table (one family: against "
        f"the baseline, the control and BDQN with the same change), {NOT_AFTER_HOLM} when only "
        f"the CI excludes 0, else {NO_DIFFERENCE}; each difference's p (Holm) is in the csv "
        f"table. Control: the reading this one differs from "
        f"by its own overrides only (config `control:`), the difference paired and judged the "
        f"same way: what the reading's change itself does. BDQN, same change: for an ODQN "
        f"reading, the BDQN reading with the same overrides, the paper's claim under that "
        f"change. Reasons: the report's "
        f"deep-readings section.*\n")
    return "\n".join(lines) + "\n" + caption


def _family(table: pd.DataFrame) -> int:
    return int(sum(table[c].notna().sum() for c in ("p", "p_control", "p_same")))


def _control_sentences(table, pct, baseline, beat, odqn, env_label="Taxi") -> list[str]:
    """The mechanism paragraph: each reading against its own control, grouped by verdict, and
    what none of the ODQN readings explains."""
    ctl = table[table.control.map(lambda c: isinstance(c, str) and bool(c))]
    if not len(ctl):
        return []
    out = ["", "Each change on its own (against its control: the reading it differs from by its "
               "own overrides only, same seeds; config `control:`): " + "; ".join(
                   f"{r.reading} - {r.control} "
                   f"{_ci(r.delta_control, r.delta_control_low, r.delta_control_high)} "
                   f"({r.verdict_control})" for r in ctl.itertuples()) + "."]
    groups = {w: list(ctl.reading[ctl.verdict_control == w]) for w in (ABOVE, BELOW,
                                                                        NO_DIFFERENCE,
                                                                        NOT_AFTER_HOLM)}
    marginal = (f"; whose own {pct}% CI excludes 0 but not after Holm: "
                f"{', '.join(groups[NOT_AFTER_HOLM])}" if groups[NOT_AFTER_HOLM] else "")
    out.append(f"Changes that raise the curve at {pct}% (after Holm): "
               f"{', '.join(groups[ABOVE]) or 'none'}; that lower it: "
               f"{', '.join(groups[BELOW]) or 'none'}; that change nothing measurable: "
               f"{', '.join(groups[NO_DIFFERENCE]) or 'none'}{marginal}.")
    tested = [r for r in odqn.reading if r in set(ctl.reading)]
    if tested and not len(beat):
        # the paper reports an advantage on Taxi only (on Acrobot: "nearly identical" curves)
        claim = (f": the advantage the paper reports for ODQN on {env_label} is produced by "
                 "none of them" if env_label == "Taxi" else "")
        out.append(f"What no reading explains: none of the single changes tested on ODQN "
                   f"({', '.join(tested)}) makes it beat BDQN ({baseline}, or BDQN with the "
                   f"same change where it ran){claim}.")
    return out


def _pair_cell(r, column: str, suffix: str) -> str:
    """The cell ``<other>: difference [CI], verdict`` of row ``r``'s comparison with the reading
    in ``column``, whose numbers are ``delta_<suffix>``, its CI and ``verdict_<suffix>``; a dash
    where there is none."""
    other = getattr(r, column)
    if not isinstance(other, str) or not other:
        return "—"
    d = [getattr(r, f"delta_{suffix}{end}") for end in ("", "_low", "_high")]
    return f"{other}: {_ci(*d)}, {getattr(r, f'verdict_{suffix}')}"


def _rows(table: pd.DataFrame, algo: str, baseline: str) -> pd.DataFrame:
    return table[(table.algo == algo) & (table.reading != baseline)]


def section_markdown(table: pd.DataFrame, ci: float, baseline: str, figure: str | None,
                     env_label: str = "Taxi",
                     table_name: str = "figures/table_deep_readings.md") -> str:
    """The report section "Does any reading make ODQN beat BDQN on <env>?", every sentence from
    the table."""
    pct = int(round(ci * 100))
    base = table[table.reading == baseline].iloc[0]
    odqn = _rows(table, "odqn", baseline)
    others = table[(table.reading != baseline) & (table.algo != "odqn")]
    out = []
    above = odqn[odqn.verdict == ABOVE]
    # above the baseline, and above BDQN with the same change where that was run
    beat = above[above.bdqn_same.map(lambda b: not (isinstance(b, str) and b))
                 | (above.verdict_same == ABOVE)]
    n_seeds = int(base.n)
    lead = (f"**{'Yes' if len(beat) else 'No'}.** Against BDQN's baseline ({baseline}: the "
            f"grid's run at its chosen point, curve mean {_ci(base.curve, base.curve_low, base.curve_high)}, "
            f"final return {_ci(base.final, base.final_low, base.final_high)}, "
            f"{base.saw_max:.0%} of {n_seeds} seeds saw the maximum reward), ")
    if len(odqn) == 0:
        lead += "no ODQN reading is selected."
    elif len(beat):
        lead += (f"{len(beat)} of {len(odqn)} ODQN readings have a curve mean above it with "
                 f"{pct}% confidence (and above BDQN with the same change, where it ran): "
                 + ", ".join(f"{r.reading} ({r.reason}; difference "
                             f"{_ci(r.delta, r.delta_low, r.delta_high)})"
                             for r in beat.itertuples()) + ".")
    elif len(above):
        lead += (f"{len(above)} of {len(odqn)} ODQN readings have a curve mean above it with "
                 f"{pct}% confidence, but none above BDQN with the same change: " + "; ".join(
                     f"{r.reading} is {_ci(r.delta, r.delta_low, r.delta_high)} above "
                     f"{baseline} and {_ci(r.delta_same, r.delta_same_low, r.delta_same_high)} "
                     f"against {r.bdqn_same} ({r.verdict_same})" for r in above.itertuples())
                 + ": under the same change BDQN does as well or better, so the change, not "
                 "optimism, makes the difference.")
    else:
        best = odqn.sort_values("delta", ascending=False).iloc[0]
        lead += (f"none of the {len(odqn)} ODQN readings has a curve mean above it with {pct}% "
                 f"confidence; the closest is {best.reading} (difference "
                 f"{_ci(best.delta, best.delta_low, best.delta_high)}, verdict {best.verdict}).")
    out.append(lead)
    out.append("")
    out.append(f"| reading | source | reason | curve mean - {baseline} [{pct}% CI] | verdict |")
    out.append("|---|---|---|---|---|")
    for r in table[table.reading != baseline].itertuples():
        out.append(f"| {r.reading} ({r.algo.upper()}) | {r.source} | {r.reason} "
                   f"| {_ci(r.delta, r.delta_low, r.delta_high)} | {r.verdict} |")
    out.append("")
    if len(odqn):
        below = odqn[odqn.verdict == BELOW]
        out.append(f"Of the ODQN readings, {len(above)} are above the baseline, {len(below)} "
                   f"below and {len(odqn) - len(above) - len(below)} show no difference at "
                   f"{pct}% after Holm; their fraction of seeds that saw the maximum reward ranges "
                   f"{odqn.saw_max.min():.0%}-{odqn.saw_max.max():.0%} "
                   f"(baseline {base.saw_max:.0%}).")
    if len(others):
        out.append("The BDQN readings: " + "; ".join(
            f"{r.reading} {r.verdict} (difference {_ci(r.delta, r.delta_low, r.delta_high)})"
            for r in others.itertuples()) + ".")
    out += _control_sentences(table, pct, baseline, beat, odqn, env_label)
    out.append("")
    out.append(f"Table: `{table_name}`; the readings' reasons are in "
               "`config/config.yaml` (`deep_readings:`) and, where [ours], in the deviations.")
    if figure:
        out.append("")
        out.append(f"![Deep readings on {env_label}: learning curves]({figure})")
    return "\n".join(out) + "\n"
