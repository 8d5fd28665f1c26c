"""``python -m obe train``: one training job (a run spec) -> its checked run table."""
from __future__ import annotations

import json
import sys
import time

from obe.cli.common import _int_at_least, _positive_int, _threads, _with_choice


def cmd_train(args) -> None:
    from obe import results
    from obe.errors import InputError, NumericalError
    from obe.results.contract import check_run_table
    from obe.results.inputs import check_writable, parse_json_arg
    from obe.training.specs import validate_spec

    _threads(args.threads)
    spec = parse_json_arg(args.spec, "--spec")
    if isinstance(spec, dict):
        spec = _with_choice(spec, args.choice)  # the table records the setting that ran
    validate_spec(spec)
    check_writable(args.out, "--out")
    t0 = time.perf_counter()
    if spec["kind"] == "tabular":
        from obe.training.tabular import train_tabular

        df = train_tabular(spec, progress=True)
    else:
        from obe.algorithms.deep import checkpoint as ckpt
        from obe.training.deep import train_deep_block

        ckpt_path = ckpt.path_for(args.out) if args.checkpoint_every > 0 else None
        try:
            df = train_deep_block(spec["env"], spec["algo"], spec["hyper"], spec["seeds"],
                                  progress=True, threads=args.threads, device=spec["device"],
                                  model=spec["model"], checkpoint=ckpt_path,
                                  checkpoint_every=args.checkpoint_every)
        except ckpt.CheckpointMismatch as err:
            raise InputError(str(err)) from None
        cfg = json.loads(df.config.iloc[0])
        df["config"] = results.canonical_json({**cfg, "spec": spec})
    try:  # never write a table that breaks the contract (e.g. a NaN evaluation return)
        check_run_table(df, args.out, spec)
    except InputError as err:
        raise NumericalError(f"{args.out}: not written: {err.problem}") from None
    results.write_table(df, args.out)
    if spec["kind"] == "deep":  # issue 22: the table is written, its checkpoint has served
        from obe.algorithms.deep import checkpoint as ckpt

        ckpt.remove(ckpt.path_for(args.out))
    print(f"wrote {args.out}: {len(df)} rows, {len(spec['seeds'])} seeds, "
          f"{time.perf_counter() - t0:.1f}s", file=sys.stderr)


def cmd_taxi_trace(args) -> None:
    """Trace the Taxi runs (obe.training.taxi_trace), then the table and the report section."""
    from obe.analysis.taxi_mechanism import mechanism_table, section_markdown, table_markdown
    from obe.errors import InputError
    from obe.results import atomic_write_text, write_table
    from obe.results.inputs import parse_json_arg
    from obe.training.taxi_trace import run_jobs, snapshot_every
    from obe.workflow.config import load_config
    from obe.workflow.dag import trace_jobs

    if args.config:
        jobs = [(label, spec) for label, spec, _ in trace_jobs(load_config(*args.config))]
    else:
        jobs = parse_json_arg(args.jobs, "--jobs", list)
        if not all(isinstance(j, list) and len(j) == 2 and isinstance(j[0], str)
                   and isinstance(j[1], dict) for j in jobs):
            raise InputError("--jobs: needs a JSON list of [label, run spec] pairs")
        jobs = [tuple(j) for j in jobs]
    from obe.training.specs import validate_spec

    for i, (_, spec) in enumerate(jobs):  # each a tabular run spec, checked as `train` does
        validate_spec(spec, f"--jobs[{i}]")
        if spec["kind"] != "tabular":
            raise InputError(f"--jobs[{i}]: a traced run is a tabular run spec, got kind "
                             f"{spec['kind']!r}")
    if not jobs:
        raise InputError("--jobs: no traced run (the config selects none of the traced readings)")
    if args.runs and len(args.runs) != len(jobs):
        raise InputError(f"--runs: {len(args.runs)} tables for {len(jobs)} traced jobs")
    seeds_df = run_jobs(jobs, args.runs)
    if args.seeds_csv:
        write_table(seeds_df, args.seeds_csv)
    n_steps = int(jobs[0][1]["steps"])
    early = snapshot_every(n_steps)
    table = mechanism_table(seeds_df, early)
    atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.6g",
                                             lineterminator="\n"))
    atomic_write_text(args.md, table_markdown(table, seeds_df.seed.nunique(), n_steps))
    atomic_write_text(args.section, section_markdown(table, n_steps, early))


def add_subcommands(sub) -> None:
    """Register ``train`` and ``taxi-trace`` on the ``python -m obe`` parser ``sub``."""
    t = sub.add_parser("train", help="run one training job (a run spec) and write its table")
    t.add_argument("--spec", required=True, help="run spec as JSON (see obe.workflow.config)")
    t.add_argument("--out", required=True, help="output .csv.gz")
    t.add_argument("--threads", type=_positive_int, required=True)
    t.add_argument("--choice", help="deep final runs: the grid rule's choice file (JSON)")
    t.add_argument("--checkpoint-every", type=_int_at_least(0), default=0,
                   help="deep runs: save the job's state to <out>.ckpt every this many steps "
                        "(0: never; config deep.checkpoint_every); a rerun resumes from it")
    t.set_defaults(func=cmd_train)

    x = sub.add_parser("taxi-trace", help="retrace the Taxi runs with counters -> the mechanism "
                                          "table and report section (issue 23)")
    src = x.add_mutually_exclusive_group(required=True)
    src.add_argument("--config", nargs="+", help="config file(s), overlays last: trace the runs "
                                                 "this config gives (obe.workflow.dag.trace_jobs)")
    src.add_argument("--jobs", help="JSON list of [label, run spec] (the Snakemake rule)")
    x.add_argument("--runs", nargs="*", default=[],
                   help="the run table of each job, same order (checked bit for bit)")
    x.add_argument("--seeds-csv", help="also write the per-seed trace table (csv or csv.gz)")
    x.add_argument("--csv", required=True)
    x.add_argument("--md", required=True)
    x.add_argument("--section", required=True)
    x.set_defaults(func=cmd_taxi_trace)
