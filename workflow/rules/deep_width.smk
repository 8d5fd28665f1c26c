# ODQN at every BDQN grid point (config `deep_width:`, issue 34 item 1): one job per point of all
# grid seeds at the grid's budget -> the width table (ODQN - BDQN per point, paired by seed), its
# figure and report section. Included from the Snakefile after deep.smk and deep_readings.smk;
# uses their globals R, F, DATA, SOURCE, STATS, RUN_INFO, canonical_json, DEEP_ENVS, DEEP_ALGOS,
# USE_GRID, DR_RUNS, DRE_RUNS and deep.smk's rule train_deep_grid (whose command, resources and
# checkpoint flag the training rule reuses). At its end, issue 34 item 2's homogeneity table.
import os
import sys

from obe.results.published import packed_path  # noqa: E402
from obe.workflow.dag import grid_choice, width_against_runs, width_benchmarks  # noqa: E402
from obe.workflow.dag import width_runs  # noqa: E402
from obe.workflow.dag import deep_reruns, rerun_benchmark, rerun_run  # noqa: E402
from obe.workflow.specs import deep_grid_spec, deep_width_spec, width_envs  # noqa: E402
from obe.workflow.specs import width_margins, width_points  # noqa: E402

W_ENVS = width_envs(config)
W_ALGO = config["deep_width"]["algo"] if W_ENVS else "odqn"
if W_ENVS and SOURCE == "published":
    # optional in published mode: until the width runs are published (under data/, by
    # `snakemake --cores 2 publish` or `python -m obe publish-part`), `figures` leaves them out
    # (per env: an env whose width runs are all published is kept)
    _W_LEFT = [
        e
        for e in W_ENVS
        if not all(
            os.path.exists(packed_path(p, R, DATA))
            for p in width_runs(config, e) + width_benchmarks(config, e)
        )
    ]
    if _W_LEFT:
        print(
            f"obe: the width runs of {', '.join(_W_LEFT)} are not all published under {DATA}/: "
            "the deep width table, figure and report section leave them out",
            file=sys.stderr,
        )
        W_ENVS = [e for e in W_ENVS if e not in _W_LEFT]
#: The width points' own run tables and their jobs' benchmark files.
W_RUNS = [p for e in W_ENVS for p in width_runs(config, e)]
W_BENCH = [p for e in W_ENVS for p in width_benchmarks(config, e)]
#: BDQN's grid run at each width point (the comparison), in W_RUNS' order.
W_AGAINST = [p for e in W_ENVS for p in width_against_runs(config, e)]
W_SECTION = f"{R}/deep_width/section.md"
W_TITLE = "The deep verdicts at every grid point"
W_TABLES = [f"{F}/table_deep_width.md", f"{F}/table_deep_width.csv"]
W_FIGURES = (W_TABLES + both(f"{F}/fig_deep_width.{{ext}}")) if W_ENVS else []
W_BENCHMARKS = W_BENCH + (
    [f"{R}/benchmarks/table_deep_width.tsv"]
    + [f"{R}/benchmarks/fig_deep_width/{e}.tsv" for e in ("pdf", "png")]
    if W_ENVS
    else []
)


use rule train_deep_grid as train_deep_width with:
    output:
        f"{R}/width/{{denv}}/{{walgo}}_{{net}}_h{{hidden}}_{{boot}}.csv.gz",
    log:
        f"{R}/logs/train_deep_width/{{denv}}_{{walgo}}_{{net}}_h{{hidden}}_{{boot}}.log",
    benchmark:
        f"{R}/benchmarks/train_deep_width/{{denv}}_{{walgo}}_{{net}}_h{{hidden}}_{{boot}}.tsv"
    wildcard_constraints:
        denv="|".join(W_ENVS) or "^$",
        walgo=W_ALGO,
        net="|".join(ALL_NETWORKS),
        hidden=r"\d+",
        boot="boot|noboot",
    params:
        spec=lambda w: canonical_json(
            deep_width_spec(config, w.denv, w.net, int(w.hidden), w.boot == "boot")
        ),


rule table_deep_width:
    """ODQN's width runs and BDQN's grid runs at the same points -> the width table (ODQN - BDQN
    per point, paired by seed, with its equivalence verdict) and the report section."""
    input:
        runs=W_RUNS,
        against=W_AGAINST,
        choice=[grid_choice(config, e) for e in W_ENVS],
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_width.md",
            caption="../report/deep_width.rst",
            category="Deep width",
            subcategory="Table",
        ),
        csv=report(
            f"{F}/table_deep_width.csv",
            caption="../report/deep_width.rst",
            category="Deep width",
            subcategory="Table",
        ),
        section=W_SECTION,
    log:
        f"{R}/logs/table_deep_width.log",
    benchmark:
        f"{R}/benchmarks/table_deep_width.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        expect=lambda w: canonical_json(
            [
                deep_width_spec(config, e, p["network"], p["hidden"], p["bootstrap"])
                for e in W_ENVS
                for p in width_points(config, e)
            ]
        ),
        expect_against=lambda w: canonical_json(
            [
                deep_grid_spec(
                    config,
                    e,
                    config["deep_width"]["against"],
                    p["network"],
                    p["hidden"],
                    p["bootstrap"],
                )
                for e in W_ENVS
                for p in width_points(config, e)
            ]
        ),
        margins=lambda w: canonical_json(width_margins(config)),
        choice=lambda w, input: " ".join(f"{e}={c}" for e, c in zip(W_ENVS, input.choice)),
        against_algo=config["deep_width"]["against"] if W_ENVS else "bdqn",
        ci=STATS["ci"],
        figure=os.path.relpath(f"{F}/fig_deep_width.png", config["report_dir"]),
    shell:
        "python -m obe deep-width --runs {input.runs} --against {input.against} "
        "--expect {params.expect:q} --expect-against {params.expect_against:q} "
        "--margins {params.margins:q} --choice {params.choice} --pick-of {params.against_algo} "
        "--ci {params.ci} --csv {output.csv} --md {output.md} --section {output.section} "
        "--figure {params.figure} > {log} 2>&1"


rule fig_deep_width:
    """ODQN - BDQN against the width: one panel per env and network, bootstrap on/off."""
    input:
        table=f"{F}/table_deep_width.csv",
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig_deep_width.{{ext}}",
            caption="../report/deep_width.rst",
            category="Deep width",
            subcategory="Figure",
        ),
    log:
        f"{R}/logs/fig_deep_width/{{ext}}.log",
    benchmark:
        f"{R}/benchmarks/fig_deep_width/{{ext}}.tsv"
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe plot deep_width --table {input.table} --out {output} > {log} 2>&1"


# Issue 34 item 2: is each deep algorithm's run at its final spec one distribution over its
# seed groups (config `deep_homogeneity:`)? Every final block, and every grid, reading and width
# run (those at a final spec, seeds aside, are groups or reruns; obe.analysis.homogeneity).
H_ON = bool(config.get("deep_homogeneity")) and bool(DEEP_ENVS)
# Issue 34 item 2(b): final blocks retrained on the machine at hand (config `deep_reruns:`), each
# the final job's own spec and seeds; the homogeneity table compares them bit for bit per seed
# with the committed block (a machine that changed the bits shows there, and whether it changed
# the distribution too).
RR_BLOCKS = deep_reruns(config) if H_ON else []
if RR_BLOCKS and SOURCE == "published":
    # optional in published mode, as the width runs: left out until all are published
    _RR_PACKED = [
        packed_path(p, R, DATA)
        for b in RR_BLOCKS
        for p in (rerun_run(config, *b), rerun_benchmark(config, *b))
    ]
    if not all(os.path.exists(q) for q in _RR_PACKED):
        print(
            f"obe: the deep reruns are not all published under {DATA}/: the homogeneity "
            "table leaves them out",
            file=sys.stderr,
        )
        RR_BLOCKS = []
RR_RUNS = [rerun_run(config, *b) for b in RR_BLOCKS]
RR_BENCH = [rerun_benchmark(config, *b) for b in RR_BLOCKS]
H_SECTION = f"{R}/deep_homogeneity/section.md"
H_TITLE = "The seed groups at each final spec"
H_FIGURES = [f"{F}/table_deep_homogeneity.md", f"{F}/table_deep_homogeneity.csv"] if H_ON else []
H_BENCHMARKS = RR_BENCH + ([f"{R}/benchmarks/table_deep_homogeneity.tsv"] if H_ON else [])


use rule train_deep as train_deep_rerun with:
    output:
        f"{R}/reruns/deep/{{denv}}/{{dalgo}}/block{{block}}.csv.gz",
    log:
        f"{R}/logs/train_deep_rerun/{{denv}}_{{dalgo}}_block{{block}}.log",
    benchmark:
        f"{R}/benchmarks/train_deep_rerun/{{denv}}_{{dalgo}}_block{{block}}.tsv"
    wildcard_constraints:
        denv="|".join(sorted({b[0] for b in RR_BLOCKS})) or "^$",
        dalgo="|".join(sorted({b[1] for b in RR_BLOCKS})) or "^$",
        block=r"\d+",


rule table_deep_homogeneity:
    """The deep runs at each algorithm's final spec -> its seed groups' homogeneity tests
    (permutation, Holm over the table), its reruns compared bit for bit, the report section."""
    input:
        finals=[
            final_run(config, e, a, b)
            for e in DEEP_ENVS
            for a in DEEP_ALGOS
            for b in deep_final_blocks(config, e)
        ],
        others=[p for e in DEEP_ENVS for p in (grid_runs(config, e) if USE_GRID else [])]
        + DR_RUNS
        + W_RUNS
        + DRE_RUNS
        + RR_RUNS,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_homogeneity.md",
            caption="../report/deep_homogeneity.rst",
            category="Deep seed groups",
        ),
        csv=report(
            f"{F}/table_deep_homogeneity.csv",
            caption="../report/deep_homogeneity.rst",
            category="Deep seed groups",
        ),
        section=H_SECTION,
    log:
        f"{R}/logs/table_deep_homogeneity.log",
    benchmark:
        f"{R}/benchmarks/table_deep_homogeneity.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        resamples=config["deep_homogeneity"]["resamples"] if H_ON else 0,
        seed=config["deep_homogeneity"]["seed"] if H_ON else 0,
        alpha=config["deep_homogeneity"]["alpha"] if H_ON else 0,
        # the results root, read off an input (not a hardcoded prefix)
        root=lambda w, input: os.path.dirname(input.info),
    shell:
        "python -m obe deep-homogeneity --finals {input.finals} --others {input.others} "
        "--root {params.root} --resamples {params.resamples} --seed {params.seed} "
        "--alpha {params.alpha} --csv {output.csv} --md {output.md} "
        "--section {output.section} > {log} 2>&1"
