"""Command line: ``python -m obe train|aggregate|table|plot ...`` (called by the Snakefile)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time


def _threads(n: int) -> None:
    """Make numba, torch and BLAS use exactly ``n`` threads (Snakemake's ``threads``)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = str(n)
    import numba

    numba.set_num_threads(n)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)


def cmd_train(args) -> None:
    from . import results

    _threads(args.threads)
    spec = json.loads(args.spec)
    t0 = time.perf_counter()
    if spec.get("kind") == "tabular":
        from .train import train_tabular

        df = train_tabular(spec, progress=True)
    elif spec.get("kind") == "deep":
        from .train_deep import train_deep_block

        hyper = spec["hyper"]
        if args.choice:
            from .grid import merge_choice

            with open(args.choice) as fh:
                hyper = merge_choice(hyper, json.load(fh), spec["algo"])
            spec = dict(spec, hyper=hyper)  # the table records the setting that ran
        df = train_deep_block(spec["env"], spec["algo"], hyper, spec["seeds"], progress=True,
                              threads=args.threads, device=spec["device"],
                              model=spec["model"])
        cfg = json.loads(df.config.iloc[0])
        df["config"] = results.canonical_json({**cfg, "spec": spec})
    else:
        raise SystemExit(f"train: spec has unknown kind {spec.get('kind')!r}")
    results.write_table(df, args.out)
    print(f"wrote {args.out}: {len(df)} rows, {len(spec['seeds'])} seeds, "
          f"{time.perf_counter() - t0:.1f}s", file=sys.stderr)


def cmd_aggregate(args) -> None:
    from . import aggregate, results

    runs = results.read_tables(args.runs)
    if args.env_label:
        runs["env"] = args.env_label
    results.write_table(aggregate.curves(runs, args.ci), args.curves)
    results.write_table(aggregate.per_seed_scores(runs), args.scores)


def cmd_grid(args) -> None:
    from . import grid, results

    scores = grid.score_grid(results.read_tables(args.runs), args.ci)
    if not grid.is_finite_scores(scores):
        raise SystemExit(f"grid: non-finite scores\n{scores}")
    results.write_table(scores, args.scores)
    results.atomic_write_text(args.choice, results.canonical_json(grid.choose(scores)) + "\n")


def cmd_grid_table(args) -> None:
    import pandas as pd

    from . import grid, results

    per_env = [pd.read_csv(p) for p in args.scores]
    scores = pd.concat(per_env, ignore_index=True)
    choices = {}
    for env_scores, c_path in zip(per_env, args.choices):
        with open(c_path) as fh:
            choices[env_scores.env.iloc[0]] = json.load(fh)
    results.write_table(scores, args.csv)
    results.atomic_write_text(args.md, grid.grid_markdown(scores, choices, args.ci))


def cmd_table(args) -> None:
    import pandas as pd

    from . import aggregate, results

    scores = pd.concat([pd.read_csv(p) for p in args.scores], ignore_index=True)
    df = aggregate.summary_table(scores, args.half, args.ci, args.reps, args.seed)
    results.write_table(df, args.csv)
    results.atomic_write_text(args.md, aggregate.summary_markdown(df, args.half, args.ci, args.reps))


def cmd_table_join(args) -> None:
    import pandas as pd

    from . import aggregate, results

    df = aggregate.joined_summary({"tabular": pd.read_csv(args.tabular),
                                   "deep": pd.read_csv(args.deep)})
    results.write_table(df, args.csv)
    results.atomic_write_text(args.md, aggregate.summary_markdown(df, aggregate.BOTH, args.ci,
                                                                  args.reps))


def cmd_plot(args) -> None:
    import pandas as pd

    from . import plots

    if args.kind == "entropic_map":
        plots.figure_entropic_map(args.out)
    elif args.kind == "returns":
        plots.figure_returns(pd.read_csv(args.curves[0]), args.env, args.out)
    elif args.kind == "time_to_max":
        plots.figure_time_to_max(pd.read_csv(args.scores[0]), args.env, args.out)
    elif args.kind == "fig3":
        envs = args.envs
        plots.figure_fig3({e: pd.read_csv(c) for e, c in zip(envs, args.curves)},
                          {e: pd.read_csv(s) for e, s in zip(envs, args.scores)}, envs, args.out)
    else:
        raise SystemExit(f"plot: unknown kind {args.kind!r}")


def cmd_report(args) -> None:
    from . import report

    report.build(args.out, tabular_csv=args.tabular_csv, tabular_md=args.tabular_md,
                 config_path=args.config, deviations=args.deviations,
                 figures_dir=args.figures_dir, bench_files=args.benchmarks,
                 extra_sections=[tuple(s.split("=", 1)) for s in args.section],
                 figure_paths=args.figures,
                 theory=dict(zip(("moments", "visits", "taylor", "operator"), args.theory))
                 if args.theory else None,
                 deep_csv=args.deep_csv, deep_md=args.deep_md, grid_md=args.grid_md)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m obe", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)

    t = sub.add_parser("train", help="run one training job (a run spec) and write its table")
    t.add_argument("--spec", required=True, help="run spec as JSON (see obe.config)")
    t.add_argument("--out", required=True, help="output .csv.gz")
    t.add_argument("--threads", type=int, required=True)
    t.add_argument("--choice", help="deep final runs: the grid rule's choice file (JSON)")
    t.set_defaults(func=cmd_train)

    a = sub.add_parser("aggregate", help="run tables of one env -> curves + per-seed scores")
    a.add_argument("--runs", nargs="+", required=True)
    a.add_argument("--curves", required=True)
    a.add_argument("--scores", required=True)
    a.add_argument("--ci", type=float, required=True)
    a.add_argument("--env-label", help="name of the env in the summaries (e.g. taxi_deep)")
    a.set_defaults(func=cmd_aggregate)

    g = sub.add_parser("grid", help="grid-search tables -> scores, choice file, grid table")
    g.add_argument("--runs", nargs="+", required=True)
    g.add_argument("--ci", type=float, required=True)
    g.add_argument("--scores", required=True, help="output .csv.gz of per-point scores")
    g.add_argument("--choice", required=True, help="output JSON {algo: {hidden, bootstrap}}")
    g.set_defaults(func=cmd_grid)

    gt = sub.add_parser("grid-table", help="per-env grid scores + choices -> grid table")
    gt.add_argument("--scores", nargs="+", required=True)
    gt.add_argument("--choices", nargs="+", required=True)
    gt.add_argument("--ci", type=float, required=True)
    gt.add_argument("--csv", required=True)
    gt.add_argument("--md", required=True)
    gt.set_defaults(func=cmd_grid_table)

    tb = sub.add_parser("table", help="per-seed scores -> summary table (.csv + .md)")
    tb.add_argument("--scores", nargs="+", required=True)
    tb.add_argument("--half", choices=["tabular", "deep"], required=True)
    tb.add_argument("--ci", type=float, required=True)
    tb.add_argument("--reps", type=int, required=True)
    tb.add_argument("--seed", type=int, required=True)
    tb.add_argument("--csv", required=True)
    tb.add_argument("--md", required=True)
    tb.set_defaults(func=cmd_table)

    tj = sub.add_parser("table-join", help="the tabular and deep summary tables as one")
    tj.add_argument("--tabular", required=True, help="the tabular summary table (.csv)")
    tj.add_argument("--deep", required=True, help="the deep summary table (.csv)")
    tj.add_argument("--ci", type=float, required=True, help="as the tables were made with")
    tj.add_argument("--reps", type=int, required=True, help="as the tables were made with")
    tj.add_argument("--csv", required=True)
    tj.add_argument("--md", required=True)
    tj.set_defaults(func=cmd_table_join)

    pl = sub.add_parser("plot", help="draw one figure from summary tables")
    pl.add_argument("kind", choices=["entropic_map", "returns", "time_to_max", "fig3"])
    pl.add_argument("--env")
    pl.add_argument("--envs", nargs="+")
    pl.add_argument("--curves", nargs="+", default=[])
    pl.add_argument("--scores", nargs="+", default=[])
    pl.add_argument("--out", required=True)
    pl.set_defaults(func=cmd_plot)

    rp = sub.add_parser("report", help="build the reproduction report from summary tables")
    rp.add_argument("--out", required=True)
    rp.add_argument("--tabular-csv", required=True)
    rp.add_argument("--tabular-md", required=True)
    rp.add_argument("--config", required=True)
    rp.add_argument("--deviations", required=True)
    rp.add_argument("--figures-dir", required=True)
    rp.add_argument("--benchmarks", nargs="*", default=[])
    rp.add_argument("--figures", nargs="*", default=[])
    rp.add_argument("--section", action="append", default=[], help="TITLE=markdown file")
    rp.add_argument("--theory", nargs=4, metavar=("MOMENTS", "VISITS", "TAYLOR", "OPERATOR"),
                    help="theory tables (.csv): moment scaling, bonus vs visits, eq. 8, operator")
    rp.add_argument("--deep-csv")
    rp.add_argument("--deep-md")
    rp.add_argument("--grid-md")
    rp.set_defaults(func=cmd_report)

    args = p.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
