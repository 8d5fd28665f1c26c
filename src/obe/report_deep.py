"""The deep half's claim rows of the reproduction report (out of :mod:`obe.report`, which
re-exports them): the deep claims of Sec. III-A checked on the deep summary table, and the
sentences that the deep readings, the width table and the paired differences add to them.
Every number is read from a generated table."""
from __future__ import annotations

import pandas as pd

from obe.report_tabular import _row, _verdict

#: Deep Taxi counts as learned when some algorithm's mean final return reaches the return of
#: delivering one passenger (1); below it, the ODQN-vs-BDQN verdict is marked inconclusive.
TAXI_LEARNED = 1.0

#: The confidence level of the tables' intervals when no config gives one (the paper's 95%);
#: :func:`build` passes the run's ``stats.ci`` from its config.
PAPER_CI = 0.95


def _pct(ci: float) -> int:
    return int(round(ci * 100))


def _signed_ci(m, lo, hi) -> str:
    return f"{m:+.2f} [{lo:.2f}, {hi:.2f}]"


def readings_note(readings: pd.DataFrame | None, ci: float = PAPER_CI,
                  env_label: str = "Taxi") -> str:
    """One sentence for a deep claim (``""`` without readings): what the deep readings of
    ``env_label`` (figures/table_deep_readings.csv, issue 23; Acrobot's
    table_deep_readings_acrobot.csv, issue 34 item 3) say of it: which ODQN readings beat BDQN (above the baseline, and above BDQN with
    the same change where that ran) and which changes raise the curve against their control."""
    if readings is None or not len(readings):
        return ""
    base = readings[readings.verdict == "baseline"]
    others = readings[readings.verdict != "baseline"]
    odqn = others[others.algo == "odqn"]
    same = odqn.bdqn_same.map(lambda b: isinstance(b, str) and bool(b))
    beat = odqn[(odqn.verdict == "above") & (~same | (odqn.verdict_same == "above"))]
    n = int(base.n.iloc[0]) if len(base) else int(readings.n.max())
    text = (f"the deep readings on the {n} grid seeds (section \"Does any reading make ODQN beat "
            f"BDQN on {env_label}?\"): ODQN beats BDQN under "
            + (", ".join(beat.reading) if len(beat) else "none")
            + f" of its {len(odqn)} readings")
    raise_ = others[others.verdict_control == "above"]
    if len(raise_):
        text += (f"; the changes that raise the curve mean at {_pct(ci)}% against their control: "
                 + ", ".join(f"{r.reading} " + _signed_ci(r.delta_control, r.delta_control_low,
                                                    r.delta_control_high)
                             for r in raise_.itertuples()))
        for r in odqn[same & odqn.reading.isin(raise_.reading)].itertuples():
            text += (f"; {r.reading} against {r.bdqn_same} "
                     + _signed_ci(r.delta_same, r.delta_same_low, r.delta_same_high)
                     + f" ({r.verdict_same})")
    else:
        text += f"; no change raises the curve mean at {_pct(ci)}% against its control"
    return text


def width_note(width: pd.DataFrame, env: str) -> str:
    """One sentence for a deep claim: what the width table (figures/table_deep_width.csv, issue
    34) says of ``env``: at how many grid points ODQN beats BDQN, is equivalent, is
    indistinguishable without equivalence, or is worse, and the verdict at BDQN's pick."""
    t = width[width.env == env]
    if not len(t):
        return ""
    cls = t.outcome
    text = (f"at every grid point BDQN trained (section \"The deep verdicts at every grid "
            f"point\", {len(t)} points, {int(t.n.min())}-seed paired curve-mean differences): ODQN beats BDQN "
            f"at {int((cls == 'beats').sum())}, is equivalent within +-{t.margin.iloc[0]:g} at "
            f"{int((cls == 'equivalent').sum())}, indistinguishable without equivalence at "
            f"{int((cls == 'not shown').sum())}, worse at {int((cls == 'worse').sum())}")
    pick = t[t.picked.astype(str).str.lower() == "true"]
    if len(pick):
        r = pick.iloc[0]
        text += f"; at BDQN's pick: {_signed_ci(r.delta, r.delta_low, r.delta_high)} ({r.verdict})"
    return text


def _pair(pairs: pd.DataFrame, env: str, baseline: str, score: str = "auc"):
    r = pairs[(pairs.env == env) & (pairs.baseline == baseline) & (pairs.score == score)]
    if r.empty:
        raise KeyError(f"deep pairs table has no row for {env}/{baseline}/{score}")
    return r.iloc[0]


def pair_note(r) -> str:
    """One paired difference of the deep pairs table (figures/table_deep_pairs.csv), in words."""
    d = 3 if abs(r.margin) < 5 else 1
    return (f"paired by seed (table_deep_pairs, n = {r.n}): {r.method.upper()} - "
            f"{r.baseline.upper()} {r.delta:+.{d}f} [{r.delta_low:.{d}f}, {r.delta_high:.{d}f}], "
            f"TOST interval [{r.tost_low:.{d}f}, {r.tost_high:.{d}f}]: {r.verdict}")


#: The verdict of a claim of equivalence when the data show neither a difference nor an
#: equivalence (issue 35: overlapping intervals cannot show that two curves are alike).
INCONCLUSIVE = "inconclusive"


def deep_claims(summary: pd.DataFrame, readings: pd.DataFrame | None = None,
                width: pd.DataFrame | None = None, pairs: pd.DataFrame | None = None,
                ci: float = PAPER_CI, readings_acrobot: pd.DataFrame | None = None) -> list[dict]:
    """Claims of Sec. III-A about the deep algorithms, checked on the deep summary table;
    ``readings`` (the deep readings' table, if run) adds what they say of the Taxi claim,
    ``readings_acrobot`` (Acrobot's, if run) of the Acrobot claim,
    ``width`` (the width table, if run) what every grid point says of each claim, ``pairs``
    (the deep pairs table) the paired differences that decide them: Taxi's "outperforms" by a
    difference whose CI excludes 0, Acrobot's "nearly identical" by equivalence at the env's
    margin (without it, by the summary's intervals, as the paper reads them); ``ci``: stats.ci."""
    claims = []
    note = (lambda env: width_note(width, env)) if width is not None else (lambda env: "")
    envs = set(summary.env)
    if "taxi_deep" in envs:
        o, b = _row(summary, "taxi_deep", "odqn"), _row(summary, "taxi_deep", "bdqn")
        best = summary[summary.env == "taxi_deep"].final_return.max()
        measured = (f"AUC ODQN {o.auc:.3f} [{o.auc_ci_low:.3f}, {o.auc_ci_high:.3f}] vs BDQN "
                    f"{b.auc:.3f} [{b.auc_ci_low:.3f}, {b.auc_ci_high:.3f}]; P(ODQN > BDQN) "
                    f"on the AUC {b.p_improve_auc:.2f} [{b.p_improve_auc_ci_low:.2f}, "
                    f"{b.p_improve_auc_ci_high:.2f}]")
        verdict = _verdict([o.auc_ci_low > b.auc_ci_high])
        if pairs is not None:
            p = _pair(pairs, "taxi_deep", "bdqn")
            measured += "; " + pair_note(p)
            verdict = _verdict([p.outcome == "beats"])
        rows = summary[summary.env == "taxi_deep"].sort_values("algo")
        measured += "; seeds that ever saw the maximum reward 15: " + ", ".join(
            f"{r.algo.upper()} {r.fraction_reached:.0%}" for r in rows.itertuples())
        if best < TAXI_LEARNED:
            measured += (f"; best final return of any deep algorithm {best:.3f} < "
                         f"{TAXI_LEARNED:g} (one passenger delivered): none learned Taxi within "
                         "the step budget, so the comparison is not informative")
            verdict += " (inconclusive: budget)"
        elif max(o.final_return, b.final_return) < TAXI_LEARNED:
            learner = rows.loc[rows.final_return.idxmax()]
            measured += (f"; final return {learner.algo.upper()} {learner.final_return:.2f} >= "
                         f"{TAXI_LEARNED:g} (one passenger delivered) but BDQN "
                         f"{b.final_return:.3f} and ODQN {o.final_return:.3f} < {TAXI_LEARNED:g}: "
                         "the budget and the network suffice for a learner, and the ensembles' "
                         "exploration fails on this maze (deviation 28)")
            verdict += " (the ensembles do not learn Taxi)"
        if readings is not None and len(readings):
            measured += "; " + readings_note(readings, ci)
        if note("taxi"):
            measured += "; " + note("taxi")
        claims.append({
            "claim": "ODQN outperforms BDQN on Taxi (higher area under the learning curve; "
                     + (f"tested here as ODQN - BDQN on the curve mean, paired by seed, its "
                        f"{_pct(ci)}% CI above 0)" if pairs is not None
                        else "CIs not overlapping)"),
            "measured": measured, "verdict": verdict})
    if "acrobot" in envs:
        o, b = _row(summary, "acrobot", "odqn"), _row(summary, "acrobot", "bdqn")
        overlap = o.auc_ci_low <= b.auc_ci_high and b.auc_ci_low <= o.auc_ci_high
        measured = (f"AUC ODQN {o.auc:.2f} [{o.auc_ci_low:.2f}, {o.auc_ci_high:.2f}] vs BDQN "
                    f"{b.auc:.2f} [{b.auc_ci_low:.2f}, {b.auc_ci_high:.2f}]")
        if not overlap:  # which way the curves differ (returns: higher is better)
            better, worse = ("ODQN", "BDQN") if o.auc > b.auc else ("BDQN", "ODQN")
            measured += (f"; the intervals do not overlap: {better} learns faster than "
                         f"{worse}")
        verdict = _verdict([overlap])
        if pairs is not None:
            p = _pair(pairs, "acrobot", "bdqn")
            measured += (f"; {pair_note(p)} (margin +-{p.margin:g}; the smallest margin the "
                         f"data show is {p.min_margin:.1f})")
            verdict = (INCONCLUSIVE if p.outcome == "not shown"
                       else _verdict([p.outcome == "equivalent"]))
        measured = "; ".join(filter(None, [measured, readings_note(readings_acrobot, ci,
                                                                    "Acrobot"), note("acrobot")]))
        claims.append({
            "claim": "On Acrobot the learning curves of BDQN and ODQN are nearly identical "
                     "(tested here as equivalence of the curve means within the env's margin, "
                     "paired by seed; the paper reads it from overlapping AUC intervals)"
                     if pairs is not None else
                     "On Acrobot the learning curves of BDQN and ODQN are nearly identical "
                     "(AUC confidence intervals overlap)",
            "measured": measured, "verdict": verdict})
    if pairs is not None:
        claims.append(outperforms_claim(pairs))
    return claims


def outperforms_claim(pairs: pd.DataFrame) -> dict:
    """The conclusion's "ODQN outperforms the comparison methods": ODQN against each baseline
    the paper names (BDQN and DQN, Sec. III) in each deep env, on the curve mean paired by seed
    (figures/table_deep_pairs.csv). Reproduced when it beats every one, partly when some, not
    reproduced when none: the per-baseline verdicts are the measured cell (issue 35 item 2)."""
    auc = pairs[pairs.score == "auc"].sort_values(["env", "baseline"])
    cells = []
    for r in auc.itertuples():
        d = 3 if abs(r.margin) < 5 else 1
        cells.append(f"{r.env}: vs {r.baseline.upper()} {r.delta:+.{d}f} [{r.delta_low:.{d}f}, "
                     f"{r.delta_high:.{d}f}]: {r.verdict}")
    return {"claim": "Conclusion: ODQN outperforms the comparison methods (BDQN and DQN, in "
                     "every deep env; ODQN minus each on the curve mean, paired by seed)",
            "measured": "; ".join(cells) + " (table_deep_pairs)",
            "verdict": _verdict(r.outcome == "beats" for r in auc.itertuples())}
