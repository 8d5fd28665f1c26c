# Beyond the paper (issue 12): time to the far reward of the N-Chain against its length N.
# Included from the Snakefile; uses its globals R, F, P, STATS, RUN_INFO, TAB_BLOCKS,
# canonical_json; the path helpers (both, scaling_run) are in obe.workflow.dag. Every job is a
# main chain job with another n_states (obe.workflow.specs.scaling_spec), trained by the same
# `python -m obe train` as the main runs; a job whose spec equals the main chain job's (N = 50 at
# the main budget) reads the main run's file, so nothing is trained twice.
from obe.workflow.specs import (
    gamma_check_algos,
    gamma_check_lengths,
    gamma_check_spec,
    scaling_algos,
    scaling_lengths,
    scaling_reuses_main,
    scaling_spec,
)  # noqa: E402
from obe.workflow.dag import both, gamma_check_run, scaling_run  # noqa: E402

SC = config["scaling"]
SC_LENGTHS = scaling_lengths(config)
SC_REUSED = {
    (n, a, b)
    for n in SC_LENGTHS
    for a in scaling_algos(config, n)
    for b in TAB_BLOCKS
    if scaling_reuses_main(config, n, a, b)
}
SC_TRAINED = sorted(
    {
        n
        for n in SC_LENGTHS
        for a in scaling_algos(config, n)
        for b in TAB_BLOCKS
        if (n, a, b) not in SC_REUSED
    }
)
SC_SECTION = f"{R}/report/section_scaling.md"
SC_TITLE = "Beyond the paper: scaling with chain length"


SC_RUNS = [
    scaling_run(config, n, a, b)
    for n in SC_LENGTHS
    for a in scaling_algos(config, n)
    for b in TAB_BLOCKS
]

#: Issue 24's discount check (scaling.gamma_check): the same jobs at another gamma, and the
#: scaling runs of the same lengths it is compared with.
GC_LENGTHS = gamma_check_lengths(config)
GC_JOBS = [(n, a, b) for n in GC_LENGTHS for a in gamma_check_algos(config, n) for b in TAB_BLOCKS]
GC_RUNS = [gamma_check_run(config, n, a, b) for n, a, b in GC_JOBS]
GC_BASE = [scaling_run(config, n, a, b) for n, a, b in GC_JOBS]
GC_TABLES = (
    [f"{F}/table_chain_scaling_gamma.md", f"{F}/table_chain_scaling_gamma.csv"] if GC_JOBS else []
)

SCALING_FIGURES = (
    both(f"{F}/chain_scaling.{{ext}}")
    + [
        f"{F}/table_chain_scaling.md",
        f"{F}/table_chain_scaling.csv",
    ]
    + GC_TABLES
)

SCALING_BENCHMARKS = (
    [
        f"{R}/benchmarks/train_scaling/chain{n}_{a}_block{b}.tsv"
        for n in SC_LENGTHS
        for a in scaling_algos(config, n)
        for b in TAB_BLOCKS
        if (n, a, b) not in SC_REUSED
    ]
    + [f"{R}/benchmarks/train_scaling_gamma/chain{n}_{a}_block{b}.tsv" for n, a, b in GC_JOBS]
    + ([f"{R}/benchmarks/table_chain_scaling_gamma/table.tsv"] if GC_JOBS else [])
    + [
        f"{R}/benchmarks/scaling_scores/chain.tsv",
        f"{R}/benchmarks/table_chain_scaling/table.tsv",
        f"{R}/benchmarks/section_scaling/section.tsv",
    ]
    + expand(f"{R}/benchmarks/fig_chain_scaling/{{ext}}.tsv", ext=["pdf", "png"])
)


rule train_scaling:
    """One chain length N != the main runs', one tabular algorithm, one block of seeds."""
    output:
        f"{R}/runs/scaling/chain{{n}}/{{algo}}/block{{block}}.csv.gz",
    log:
        f"{R}/logs/train_scaling/chain{{n}}_{{algo}}_block{{block}}.log",
    benchmark:
        f"{R}/benchmarks/train_scaling/chain{{n}}_{{algo}}_block{{block}}.tsv"
    wildcard_constraints:
        n="|".join(map(str, SC_TRAINED)) or "no-length-to-train",
    conda:
        "../../envs/obe.yaml"
    threads: 1
    resources:
        # BQL at N = 400 peaks at 1,236 MB (its benchmark file): 1.5x that, rounded up
        mem_mb=2000,
        runtime=30,
    params:
        spec=lambda w: canonical_json(scaling_spec(config, int(w.n), w.algo, int(w.block))),
    shell:
        TRAIN_SHELL


rule train_scaling_gamma:
    """The discount check (issue 24): one scaling job at gamma = 1 - c / N instead of the
    chain's gamma, trained by the same command."""
    output:
        f"{R}/runs/scaling_gamma/chain{{n}}/{{algo}}/block{{block}}.csv.gz",
    log:
        f"{R}/logs/train_scaling_gamma/chain{{n}}_{{algo}}_block{{block}}.log",
    benchmark:
        f"{R}/benchmarks/train_scaling_gamma/chain{{n}}_{{algo}}_block{{block}}.tsv"
    wildcard_constraints:
        n="|".join(map(str, GC_LENGTHS)) or "no-length-to-check",
    conda:
        "../../envs/obe.yaml"
    threads: 1
    resources:
        # BQL at N = 400 peaks at 1,236 MB (its benchmark file): 1.5x that, rounded up
        mem_mb=2000,
        runtime=30,
    params:
        spec=lambda w: canonical_json(gamma_check_spec(config, int(w.n), w.algo, int(w.block))),
    shell:
        TRAIN_SHELL


rule table_chain_scaling_gamma:
    """The discount check (issue 24): per (N, algo) the chain's gamma against 1 - c / N."""
    input:
        base=GC_BASE,
        check=GC_RUNS,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_chain_scaling_gamma.md",
            caption="../report/scaling.rst",
            category="Beyond the paper",
            subcategory="Chain scaling",
        ),
        csv=report(
            f"{F}/table_chain_scaling_gamma.csv",
            caption="../report/scaling.rst",
            category="Beyond the paper",
            subcategory="Chain scaling",
        ),
    log:
        f"{R}/logs/table_chain_scaling_gamma/table.log",
    benchmark:
        f"{R}/benchmarks/table_chain_scaling_gamma/table.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        main_gamma=config["tabular"]["envs"]["chain"]["model"]["gamma"],
    shell:
        "python -m obe scaling-gamma-table --runs {input.base} {input.check} --ci {params.ci} "
        "--main-gamma {params.main_gamma} --csv {output.csv} --md {output.md} > {log} 2>&1"


rule scaling_scores:
    """Every length's run tables -> per-seed scores (N read from each table's own spec)."""
    input:
        SC_RUNS,
    output:
        f"{R}/summary/scaling/chain_scores.csv.gz",
    log:
        f"{R}/logs/scaling_scores/chain.log",
    benchmark:
        f"{R}/benchmarks/scaling_scores/chain.tsv"
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe scaling-scores --runs {input} --out {output} > {log} 2>&1"


rule table_chain_scaling:
    """Per (N, algo): fraction reached, Kaplan-Meier median [CI], final return; growth fits with
    bootstrap-over-seeds CIs; OQL's crossover with QL and OIQL (issue 24)."""
    input:
        data=f"{R}/summary/scaling/chain_scores.csv.gz",
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_chain_scaling.md",
            caption="../report/scaling.rst",
            category="Beyond the paper",
            subcategory="Chain scaling",
        ),
        csv=report(
            f"{F}/table_chain_scaling.csv",
            caption="../report/scaling.rst",
            category="Beyond the paper",
            subcategory="Chain scaling",
        ),
    log:
        f"{R}/logs/table_chain_scaling/table.log",
    benchmark:
        f"{R}/benchmarks/table_chain_scaling/table.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
        min_fit=SC["fit_min_lengths"],
        resamples=STATS["bootstrap_resamples"],
        seed=STATS["bootstrap_seed"],
    shell:
        "python -m obe scaling-table --scores {input.data} --ci {params.ci} "
        "--min-fit {params.min_fit} --resamples {params.resamples} --seed {params.seed} "
        "--csv {output.csv} --md {output.md} > {log} 2>&1"


rule fig_chain_scaling:
    """Log-log: median steps to the far reward against N, CI bands, references N^2 and 2^N."""
    input:
        f"{F}/table_chain_scaling.csv",
    output:
        report(
            f"{F}/chain_scaling.{{ext}}",
            caption="../report/scaling.rst",
            category="Beyond the paper",
            subcategory="Chain scaling",
        ),
    log:
        f"{R}/logs/fig_chain_scaling/{{ext}}.log",
    benchmark:
        f"{R}/benchmarks/fig_chain_scaling/{{ext}}.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        ci=STATS["ci"],
    shell:
        "python -m obe scaling-plot --table {input} --ci {params.ci} --out {output} > {log} 2>&1"


rule section_scaling:
    """The report's section on chain scaling; its conclusion is generated from the fits."""
    input:
        csv=f"{F}/table_chain_scaling.csv",
        md=f"{F}/table_chain_scaling.md",
        png=f"{F}/chain_scaling.png",
        gamma=GC_TABLES,
    output:
        SC_SECTION,
    log:
        f"{R}/logs/section_scaling/section.log",
    benchmark:
        f"{R}/benchmarks/section_scaling/section.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        report_dir=P,
        ci=STATS["ci"],
        floor=SC["budget"]["floor"],
        per_n2=SC["budget"]["per_n2"],
        gamma=lambda w, input: (
            f"--gamma-table {input.gamma[1]} --gamma-table-md {input.gamma[0]} "
            f"--main-gamma {config['tabular']['envs']['chain']['model']['gamma']}"
            if input.gamma
            else ""
        ),
    shell:
        "python -m obe scaling-section --table {input.csv} --table-md {input.md} "
        "--figure {input.png} --report-dir {params.report_dir} --floor {params.floor} "
        "--per-n2 {params.per_n2} --ci {params.ci} {params.gamma} --out {output} > {log} 2>&1"


# drawing and text only: run where Snakemake runs (as the Snakefile's other plot rules)
localrules:
    fig_chain_scaling,
    section_scaling,
