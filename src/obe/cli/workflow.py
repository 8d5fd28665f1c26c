"""``python -m obe progress|plan|slurm-resources``: where a run stands, what a planned run
costs, and the cluster limits from the committed benchmark files (obe.workflow.progress,
obe.workflow.resources)."""
from __future__ import annotations

from pathlib import Path


def cmd_progress(args) -> None:
    from obe.errors import InputError
    from obe.workflow.progress import running

    if not args.results.is_dir():
        raise InputError(f"--results {args.results}: no such results folder (the run's "
                         "output_root)")
    jobs = running(args.results, args.since)
    if not jobs:
        print(f"no running job under {args.results}: no log there drew a progress bar in the "
              f"last {args.since:.0f} s")
    for log, line in jobs:
        print(f"{log}: {line}")


def cmd_plan(args) -> None:
    from obe.workflow.progress import plan

    print(plan(args.snakemake_args))


def cmd_slurm_resources(args) -> None:
    from obe.errors import InputError
    from obe.results import atomic_write_text
    from obe.results.inputs import check_writable
    from obe.workflow.resources import doc_table, measure, profile_block, splice

    measured = measure(args.benchmarks)
    if not measured:
        raise InputError(f"--benchmarks {args.benchmarks}: no benchmark files (.tsv) there")
    block, table = profile_block(measured), doc_table(measured)
    if not args.write:
        print("\n".join(block + [""] + table))
        return
    for path, new in ((args.profile, block), (args.doc, table)):
        check_writable(path, str(path))
        atomic_write_text(path, splice(path.read_text(), new, path))
        print(f"wrote {path}")


def add_subcommands(sub) -> None:
    """Register ``progress``, ``plan`` and ``slurm-resources`` on the ``python -m obe`` parser."""
    from obe.cli.common import _nonneg_float
    from obe.workflow.resources import ROOT

    p = sub.add_parser("progress", help="every running job's latest progress line (its log's "
                                        "tqdm bar: rate and ETA)")
    p.add_argument("--results", type=Path, default=ROOT / "results",
                   help="the run's output_root (default results)")
    p.add_argument("--since", type=_nonneg_float, default=600,
                   help="a log written in the last this many seconds counts (default 600)")
    p.set_defaults(func=cmd_progress)

    q = sub.add_parser("plan", help="the jobs a snakemake command would run and their estimated "
                                    "CPU time (from data/benchmarks/)")
    q.add_argument("snakemake_args", nargs="*", metavar="SNAKEMAKE_ARG",
                   help="targets and options as for snakemake (e.g. figures --configfile "
                        "config/smoke.yaml); put them after --")
    q.set_defaults(func=cmd_plan)

    r = sub.add_parser("slurm-resources", help="profiles/slurm's runtime and mem_mb from the "
                                               "committed benchmark files (1.5x the largest)")
    r.add_argument("--write", action="store_true",
                   help="rewrite the blocks in profiles/slurm/config.yaml and docs/cluster.md")
    r.add_argument("--benchmarks", type=Path, default=ROOT / "data" / "benchmarks")
    r.add_argument("--profile", type=Path, default=ROOT / "profiles" / "slurm" / "config.yaml")
    r.add_argument("--doc", type=Path, default=ROOT / "docs" / "cluster.md")
    r.set_defaults(func=cmd_slurm_resources)
