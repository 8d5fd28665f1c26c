# obe-artifact workflow: config -> seeded training -> summaries -> figures/tables -> report.
#
#   snakemake --cores 2 figures                       # everything, paper scale
#   snakemake --cores 2 figures/fig3_returns_taxi.pdf # one figure (and only what it needs)
#   snakemake --cores 2 figures --configfile config/smoke.yaml   # tiny budgets, own output root
#
# Each file has exactly one producing rule. Figure and table rules read summary
# tables only, so changing a plot never retrains anything. Training params are
# the canonical JSON run spec of the job: an unchanged config means nothing to do.
import os
import sys

from snakemake.utils import validate

sys.path.insert(0, str(Path(workflow.basedir) / "src"))
from obe.errors import ConfigError  # noqa: E402
from obe.results import canonical_json  # noqa: E402
from obe.workflow.config import check_yaml_files  # noqa: E402
from obe.workflow.config import validate as obe_validate  # noqa: E402
from obe.workflow.dag import both, file_digest, training_benchmarks, tree_mark  # noqa: E402
from obe.workflow.specs import expected_scores, tabular_blocks, tabular_spec  # noqa: E402


configfile: "config/config.yaml"


# `snakemake --report report.html` (or .zip) after a run: every figure and table below is
# registered with report() and a caption from workflow/report/ (the claim it tests, its config).
report: "workflow/report/workflow.rst"


# Every rule names its software environment with `conda:` (used under `--sdm conda`):
# envs/obe.yaml, the same pins as pyproject.toml; rules in workflow/rules/ name it as
# ../../envs/obe.yaml (a rule's paths are relative to its own file). Helper functions of the
# rule files live in obe.workflow (dag: paths, specs: run specs); shell commands read only their
# rule's own input, output, params, log and threads (`snakemake --lint` and `snakefmt --check .`
# are clean: tests/workflow/test_lint.py).


try:  # one line per problem naming the key path, e.g. tabular/seeds/count; no traceback
    check_yaml_files(workflow.configfiles)  # a key written twice in a config file
    obe_validate(config, "config")
except ConfigError as err:
    raise SystemExit("\n".join(f"error: {line}" for line in str(err).splitlines()))
validate(config, "config/schema.yaml")

R = config["output_root"]
F = config["figures_dir"]
P = config["report_dir"]
TAB = config["tabular"]
TAB_ENVS = list(TAB["envs"])
TAB_ALGOS = TAB["algorithms"]
TAB_BLOCKS = tabular_blocks(config)
STATS = config["stats"]
#: Provenance of this results tree (Python, packages, CPU). Every figure/table rule reads it, and
#: rule run_info reads the tree's birth mark TREE (written now if the tree is new: a fresh clone),
#: so in a new results tree any committed figure asked for is regenerated (from seeded training,
#: or from data/ with source=published) although it is present; a second run then does nothing
#: (obe.dag.tree_mark says why Snakemake needs the mark).
RUN_INFO = f"{R}/run_info.json"
TREE = tree_mark(R)
#: Where the committed figures' checksums and the published per-seed data live.
SUMS = f"{F}/SHA256SUMS"
DATA = config["data_dir"]
SOURCE = config["source"]
#: The machine each published job ran on (written by `python -m obe publish`): the report's
#: resources table names it for every benchmark file with the published copy's bytes (in
#: published mode all training jobs; in train mode the restored or published ones); the other
#: jobs ran here (RUN_INFO).
MACHINES = f"{DATA}/machines.json"
PUBLISHED_MACHINES = [MACHINES] if os.path.exists(MACHINES) else []


wildcard_constraints:
    env="|".join(TAB_ENVS),
    algo="|".join(TAB_ALGOS),
    block=r"\d+",
    ext="pdf|png",


FIGURES = (
    both(f"{F}/fig1_entropic_map.{{ext}}")
    + [p for env in TAB_ENVS for p in both(f"{F}/fig3_returns_{env}.{{ext}}")]
    + [p for env in TAB_ENVS for p in both(f"{F}/fig3_time_to_max_{env}.{{ext}}")]
    + [f"{F}/table_tabular_summary.md", f"{F}/table_tabular_summary.csv"]
    + ([f"{F}/table_tabular_escape.md", f"{F}/table_tabular_escape.csv"] if TAB_ENVS else [])
)


# Every benchmark file the report's claims -> commands -> resources table reads.
TAB_BENCHMARKS = (
    expand(
        f"{R}/benchmarks/train_tabular/{{env}}_{{algo}}_block{{block}}.tsv",
        env=TAB_ENVS,
        algo=TAB_ALGOS,
        block=TAB_BLOCKS,
    )
    + expand(f"{R}/benchmarks/aggregate_tabular/{{env}}.tsv", env=TAB_ENVS)
    + [f"{R}/benchmarks/table_tabular_summary.tsv", f"{R}/benchmarks/table_tabular_escape.tsv"]
    + expand(
        f"{R}/benchmarks/{{fig}}/{{env}}_{{ext}}.tsv",
        fig=["fig3_returns", "fig3_time_to_max"],
        env=TAB_ENVS,
        ext=["pdf", "png"],
    )
    + expand(f"{R}/benchmarks/fig1_entropic_map/{{ext}}.tsv", ext=["pdf", "png"])
)


#: The command of every tabular-kind training rule (train_tabular, train_sensitivity,
#: train_scaling, train_scaling_gamma): one run spec -> its run table, written once here.
TRAIN_SHELL = (
    "python -m obe train --spec '{params.spec}' --out {output} --threads {threads} > {log} 2>&1"
)


include: "workflow/rules/theory.smk"
include: "workflow/rules/deep.smk"
include: "workflow/rules/deep_readings.smk"
include: "workflow/rules/deep_width.smk"
include: "workflow/rules/sensitivity.smk"
include: "workflow/rules/scaling.smk"
include: "workflow/rules/count_bonus.smk"


#: Every committed figure and table (not the report, which includes the check of these).
PUBLISHED_FIGURES = (
    FIGURES
    + THEORY_FIGURES
    + DEEP_FIGURES
    + SENS_FIGURES
    + MECH_FIGURES
    + DR_FIGURES
    + DRE_FIGURES
    + W_FIGURES
    + H_FIGURES
    + SCALING_FIGURES
    + CB_FIGURES
    + both(f"{F}/fig3.{{ext}}")
)
#: Every per-seed table the figures are computed from (published under data/).
PUBLISHED_RUNS = sorted(
    set(
        expand(
            f"{R}/runs/tabular/{{env}}/{{algo}}/block{{block}}.csv.gz",
            env=TAB_ENVS,
            algo=TAB_ALGOS,
            block=TAB_BLOCKS,
        )
        + DEEP_RUNS
        + DR_RUNS
        + DRE_RUNS
        + W_RUNS
        + RR_RUNS
        + SENS_RUNS
        + SC_RUNS
        + GC_RUNS
        + CB_RUNS
        + TH_UPDATES
        + TH_CELLS
        + TH_IDENTITY
        + [f"{R}/theory/bonus_taylor.csv.gz"]
    )
)
#: The training jobs' own benchmark files (the resources table's training rows), published
#: beside the tables they belong to.
PUBLISHED_BENCH = training_benchmarks(
    TAB_BENCHMARKS
    + DEEP_BENCHMARKS
    + DR_BENCHMARKS
    + DRE_BENCHMARKS
    + W_BENCHMARKS
    + RR_BENCH
    + THEORY_BENCHMARKS
    + SCALING_BENCHMARKS
    + SENS_BENCHMARKS
    + CB_BENCHMARKS
)
#: The grid's selections (scores and choice file per env), published beside the grid tables
#: though they are derived from them: `python -m obe restore-tree` then restores them with the
#: tables' modification time, so a restored tree does not rerun grid_select, whose new choice
#: file would make Snakemake (by mtime) retrain every final and reading that reads it. Published
#: mode does not restore them: grid_select recomputes them from the grid tables there.
PUBLISHED_SELECTIONS = (
    [f for e in DEEP_ENVS for f in (grid_scores(config, e), grid_choice(config, e))]
    if USE_GRID
    else []
) + (
    [f for e in CB_ENVS for f in (cbs.scores_path(R, e), cbs.choice_path(R, e))] if CB_RUNS else []
)
CHECK = f"{R}/reproduction_check.md"

if SOURCE == "published":

    include: "workflow/rules/published.smk"


# At the start of a run (not a dry run): where each job's progress is, and how to see it all.
onstart:
    print(
        f"obe: each job's progress bar (rate, ETA) is in its log under {R}/logs/; "
        f"`python -m obe progress --results {R}` prints every running job's latest one, "
        "`python -m obe plan -- <targets>` the planned jobs' estimated CPU time."
    )


# Cheap drawing/table/report rules (each reads an aggregated file: a summary, a curve table,
# the theory checks' data; seconds, no training) run where Snakemake runs (on a cluster: the
# login node), which saves a queue wait and a job's Snakemake start per figure. The rules
# that train, aggregate run tables or resample (bootstrap) stay cluster jobs.
localrules:
    figures,
    fig1_entropic_map,
    fig3_returns,
    fig3_time_to_max,
    fig3_returns_deep,
    fig3_time_to_max_deep,
    fig3,
    fig_time_to_max_km,
    report,
    run_info,
    reproduction_check,
    publish,
    table_tabular_summary,
    table_deep_summary,
    table_summary,
    table_grid_search,
    table_sensitivity,
    fig_sensitivity,
    fig_deep_readings,
    fig_deep_width,
    fig_count_bonus,
    theory_moment_table,
    theory_moment_figure,
    theory_visits_table,
    theory_visits_figure,
    theory_taylor_table,
    theory_taylor_figure,


rule figures:
    """Every figure and table of the paper, and the reproduction report."""
    input:
        FIGURES,
        THEORY_FIGURES,
        DEEP_FIGURES,
        SENS_FIGURES,
        MECH_FIGURES,
        DR_FIGURES,
        DRE_FIGURES,
        W_FIGURES,
        H_FIGURES,
        SCALING_FIGURES,
        CB_FIGURES,
        both(f"{F}/fig3.{{ext}}"),
        CHECK,
        f"{P}/report.md",
        f"{P}/report.html",
        f"{P}/appendix.md",
        f"{P}/appendix.html",


# --------------------------------------------------------------------------- provenance
rule run_info:
    """Provenance of this results tree: Python, pinned packages, CPU, git commit."""
    input:
        TREE,
    output:
        RUN_INFO,
    log:
        f"{R}/logs/run_info.log",
    conda:
        "envs/obe.yaml"
    params:
        source=SOURCE,
    shell:
        "python -m obe run-info --source {params.source} --out {output} > {log} 2>&1"


rule reproduction_check:
    """File by file: is each regenerated figure and table byte-identical to the committed one?"""
    input:
        figures=PUBLISHED_FIGURES,
        info=RUN_INFO,
    output:
        report(
            CHECK,
            caption="workflow/report/check.rst",
            category="Reproduction report",
            subcategory="Reproduction check",
        ),
    log:
        f"{R}/logs/reproduction_check.log",
    conda:
        "envs/obe.yaml"
    params:
        sums=SUMS,
        # the checksums' digest: rerun the check when `publish` rewrites them (not an input:
        # that would make every `figures` run publish; obe.workflow.dag.file_digest)
        sums_digest=file_digest(SUMS),
    shell:
        "python -m obe check --sums {params.sums} --out {output} {input.figures} > {log} 2>&1 "
        "&& cat {log}"


rule publish:
    """After a full run: pack the per-seed tables into data/ and record the figures' checksums
    (commit both; `snakemake --cores 2 publish`)."""
    input:
        runs=PUBLISHED_RUNS + PUBLISHED_BENCH + PUBLISHED_SELECTIONS,
        info=RUN_INFO,
        figures=PUBLISHED_FIGURES,
    output:
        sums=SUMS,
    log:
        f"{R}/logs/publish.log",
    conda:
        "envs/obe.yaml"
    params:
        data=DATA,
        # the results root R, read off an input (RUN_INFO is R/run_info.json), not a hardcoded
        # prefix of the inputs
        results=lambda w, input: os.path.dirname(input.info),
    shell:
        "python -m obe publish --results {params.results} --data {params.data} "
        "--runs {input.runs} {input.info} "
        "> {log} 2>&1 && python -m obe sums --out {output.sums} {input.figures} >> {log} 2>&1"


include: "workflow/rules/tabular.smk"


# --------------------------------------------------------------------------- report
rule report:
    """The reproduction report: claims, verdicts, tables and figures, all read from outputs."""
    input:
        tabular_csv=f"{F}/table_tabular_summary.csv",
        tabular_md=f"{F}/table_tabular_summary.md",
        escape=f"{F}/table_tabular_escape.csv",
        scaling_csv=f"{F}/table_chain_scaling.csv",
        escape_md=f"{F}/table_tabular_escape.md",
        config="config/config.yaml",
        deviations="paper/deviations.md",
        figures=[
            p
            for p in FIGURES + DEEP_FIGURES + both(f"{F}/fig3.{{ext}}") + THEORY_FIGURES
            if p.endswith(".png")
        ],
        deep_csv=f"{F}/table_deep_summary.csv",
        deep_md=f"{F}/table_deep_summary.md",
        deep_pairs=f"{F}/table_deep_pairs.csv",
        deep_pairs_md=f"{F}/table_deep_pairs.md",
        grid_md=[f"{F}/table_grid_search.md"] if USE_GRID else [],
        theory=[
            f"{F}/{n}.csv"
            for n in (
                "table_moment_scaling",
                "table_bonus_visits",
                "table_bonus_taylor",
                "table_obe_operator",
            )
        ],
        scaling=SC_SECTION,
        sensitivity=SENS_SECTION,
        mechanism=MECH_SECTION if MECH_JOBS else [],
        deep_readings=DR_SECTION if DR_FIGURES else [],
        deep_readings_csv=f"{F}/table_deep_readings.csv" if DR_FIGURES else [],
        deep_readings_env=[DRE_SECTIONS[e] for e in DRE_ENVS]
        + [f"{F}/table_deep_readings_{e}.csv" for e in DRE_ENVS],
        deep_width=W_SECTION if W_FIGURES else [],
        deep_width_csv=f"{F}/table_deep_width.csv" if W_FIGURES else [],
        deep_homogeneity=H_SECTION if H_ON else [],
        count_bonus=CB_SECTION if CB_FIGURES else [],
        check=CHECK,
        info=RUN_INFO,
        machines=PUBLISHED_MACHINES,
        benchmarks=TAB_BENCHMARKS
        + DEEP_BENCHMARKS
        + THEORY_BENCHMARKS
        + SCALING_BENCHMARKS
        + SENS_BENCHMARKS
        + MECH_BENCHMARKS
        + DR_BENCHMARKS
        + DRE_BENCHMARKS
        + W_BENCHMARKS
        + H_BENCHMARKS
        + CB_BENCHMARKS
        + CB_ANALYSIS_BENCHMARKS,
    output:
        md=report(
            f"{P}/report.md",
            caption="workflow/report/report.rst",
            category="Reproduction report",
            subcategory="Claims and verdicts",
        ),
        html=report(
            f"{P}/report.html",
            caption="workflow/report/report.rst",
            category="Reproduction report",
            subcategory="Claims and verdicts",
        ),
        # the hyper-parameters and resources tables (obe.report.APPENDIX; issue 35 item 5)
        appendix=report(
            f"{P}/appendix.md",
            caption="workflow/report/report.rst",
            category="Reproduction report",
            subcategory="Appendix: hyper-parameters and resources",
        ),
        appendix_html=f"{P}/appendix.html",
    log:
        f"{R}/logs/report.log",
    conda:
        "envs/obe.yaml"
    params:
        # the figures directory F, read off an input (not a hardcoded prefix of the inputs)
        figures_dir=lambda w, input: os.path.dirname(input.tabular_csv),
        sens_title=SENS_TITLE,
        mech=lambda w, input: (f"--section '{MECH_TITLE}={input.mechanism}'" if MECH_JOBS else ""),
        dr=lambda w, input: (
            f"--section '{DR_TITLE}={input.deep_readings}' "
            f"--deep-readings-csv {input.deep_readings_csv}"
            if DR_FIGURES
            else ""
        )
        + "".join(f" --section '{DRE_TITLES[e]}={DRE_SECTIONS[e]}'" for e in DRE_ENVS)
        + (
            f" --deep-readings-acrobot-csv {F}/table_deep_readings_acrobot.csv"
            if "acrobot" in DRE_ENVS
            else ""
        ),
        width=lambda w, input: (
            f"--section '{W_TITLE}={input.deep_width}' --deep-width-csv {input.deep_width_csv}"
            if W_FIGURES
            else ""
        ),
        homogeneity=lambda w, input: (
            f"--section '{H_TITLE}={input.deep_homogeneity}'" if H_ON else ""
        ),
        sc_title=SC_TITLE,
        near=config["claims"]["near_optimal"],
        share=config["claims"]["escape_share"],
        count_bonus=lambda w, input: (
            f"--section '{CB_TITLE}={input.count_bonus}'" if CB_FIGURES else ""
        ),
        grid_md=lambda w, input: f"--grid-md {input.grid_md}" if USE_GRID else "",
        # a published tree without data/machines.json (published before machines were
        # recorded) gets no machine column: its training jobs did not run here
        machines=lambda w, input: (
            f"--run-info {input.info} --machines {input.machines}"
            if input.machines
            else ("" if SOURCE == "published" else f"--run-info {input.info}")
        ),
    shell:
        "python -m obe report --out {output.md} --tabular-csv {input.tabular_csv} "
        "--tabular-md {input.tabular_md} --config {input.config} --deviations {input.deviations} "
        "--figures-dir {params.figures_dir} --benchmarks {input.benchmarks} "
        "--figures {input.figures} --theory {input.theory} --deep-csv {input.deep_csv} "
        "--deep-md {input.deep_md} --deep-pairs-csv {input.deep_pairs} "
        "--section '{params.sens_title}={input.sensitivity}' "
        "{params.mech} {params.dr} {params.width} {params.homogeneity} "
        "--section 'Reproduction check={input.check}' "
        "--section '{params.sc_title}={input.scaling}' {params.count_bonus} {params.grid_md} "
        "--near-optimal {params.near} --escape-csv {input.escape} --escape-share {params.share} "
        "--scaling-csv {input.scaling_csv} {params.machines} > {log} 2>&1"
