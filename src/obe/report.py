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

from obe.results import atomic_write_text
from obe.results.inputs import read_csv
from obe.results.published import cpu_label, read_machines

#: A claim is "reproduced" when it holds in every environment it is made for, "partly" when
#: it holds in some, "not reproduced" when in none.
VERDICTS = ("reproduced", "partly", "not reproduced")


def _verdict(flags) -> str:
    flags = list(flags)
    if all(flags):
        return VERDICTS[0]
    return VERDICTS[1] if any(flags) else VERDICTS[2]


def _row(df, env, algo):
    r = df[(df.env == env) & (df.algo == algo)]
    if r.empty:
        raise KeyError(f"summary table has no row for {env}/{algo}")
    return r.iloc[0]


#: The tabular claims of Sec. III-A: id -> (claim, envs it is made for; None = every env).
TABULAR_CLAIMS = {
    "auc_best": ("OQL learns faster than the other tabular algorithms (highest area under the "
                 "learning curve)", None),
    "time_to_max": ("On Chain and Taxi, OQL finds the highest reward faster than BQL or QL",
                    ("chain", "taxi")),
    "oiql_fast": ("OIQL also finds high rewards fast (box plots)", None),
    "near_optimal": ("OQL converges to a near-optimal solution (final return >= 90% of the "
                     "best algorithm's)", None),
}
#: What each check's number is (the sensitivity table's column header).
CLAIM_NUMBER = {
    "auc_best": "OQL's AUC rank (1 = best)",
    "time_to_max": "OQL median steps to max / faster of QL, BQL (< 1 holds)",
    "oiql_fast": "OIQL median steps to max / fastest other (<= 1 holds)",
    "near_optimal": "OQL final return / best final return (>= 0.9 holds)",
}
NEAR_OPTIMAL = 0.9


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b != 0 else float("nan")


def tabular_claim_checks(summary: pd.DataFrame) -> list[dict]:
    """Each tabular claim checked on each env it is made for: one dict per (claim, env) with
    ``holds``, the number behind it (:data:`CLAIM_NUMBER`) and a note. The report's verdicts
    and the sensitivity table both come from here."""
    envs = list(dict.fromkeys(summary.env))
    checks = []

    def add(claim, env, holds, value, note):
        checks.append({"claim": claim, "env": env, "holds": bool(holds), "value": float(value),
                       "note": note})

    for env in envs:
        g = summary[summary.env == env]
        best, o = g.loc[g.auc.idxmax()], _row(summary, env, "oql")
        rank = int((g.auc > o.auc).sum()) + 1
        add("auc_best", env, best.algo == "oql", rank,
            f"{env}: best AUC {best.algo.upper()} {best.auc:.3f}; OQL {o.auc:.3f}")
    for env in [e for e in TABULAR_CLAIMS["time_to_max"][1] if e in envs]:
        o = _row(summary, env, "oql")
        others = [_row(summary, env, a) for a in ("ql", "bql")]
        add("time_to_max", env, all(o.median_steps_to_max < x.median_steps_to_max for x in others),
            _ratio(o.median_steps_to_max, min(x.median_steps_to_max for x in others)),
            f"{env}: median steps to max OQL {o.median_steps_to_max:,.0f} "
            f"({o.fraction_reached:.0%} reached), QL {others[0].median_steps_to_max:,.0f}"
            f", BQL {others[1].median_steps_to_max:,.0f}")
    for env in envs:
        g = summary[summary.env == env]
        oi = _row(summary, env, "oiql")
        fastest_other = g[g.algo != "oiql"].median_steps_to_max.min()
        add("oiql_fast", env, oi.median_steps_to_max <= g.median_steps_to_max.min(),
            _ratio(oi.median_steps_to_max, fastest_other),
            f"{env}: OIQL median {oi.median_steps_to_max:,.0f} vs fastest other "
            f"{fastest_other:,.0f}")
    for env in envs:
        g = summary[summary.env == env]
        o, best = _row(summary, env, "oql"), g.final_return.max()
        add("near_optimal", env, o.final_return >= NEAR_OPTIMAL * best,
            _ratio(o.final_return, best),
            f"{env}: OQL final {o.final_return:.3f} vs best {best:.3f}")
    return checks


def tabular_claims(summary: pd.DataFrame) -> list[dict]:
    """Claims of Sec. III-A about the tabular algorithms, checked on the summary table."""
    checks = tabular_claim_checks(summary)
    claims = []
    for cid, (text, _) in TABULAR_CLAIMS.items():
        mine = [c for c in checks if c["claim"] == cid]
        claims.append({"claim": text, "measured": "; ".join(c["note"] for c in mine),
                       "verdict": _verdict(c["holds"] for c in mine)})
    return claims


#: Deep Taxi counts as learned when some algorithm's mean final return reaches the return of
#: delivering one passenger (1); below it, the ODQN-vs-BDQN verdict is marked inconclusive.
TAXI_LEARNED = 1.0


def _signed_ci(m, lo, hi) -> str:
    return f"{m:+.2f} [{lo:.2f}, {hi:.2f}]"


def readings_note(readings: pd.DataFrame) -> str:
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
        text += ("; the changes that raise the curve mean at 95% against their control: "
                 + ", ".join(f"{r.reading} " + _signed_ci(r.delta_control, r.delta_control_low,
                                                    r.delta_control_high)
                             for r in raise_.itertuples()))
        for r in odqn[same & odqn.reading.isin(raise_.reading)].itertuples():
            text += (f"; {r.reading} against {r.bdqn_same} "
                     + _signed_ci(r.delta_same, r.delta_same_low, r.delta_same_high)
                     + f" ({r.verdict_same})")
    else:
        text += "; no change raises the curve mean at 95% against its control"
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


def deep_claims(summary: pd.DataFrame, readings: pd.DataFrame | None = None,
                width: pd.DataFrame | None = None) -> list[dict]:
    """Claims of Sec. III-A about the deep algorithms, checked on the deep summary table;
    ``readings`` (the deep readings' table, if run) adds what they say of the Taxi claim,
    ``width`` (the width table, if run) what every grid point says of each claim."""
    claims = []
    note = (lambda env: width_note(width, env)) if width is not None else (lambda env: "")
    envs = set(summary.env)
    if "taxi_deep" in envs:
        o, b = _row(summary, "taxi_deep", "odqn"), _row(summary, "taxi_deep", "bdqn")
        best = summary[summary.env == "taxi_deep"].final_return.max()
        measured = (f"AUC ODQN {o.auc:.3f} [{o.auc_ci_low:.3f}, {o.auc_ci_high:.3f}] vs BDQN "
                    f"{b.auc:.3f} [{b.auc_ci_low:.3f}, {b.auc_ci_high:.3f}]; P(ODQN > BDQN) "
                    f"{b.p_improve:.2f} [{b.p_improve_ci_low:.2f}, {b.p_improve_ci_high:.2f}]")
        verdict = _verdict([o.auc_ci_low > b.auc_ci_high])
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
            measured += "; " + readings_note(readings)
        if note("taxi"):
            measured += "; " + note("taxi")
        claims.append({
            "claim": "ODQN outperforms BDQN on Taxi (higher area under the learning curve, "
                     "CIs not overlapping)",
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
        if note("acrobot"):
            measured += "; " + note("acrobot")
        claims.append({
            "claim": "On Acrobot the learning curves of BDQN and ODQN are nearly identical "
                     "(AUC confidence intervals overlap)",
            "measured": measured, "verdict": _verdict([overlap])})
    return claims


def theory_claims(moments: pd.DataFrame, visits: pd.DataFrame, taylor: pd.DataFrame,
                  operator: pd.DataFrame) -> list[dict]:
    """Analytic claims of Sec. II, checked on the theory tables (thresholds live in config)."""
    claims = []
    checked = moments[moments.checked > 0]
    claims.append({
        "claim": "Eq. 12: after an OQL update the n-th central moment of the members is scaled by "
                 "exactly (1 - alpha)^n",
        "measured": (f"{int(checked.checked.sum()):,} informative updates (alpha < 1) over "
                     f"{checked.env.nunique()} envs, n = {sorted(set(checked.n))}: max relative "
                     f"error {checked.max_rel_error.max():.1e}; with the config's alpha_1 = 1 the "
                     f"members collapse at the first visit (trivially true)"),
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


def claims_markdown(claims: list[dict]) -> str:
    lines = ["| claim (paper) | measured here | verdict |", "|---|---|---|"]
    for c in claims:
        cells = [str(c[k]).replace("|", "/") for k in ("claim", "measured", "verdict")]
        lines.append(f"| {cells[0]} | {cells[1]} | **{cells[2]}** |")
    return "\n".join(lines) + "\n"


_LINE = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_][A-Za-z0-9_]*):(?P<value>[^#]*)(#\s*(?P<comment>.*))?$")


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


#: Claim groups of the report -> the snakemake target that checks them -> the rules whose
#: ``benchmark:`` files (``results/benchmarks/<rule>/...``) make up its cost [-> a predicate on
#: the job name: a row for part of a rule's jobs].
CLAIM_TARGETS = (
    ("Fig. 1 (entropic map)", "figures/fig1_entropic_map.pdf", ("fig1_entropic_map",)),
    ("Tabular claims (Fig. 3 tabular panels, summary table)", "figures/table_tabular_summary.md",
     ("train_tabular", "aggregate_tabular", "table_tabular_summary", "fig3_returns",
      "fig3_time_to_max")),
    ("Deep claims (grid search, Fig. 3 deep panels, deep summary)",
     "figures/table_deep_summary.md", ("train_deep_grid", "train_deep", "aggregate_deep")),
    ("Theory claims (eqs. 8, 12, bonus vs visits, OBE operator, eqs. 9-11)", "theory",
     ("theory",)),
    ("Sensitivity of the tabular verdicts (readings; the baseline is the main runs)",
     "figures/table_sensitivity.md",
     ("train_sensitivity", "summary_sensitivity", "table_sensitivity", "fig_sensitivity")),
    ("Why optimism fails on Taxi: the tabular mechanism trace (issue 23; the runs are the "
     "main and sensitivity runs)", "figures/table_taxi_mechanism.md", ("taxi_mechanism",)),
    ("Deep readings on Taxi (issue 23; the baseline is the grid's own run)",
     "figures/table_deep_readings.md",
     ("train_deep_reading", "table_deep_readings", "fig_deep_readings")),
    ("ODQN at every BDQN grid point (issue 34; the comparison is the grid's own BDQN runs)",
     "figures/table_deep_width.md", ("train_deep_width", "table_deep_width", "fig_deep_width")),
    ("Beyond the paper: time to the far reward against chain length (N = 50 runs are the "
     "tabular claims' own)", "figures/table_chain_scaling.md",
     ("train_scaling", "scaling_scores", "table_chain_scaling", "fig_chain_scaling",
      "section_scaling", "train_scaling_gamma", "table_chain_scaling_gamma")),
    ("of which the training at N > 100 (issue 24)",
     "figures/table_chain_scaling.md", ("train_scaling",), lambda job: _chain_n(job) > 100),
    ("of which the discount check (issue 24, `scaling.gamma_check`)",
     "figures/table_chain_scaling_gamma.md", ("train_scaling_gamma", "table_chain_scaling_gamma")),
)


def _chain_n(job: str) -> int:
    """N of a chain-scaling training job's benchmark name ``chain<N>_<algo>_block<b>``."""
    import re

    m = re.match(r"chain(\d+)_", job)
    return int(m.group(1)) if m else -1


def _bench_rows(bench_files) -> list[tuple[str, str, float, float, float]]:
    """(rule, job, CPU s, wall s, peak RSS MB) of every benchmark file ``.../<rule>/<job>.tsv``.

    CPU s is Snakemake's ``cpu_time`` (user + system of the job's processes): for the
    one-thread jobs of this DAG it is the time the job needs on an idle core, whatever else
    shared the machine; the wall time ``s`` grows with the machine's load."""
    rows = []
    for f in sorted(map(Path, bench_files)):
        b = pd.read_csv(f, sep="\t")
        rule = f.stem if f.parent.name == "benchmarks" else f.parent.name  # top-level: <rule>.tsv
        rows.append((rule, f.stem, float(b.cpu_time.iloc[0]), float(b.s.iloc[0]),
                     float(b.max_rss.iloc[0])))
    return rows


def _machine_label(m: dict | None) -> str:
    if not m:
        return "not recorded"
    # a run_info.json written before the numba target was recorded (2026-12-22) has none
    return f"{cpu_label(m)}, numba {m.get('numba_target', 'target not recorded')}"


def job_machines(bench_files, published: dict | None, here: dict | None,
                 published_root=None) -> list[str]:
    """The machine each benchmark file's job ran on, as a label: a training job whose file
    ``data/machines.json`` (``published``) records by its path from ``benchmarks/`` on, that
    record (``None`` there: not recorded); any other job ran here (``here``: this results
    tree's ``run_info.json``, the machine the tree was started on: a tree does not record
    where each of its own jobs ran). ``published_root`` (data/, beside machines.json): the
    record holds only for a file with its published copy's bytes there (a published job, or
    one restored from data/; a job retrained here has its own timings, so other bytes)."""
    labels = []
    for f in sorted(map(Path, bench_files)):
        parts = f.parts
        key = "/".join(parts[parts.index("benchmarks"):]) if "benchmarks" in parts else f.name
        theirs = bool(published) and key in published
        if theirs and published_root is not None:
            copy = Path(published_root) / key
            theirs = copy.is_file() and copy.read_bytes() == f.read_bytes()
        labels.append(_machine_label(published[key] if theirs else here))
    return labels


def _machines_lines(rows, labels) -> list[str]:
    by: dict[str, list[float]] = {}
    for r, label in zip(rows, labels):
        by.setdefault(label, []).append(r[2])
    lines = ["", "Machines the jobs ran on (a job's CPU seconds depend on its machine): "
             "`data/machines.json` says where each published job ran, for the benchmark "
             "files that are the published ones byte for byte; every other job is labelled "
             "with this results tree's `run_info.json`, the machine the tree was started on "
             "(a tree does not record where each of its own jobs ran):", ""]
    lines += [f"- {label}: {len(c)} jobs, {sum(c):.0f} CPU s"
              for label, c in sorted(by.items(), key=lambda kv: -sum(kv[1]))]
    return lines


def resources_table(bench_files, cores: int = 2, machines: list[str] | None = None) -> str:
    """Claims -> command -> resources (ACM artifact-evaluation style), from benchmark files.

    Per claim group: the target that checks it, its jobs, the sum of their CPU times (each
    job runs on one core), the longest job's, the wall time it needs on ``cores`` idle cores
    at best, ``max(sum / cores, longest)`` (a lower bound: Snakemake may not pack perfectly),
    the measured wall times' sum (inflated by whatever else ran on the machine) and the
    peak memory. ``machines``: each job's machine (:func:`job_machines`, in the order of the
    sorted files), summed per machine and shown per job where they differ.
    """
    rows = _bench_rows(bench_files)
    if not rows:
        return "_no benchmark files_\n"

    def row(title, target, group):
        total, longest = sum(r[2] for r in group), max(r[2] for r in group)
        wall = sum(r[3] for r in group)
        return (f"| {title} | `{target}` | {len(group)} | {total:.0f} | {longest:.0f} | "
                f"{max(total / cores, longest):.0f} | {wall:.0f} | "
                f"{max(r[4] for r in group):.0f} |")

    lines = [f"| claims | command (`snakemake --cores {cores} ...`) | jobs | CPU s (sum) | "
             f"longest job, CPU s | wall on {cores} idle cores, s (>=) | measured wall s (sum) "
             "| peak RSS MB |",
             "|---|---|---|---|---|---|---|---|"]
    for title, target, rules, *only in CLAIM_TARGETS:
        group = [r for r in rows if r[0] in rules and (not only or only[0](r[1]))]
        if group:
            lines.append(row(title, target, group))
    lines.append(row("**everything**", "figures", rows))
    if machines:
        lines += _machines_lines(rows, machines)
    # one machine for every job: the summary line says it, the per-job column would repeat it
    column = bool(machines) and len(set(machines)) > 1
    made = machines if column else [None] * len(rows)
    lines += ["", "Per job:", "",
              "| rule | job | CPU s | wall s | peak RSS MB |" + (" machine |" if column else ""),
              "|---|---|---|---|---|" + ("---|" if column else "")]
    lines += [f"| {r} | {j} | {c:.1f} | {w:.1f} | {m:.0f} |" + (f" {on} |" if on else "")
              for (r, j, c, w, m), on in zip(rows, made)]
    return "\n".join(lines) + "\n"


def _machines_for(bench_files, run_info, machines) -> list[str] | None:
    import json

    if run_info is None and machines is None:
        return None
    here = json.loads(Path(run_info).read_text()) if run_info else None
    published = read_machines(machines) if machines else None
    # the published copies lie beside machines.json (data/benchmarks/...)
    root = Path(machines).parent if machines else None
    return job_machines(bench_files, published, here, published_root=root)


def build(out_md: Path, *, tabular_csv, tabular_md, config_path, deviations, figures_dir,
          bench_files, extra_sections=(), figure_paths=(), theory=None, deep_csv=None,
          deep_md=None, grid_md=None, deep_readings_csv=None, run_info=None,
          machines=None, deep_width_csv=None) -> None:
    """The report (markdown and HTML). ``run_info``: this results tree's ``run_info.json``
    (the machine its local jobs ran on); ``machines``: ``data/machines.json`` in published
    mode (the machines of the published training jobs), for the resources table."""
    summary = read_csv(tabular_csv, "tabular summary table", columns=("env", "algo"))
    fig_rel = lambda p: Path(p).resolve().relative_to(Path(out_md).resolve().parent.parent)  # noqa: E731
    parts = [
        "# Reproduction report: Exploration Driven by an Optimistic Bellman Equation\n",
        "Tosatto, D'Eramo, Pajarinen, Restelli, Peters (IJCNN 2019). Generated by "
        "`snakemake --cores 2 figures` from seeded runs; every number below is read from the "
        "summary tables by `obe.report`.\n",
        "## Claims, tabular half\n", claims_markdown(tabular_claims(summary)),
        "\n### Summary table (tabular)\n", Path(tabular_md).read_text(), "\n",
    ]
    for p in figure_paths:
        if str(p).endswith(".png"):
            parts.append(f"![{Path(p).stem}](../{fig_rel(p)})\n")
    if deep_csv:
        readings = (read_csv(deep_readings_csv, "deep readings table",
                             columns=("reading", "algo", "verdict", "verdict_control"))
                    if deep_readings_csv else None)
        width = (read_csv(deep_width_csv, "deep width table",
                          columns=("env", "picked", "verdict", "outcome", "delta", "margin"))
                 if deep_width_csv else None)
        parts += ["\n## Claims, deep half\n", claims_markdown(deep_claims(
                      read_csv(deep_csv, "deep summary table", columns=("env", "algo")),
                      readings, width)),
                  "\n### Summary table (deep)\n", Path(deep_md).read_text(), "\n"]
        if grid_md:
            parts += ["\n### Grid search (deep)\n", Path(grid_md).read_text(), "\n"]
    if theory:
        t = {k: pd.read_csv(v) for k, v in theory.items()}
        parts += ["\n## Claims, theory (Sec. II)\n",
                  claims_markdown(theory_claims(t["moments"], t["visits"], t["taylor"],
                                                t["operator"]))]
        for k in ("moments", "visits", "taylor", "operator"):
            md = Path(theory[k]).with_suffix(".md")
            if md.exists():
                parts += [f"\n### {md.stem.replace('_', ' ')}\n", md.read_text(), "\n"]
    for title, path in extra_sections:
        parts += [f"\n## {title}\n", Path(path).read_text(), "\n"]
    parts += ["\n", Path(deviations).read_text(), "\n## Hyper-parameters (from `config/config.yaml`)\n",
              hyper_table(config_path),
              "\n## Claims, commands and resources (Snakemake benchmark files)\n",
              resources_table(bench_files, machines=_machines_for(bench_files, run_info,
                                                                  machines))]
    md = "\n".join(parts)
    atomic_write_text(out_md, md)
    import markdown

    html = markdown.markdown(md, extensions=["tables", "fenced_code"])
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse;font-size:85%}td,th{border:1px solid #ccc;"
             "padding:2px 6px}img{max-width:32em}")
    atomic_write_text(Path(out_md).with_suffix(".html"),
                      f"<!doctype html><meta charset='utf-8'><title>obe-artifact report</title>"
                      f"<style>{style}</style>\n{html}")
