"""The report's resources table (issue 37: out of obe.report, which re-exports it): each claim
group of the report -> the snakemake target that checks it -> the CPU time, wall time and peak
memory of its rules' jobs, read from their Snakemake benchmark files, with the machine each job
ran on."""
from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from obe.results.published import cpu_label, read_machines


#: Claim groups of the report -> the snakemake target that checks them -> the rules whose
#: ``benchmark:`` files (``results/benchmarks/<rule>/...``) make up its cost [-> a predicate on
#: the job name: a row for part of a rule's jobs].
CLAIM_TARGETS = (
    ("Fig. 1 (entropic map)", "figures/fig1_entropic_map.pdf", ("fig1_entropic_map",)),
    ("Tabular claims (Fig. 3 tabular panels, summary table)", "figures/table_tabular_summary.md",
     ("train_tabular", "aggregate_tabular", "table_tabular_summary", "fig3_returns",
      "fig3_time_to_max", "table_tabular_escape")),
    ("Deep claims (grid search, Fig. 3 deep panels, deep summary)",
     "figures/table_deep_summary.md", ("train_deep_grid", "train_deep", "aggregate_deep")),
    ("Theory claims (eqs. 8, 12, bonus vs visits, OBE operator, eqs. 9-11)", "theory",
     ("theory",)),
    ("Sensitivity of the tabular verdicts (readings; the baseline is the main runs)",
     "figures/table_sensitivity.md",
     ("train_sensitivity", "summary_sensitivity", "table_sensitivity", "fig_sensitivity")),
    ("Why optimism fails on Taxi: the tabular mechanism trace (issue 23; the runs are the "
     "main and sensitivity runs)", "figures/table_taxi_mechanism.md", ("taxi_mechanism",)),
    ("Deep readings on Taxi (issue 23; the baseline is the grid's own run)",
     "figures/table_deep_readings.md",
     ("train_deep_reading", "table_deep_readings", "fig_deep_readings"),
     lambda job: not job.startswith("acrobot_")),
    ("Deep readings on Acrobot (issue 34 item 3; the baseline is the grid's own run)",
     "figures/table_deep_readings_acrobot.md",
     ("train_deep_reading", "table_deep_readings_env", "fig_deep_readings_env"),
     lambda job: job.startswith("acrobot")),
    ("ODQN at every BDQN grid point (issue 34; the comparison is the grid's own BDQN runs)",
     "figures/table_deep_width.md", ("train_deep_width", "table_deep_width", "fig_deep_width")),
    ("Final blocks rerun on the machine at hand (issue 34 item 2(b); compared bit for bit with "
     "the committed blocks)", "figures/table_deep_homogeneity.md", ("train_deep_rerun",)),
    ("Beyond the paper: time to the far reward against chain length (N = 50 runs are the "
     "tabular claims' own)", "figures/table_chain_scaling.md",
     ("train_scaling", "scaling_scores", "table_chain_scaling", "fig_chain_scaling",
      "section_scaling", "train_scaling_gamma", "table_chain_scaling_gamma")),
    ("of which the training at N > 100 (issue 24)",
     "figures/table_chain_scaling.md", ("train_scaling",), lambda job: _chain_n(job) > 100),
    ("of which the discount check (issue 24, `scaling.gamma_check`)",
     "figures/table_chain_scaling_gamma.md", ("train_scaling_gamma", "table_chain_scaling_gamma")),
    ("Beyond the paper: OBE against the explicit count bonus (issue 36; tuning, finals, chain "
     "scaling; OQL's eta = 10 runs are the tabular claims' own)", "figures/table_count_bonus.md",
     ("train_count_bonus_tune", "train_count_bonus", "train_count_bonus_scaling",
      "table_count_bonus", "fig_count_bonus")),
    ("of which the tuning (`count_bonus.tune`, on the tuning seeds)",
     "figures/table_count_bonus.md", ("train_count_bonus_tune",)),
)


def _chain_n(job: str) -> int:
    """N of a chain-scaling training job's benchmark name ``chain<N>_<algo>_block<b>``."""
    m = re.match(r"chain(\d+)_", job)
    return int(m.group(1)) if m else -1


def _bench_rows(bench_files) -> list[tuple[str, str, float, float, float]]:
    """(rule, job, CPU s, wall s, peak RSS MB) of every benchmark file ``.../<rule>/<job>.tsv``.

    CPU s is Snakemake's ``cpu_time`` (user + system of the job's processes): for the
    one-thread jobs of this DAG it is the time the job needs on an idle core, whatever else
    shared the machine; the wall time ``s`` grows with the machine's load."""
    rows = []
    for f in sorted(map(Path, bench_files)):
        b = pd.read_csv(f, sep="\t")
        rule = f.stem if f.parent.name == "benchmarks" else f.parent.name  # top-level: <rule>.tsv
        rows.append((rule, f.stem, float(b.cpu_time.iloc[0]), float(b.s.iloc[0]),
                     float(b.max_rss.iloc[0])))
    return rows


def _machine_label(m: dict | None) -> str:
    if not m:
        return "not recorded"
    # a run_info.json written before the numba target was recorded (2026-12-22) has none
    return f"{cpu_label(m)}, numba {m.get('numba_target', 'target not recorded')}"


def job_machines(bench_files, published: dict | None, here: dict | None,
                 published_root=None) -> list[str]:
    """The machine each benchmark file's job ran on, as a label: a training job whose file
    ``data/machines.json`` (``published``) records by its path from ``benchmarks/`` on, that
    record (``None`` there: not recorded); any other job ran here (``here``: this results
    tree's ``run_info.json``, the machine the tree was started on: a tree does not record
    where each of its own jobs ran). ``published_root`` (data/, beside machines.json): the
    record holds only for a file with its published copy's bytes there (a published job, or
    one restored from data/; a job retrained here has its own timings, so other bytes)."""
    labels = []
    for f in sorted(map(Path, bench_files)):
        parts = f.parts
        key = "/".join(parts[parts.index("benchmarks"):]) if "benchmarks" in parts else f.name
        theirs = bool(published) and key in published
        if theirs and published_root is not None:
            copy = Path(published_root) / key
            theirs = copy.is_file() and copy.read_bytes() == f.read_bytes()
        labels.append(_machine_label(published[key] if theirs else here))
    return labels


def _machines_lines(rows, labels) -> list[str]:
    by: dict[str, list[float]] = {}
    for r, label in zip(rows, labels):
        by.setdefault(label, []).append(r[2])
    lines = ["", "Machines the jobs ran on (a job's CPU seconds depend on its machine): "
             "`data/machines.json` says where each published job ran, for the benchmark "
             "files that are the published ones byte for byte; every other job is labelled "
             "with this results tree's `run_info.json`, the machine the tree was started on "
             "(a tree does not record where each of its own jobs ran):", ""]
    lines += [f"- {label}: {len(c)} jobs, {sum(c):.0f} CPU s"
              for label, c in sorted(by.items(), key=lambda kv: -sum(kv[1]))]
    return lines


def resources_table(bench_files, cores: int = 2, machines: list[str] | None = None) -> str:
    """Claims -> command -> resources (ACM artifact-evaluation style), from benchmark files.

    Per claim group: the target that checks it, its jobs, the sum of their CPU times (each
    job runs on one core), the longest job's, the wall time it needs on ``cores`` idle cores
    at best, ``max(sum / cores, longest)`` (a lower bound: Snakemake may not pack perfectly),
    the measured wall times' sum (inflated by whatever else ran on the machine) and the
    peak memory. ``machines``: each job's machine (:func:`job_machines`, in the order of the
    sorted files), summed per machine and shown per job where they differ.
    """
    rows = _bench_rows(bench_files)
    if not rows:
        return "_no benchmark files_\n"

    def row(title, target, group):
        total, longest = sum(r[2] for r in group), max(r[2] for r in group)
        wall = sum(r[3] for r in group)
        return (f"| {title} | `{target}` | {len(group)} | {total:.0f} | {longest:.0f} | "
                f"{max(total / cores, longest):.0f} | {wall:.0f} | "
                f"{max(r[4] for r in group):.0f} |")

    lines = [f"| claims | command (`snakemake --cores {cores} ...`) | jobs | CPU s (sum) | "
             f"longest job, CPU s | wall on {cores} idle cores, s (>=) | measured wall s (sum) "
             "| peak RSS MB |",
             "|---|---|---|---|---|---|---|---|"]
    for title, target, rules, *only in CLAIM_TARGETS:
        group = [r for r in rows if r[0] in rules and (not only or only[0](r[1]))]
        if group:
            lines.append(row(title, target, group))
    lines.append(row("**everything**", "figures", rows))
    if machines:
        lines += _machines_lines(rows, machines)
    # one machine for every job: the summary line says it, the per-job column would repeat it
    column = bool(machines) and len(set(machines)) > 1
    made = machines if column else [None] * len(rows)
    lines += ["", "Per job:", "",
              "| rule | job | CPU s | wall s | peak RSS MB |" + (" machine |" if column else ""),
              "|---|---|---|---|---|" + ("---|" if column else "")]
    lines += [f"| {r} | {j} | {c:.1f} | {w:.1f} | {m:.0f} |" + (f" {on} |" if on else "")
              for (r, j, c, w, m), on in zip(rows, made)]
    return "\n".join(lines) + "\n"


def _machines_for(bench_files, run_info, machines) -> list[str] | None:
    import json

    if run_info is None and machines is None:
        return None
    here = json.loads(Path(run_info).read_text()) if run_info else None
    published = read_machines(machines) if machines else None
    # the published copies lie beside machines.json (data/benchmarks/...)
    root = Path(machines).parent if machines else None
    return job_machines(bench_files, published, here, published_root=root)
