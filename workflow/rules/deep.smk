# Deep half (Sec. III): grid search on the grid seeds -> choice file -> final runs on the final
# seeds -> summaries -> Fig. 3 deep panels, the grid table and the deep summary table.
# Included from the Snakefile; uses its globals R, F, STATS, RUN_INFO, TAB_ENVS, canonical_json,
# expected_scores. The path helpers (both, grid_runs, final_run, ...) are in obe.workflow.dag.
from obe.catalog import ALL_NETWORKS, DEEP_ENV_LABEL  # noqa: E402
from obe.workflow.specs import deep_envs, deep_final_blocks, deep_final_spec  # noqa: E402
from obe.workflow.specs import deep_grid_spec, deep_margins, grid_points  # noqa: E402
from obe.workflow.dag import both, final_benchmark, final_run, grid_benchmarks  # noqa: E402
from obe.workflow.dag import grid_choice, grid_expect, grid_runs, grid_scores  # noqa: E402

DEEP = config["deep"]
DEEP_ENVS = deep_envs(config)
DEEP_ALGOS = list(DEEP["algos"])
DEEP_LABELS = [DEEP_ENV_LABEL[e] for e in DEEP_ENVS]
LABEL_TO_ENV = {DEEP_ENV_LABEL[e]: e for e in DEEP_ENVS}
USE_GRID = DEEP["final"]["use_grid"]


#: Every deep run table: the grid points and the final blocks.
DEEP_RUNS = [p for e in DEEP_ENVS for p in (grid_runs(config, e) if USE_GRID else [])] + [
    final_run(config, e, a, b)
    for e in DEEP_ENVS
    for a in DEEP_ALGOS
    for b in deep_final_blocks(config, e)
]

DEEP_FIGURES = (
    [p for lab in DEEP_LABELS for p in both(f"{F}/fig3_returns_{lab}.{{ext}}")]
    + [p for lab in DEEP_LABELS for p in both(f"{F}/fig3_time_to_max_{lab}.{{ext}}")]
    + both(f"{F}/fig_time_to_max_km.{{ext}}")
    + [f"{F}/table_deep_summary.md", f"{F}/table_deep_summary.csv"]
    + [f"{F}/table_deep_pairs.md", f"{F}/table_deep_pairs.csv"]
    + [f"{F}/table_summary.md", f"{F}/table_summary.csv"]
    + ([f"{F}/table_grid_search.md", f"{F}/table_grid_search.csv"] if USE_GRID else [])
)


DEEP_BENCHMARKS = (
    [p for e in DEEP_ENVS for p in (grid_benchmarks(config, e) if USE_GRID else [])]
    + [
        final_benchmark(config, e, a, b)
        for e in DEEP_ENVS
        for a in DEEP_ALGOS
        for b in deep_final_blocks(config, e)
    ]
    + expand(f"{R}/benchmarks/aggregate_deep/{{dlabel}}.tsv", dlabel=DEEP_LABELS)
)


rule train_deep_grid:
    """One grid point (algo, network, hidden units, bootstrapping) of one deep env, all grid
    seeds."""
    output:
        f"{R}/grid/{{denv}}/{{dalgo}}_{{net}}_h{{hidden}}_{{boot}}.csv.gz",
    log:
        f"{R}/logs/train_deep_grid/{{denv}}_{{dalgo}}_{{net}}_h{{hidden}}_{{boot}}.log",
    benchmark:
        f"{R}/benchmarks/train_deep_grid/{{denv}}_{{dalgo}}_{{net}}_h{{hidden}}_{{boot}}.tsv"
    wildcard_constraints:
        denv="|".join(DEEP_ENVS),
        dalgo="|".join(DEEP_ALGOS),
        net="|".join(ALL_NETWORKS),
        hidden=r"\d+",
        boot="boot|noboot",
    conda:
        "../../envs/obe.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=120,
        # issue 22: a resource, not a param: results do not depend on it, so changing it
        # must not make Snakemake rerun finished jobs
        checkpoint_every=DEEP.get("checkpoint_every", 0),
    params:
        spec=lambda w: canonical_json(
            deep_grid_spec(config, w.denv, w.dalgo, w.net, int(w.hidden), w.boot == "boot")
        ),
    shell:
        "python -m obe train --spec '{params.spec}' --out {output} --threads {threads} "
        "--checkpoint-every {resources.checkpoint_every} > {log} 2>&1"


rule grid_select:
    """The paper's protocol: score every grid point on the grid seeds, pick BDQN's and DQN's
    best setting; ODQN takes BDQN's."""
    input:
        lambda w: grid_runs(config, w.denv),
    output:
        scores=f"{R}/grid/{{denv}}_scores.csv.gz",
        choice=f"{R}/grid/{{denv}}_choice.json",
    log:
        f"{R}/logs/grid_select/{{denv}}.log",
    wildcard_constraints:
        denv="|".join(DEEP_ENVS),
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        expect=lambda w: grid_expect(config, w.denv),
    shell:
        "python -m obe grid --runs {input} --ci {params.ci} --scores {output.scores} "
        "--choice {output.choice} --expect {params.expect:q} > {log} 2>&1"


rule grid_stability:
    """How often the selection rule picks each point on bootstrap resamples of the grid seeds
    (the grid table's "picked in" column; config deep.grid.stability)."""
    input:
        lambda w: grid_runs(config, w.denv),
    output:
        f"{R}/grid/{{denv}}_stability.json",
    log:
        f"{R}/logs/grid_stability/{{denv}}.log",
    wildcard_constraints:
        denv="|".join(DEEP_ENVS),
    conda:
        "../../envs/obe.yaml"
    params:
        reps=config["deep"]["grid"]["stability"]["reps"],
        seed=config["deep"]["grid"]["stability"]["seed"],
        expect=lambda w: grid_expect(config, w.denv),
    shell:
        "python -m obe grid-stability --runs {input} --reps {params.reps} --seed {params.seed} "
        "--out {output} --expect {params.expect:q} > {log} 2>&1"


rule table_grid_search:
    """The grid-search table (every point, its score and CI, the chosen setting and how often
    it is picked on resamples of the grid seeds)."""
    input:
        scores=[grid_scores(config, e) for e in DEEP_ENVS],
        choices=[grid_choice(config, e) for e in DEEP_ENVS],
        stability=[f"{R}/grid/{e}_stability.json" for e in DEEP_ENVS],
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_grid_search.md",
            caption="../report/grid.rst",
            category="Tables",
            subcategory="Grid search (deep)",
        ),
        csv=report(
            f"{F}/table_grid_search.csv",
            caption="../report/grid.rst",
            category="Tables",
            subcategory="Grid search (deep)",
        ),
    log:
        f"{R}/logs/table_grid_search.log",
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
    shell:
        "python -m obe grid-table --scores {input.scores} --choices {input.choices} "
        "--stability {input.stability} --ci {params.ci} --csv {output.csv} --md {output.md} "
        "> {log} 2>&1"


rule train_deep:
    """One deep (env, algo) over one block of the final seeds, with the grid's chosen setting
    (or the config's pin when deep.final.use_grid is false)."""
    input:
        choice=(lambda w: grid_choice(config, w.denv)) if USE_GRID else [],
    output:
        f"{R}/runs/deep/{{denv}}/{{dalgo}}/block{{block}}.csv.gz",
    log:
        f"{R}/logs/train_deep/{{denv}}_{{dalgo}}_block{{block}}.log",
    benchmark:
        f"{R}/benchmarks/train_deep/{{denv}}_{{dalgo}}_block{{block}}.tsv"
    wildcard_constraints:
        denv="|".join(DEEP_ENVS),
        dalgo="|".join(DEEP_ALGOS),
    conda:
        "../../envs/obe.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=240,
        checkpoint_every=DEEP.get("checkpoint_every", 0),
    params:
        spec=lambda w: canonical_json(deep_final_spec(config, w.denv, w.dalgo, int(w.block))),
        choice=lambda w, input: f"--choice {input.choice}" if USE_GRID else "",
    shell:
        "python -m obe train --spec '{params.spec}' {params.choice} --out {output} "
        "--threads {threads} --checkpoint-every {resources.checkpoint_every} > {log} 2>&1"


rule aggregate_deep:
    """All final blocks of one deep env -> learning curves + per-seed scores. Each run table
    is checked against the spec this config (and the grid's choice) gives its path."""
    input:
        runs=lambda w: [
            final_run(config, LABEL_TO_ENV[w.dlabel], a, b)
            for a in DEEP_ALGOS
            for b in deep_final_blocks(config, LABEL_TO_ENV[w.dlabel])
        ],
        choice=(lambda w: grid_choice(config, LABEL_TO_ENV[w.dlabel])) if USE_GRID else [],
    output:
        curves=f"{R}/summary/deep/{{dlabel}}_curves.csv.gz",
        scores=f"{R}/summary/deep/{{dlabel}}_scores.csv.gz",
    log:
        f"{R}/logs/aggregate_deep/{{dlabel}}.log",
    benchmark:
        f"{R}/benchmarks/aggregate_deep/{{dlabel}}.tsv"
    wildcard_constraints:
        dlabel="|".join(DEEP_LABELS),
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        expect=lambda w: canonical_json(
            [
                deep_final_spec(config, LABEL_TO_ENV[w.dlabel], a, b)
                for a in DEEP_ALGOS
                for b in deep_final_blocks(config, LABEL_TO_ENV[w.dlabel])
            ]
        ),
        choice=lambda w, input: f"--choice {input.choice}" if USE_GRID else "",
    shell:
        "python -m obe aggregate --runs {input.runs} --curves {output.curves} "
        "--scores {output.scores} --ci {params.ci} --env-label {wildcards.dlabel} "
        "--expect {params.expect:q} {params.choice} > {log} 2>&1"


rule fig3_returns_deep:
    """Fig. 3, top row (deep): average return with 95% CI over the final seeds."""
    input:
        data=f"{R}/summary/deep/{{dlabel}}_curves.csv.gz",
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig3_returns_{{dlabel}}.{{ext}}",
            caption="../report/fig3_returns.rst",
            category="Fig. 3",
            subcategory="Returns",
        ),
    log:
        f"{R}/logs/fig3_returns_deep/{{dlabel}}_{{ext}}.log",
    wildcard_constraints:
        dlabel="|".join(DEEP_LABELS),
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe plot returns --env {wildcards.dlabel} --curves {input.data} "
        "--out {output} > {log} 2>&1"


rule fig3_time_to_max_deep:
    """Fig. 3, bottom row (deep): steps before the maximum reward was first observed."""
    input:
        data=f"{R}/summary/deep/{{dlabel}}_scores.csv.gz",
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig3_time_to_max_{{dlabel}}.{{ext}}",
            caption="../report/fig3_time_to_max.rst",
            category="Fig. 3",
            subcategory="Steps to max reward",
        ),
    log:
        f"{R}/logs/fig3_time_to_max_deep/{{dlabel}}_{{ext}}.log",
    wildcard_constraints:
        dlabel="|".join(DEEP_LABELS),
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe plot time_to_max --env {wildcards.dlabel} --scores {input.data} "
        "--out {output} > {log} 2>&1"


rule table_deep_summary:
    """Summary table of the deep half (same statistics as the tabular one)."""
    input:
        data=expand(f"{R}/summary/deep/{{dlabel}}_scores.csv.gz", dlabel=DEEP_LABELS),
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_summary.md",
            caption="../report/summary_table.rst",
            category="Tables",
            subcategory="Deep summary",
        ),
        csv=report(
            f"{F}/table_deep_summary.csv",
            caption="../report/summary_table.rst",
            category="Tables",
            subcategory="Deep summary",
        ),
    log:
        f"{R}/logs/table_deep_summary.log",
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        reps=STATS["bootstrap_resamples"],
        seed=STATS["bootstrap_seed"],
        expect=canonical_json([expected_scores(config, "deep", e) for e in DEEP_ENVS]),
    shell:
        "python -m obe table --half deep --scores {input.data} --ci {params.ci} "
        "--reps {params.reps} --seed {params.seed} --csv {output.csv} --md {output.md} "
        "--expect {params.expect:q} > {log} 2>&1"


rule table_deep_pairs:
    """The deep finals' verdicts as paired differences (issue 35): the paper's method minus
    each baseline per seed, on the curve mean and the final return, with a CI and the
    equivalence verdict at the env's margin (obe.analysis.deep_pairs)."""
    input:
        data=expand(f"{R}/summary/deep/{{dlabel}}_scores.csv.gz", dlabel=DEEP_LABELS),
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_pairs.md",
            caption="../report/deep_pairs.rst",
            category="Tables",
            subcategory="Deep paired differences",
        ),
        csv=report(
            f"{F}/table_deep_pairs.csv",
            caption="../report/deep_pairs.rst",
            category="Tables",
            subcategory="Deep paired differences",
        ),
    log:
        f"{R}/logs/table_deep_pairs.log",
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        margins=canonical_json(deep_margins(config)),
        expect=canonical_json([expected_scores(config, "deep", e) for e in DEEP_ENVS]),
    shell:
        "python -m obe deep-pairs --scores {input.data} --margins {params.margins:q} "
        "--ci {params.ci} --csv {output.csv} --md {output.md} --expect {params.expect:q} "
        "> {log} 2>&1"


rule table_summary:
    """Both halves' summary rows in one table (the deep rows join the tabular ones; the numbers
    are read from the two per-half tables, not recomputed)."""
    input:
        tabular=f"{F}/table_tabular_summary.csv",
        deep=f"{F}/table_deep_summary.csv",
    output:
        md=report(
            f"{F}/table_summary.md",
            caption="../report/summary_table.rst",
            category="Tables",
            subcategory="Summary (both halves)",
        ),
        csv=report(
            f"{F}/table_summary.csv",
            caption="../report/summary_table.rst",
            category="Tables",
            subcategory="Summary (both halves)",
        ),
    log:
        f"{R}/logs/table_summary.log",
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        reps=STATS["bootstrap_resamples"],
    shell:
        "python -m obe table-join --tabular {input.tabular} --deep {input.deep} --ci {params.ci} "
        "--reps {params.reps} --csv {output.csv} --md {output.md} > {log} 2>&1"


rule fig3:
    """The whole Fig. 3 as one 2 x 5 panel figure: tabular and deep returns (top), steps to the
    maximum reward (bottom)."""
    input:
        curves=[f"{R}/summary/tabular/{e}_curves.csv.gz" for e in TAB_ENVS]
        + [f"{R}/summary/deep/{lab}_curves.csv.gz" for lab in DEEP_LABELS],
        scores=[f"{R}/summary/tabular/{e}_scores.csv.gz" for e in TAB_ENVS]
        + [f"{R}/summary/deep/{lab}_scores.csv.gz" for lab in DEEP_LABELS],
    output:
        report(
            f"{F}/fig3.{{ext}}",
            caption="../report/fig3.rst",
            category="Fig. 3",
            subcategory="Whole figure (2 x 5 panels)",
        ),
    log:
        f"{R}/logs/fig3/{{ext}}.log",
    conda:
        "../../envs/obe.yaml"
    params:
        envs=TAB_ENVS + DEEP_LABELS,
    shell:
        "python -m obe plot fig3 --envs {params.envs} --curves {input.curves} "
        "--scores {input.scores} --out {output} > {log} 2>&1"


rule fig_time_to_max_km:
    """Time to the maximum reward as Kaplan-Meier survival curves, every env (issue 35 item 4):
    the censored times that Fig. 3's boxes draw at the budget."""
    input:
        scores=[f"{R}/summary/tabular/{e}_scores.csv.gz" for e in TAB_ENVS]
        + [f"{R}/summary/deep/{lab}_scores.csv.gz" for lab in DEEP_LABELS],
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig_time_to_max_km.{{ext}}",
            caption="../report/time_to_max_km.rst",
            category="Fig. 3",
            subcategory="Steps to max reward: survival curves",
        ),
    log:
        f"{R}/logs/fig_time_to_max_km/{{ext}}.log",
    conda:
        "../../envs/obe.yaml"
    params:
        envs=TAB_ENVS + DEEP_LABELS,
    shell:
        "python -m obe plot time_to_max_km --envs {params.envs} --scores {input.scores} "
        "--out {output} > {log} 2>&1"
