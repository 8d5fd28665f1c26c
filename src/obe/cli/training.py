"""``python -m obe train``: one training job (a run spec) -> its checked run table."""
from __future__ import annotations

import json
import sys
import time

from obe.cli.common import _positive_int, _threads, _with_choice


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
        from obe.training.deep import train_deep_block

        df = train_deep_block(spec["env"], spec["algo"], spec["hyper"], spec["seeds"],
                              progress=True, threads=args.threads, device=spec["device"],
                              model=spec["model"])
        cfg = json.loads(df.config.iloc[0])
        df["config"] = results.canonical_json({**cfg, "spec": spec})
    try:  # never write a table that breaks the contract (e.g. a NaN evaluation return)
        check_run_table(df, args.out, spec)
    except InputError as err:
        raise NumericalError(f"{args.out}: not written: {err.problem}") from None
    results.write_table(df, args.out)
    print(f"wrote {args.out}: {len(df)} rows, {len(spec['seeds'])} seeds, "
          f"{time.perf_counter() - t0:.1f}s", file=sys.stderr)


def add_subcommands(sub) -> None:
    """Register ``train`` on the ``python -m obe`` parser ``sub``."""
    t = sub.add_parser("train", help="run one training job (a run spec) and write its table")
    t.add_argument("--spec", required=True, help="run spec as JSON (see obe.workflow.config)")
    t.add_argument("--out", required=True, help="output .csv.gz")
    t.add_argument("--threads", type=_positive_int, required=True)
    t.add_argument("--choice", help="deep final runs: the grid rule's choice file (JSON)")
    t.set_defaults(func=cmd_train)
