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

from obe.report_deep import (INCONCLUSIVE, PAPER_CI, TAXI_LEARNED,  # noqa: F401 - re-exported
                             _pct, deep_claims, outperforms_claim, pair_note, readings_note,
                             width_note)
from obe.report_resources import (CLAIM_TARGETS, _machines_for,  # noqa: F401 - re-exported
                                   job_machines, resources_table)
from obe.report_tabular import (  # noqa: F401 - re-exported
    CLAIM_NUMBER, TABULAR_CLAIMS, VERDICTS, _median_text, _ratio, _row, _verdict,
    bql_source_markdown, escape_claim, per_baseline, tabular_claim_checks, tabular_claims,
)
from obe.results import atomic_write_text
from obe.results.inputs import read_csv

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


def _deep_half(deep_csv, readings_csv, width_csv, pairs_csv, readings_acrobot_csv,
               ci: float) -> list[dict]:
    """The deep claims' rows from the deep summary and the tables that refine them (each
    optional: a table that is not given adds nothing)."""
    def table(path, what, columns):
        return read_csv(path, what, columns=columns) if path else None

    readings, readings_acrobot = (
        table(p, "deep readings table", ("reading", "algo", "verdict", "verdict_control"))
        for p in (readings_csv, readings_acrobot_csv))
    width = table(width_csv, "deep width table",
                  ("env", "picked", "verdict", "outcome", "delta", "margin"))
    pairs = table(pairs_csv, "deep pairs table",
                  ("env", "baseline", "score", "delta", "verdict", "outcome", "margin"))
    return deep_claims(read_csv(deep_csv, "deep summary table", columns=("env", "algo")),
                       readings, width, pairs, ci, readings_acrobot)


def _bql_source_part(summary: pd.DataFrame, scaling_csv, config_path) -> list[str]:
    """The tabular half's section on BQL against its source (issue 35 item 7)."""
    import yaml

    scaling = read_csv(scaling_csv, "chain scaling table", columns=("n_states", "algo"))
    return ["\n### BQL against its source (Osband et al. 2016)\n", bql_source_markdown(
        summary, scaling, yaml.safe_load(Path(config_path).read_text())), "\n"]


def build(out_md: Path, *, tabular_csv, tabular_md, config_path, deviations, figures_dir,
          bench_files, extra_sections=(), figure_paths=(), theory=None, deep_csv=None,
          deep_md=None, grid_md=None, deep_readings_csv=None, run_info=None,
          deep_readings_acrobot_csv=None,
          machines=None, deep_width_csv=None, deep_pairs_csv=None, near_optimal=None,
          escape_csv=None, escape_share=None, scaling_csv=None) -> None:
    """The report (markdown and HTML). ``run_info``: this results tree's ``run_info.json``
    (the machine its local jobs ran on); ``machines``: ``data/machines.json`` in published
    mode (the machines of the published training jobs), for the resources table."""
    summary = read_csv(tabular_csv, "tabular summary table", columns=("env", "algo"))
    ci = _config_ci(config_path)
    fig_rel = lambda p: Path(p).resolve().relative_to(Path(out_md).resolve().parent.parent)  # noqa: E731
    halves = [("Claims, tabular half", _tabular_claims(summary, near_optimal, escape_csv,
                                                       escape_share))]
    if deep_csv:
        halves.append(("Claims, deep half", _deep_half(
            deep_csv, deep_readings_csv, deep_width_csv, deep_pairs_csv,
            deep_readings_acrobot_csv, ci)))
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
    if scaling_csv:
        parts += _bql_source_part(summary, scaling_csv, config_path)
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


#: The level of the Kaplan-Meier figure's pointwise band (obe.analysis.survival draws it at this
#: level; the figure's caption below and workflow/report/time_to_max_km.rst name it).
KM_BAND = 0.95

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
