# Deep readings on Taxi (config `deep_readings:`, issue 23 item 3): each trained reading is one job
# of all grid seeds at the grid's budget on the grid's BDQN choice -> the readings' table, curves,
# figure and report section. A reading that trains nothing (bdqn_baseline) is the grid's own run
# at the chosen point, picked from the grid tables by the choice file.
# Included from the Snakefile after deep.smk; uses its globals R, F, DATA, SOURCE, STATS, RUN_INFO,
# USE_GRID, canonical_json and deep.smk's rule train_deep (whose command, resources and checkpoint flag the
# training rule reuses).
import os
import re
import shlex
import sys

from obe.results.published import packed_path  # noqa: E402
from obe.workflow.dag import both, deep_reading_benchmark, deep_reading_grid_runs  # noqa: E402
from obe.workflow.dag import deep_reading_run, deep_reading_trained, grid_choice  # noqa: E402
from obe.workflow.specs import DEEP_READINGS_BASELINE, DEEP_READINGS_ENV  # noqa: E402
from obe.workflow.specs import deep_reading_envs, deep_reading_spec, deep_readings  # noqa: E402

DR_READINGS = deep_readings(config)
DR_TRAINED = deep_reading_trained(config)
if DR_READINGS and SOURCE == "published":
    # optional in published mode: until the readings' tables are published (under data/, by
    # `snakemake --cores 2 publish` or `python -m obe publish-part`), `figures` leaves them out
    _DR_PACKED = [
        packed_path(p, R, DATA)
        for r in DR_TRAINED
        for p in (deep_reading_run(config, r), deep_reading_benchmark(config, r))
    ]
    if not all(os.path.exists(q) for q in _DR_PACKED):
        print(
            f"obe: the deep readings' tables are not published under {DATA}/: the deep "
            "readings' table, figure and report section are left out",
            file=sys.stderr,
        )
        DR_READINGS, DR_TRAINED = [], []
#: The readings' own run tables (published under data/ like every deep run).
DR_RUNS = [deep_reading_run(config, r) for r in DR_TRAINED]
DR_GRID_RUNS = deep_reading_grid_runs(config) if DR_READINGS else []
DR_CHOICE = [grid_choice(config, DEEP_READINGS_ENV)] if DR_READINGS and USE_GRID else []
DR_TITLE = "Does any reading make ODQN beat BDQN on Taxi?"
DR_SECTION = f"{R}/deep_readings/section.md"
DR_TABLES = [f"{F}/table_deep_readings.md", f"{F}/table_deep_readings.csv"]
DR_FIGURES = (DR_TABLES + both(f"{F}/fig_deep_readings.{{ext}}")) if DR_READINGS else []
DR_BENCHMARKS = [deep_reading_benchmark(config, r) for r in DR_TRAINED] + (
    [f"{R}/benchmarks/table_deep_readings.tsv"]
    + [f"{R}/benchmarks/fig_deep_readings/{e}.tsv" for e in ("pdf", "png")]
    if DR_READINGS
    else []
)
_DR_RE = "|".join(re.escape(r) for r in DR_TRAINED) or "^$"


use rule train_deep as train_deep_reading with:
    input:
        choice=DR_CHOICE,
    output:
        f"{R}/runs/deep_readings/{{dreading}}/block0.csv.gz",
    log:
        f"{R}/logs/train_deep_reading/{{dreading}}_block0.log",
    benchmark:
        f"{R}/benchmarks/train_deep_reading/{{dreading}}_block0.tsv"
    wildcard_constraints:
        dreading=_DR_RE,
    params:
        spec=lambda w: canonical_json(deep_reading_spec(config, w.dreading)),
        choice=lambda w, input: f"--choice {input.choice}" if USE_GRID else "",


rule table_deep_readings:
    """The readings' run tables (the grid's own for a reading that trains nothing) -> the
    readings' table, their curves and the report section."""
    input:
        runs=DR_RUNS,
        grid=DR_GRID_RUNS,
        choice=DR_CHOICE,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_readings.md",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Table",
        ),
        csv=report(
            f"{F}/table_deep_readings.csv",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Table",
        ),
        curves=f"{R}/deep_readings/curves.csv.gz",
        section=DR_SECTION,
    log:
        f"{R}/logs/table_deep_readings.log",
    benchmark:
        f"{R}/benchmarks/table_deep_readings.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        names=DR_READINGS,
        # functions: the reasons hold braces ("U{2..M}") that a plain string would expand
        readings=lambda w: shlex.quote(
            canonical_json({r: config["deep_readings"]["readings"][r] for r in DR_READINGS})
        ),
        runs=[deep_reading_run(config, r) if r in DR_TRAINED else "grid" for r in DR_READINGS],
        expect=lambda w: shlex.quote(
            canonical_json([deep_reading_spec(config, r) for r in DR_READINGS])
        ),
        choice=lambda w, input: f"--choice {input.choice}" if input.choice else "",
        grid=lambda w, input: f"--grid-runs {input.grid}" if input.grid else "",
        baseline=DEEP_READINGS_BASELINE,
        ci=STATS["ci"],
        figure=os.path.relpath(f"{F}/fig_deep_readings.png", config["report_dir"]),
    shell:
        "python -m obe deep-readings --names {params.names} --readings {params.readings} "
        "--runs {params.runs} {params.grid} --expect {params.expect} {params.choice} "
        "--baseline {params.baseline} --ci {params.ci} --csv {output.csv} --md {output.md} "
        "--curves {output.curves} --section {output.section} --figure {params.figure} "
        "> {log} 2>&1"


rule fig_deep_readings:
    """The readings' learning curves with their CI bands, one panel."""
    input:
        curves=f"{R}/deep_readings/curves.csv.gz",
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig_deep_readings.{{ext}}",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Learning curves",
        ),
    log:
        f"{R}/logs/fig_deep_readings/{{ext}}.log",
    benchmark:
        f"{R}/benchmarks/fig_deep_readings/{{ext}}.tsv"
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe plot deep_readings --curves {input.curves} --out {output} > {log} 2>&1"


# Issue 34 item 3: readings on the other deep envs (config `deep_readings.other_envs`), each at
# that env's grid pick and grid seeds, with its own table, figure and report section
# (figures/table_deep_readings_<env>.*); Taxi's above keep their paths and bytes.
DRE_ENVS = [e for e in deep_reading_envs(config) if e != DEEP_READINGS_ENV]
if DRE_ENVS and SOURCE == "published":
    # optional in published mode, per env, as Taxi's
    _DRE_LEFT = [
        e
        for e in DRE_ENVS
        if not all(
            os.path.exists(packed_path(p, R, DATA))
            for r in deep_reading_trained(config, e)
            for p in (deep_reading_run(config, r, e), deep_reading_benchmark(config, r, e))
        )
    ]
    if _DRE_LEFT:
        print(
            f"obe: the deep readings of {', '.join(_DRE_LEFT)} are not all published under "
            f"{DATA}/: their table, figure and report section are left out",
            file=sys.stderr,
        )
        DRE_ENVS = [e for e in DRE_ENVS if e not in _DRE_LEFT]
DRE_READINGS = {e: deep_readings(config, e) for e in DRE_ENVS}
DRE_TRAINED = {e: deep_reading_trained(config, e) for e in DRE_ENVS}
DRE_RUNS = [deep_reading_run(config, r, e) for e in DRE_ENVS for r in DRE_TRAINED[e]]
DRE_SECTIONS = {e: f"{R}/deep_readings_{e}/section.md" for e in DRE_ENVS}
DRE_TITLES = {e: f"Does any reading make ODQN beat BDQN on {e.capitalize()}?" for e in DRE_ENVS}
DRE_FIGURES = [
    f
    for e in DRE_ENVS
    for f in [f"{F}/table_deep_readings_{e}.md", f"{F}/table_deep_readings_{e}.csv"]
    + both(f"{F}/fig_deep_readings_{e}.{{ext}}")
]
DRE_BENCHMARKS = [
    f
    for e in DRE_ENVS
    for f in [deep_reading_benchmark(config, r, e) for r in DRE_TRAINED[e]]
    + [f"{R}/benchmarks/table_deep_readings_env/{e}.tsv"]
    + [f"{R}/benchmarks/fig_deep_readings_env/{e}_{x}.tsv" for x in ("pdf", "png")]
]
_DRE_ENV_RE = "|".join(DRE_ENVS) or "^$"
_DRE_RE = "|".join(sorted({re.escape(r) for e in DRE_ENVS for r in DRE_TRAINED[e]})) or "^$"


use rule train_deep as train_deep_reading_env with:
    input:
        choice=(lambda w: [grid_choice(config, w.renv)]) if USE_GRID else [],
    output:
        f"{R}/runs/deep_readings/{{renv}}/{{dreading}}/block0.csv.gz",
    log:
        f"{R}/logs/train_deep_reading/{{renv}}_{{dreading}}_block0.log",
    benchmark:
        f"{R}/benchmarks/train_deep_reading/{{renv}}_{{dreading}}_block0.tsv"
    wildcard_constraints:
        renv=_DRE_ENV_RE,
        dreading=_DRE_RE,
    params:
        spec=lambda w: canonical_json(deep_reading_spec(config, w.dreading, w.renv)),
        choice=lambda w, input: f"--choice {input.choice}" if USE_GRID else "",


rule table_deep_readings_env:
    """Another env's readings (issue 34 item 3) -> their table, curves and report section, as
    Taxi's."""
    input:
        runs=lambda w: [deep_reading_run(config, r, w.renv) for r in DRE_TRAINED[w.renv]],
        grid=lambda w: deep_reading_grid_runs(config, w.renv),
        choice=(lambda w: [grid_choice(config, w.renv)]) if USE_GRID else [],
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_deep_readings_{{renv}}.md",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Table",
        ),
        csv=report(
            f"{F}/table_deep_readings_{{renv}}.csv",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Table",
        ),
        curves=f"{R}/deep_readings_{{renv}}/curves.csv.gz",
        section=f"{R}/deep_readings_{{renv}}/section.md",
    log:
        f"{R}/logs/table_deep_readings_env/{{renv}}.log",
    benchmark:
        f"{R}/benchmarks/table_deep_readings_env/{{renv}}.tsv"
    wildcard_constraints:
        renv=_DRE_ENV_RE,
    conda:
        "../../envs/obe.yaml"
    params:
        names=lambda w: DRE_READINGS[w.renv],
        readings=lambda w: shlex.quote(
            canonical_json(
                {r: config["deep_readings"]["readings"][r] for r in DRE_READINGS[w.renv]}
            )
        ),
        runs=lambda w: [
            deep_reading_run(config, r, w.renv) if r in DRE_TRAINED[w.renv] else "grid"
            for r in DRE_READINGS[w.renv]
        ],
        expect=lambda w: shlex.quote(
            canonical_json([deep_reading_spec(config, r, w.renv) for r in DRE_READINGS[w.renv]])
        ),
        choice=lambda w, input: f"--choice {input.choice}" if input.choice else "",
        grid=lambda w, input: f"--grid-runs {input.grid}" if input.grid else "",
        baseline=DEEP_READINGS_BASELINE,
        ci=STATS["ci"],
        figure=lambda w: os.path.relpath(
            f"{F}/fig_deep_readings_{w.renv}.png", config["report_dir"]
        ),
        table_name=lambda w: f"figures/table_deep_readings_{w.renv}.md",
    shell:
        "python -m obe deep-readings --names {params.names} --readings {params.readings} "
        "--runs {params.runs} {params.grid} --expect {params.expect} {params.choice} "
        "--baseline {params.baseline} --ci {params.ci} --csv {output.csv} --md {output.md} "
        "--curves {output.curves} --section {output.section} --figure {params.figure} "
        "--table-name {params.table_name} > {log} 2>&1"


rule fig_deep_readings_env:
    """Another env's readings' learning curves, as Taxi's."""
    input:
        curves=f"{R}/deep_readings_{{renv}}/curves.csv.gz",
        info=RUN_INFO,
    output:
        report(
            f"{F}/fig_deep_readings_{{renv}}.{{ext}}",
            caption="../report/deep_readings.rst",
            category="Deep readings",
            subcategory="Learning curves",
        ),
    log:
        f"{R}/logs/fig_deep_readings_env/{{renv}}_{{ext}}.log",
    benchmark:
        f"{R}/benchmarks/fig_deep_readings_env/{{renv}}_{{ext}}.tsv"
    wildcard_constraints:
        renv=_DRE_ENV_RE,
        ext="pdf|png",
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe plot deep_readings --curves {input.curves} --env {wildcards.renv} "
        "--out {output} > {log} 2>&1"
