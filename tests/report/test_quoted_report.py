"""Issue 35 item 6 for the report's hand-written text: the prose that the report writers type
into their string literals (paper/report.md and paper/appendix.md are generated; their numbers
come from tables, except those typed here) and the Snakemake report captions
(workflow/report/*.rst).

The document is collected from the code, not from the generated page: every string constant of
the report-writing modules (f-strings with each replacement field as ``{}``) and every caption
with its Jinja fields blanked. Not prose, so not collected: docstrings, format specs (inside
``{...:spec}``), regular expressions (arguments of ``re.*``), error messages (``raise``), strings
without a blank (column names, keys, file paths, colours, plot styles) or without a letter (a
table cell such as grid.py's ``" <1% |"``, a share below 0.005), and the functions named in
:data:`NOT_PROSE`. Every number left is either quoted (computed here from the config or the
module constant the text describes) or a literal of a named kind (tests/report/quoting.py); a
number in neither fails :func:`test_no_number_without_a_source`. A number that a writer can read
from its source is not a literal at all: it is a replacement field (``{}``), so it is not here.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from obe.workflow.config import PAPER_CONFIG, load_config

from tests.report.quoting import numbers, stale, unsourced

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "obe"

#: The modules that write the report's text: the report itself, its tables' and sections'
#: writers (each section.md, table .md and caption that paper/report.md splices in), the
#: theory tables' captions and the reproduction check's paragraph.
MODULES = (
    "report.py", "report_deep.py", "report_tabular.py", "report_resources.py",
    *(f"analysis/{m}.py" for m in (
        "aggregate", "count_bonus", "deep_pairs", "deep_readings", "escape", "grid",
        "homogeneity", "scaling", "scaling_bootstrap", "scaling_gamma", "scaling_section",
        "sensitivity", "sensitivity_intervals", "statistics", "survival", "taxi_mechanism",
        "width")),
    "theory/moments.py", "theory/operator.py", "theory/taylor.py",
    "cli/theory.py", "results/published.py",
)
#: Functions of those modules whose strings are not report prose: the HTML page's style sheet,
#: the theory commands' parser help and logging, and published.py's data handling (only its
#: ``check_markdown`` writes a report section).
NOT_PROSE = {
    "report.py": ("_write_page",),
    "cli/theory.py": ("add_subcommands", "cmd_trace", "cmd_taylor"),
}
ONLY = {"results/published.py": ("check_markdown",)}
CAPTIONS = sorted((ROOT / "workflow" / "report").glob("*.rst"))


def _text(node) -> str:
    if isinstance(node, ast.Constant):
        return node.value
    return "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)


def _is_re_call(node) -> bool:
    f = node.func if isinstance(node, ast.Call) else None
    return isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "re"


def prose(source: str, skip_functions=(), only_functions=None) -> list[str]:
    """The report prose of one module's source, in order (see the module docstring)."""
    tree = ast.parse(source)
    skip: set[int] = set()
    roots = [tree]
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) \
                and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant):
            skip.add(id(body[0].value))  # a docstring
        if isinstance(node, ast.Raise) or _is_re_call(node) or (
                isinstance(node, ast.FunctionDef) and node.name in skip_functions):
            skip.update(id(c) for c in ast.walk(node))
        if isinstance(node, ast.JoinedStr):  # its parts and format specs: read as one text
            skip.update(id(c) for c in ast.walk(node) if c is not node)
    defined = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    missing = (set(skip_functions) | set(only_functions or ())) - defined
    if missing:  # a renamed function would silently widen or empty the document
        raise ValueError(f"no such function: {sorted(missing)}")
    if only_functions is not None:
        roots = [n for n in ast.walk(tree)
                 if isinstance(n, ast.FunctionDef) and n.name in only_functions]
    out = []
    for root in roots:
        for node in ast.walk(root):
            if id(node) in skip:
                continue
            if isinstance(node, ast.JoinedStr) or (isinstance(node, ast.Constant)
                                                   and isinstance(node.value, str)):
                text = _text(node)
                if re.search(r"\s", text.strip()) and re.search(r"[A-Za-z]", text):
                    out.append(text)
    return out


def caption_prose(text: str) -> str:
    """A Snakemake caption without its Jinja fields and tags (they are read from the config)."""
    return re.sub(r"\{\{.*?\}\}|\{%.*?%\}", "{}", text, flags=re.S)


def document() -> str:
    parts = []
    for m in MODULES:
        parts += prose((SRC / m).read_text(), NOT_PROSE.get(m, ()), ONLY.get(m))
    parts += [caption_prose(p.read_text()) for p in CAPTIONS]
    return "\n".join(" ".join(p.split()) for p in parts)


DOC = document()


def _km_band() -> float:
    from obe.analysis import survival
    return survival.KM_BAND


def _deviation(title: str, deviations: str) -> str:
    """The number of paper/deviations.md's item whose bold title starts with ``title``."""
    m = re.search(r"^(\d+)\. \*\*" + re.escape(title), deviations, flags=re.M)
    return m[1] if m else "(no such deviation)"


def _margin_share(config) -> str:
    """The deep margins as a share of each env's range of returns (Taxi 0..15, the paper's
    largest reward; Acrobot -limit..0, -1 a step): one share for both, as the captions say."""
    m = config["deep_width"]["margin"]
    limit = config["deep"]["envs"]["acrobot"]["max_episode_steps"]
    shares = {round(m["taxi"] / 15.0, 6), round(m["acrobot"] / limit, 6)}
    return f"{shares.pop():.0%}" if len(shares) == 1 else f"one of {sorted(shares)}"


def _count_bonus_share(config_text: str) -> str:
    """The count-bonus margins' rule as config/config.yaml's comment on them states it."""
    block = config_text[config_text.index("\ncount_bonus:"):]
    block = block[block.index("  margin:"):][:400]
    m = re.search(r"(\d+)% of the optimal policy's return", block)
    return f"{m[1]}%" if m else "(not in the config)"


def _sources() -> dict:
    """Everything the quotes read, so that a test can change one source."""
    from obe.environments.tabular import chain
    from obe.training.taxi_trace import FINAL_RTOL

    c20 = chain(20)
    return {"config": load_config(PAPER_CONFIG), "config_text": Path(PAPER_CONFIG).read_text(),
            "km_band": _km_band(), "deviations": (ROOT / "paper" / "deviations.md").read_text(),
            "chain_horizon": c20.horizon - c20.n_states, "chain_reward": c20.max_reward,
            "final_rtol": FINAL_RTOL}


def _quotes(src: dict) -> dict[str, str]:
    """{quoted text: its source's value, as the prose gives it}: the settings that module-level
    labels and captions name where no table or config is at hand to format them from."""
    config = src["config"]
    tab = config["tabular"]
    eta = f"{tab['hyper']['eta']:g}"
    return {
        # --- report.py: the deep Taxi claim's pointer into paper/deviations.md
        "exploration fails on this maze (deviation 28)": (
            "exploration fails on this maze (deviation "
            f"{_deviation('Deep Taxi: why the ensembles do not learn it', src['deviations'])})"),
        # --- report_resources.CLAIM_TARGETS (the appendix's claims -> commands table)
        "(N = 50 runs are the tabular claims' own)": (
            f"(N = {tab['envs']['chain']['model']['n_states']} runs are the tabular "
            "claims' own)"),
        "OQL's eta = 10 runs are the tabular claims' own": (
            f"OQL's eta = {eta} runs are the tabular claims' own"),
        # --- analysis/count_bonus.py: its label of the main runs' OQL and its section
        "OQL (eta = 10)": f"OQL (eta = {eta})",
        "OQL is shown at the paper's eta = 10 (the main runs)": (
            f"OQL is shown at the paper's eta = {eta} (the main runs)"),
        "the crossover with OQL at eta = 10 from": f"the crossover with OQL at eta = {eta} from",
        "`count_bonus.margin`, 5% of the optimal policy's return": (
            f"`count_bonus.margin`, {_count_bonus_share(src['config_text'])} of the optimal "
            "policy's return"),
        # --- analysis/deep_pairs.py: the deep pairs table's caption
        "`deep_width.margin`, 5% of the env's range of returns": (
            f"`deep_width.margin`, {_margin_share(config)} of the env's range of returns"),
        # --- analysis/scaling.py and scaling_section.py: the chain model (obe.environments)
        "until s_N's reward 1 was first observed": (
            f"until s_N's reward {src['chain_reward']:g} was first observed"),
        "horizon N + 9,": f"horizon N + {src['chain_horizon']},",
        # --- analysis/taxi_mechanism.py: the mechanism table's caption and section
        "it enters G w.p. 0.9": (
            f"it enters G w.p. {tab['envs']['taxi']['model']['success_prob']:g}"),
        "(its members then agree: alpha_1 = 1)": (
            f"(its members then agree: alpha_1 = {tab['hyper']['alpha_init']:g})"),
        "(to 1e-12, the CSV round trip)": f"(to {src['final_rtol']:g}, the CSV round trip)",
        # --- workflow/report/time_to_max_km.rst: the survival figure's band (obe.analysis.survival)
        "with the pointwise 95% band (log-log)": (
            f"with the pointwise {src['km_band']:.0%} band (log-log)"),
    }


#: Numbers in the prose that are not results (tests/report/quoting.py's kinds), verbatim with
#: their context, grouped by the module or caption that types them.
LITERALS = {
    "paper": (
        # report_tabular.py: BQL's source, the paper's ref. [25] (issue 35 item 7)
        "(Osband et al. 2016)", "Van Roy (2016)", "NeurIPS 2016", "opening of Sec. 1 only",
        "citing [25]", "N + 9 = {}",
        # report.py: the paper, its equations, figures and Taxi's largest reward (Sec. III)
        "(IJCNN 2019)", "Fig. 1 of the paper", "Fig. 3, {env}", "Fig. 3 as one figure",
        "Eq. 12: the n-th central moment", "against (1 - alpha)^n", "Eq. 8: the bonus",
        "Eq. 12: after an OQL update", "scaled by exactly (1 - alpha)^n",
        "scaled by prod (1 - alpha_i)^2)", "Eq. 8: U = eta gamma M_2 + O(eta^2)",
        "(eqs. 9-11) equals Q of the OBE / Definition 1", "with eq. 11 read as",
        "eq. 11 as typeset", "seeds that ever saw the maximum reward 15",
        "; U / (eta gamma^2 M_2) -> {} (= 1/2): erratum, U = eta gamma^2 M_2 / 2 + O(eta^2)",
        # report_resources.py: the claims -> commands table
        "Fig. 1 (entropic map)", "(Fig. 3 tabular panels", "Fig. 3 deep panels",
        "(eqs. 8, 12, bonus vs visits, OBE operator, eqs. 9-11)",
        # analysis/count_bonus.py: the count-bonus learners' papers and update rules
        "Strehl and Littman 2008's", "Dong et al. 2019's", "(rate (H + 1)/(H + k)",
        # analysis/scaling_section.py: the paper's chain and its ref. [25]
        "on one chain length (N = 50)", "Osband et al. (2016), the paper's ref. [25]",
        # analysis/taxi_mechanism.py: Taxi's rewards by passengers aboard (0/1/3/15, Sec. III)
        "tried it, never paid 15", "seeds saw 15;", "that never saw 15 stopped at",
        "share of visits with 3 aboard that tried the goal move", "seeds that saw 15",
        "median step of the first 15", "seeds that never saw 15: where they stopped",
        "pays 0/1/3/15 by passengers aboard", "every seed saw 15.", "steps to 15 (exactly)",
        "seeds that never see 15", "its Q~ is r = 0 with no future",
        # theory/*.py and cli/theory.py: the equations of Sec. II the theory tables check
        "(eqs. 9-11 vs Def. 1)", "eq. 11 {}, alpha {}", "Eq. 12 on OQL runs (Definition 1 in "
        "the split of eqs. 9-11)", "(1 - alpha)^n times the moment before",
        "updates with alpha < 1", "M_2^(n/2). Rel. error = |M_after - (1-alpha)^n M_before| / "
        "((1-alpha)^n |M_before|)", "by ((1-alpha)^2 M_2)^(n/2) instead",
        "for n = 3 the relative error is inflated where M_3 is near 0",
        "alpha = 1 updates (the config schedule's", "predict M_n = 0", "tests eq. 12 only",
        "prod_{i<=N} (1 - alpha_i)^2 times its M_2 at t = 0", "U: eq. 7 on Q",
        "(Problem 1) at the end", "U >= 0 everywhere (Jensen)",
        "Eq. 8 on random ensembles V'_m ~ N(0, sigma): fit U / (gamma^2 M_2) = c1 eta + c2 "
        "eta^2", "The expansion of (1/eta) log mean exp(eta gamma V') gives U = eta gamma^2 M_2 "
        "/ 2 + eta^2 gamma^3 M_3 / 6 + O(eta^3), i.e. c1 = 1/2; eq. 8 as printed (U = eta gamma "
        "M_2 + O(eta^2), M_2 of V') claims c1 = 1/gamma, i.e. a coefficient of 1 in the paper's "
        "units where we measure gamma/2. Erratum: a factor 1/2 and a factor gamma are missing "
        "in eq. 8.",
        "T(Q)_i(s,a) = R(s,a) + (1/eta) log mean_m", "(Problem 1, eq. 4), terminal successors "
        "worth 0", "(bound 2 tol gamma / (1 - gamma)", "a Definition-1 table",
        "(eqs. 9-11), for our reading of eq. 11", "checked (alpha<1)", "alpha=1 updates",
        "alpha=1 residual", "expansion: 1/2", "eq. 8 printed: 1/gamma",
        "max |c2 - gamma M3/(6 M2)|", "trivial: alpha = 1 only, members collapse (M_n -> 0)",
        # workflow/report/*.rst
        "(Dong et al. 2019's", "**Fig. 1** (entropic map)", "**Fig. 3** as in the paper",
        "**Fig. 3, top row**", "**Fig. 3, bottom row**", "the paper's ref. [25]",
        "saw the reward 15,", "never saw 15 stopped", "{}eq. 12, each update",
        "by (1 - alpha)^n, n =", "prod (1 - alpha_i)^2 law", "{}eq. 8, the expansion",
        "Q~ + Q_E = Q (eqs. 9-11)",
        "as Fig. 3's bottom-row boxes", "(Tosatto et al., IJCNN 2019)",
    ),
    "issue": (
        "(issue 23; the runs are", "(issue 23; the baseline", "(issue 34; the comparison",
        "(issue 34 item 2(b);", "(issue 34 item 3;", "N > 100 (issue 24)", "(issue 24, `scaling.gamma_check`)",
        "(issue 36; tuning", "Beyond the paper (issue 36)", "*Discount check (issue 24)",
        # workflow/report/*.rst
        "explicit count bonus** (issue 36)", "(issue 34 item 2)", "a difference (issue 35)",
        "on Taxi** (issue 23)", "grid point** (issue 34)", "OIQL's (issue 24)",
        "mechanism, issue 23)",
    ),
    "command": ("`snakemake --cores 2 figures`", "`snakemake --cores 2 publish`"),
    "unit": (
        "goal entries per 1,000 steps",  # obe.training.taxi_trace counts entries per 1000 steps
    ),
    "prose": (
        # report_tabular.py: the BQL section's numbered reasons and its untested variant
        "separately): (1) on", "; (2) on a deterministic", "; (3) no epsilon",
        "with r = 0 and", "masks off (p = 1)",
        # the rules the verdicts apply, stated beside them (report_tabular: rank 1 is the best,
        # OQL's ratio must be below 1, OIQL's at most 1; the code's comparisons are < and <=)
        "(1 = best)", "(< 1 holds)", "(<= 1 holds)", "{}% CI above 0)",
        "(alpha < 1)",
        # the definitions of the statistics (a median crosses 1/2; a CI that excludes 0)
        "stays above 1/2 within the budget", "{}% CI excludes 0", "CI excludes 0",
        "(n - 2 dof:", "$\\propto N^2$", "$\\propto 2^N$",
        # scaling_gamma.py and scaling.rst: the discount check's rule and the frontier bound
        "gamma = 1 - c / N", "r / (1 - gamma)), d* = ln(v (1 - gamma) / r) / -ln(gamma)",
        "(d* > N - 1)", "if d* > N - 1", "budget of max({}, {} N^2)",
        # taxi_mechanism.py: Taxi's geometry (two cells next to the goal, one set of three)
        "(of 2 cells x 1 passenger set)",
        # cli/theory.py: the bonus table's columns (cells never visited, and visited)
        "median U, n=0", "median U, n>0",
        # fig1.rst: the limit the figure illustrates
        "(eta -> 0)",
    ),
}


def test_every_quoted_number_is_its_sources():
    assert not stale(DOC, _quotes(_sources()))


def test_no_number_without_a_source():
    stray = unsourced(DOC, _quotes(_sources()), LITERALS)
    assert not stray, (f"numbers typed into the report's prose without a declared source in "
                       f"{Path(__file__).name}: {stray}")


def test_the_collector_reads_prose_and_skips_code():
    """f-string text is read around its fields; docstrings, format specs, regexes, error
    messages and one-word strings are not prose."""
    source = '''
def f(x, table):
    """Docstring with 7 items."""
    import re
    re.compile(r"^(\\d+) at 3 places$")
    if x < 0:
        raise ValueError(f"x must be >= 0, got {x}")
    return f"the {x:.2f} paired by 64 seeds" + table["col_2"] + "0.4" + " <1% |"
'''
    assert prose(source) == ["the {} paired by 64 seeds"]
    assert numbers(" ".join(prose(source))) == ["64"]
    assert caption_prose("over {{ c['n'] }} seeds at 95%{% if x %} and 3{% endif %}") == (
        "over {} seeds at 95%{} and 3{}")


def test_the_report_writes_the_configs_level_not_a_typed_one():
    """The numbers that were typed and are now read: the tables' level (config ``stats.ci``) in
    the report's captions and deep claims, the survival figure's band in its caption, and the
    config schedule's alpha_1 in the eq. 12 claim (issue 35 item 6)."""
    import pandas as pd

    from obe import report

    assert "90% CI over the seeds" in report._caption("fig3_returns_chain", 0.9)
    assert f"{_km_band():.0%} bands" in report._caption("fig_time_to_max_km", 0.9)
    assert report._config_ci(PAPER_CONFIG) == load_config(PAPER_CONFIG)["stats"]["ci"]
    readings = pd.DataFrame({"reading": ["base", "r1"], "algo": ["bdqn", "odqn"],
                             "verdict": ["baseline", "not detected"], "n": [20, 20],
                             "verdict_control": ["", "not detected"], "bdqn_same": ["", ""],
                             "verdict_same": ["", ""]})
    assert "at 90% against its control" in report.readings_note(readings, 0.9)
    moments = pd.DataFrame({"env": ["chain"] * 2, "schedule": ["config", "half"],
                            "alpha_init": [1.0, 0.5], "n": [2, 2], "checked": [0, 5],
                            "max_rel_error": [float("nan"), 1e-9], "verdict": ["t", "holds"]})
    visits = pd.DataFrame({"checked": [1], "min_u_sample": [0.1], "min_u_model": [0.1],
                           "max_rel_error_m2_product": [1e-9], "verdict": ["holds"],
                           "spearman_u_vs_n": [-0.5]})
    taylor = pd.DataFrame({"paper_coef_mean": [0.5], "gamma": [0.99], "c1_mean": [0.5],
                           "paper_coef_claimed": [0.5]})
    operator = pd.DataFrame({"check": ["contraction a", "OVI fixed point", "identity x"],
                             "measured": [0.9, 1e-9, 1e-12], "bound": [0.99] * 3,
                             "n": [10] * 3, "holds": ["True"] * 3,
                             "setting": ["", "", "max_inside"]})
    eq12 = lambda m: report.theory_claims(m, visits, taylor, operator)[0]["measured"]  # noqa: E731
    assert "with the config's alpha_1 = 1 the members collapse" in eq12(moments)
    below = moments.assign(alpha_init=[0.5, 0.5])
    assert "collapse" not in eq12(below)


@pytest.mark.parametrize("quoted, change", [
    ("OQL (eta = 10)", lambda s: s["config"]["tabular"]["hyper"].update(eta=3.0)),
    ("with the pointwise 95% band (log-log)", lambda s: s.update(km_band=0.9)),
    ("exploration fails on this maze (deviation 28)",
     lambda s: s.update(deviations=s["deviations"].replace("28. **Deep Taxi", "27a. **Deep Taxi"))),
    ("`deep_width.margin`, 5% of the env's range of returns",
     lambda s: s["config"]["deep_width"]["margin"].update(acrobot=50.0)),
])
def test_a_changed_source_is_caught(quoted, change):
    """The check can fail: a source that moves makes its quote stale, and it is named."""
    src = _sources()
    assert _quotes(src)[quoted] == quoted
    change(src)
    assert _quotes(src)[quoted] != quoted
    assert any(repr(quoted) in line for line in stale(DOC, _quotes(src)))


def test_a_number_typed_into_a_writer_is_named():
    """A number added to a writer's prose without a quote or a literal fails the test."""
    planted = DOC + "\nOQL beats QL in 11 of 12 envs"
    assert unsourced(planted, _quotes(_sources()), LITERALS) == ["11", "12"]
