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
from obe.workflow.specs import deep_reading_spec, deep_readings  # noqa: E402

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
