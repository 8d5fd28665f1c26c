"""The reproduction report (paper/report.md + report.html), built from summary tables.

Every number in the report is read here from a generated table; verdicts are computed by
the named functions below, each stating its threshold, so a changed result changes the
report. Nothing is typed by hand except the prose of ``paper/deviations.md``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from obe.analysis.survival import KM_BAND
from obe.report_resources import (CLAIM_TARGETS, _machines_for,  # noqa: F401 - re-exported
                                   job_machines, resources_table)
from obe.report_tabular import (  # noqa: F401 - re-exported
    CLAIM_NUMBER, TABULAR_CLAIMS, VERDICTS, _median_text, _ratio, _row, _verdict,
    escape_claim, per_baseline, tabular_claim_checks, tabular_claims,
)
from obe.results import atomic_write_text
from obe.results.inputs import read_csv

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


def readings_note(readings: pd.DataFrame, ci: float = PAPER_CI) -> str:
    """One sentence for the Taxi claim: what the deep readings (figures/table_deep_readings.csv,
    issue 23) say of it: which ODQN readings beat BDQN (above the baseline, and above BDQN with
    the same change where that ran) and which changes raise the curve against their control."""
    base = readings[readings.verdict == "baseline"]
    others = readings[readings.verdict != "baseline"]
    odqn = others[others.algo == "odqn"]
    same = odqn.bdqn_same.map(lambda b: isinstance(b, str) and bool(b))
    beat = odqn[(odqn.verdict == "above") & (~same | (odqn.verdict_same == "above"))]
    n = int(base.n.iloc[0]) if len(base) else int(readings.n.max())
    text = (f"the deep readings on the {n} grid seeds (section \"Does any reading make ODQN beat "
            f"BDQN on Taxi?\"): ODQN beats BDQN under "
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
                width: pd.DataFrame | None = None,
                pairs: pd.DataFrame | None = None, ci: float = PAPER_CI) -> list[dict]:
    """Claims of Sec. III-A about the deep algorithms, checked on the deep summary table;
    ``readings`` (the deep readings' table, if run) adds what they say of the Taxi claim,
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
        if note("acrobot"):
            measured += "; " + note("acrobot")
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


def theory_claims(moments: pd.DataFrame, visits: pd.DataFrame, taylor: pd.DataFrame,
                  operator: pd.DataFrame) -> list[dict]:
    """Analytic claims of Sec. II, checked on the theory tables (thresholds live in config)."""
    claims = []
    checked = moments[moments.checked > 0]
    # the config's own schedule (table_moment_scaling's "config" rows): with alpha_1 = 1 its
    # first update sets every member to one target, so it checks eq. 12 only trivially
    first = set(moments.alpha_init[moments.schedule == "config"]) \
        if "schedule" in moments.columns else set()
    collapse = (f"; with the config's alpha_1 = {first.pop():g} the members collapse at the "
                "first visit (trivially true)") if first == {1} else ""
    claims.append({
        "claim": "Eq. 12: after an OQL update the n-th central moment of the members is scaled by "
                 "exactly (1 - alpha)^n",
        "measured": (f"{int(checked.checked.sum()):,} informative updates (alpha < 1) over "
                     f"{checked.env.nunique()} envs, n = {sorted(set(checked.n))}: max relative "
                     f"error {checked.max_rel_error.max():.1e}" + collapse),
        "verdict": _verdict(checked.verdict.eq("holds")) if len(checked) else VERDICTS[2]})
    ok = visits[visits.checked > 0]
    claims.append({
        "claim": "The bonus is always positive and decreases with the number of visits "
                 "(second moment scaled by prod (1 - alpha_i)^2)",
        "measured": (f"min U {min(visits.min_u_sample.min(), visits.min_u_model.min()):.2g}; "
                     f"product law max rel. error {ok.max_rel_error_m2_product.max():.1e}; "
                     f"Spearman(U, n) from {visits.spearman_u_vs_n.min():.2f} to "
                     f"{visits.spearman_u_vs_n.max():.2f}"),
        "verdict": _verdict([(visits.min_u_sample.min() >= 0) and (visits.min_u_model.min() >= 0),
                             bool(ok.verdict.eq("holds").all()),
                             bool((visits.spearman_u_vs_n < 0).all())])})
    claims.append({
        "claim": "Eq. 8: U = eta gamma M_2 + O(eta^2) (M_2 of V')",
        "measured": ("fitted coefficient of eta gamma M_2: " + ", ".join(
            f"{r.paper_coef_mean:.3f} at gamma={r.gamma:g}" for r in taylor.itertuples())
            + f"; U / (eta gamma^2 M_2) -> {taylor.c1_mean.mean():.4f} (= 1/2): erratum, "
              "U = eta gamma^2 M_2 / 2 + O(eta^2)"),
        "verdict": _verdict(np.isclose(taylor.paper_coef_mean, taylor.paper_coef_claimed,
                                       rtol=0.05))})
    con = operator[operator.check.str.startswith("contraction")]
    fp = operator[operator.check.str.startswith("OVI fixed point")]
    ident = operator[operator.check.str.startswith("identity")]
    claims.append({
        "claim": "The optimistic Bellman operator is a max-norm gamma-contraction",
        "measured": f"largest measured ratio {con.measured.max():.6f} (gamma = "
                    f"{con.bound.max():g}) over {int(con.n.sum()):,} random pairs",
        "verdict": _verdict(con.holds.astype(str).eq("True"))})
    claims.append({
        "claim": "With identical members OBE behaves as the BE; its solution is the BE's Q*",
        "measured": f"max abs difference of OVI's and VI's fixed points {fp.measured.max():.1e} "
                    f"over {len(fp)} runs (identical and random initial ensembles)",
        "verdict": _verdict(fp.holds.astype(str).eq("True"))})
    ours = ident[ident.setting.str.contains("max_inside")]
    typeset = ident[~ident.setting.str.contains("max_inside")]
    claims.append({
        "claim": "Q~ + Q_E (eqs. 9-11) equals Q of the OBE / Definition 1",
        "measured": f"max abs error {ours.measured.max():.1e} on recorded transitions with eq. 11 "
                    "read as exp(eta gamma max_a'(Q~ + Q_E)); eq. 11 as typeset: errors "
                    f"{typeset.measured.min():.2g} to {typeset.measured.max():.2g} (erratum)",
        "verdict": _verdict(ours.holds.astype(str).eq("True"))})
    return claims


#: The appendix page beside the report (hyper-parameters, resources; issue 35 item 5).
APPENDIX = "appendix.md"


def anchor(title: str) -> str:
    """A heading's link target as GitHub and python-markdown's ``toc`` both make it for these
    titles: lower case, punctuation dropped, spaces as dashes."""
    return re.sub(r"[^\w\- ]", "", title.lower()).strip().replace(" ", "-")


def _tabular_claims(summary, near_optimal, escape_csv, escape_share) -> list[dict]:
    """The tabular half's claims: the summary table's, and the OIQL escape claim's row from its
    table (if given)."""
    if near_optimal is None:
        raise ValueError("report: near_optimal (config claims.near_optimal) is required")
    claims = tabular_claims(summary, near_optimal)
    if escape_csv:
        escape = read_csv(escape_csv, "tabular escape table",
                          columns=("env", "algo", "km_median", "p", "p_holm", "holds"))
        claims.append(escape_claim(escape, escape_share))
    return claims


def verdicts_markdown(halves: list[tuple[str, list[dict]]]) -> str:
    """One table of every claim's verdict, each linked to the section that decides it."""
    lines = ["| claim (paper) | verdict | decided in |", "|---|---|---|"]
    for title, claims in halves:
        for c in claims:
            lines.append(f"| {str(c['claim']).replace('|', '/')} | **{c['verdict']}** "
                         f"| [{title}](#{anchor(title)}) |")
    return "\n".join(lines) + "\n"


def claims_markdown(claims: list[dict]) -> str:
    lines = ["| claim (paper) | measured here | verdict |", "|---|---|---|"]
    for c in claims:
        cells = [str(c[k]).replace("|", "/") for k in ("claim", "measured", "verdict")]
        lines.append(f"| {cells[0]} | {cells[1]} | **{cells[2]}** |")
    return "\n".join(lines) + "\n"


#: One ``key: value  # comment`` line of the config; a key may hold dots and dashes (the readings
#: ``alpha_const_0.1``, ``odqn_chi_0.5``: without them their lines did not match, and their
#: values were labelled with the key above them).
_LINE = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_][A-Za-z0-9_.-]*):(?P<value>[^#]*)(#\s*(?P<comment>.*))?$")


def hyper_table(config_path: str | Path) -> str:
    """Markdown table of every config value with the source comment next to it."""
    rows, stack = [], []
    for raw in Path(config_path).read_text().splitlines():
        m = _LINE.match(raw)
        if not m:
            continue
        depth = len(m["indent"]) // 2
        stack = stack[:depth] + [m["key"]]
        value = m["value"].strip()
        if value:
            rows.append(("/".join(stack), value, (m["comment"] or "").strip()))
    lines = ["| key | value | source and reason |", "|---|---|---|"]
    lines += [f"| `{k}` | `{v}` | {c.replace('|', '/')} |" for k, v, c in rows]
    return "\n".join(lines) + "\n"


def _config_ci(config_path: str | Path) -> float:
    """The confidence level of the run's tables (``stats.ci`` of its config)."""
    import yaml

    return float(yaml.safe_load(Path(config_path).read_text())["stats"]["ci"])


def build(out_md: Path, *, tabular_csv, tabular_md, config_path, deviations, figures_dir,
          bench_files, extra_sections=(), figure_paths=(), theory=None, deep_csv=None,
          deep_md=None, grid_md=None, deep_readings_csv=None, run_info=None,
          machines=None, deep_width_csv=None, deep_pairs_csv=None, near_optimal=None,
          escape_csv=None, escape_share=None) -> None:
    """The report (markdown and HTML). ``run_info``: this results tree's ``run_info.json``
    (the machine its local jobs ran on); ``machines``: ``data/machines.json`` in published
    mode (the machines of the published training jobs), for the resources table."""
    summary = read_csv(tabular_csv, "tabular summary table", columns=("env", "algo"))
    ci = _config_ci(config_path)
    fig_rel = lambda p: Path(p).resolve().relative_to(Path(out_md).resolve().parent.parent)  # noqa: E731
    halves = [("Claims, tabular half", _tabular_claims(summary, near_optimal, escape_csv,
                                                       escape_share))]
    if deep_csv:
        readings = (read_csv(deep_readings_csv, "deep readings table",
                             columns=("reading", "algo", "verdict", "verdict_control"))
                    if deep_readings_csv else None)
        width = (read_csv(deep_width_csv, "deep width table",
                          columns=("env", "picked", "verdict", "outcome", "delta", "margin"))
                 if deep_width_csv else None)
        pairs = (read_csv(deep_pairs_csv, "deep pairs table",
                          columns=("env", "baseline", "score", "delta", "verdict", "outcome",
                                   "margin"))
                 if deep_pairs_csv else None)
        halves.append(("Claims, deep half", deep_claims(
            read_csv(deep_csv, "deep summary table", columns=("env", "algo")),
            readings, width, pairs, ci)))
    if theory:
        t = {k: pd.read_csv(v) for k, v in theory.items()}
        halves.append(("Claims, theory (Sec. II)", theory_claims(
            t["moments"], t["visits"], t["taylor"], t["operator"])))
    claims = dict(halves)
    parts = [
        "# Reproduction report: Exploration Driven by an Optimistic Bellman Equation\n",
        "Tosatto, D'Eramo, Pajarinen, Restelli, Peters (IJCNN 2019). Generated by "
        "`snakemake --cores 2 figures` from seeded runs; every number below is read from the "
        "summary tables by `obe.report`. The hyper-parameters (every value of "
        f"`config/config.yaml` with its source) and the resources of every job are in the "
        f"appendix, [{APPENDIX}]({APPENDIX}).\n",
        "## Verdicts at a glance\n", verdicts_markdown(halves),
        "## Claims, tabular half\n", claims_markdown(claims["Claims, tabular half"]),
        "\n### Summary table (tabular)\n", Path(tabular_md).read_text(), "\n",
    ]
    if escape_csv:
        parts += ["\n### Steps to a near-optimal greedy policy (tabular)\n",
                  Path(escape_csv).with_suffix(".md").read_text(), "\n"]
    for p in figure_paths:
        if str(p).endswith(".png"):
            parts.append(f"![{Path(p).stem}](../{fig_rel(p)})\n")
    if deep_csv:
        parts += ["\n## Claims, deep half\n", claims_markdown(claims["Claims, deep half"]),
                  "\n### Summary table (deep)\n", Path(deep_md).read_text(), "\n"]
        if deep_pairs_csv:
            parts += ["\n### Paired differences (deep)\n",
                      Path(deep_pairs_csv).with_suffix(".md").read_text(), "\n"]
        if grid_md:
            parts += ["\n### Grid search (deep)\n", Path(grid_md).read_text(), "\n"]
    if theory:
        parts += ["\n## Claims, theory (Sec. II)\n",
                  claims_markdown(claims["Claims, theory (Sec. II)"])]
        for k in ("moments", "visits", "taylor", "operator"):
            md = Path(theory[k]).with_suffix(".md")
            if md.exists():
                parts += [f"\n### {md.stem.replace('_', ' ')}\n", md.read_text(), "\n"]
    for title, path in extra_sections:
        parts += [f"\n## {title}\n", Path(path).read_text(), "\n"]
    parts += ["\n", Path(deviations).read_text(), "\n"]
    appendix = [
        "# Appendix to the reproduction report\n",
        "The configuration and the cost of every job behind [the report](report.md).\n",
        "\n## Hyper-parameters (from `config/config.yaml`)\n", hyper_table(config_path),
        "\n## Claims, commands and resources (Snakemake benchmark files)\n",
        resources_table(bench_files, machines=_machines_for(bench_files, run_info, machines))]
    _write_page(Path(out_md).with_name(APPENDIX), "\n".join(appendix), "obe-artifact appendix")
    body, captions = number_figures("\n".join(parts), ci)
    marker = "## Claims, tabular half\n"  # the index closes the first section, after the verdicts
    body = body.replace(marker, figure_index(captions) + "\n" + marker, 1)
    _write_page(Path(out_md), body, "obe-artifact report")


#: Each figure's caption in the report, by file stem (``{env}``: the env of a per-env figure;
#: ``{ci}``: the tables' confidence level, ``{band}``: the survival figure's, in percent); a
#: figure without one is captioned by its name (issue 35 item 5: numbered, referenced).
FIGURE_CAPTIONS = {
    "fig1_entropic_map": "Fig. 1 of the paper: function estimates and their entropic-map "
                         "combination for several eta",
    "fig3_returns_{env}": "Fig. 3, {env}: average greedy return with its {ci}% CI over the seeds",
    "fig3_time_to_max_{env}": "Fig. 3, {env}: steps until the maximum reward was first seen "
                              "(box plots; a seed that never saw it is drawn at the budget)",
    "fig3": "Fig. 3 as one figure (every env, both rows)",
    "fig_time_to_max_km": "Kaplan-Meier survival curves of the steps to the maximum reward, "
                          "every env, with their {band}% bands (censoring-aware)",
    "moment_scaling": "Eq. 12: the n-th central moment of the members after an update against "
                      "(1 - alpha)^n",
    "bonus_vs_visits": "OQL's exploration bonus Q_E against the visits of its cell",
    "bonus_taylor": "Eq. 8: the bonus against its Taylor expansion in eta",
    "sensitivity": "The tabular verdicts under every reading of the paper's open choices",
    "fig_deep_readings": "Deep readings on Taxi: learning curves",
    "fig_deep_readings_acrobot": "Deep readings on Acrobot: learning curves",
    "fig_deep_width": "ODQN - BDQN at every grid point, against the width",
    "chain_scaling": "Median steps to the far reward of the N-Chain against N",
    "fig_count_bonus": "The count-bonus learners against OQL: return curves per env and the "
                       "chain-length scaling",
}
_IMAGE = re.compile(r"^!\[[^\]]*\]\((?P<path>[^)]+)\)\s*$")


def _caption(stem: str, ci: float = PAPER_CI) -> str:
    for key, text in FIGURE_CAPTIONS.items():
        pattern = "^" + re.escape(key).replace(re.escape("{env}"), "(?P<env>.+)") + "$"
        m = re.match(pattern, stem)
        if m:
            return text.format(env=m.groupdict().get("env", ""), ci=_pct(ci),
                               band=_pct(KM_BAND))
    return stem.replace("_", " ")


def number_figures(md: str, ci: float = PAPER_CI) -> tuple[str, list[str]]:
    """Every image of ``md`` numbered in order of appearance, anchored (``figure-N``) and
    captioned ("*Figure N. caption.*", ``ci`` the tables' confidence level); returns the new
    text and the captions."""
    out, captions = [], []
    for line in md.split("\n"):
        m = _IMAGE.match(line)
        if not m:
            out.append(line)
            continue
        n = len(captions) + 1
        cap = _caption(Path(m["path"]).stem, ci)
        captions.append(cap)
        out += [f'<a id="figure-{n}"></a>![Figure {n}]({m["path"]})', "",
                f"*Figure {n}. {cap}.*"]
    return "\n".join(out), captions


def figure_index(captions: list[str]) -> str:
    """The report's list of its figures, each a link to it (the text's reference to each)."""
    if not captions:
        return ""
    items = "; ".join(f"[Figure {i}](#figure-{i}): {c}" for i, c in enumerate(captions, 1))
    return f"Figures, in order: {items}.\n"


def _write_page(out_md: Path, md: str, title: str) -> None:
    """``out_md`` and its HTML twin (python-markdown; ``toc`` gives every heading the id that
    the verdict table's links use, GitHub's slug for these titles)."""
    atomic_write_text(out_md, md)
    import markdown

    html = markdown.markdown(md, extensions=["tables", "fenced_code", "toc"])
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse;font-size:85%}td,th{border:1px solid #ccc;"
             "padding:2px 6px}img{max-width:32em}")
    atomic_write_text(out_md.with_suffix(".html"),
                      f"<!doctype html><meta charset='utf-8'><title>{title}</title>"
                      f"<style>{style}</style>\n{html}")
