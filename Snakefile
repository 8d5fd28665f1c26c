# obe-artifact workflow: config -> seeded training -> summaries -> figures/tables -> report.
#
#   snakemake --cores 2 figures                       # everything, paper scale
#   snakemake --cores 2 figures/fig3_returns_taxi.pdf # one figure (and only what it needs)
#   snakemake --cores 2 figures --configfile config/smoke.yaml   # tiny budgets, own output root
#
# Each file has exactly one producing rule. Figure and table rules read summary
# tables only, so changing a plot never retrains anything. Training params are
# the canonical JSON run spec of the job: an unchanged config means nothing to do.
import sys

from snakemake.utils import validate

sys.path.insert(0, str(Path(workflow.basedir) / "src"))
from obe.config import tabular_blocks, tabular_spec, validate as obe_validate  # noqa: E402
from obe.results import canonical_json  # noqa: E402


configfile: "config/config.yaml"

# Every rule runs in this environment under `--sdm conda` (same pins as pyproject.toml).
conda: "envs/obe.yaml"


obe_validate(config, "config")  # our messages name the key path, e.g. tabular/seeds/count
validate(config, "config/schema.yaml")

R = config["output_root"]
F = config["figures_dir"]
P = config["report_dir"]
TAB = config["tabular"]
TAB_ENVS = list(TAB["envs"])
TAB_ALGOS = TAB["algorithms"]
TAB_BLOCKS = tabular_blocks(config)
STATS = config["stats"]
PY = "python -m obe"


wildcard_constraints:
    env="|".join(TAB_ENVS),
    algo="|".join(TAB_ALGOS),
    block=r"\d+",
    ext="pdf|png",


def both(path):
    return [path.replace("{ext}", e) for e in ("pdf", "png")]


FIGURES = (
    both(f"{F}/fig1_entropic_map.{{ext}}")
    + [p for env in TAB_ENVS for p in both(f"{F}/fig3_returns_{env}.{{ext}}")]
    + [p for env in TAB_ENVS for p in both(f"{F}/fig3_time_to_max_{env}.{{ext}}")]
    + [f"{F}/table_tabular_summary.md", f"{F}/table_tabular_summary.csv"]
)


# Every benchmark file the report's claims -> commands -> resources table reads.
TAB_BENCHMARKS = (
    expand(f"{R}/benchmarks/train_tabular/{{env}}_{{algo}}_block{{block}}.tsv",
           env=TAB_ENVS, algo=TAB_ALGOS, block=TAB_BLOCKS)
    + expand(f"{R}/benchmarks/aggregate_tabular/{{env}}.tsv", env=TAB_ENVS)
    + [f"{R}/benchmarks/table_tabular_summary.tsv"]
    + expand(f"{R}/benchmarks/{{fig}}/{{env}}_{{ext}}.tsv",
             fig=["fig3_returns", "fig3_time_to_max"],
             env=TAB_ENVS, ext=["pdf", "png"])
    + expand(f"{R}/benchmarks/fig1_entropic_map/{{ext}}.tsv", ext=["pdf", "png"])
)

include: "workflow/rules/theory.smk"
include: "workflow/rules/deep.smk"


# Cheap drawing/report rules run where Snakemake runs (on a cluster: the login node), which
# saves a queue wait per figure.
localrules:
    figures,
    fig1_entropic_map,
    fig3_returns,
    fig3_time_to_max,
    fig3_returns_deep,
    fig3_time_to_max_deep,
    fig3,
    report,


rule figures:
    """Every figure and table of the paper, and the reproduction report."""
    input:
        FIGURES,
        THEORY_FIGURES,
        DEEP_FIGURES,
        both(f"{F}/fig3.{{ext}}"),
        f"{P}/report.md",
        f"{P}/report.html",


# --------------------------------------------------------------------------- training
rule train_tabular:
    """One tabular (env, algo) over one block of seeds."""
    output:
        f"{R}/runs/tabular/{{env}}/{{algo}}/block{{block}}.csv.gz",
    params:
        spec=lambda w: canonical_json(tabular_spec(config, w.env, w.algo, int(w.block))),
    log:
        f"{R}/logs/train_tabular/{{env}}_{{algo}}_block{{block}}.log",
    benchmark:
        f"{R}/benchmarks/train_tabular/{{env}}_{{algo}}_block{{block}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "{PY} train --spec '{params.spec}' --out {output} --threads {threads} > {log} 2>&1"


# --------------------------------------------------------------------------- aggregation
rule aggregate_tabular:
    """All seed blocks of one tabular env -> learning curves + per-seed scores."""
    input:
        lambda w: expand(f"{R}/runs/tabular/{w.env}/{{algo}}/block{{block}}.csv.gz",
                         algo=TAB_ALGOS, block=TAB_BLOCKS),
    output:
        curves=f"{R}/summary/tabular/{{env}}_curves.csv.gz",
        scores=f"{R}/summary/tabular/{{env}}_scores.csv.gz",
    params:
        ci=STATS["ci"],
    benchmark:
        f"{R}/benchmarks/aggregate_tabular/{{env}}.tsv"
    shell:
        "{PY} aggregate --runs {input} --curves {output.curves} --scores {output.scores} "
        "--ci {params.ci}"


# --------------------------------------------------------------------------- figures / tables
rule fig1_entropic_map:
    """Fig. 1: function estimates and their entropic-map combination for several eta."""
    output:
        f"{F}/fig1_entropic_map.{{ext}}",
    benchmark:
        f"{R}/benchmarks/fig1_entropic_map/{{ext}}.tsv"
    shell:
        "{PY} plot entropic_map --out {output}"


rule fig3_returns:
    """Fig. 3, top row (tabular): average return with 95% CI."""
    input:
        f"{R}/summary/tabular/{{env}}_curves.csv.gz",
    output:
        f"{F}/fig3_returns_{{env}}.{{ext}}",
    benchmark:
        f"{R}/benchmarks/fig3_returns/{{env}}_{{ext}}.tsv"
    shell:
        "{PY} plot returns --env {wildcards.env} --curves {input} --out {output}"


rule fig3_time_to_max:
    """Fig. 3, bottom row (tabular): steps before the maximum reward was first observed."""
    input:
        f"{R}/summary/tabular/{{env}}_scores.csv.gz",
    output:
        f"{F}/fig3_time_to_max_{{env}}.{{ext}}",
    benchmark:
        f"{R}/benchmarks/fig3_time_to_max/{{env}}_{{ext}}.tsv"
    shell:
        "{PY} plot time_to_max --env {wildcards.env} --scores {input} --out {output}"


rule table_tabular_summary:
    """Summary table of the tabular half (paper statistics + rliable IQM / P(improvement))."""
    input:
        expand(f"{R}/summary/tabular/{{env}}_scores.csv.gz", env=TAB_ENVS),
    output:
        md=f"{F}/table_tabular_summary.md",
        csv=f"{F}/table_tabular_summary.csv",
    params:
        ci=STATS["ci"],
        reps=STATS["bootstrap_resamples"],
        seed=STATS["bootstrap_seed"],
    benchmark:
        f"{R}/benchmarks/table_tabular_summary.tsv"
    shell:
        "{PY} table --half tabular --scores {input} --ci {params.ci} --reps {params.reps} "
        "--seed {params.seed} --csv {output.csv} --md {output.md}"


# --------------------------------------------------------------------------- report
rule report:
    """The reproduction report: claims, verdicts, tables and figures, all read from outputs."""
    input:
        tabular_csv=f"{F}/table_tabular_summary.csv",
        tabular_md=f"{F}/table_tabular_summary.md",
        config="config/config.yaml",
        deviations="paper/deviations.md",
        figures=[p for p in FIGURES + DEEP_FIGURES + both(f"{F}/fig3.{{ext}}") + THEORY_FIGURES
                 if p.endswith(".png")],
        deep_csv=f"{F}/table_deep_summary.csv",
        deep_md=f"{F}/table_deep_summary.md",
        grid_md=[f"{F}/table_grid_search.md"] if USE_GRID else [],
        theory=[f"{F}/{n}.csv" for n in ("table_moment_scaling", "table_bonus_visits",
                                          "table_bonus_taylor", "table_obe_operator")],
        benchmarks=TAB_BENCHMARKS + DEEP_BENCHMARKS + THEORY_BENCHMARKS,
    output:
        md=f"{P}/report.md",
        html=f"{P}/report.html",
    shell:
        "{PY} report --out {output.md} --tabular-csv {input.tabular_csv} "
        "--tabular-md {input.tabular_md} --config {input.config} --deviations {input.deviations} "
        "--figures-dir {F} --benchmarks {input.benchmarks} --figures {input.figures} "
        "--theory {input.theory} --deep-csv {input.deep_csv} --deep-md {input.deep_md} "
        + ("--grid-md {input.grid_md}" if USE_GRID else "")
