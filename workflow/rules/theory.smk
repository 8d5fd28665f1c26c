# Theory checks of Sec. II (issue 5): eq. 12, bonus vs visits, eq. 8, the OBE operator and the
# eqs. 9-11 identity. Included from the Snakefile (after R, F, TAB_ENVS, RUN_INFO are defined and
# before `rule figures`, whose input should add THEORY_FIGURES):
#
#   include: "workflow/rules/theory.smk"
#
# Needs the `theory:` block of config/theory_fragment.yaml in the config. Every check is cheap
# (< 30 s on one core); data rules write results/theory/*, table and figure rules only read them.
from obe.workflow.dag import both  # noqa: E402
from obe.theory.specs import theory_spec  # noqa: E402

TH = config["theory"]
TH_TRACE = TH["oql_trace"]
TH_FLOORS = (
    f"--orders {' '.join(str(n) for n in TH_TRACE['orders'])} "
    f"--spread-floor {TH_TRACE['spread_floor']} "
    f"--standardized-floor {TH_TRACE['standardized_floor']}"
)
TH_UPDATES = expand(f"{R}/theory/oql_trace/{{env}}_updates.csv.gz", env=TAB_ENVS)
TH_CELLS = expand(f"{R}/theory/oql_trace/{{env}}_cells.csv.gz", env=TAB_ENVS)
TH_IDENTITY = expand(f"{R}/theory/oql_trace/{{env}}_identity.csv.gz", env=TAB_ENVS)

THEORY_FIGURES = (
    both(f"{F}/moment_scaling.{{ext}}")
    + both(f"{F}/bonus_vs_visits.{{ext}}")
    + both(f"{F}/bonus_taylor.{{ext}}")
    + [
        f"{F}/{name}.{ext}"
        for name in (
            "table_moment_scaling",
            "table_bonus_visits",
            "table_bonus_taylor",
            "table_obe_operator",
        )
        for ext in ("md", "csv")
    ]
)


THEORY_BENCHMARKS = expand(f"{R}/benchmarks/theory/trace_{{env}}.tsv", env=TAB_ENVS) + [
    f"{R}/benchmarks/theory/{n}.tsv" for n in ("moment_table", "taylor", "obe_operator")
]


rule theory:
    """Every theory check (figures and tables)."""
    input:
        THEORY_FIGURES,


rule theory_trace:
    """Instrumented OQL on one tabular env, every alpha schedule: per-update moments, U, identity."""
    output:
        updates=f"{R}/theory/oql_trace/{{env}}_updates.csv.gz",
        cells=f"{R}/theory/oql_trace/{{env}}_cells.csv.gz",
        identity=f"{R}/theory/oql_trace/{{env}}_identity.csv.gz",
    log:
        f"{R}/logs/theory/trace_{{env}}.log",
    benchmark:
        f"{R}/benchmarks/theory/trace_{{env}}.tsv"
    conda:
        "../../envs/obe.yaml"
    threads: 1
    params:
        spec=lambda w: canonical_json(theory_spec(config, "oql_trace", w.env)),
    shell:
        "python -m obe theory trace --spec '{params.spec}' --updates {output.updates} "
        "--cells {output.cells} --identity {output.identity} > {log} 2>&1"


rule theory_moment_table:
    """Eq. 12: max relative error of M_n(after) = (1 - alpha)^n M_n(before), n = 2, 3, 4."""
    input:
        data=TH_UPDATES,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_moment_scaling.md",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 12 moment scaling",
        ),
        csv=report(
            f"{F}/table_moment_scaling.csv",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 12 moment scaling",
        ),
    log:
        f"{R}/logs/theory/moment_table.log",
    benchmark:
        f"{R}/benchmarks/theory/moment_table.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        floors=TH_FLOORS,
        tol=TH_TRACE["rel_tol"],
    shell:
        "python -m obe theory moment-table --updates {input.data} {params.floors} "
        "--rel-tol {params.tol} --csv {output.csv} --md {output.md} > {log} 2>&1"


rule theory_moment_figure:
    """Eq. 12: measured vs predicted scaling factor of the central moments."""
    input:
        data=TH_UPDATES,
        info=RUN_INFO,
    output:
        report(
            f"{F}/moment_scaling.{{ext}}",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 12 moment scaling",
        ),
    log:
        f"{R}/logs/theory/moment_figure_{{ext}}.log",
    conda:
        "../../envs/obe.yaml"
    params:
        floors=TH_FLOORS,
    shell:
        "python -m obe theory moment-figure --updates {input.data} {params.floors} "
        "--out {output} > {log} 2>&1"


rule theory_visits_table:
    """Bonus vs visits: prod (1 - alpha_i)^2 law of M_2 and U(s, a) against n(s, a)."""
    input:
        updates=TH_UPDATES,
        cells=TH_CELLS,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_bonus_visits.md",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Bonus vs visits",
        ),
        csv=report(
            f"{F}/table_bonus_visits.csv",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Bonus vs visits",
        ),
    log:
        f"{R}/logs/theory/visits_table.log",
    conda:
        "../../envs/obe.yaml"
    params:
        floor=TH_TRACE["spread_floor"],
        tol=TH_TRACE["rel_tol"],
    shell:
        "python -m obe theory visits-table --updates {input.updates} --cells {input.cells} "
        "--spread-floor {params.floor} --rel-tol {params.tol} --csv {output.csv} --md {output.md} "
        "> {log} 2>&1"


rule theory_visits_figure:
    """Bonus vs visits figure."""
    input:
        updates=TH_UPDATES,
        cells=TH_CELLS,
        info=RUN_INFO,
    output:
        report(
            f"{F}/bonus_vs_visits.{{ext}}",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Bonus vs visits",
        ),
    log:
        f"{R}/logs/theory/visits_figure_{{ext}}.log",
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe theory visits-figure --updates {input.updates} --cells {input.cells} "
        "--out {output} > {log} 2>&1"


rule theory_taylor_data:
    """Eq. 8: U on random ensembles over a grid of eta and gamma."""
    output:
        f"{R}/theory/bonus_taylor.csv.gz",
    log:
        f"{R}/logs/theory/taylor.log",
    benchmark:
        f"{R}/benchmarks/theory/taylor.tsv"
    conda:
        "../../envs/obe.yaml"
    params:
        spec=canonical_json(theory_spec(config, "bonus_taylor")),
    shell:
        "python -m obe theory taylor --spec '{params.spec}' --data {output} > {log} 2>&1"


rule theory_taylor_table:
    """Eq. 8: fitted leading coefficient (1/2, not the printed 1/gamma)."""
    input:
        data=f"{R}/theory/bonus_taylor.csv.gz",
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_bonus_taylor.md",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 8 expansion",
        ),
        csv=report(
            f"{F}/table_bonus_taylor.csv",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 8 expansion",
        ),
    log:
        f"{R}/logs/theory/taylor_table.log",
    conda:
        "../../envs/obe.yaml"
    params:
        fit=TH["bonus_taylor"]["eta_fit_max"],
    shell:
        "python -m obe theory taylor-table --data {input.data} --eta-fit-max {params.fit} "
        "--csv {output.csv} --md {output.md} > {log} 2>&1"


rule theory_taylor_figure:
    """Eq. 8 figure."""
    input:
        data=f"{R}/theory/bonus_taylor.csv.gz",
        info=RUN_INFO,
    output:
        report(
            f"{F}/bonus_taylor.{{ext}}",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="Eq. 8 expansion",
        ),
    log:
        f"{R}/logs/theory/taylor_figure_{{ext}}.log",
    conda:
        "../../envs/obe.yaml"
    params:
        fit=TH["bonus_taylor"]["eta_fit_max"],
    shell:
        "python -m obe theory taylor-figure --data {input.data} --eta-fit-max {params.fit} "
        "--out {output} > {log} 2>&1"


rule theory_obe_operator:
    """OBE operator: contraction ratios, OVI fixed point vs VI, and the eqs. 9-11 identity."""
    input:
        updates=TH_UPDATES,
        identity=TH_IDENTITY,
        info=RUN_INFO,
    output:
        md=report(
            f"{F}/table_obe_operator.md",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="OBE operator",
        ),
        csv=report(
            f"{F}/table_obe_operator.csv",
            caption="../report/theory.rst",
            category="Theory",
            subcategory="OBE operator",
        ),
    log:
        f"{R}/logs/theory/obe_operator.log",
    benchmark:
        f"{R}/benchmarks/theory/obe_operator.tsv"
    conda:
        "../../envs/obe.yaml"
    threads: 1
    params:
        spec=canonical_json(theory_spec(config, "obe_operator")),
    shell:
        "python -m obe theory obe-operator --spec '{params.spec}' --updates {input.updates} "
        "--identity {input.identity} --csv {output.csv} --md {output.md} > {log} 2>&1"
