"""``python -m obe plot|report``: draw one figure from summary tables, build the report."""
from __future__ import annotations


def cmd_plot(args) -> None:
    import pandas as pd

    from obe import plots

    from obe.errors import InputError
    from obe.results.summaries import check_curves, check_scores
    from obe.results.inputs import read_csv

    def summary(kind: str, path: str, env: str):
        df = read_csv(path, f"{kind} table")
        (check_curves if kind == "curves" else check_scores)(df, path,
                                                                           {"env": env})
        return df

    def need(arg: str, values: list, n: int | None = 1):
        if not values or (n is not None and len(values) != n):
            raise InputError(f"plot {args.kind}: needs {arg} "
                                    f"({'one file' if n == 1 else f'{n} files, one per --envs'})")

    if args.kind in ("returns", "time_to_max"):
        need("--env", [args.env] if args.env else [])
    if args.kind == "entropic_map":
        plots.figure_entropic_map(args.out)
    elif args.kind == "returns":
        need("--curves", args.curves)
        plots.figure_returns(summary("curves", args.curves[0], args.env), args.env, args.out)
    elif args.kind == "time_to_max":
        need("--scores", args.scores)
        plots.figure_time_to_max(summary("scores", args.scores[0], args.env), args.env, args.out)
    elif args.kind == "sensitivity":
        from obe.analysis.sensitivity import figure_sensitivity

        figure_sensitivity(read_csv(args.table, "sensitivity table", columns=("reading",)),
                           args.out)
    elif args.kind == "deep_readings":
        need("--curves", args.curves)
        curves = read_csv(args.curves[0], "deep readings curves",
                          columns=("reading", "algo", "step", "n", "mean", "ci_low", "ci_high"))
        plots.figure_deep_readings(curves, args.out, (args.env or "taxi").capitalize())
    elif args.kind == "deep_width":
        from obe.analysis.width import COLUMNS

        plots.figure_deep_width(read_csv(args.table, "deep width table", columns=COLUMNS),
                                args.out)
    elif args.kind == "time_to_max_km":
        from obe.analysis.survival import figure_time_to_max_km

        envs = args.envs or []
        need("--envs", envs, None)
        need("--scores", args.scores, len(envs))
        figure_time_to_max_km({e: summary("scores", s, e) for e, s in zip(envs, args.scores)},
                              envs, args.out)
    elif args.kind == "fig3":
        envs = args.envs or []
        need("--envs", envs, None)
        need("--curves", args.curves, len(envs))
        need("--scores", args.scores, len(envs))
        plots.figure_fig3({e: summary("curves", c, e) for e, c in zip(envs, args.curves)},
                          {e: summary("scores", s, e) for e, s in zip(envs, args.scores)}, envs,
                          args.out)
    else:
        raise SystemExit(f"plot: unknown kind {args.kind!r}")


def cmd_report(args) -> None:
    from obe import report

    report.build(args.out, tabular_csv=args.tabular_csv, tabular_md=args.tabular_md,
                 config_path=args.config, deviations=args.deviations,
                 figures_dir=args.figures_dir, bench_files=args.benchmarks,
                 extra_sections=[tuple(s.split("=", 1)) for s in args.section],
                 figure_paths=args.figures,
                 theory=dict(zip(("moments", "visits", "taylor", "operator"), args.theory))
                 if args.theory else None,
                 deep_csv=args.deep_csv, deep_md=args.deep_md, grid_md=args.grid_md,
                 deep_readings_csv=args.deep_readings_csv, run_info=args.run_info,
                 deep_readings_acrobot_csv=args.deep_readings_acrobot_csv,
                 deep_width_csv=args.deep_width_csv, deep_pairs_csv=args.deep_pairs_csv,
                 machines=args.machines, near_optimal=args.near_optimal,
                 escape_csv=args.escape_csv, escape_share=args.escape_share,
                 scaling_csv=args.scaling_csv)


def add_subcommands(sub) -> None:
    """Register ``plot`` and ``report`` on the ``python -m obe`` parser ``sub``."""
    pl = sub.add_parser("plot", help="draw one figure from summary tables")
    pl.add_argument("kind", choices=["entropic_map", "returns", "time_to_max", "fig3",
                                     "time_to_max_km", "sensitivity", "deep_readings",
                                     "deep_width"])
    pl.add_argument("--table", help="sensitivity, deep_width: the table (.csv)")
    pl.add_argument("--env")
    pl.add_argument("--envs", nargs="+")
    pl.add_argument("--curves", nargs="+", default=[])
    pl.add_argument("--scores", nargs="+", default=[])
    pl.add_argument("--out", required=True)
    pl.set_defaults(func=cmd_plot, draws_figure=True)  # obe.numpy_target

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
    rp.add_argument("--run-info", help="this results tree's run_info.json: the machine its "
                    "local jobs ran on (the resources table's machine column)")
    rp.add_argument("--machines", help="data/machines.json: the machines of the published "
                    "jobs, named for the benchmark files with their published copy's bytes "
                    "(beside it, under benchmarks/)")
    rp.add_argument("--deep-readings-csv",
                    help="the deep readings' table (.csv): the Taxi claim's row cites it")
    rp.add_argument("--scaling-csv", help="the chain-scaling table (.csv): the section on BQL "
                    "against its source quotes its BQL and QL rows")
    rp.add_argument("--deep-readings-acrobot-csv",
                    help="Acrobot's deep readings' table (.csv): the Acrobot claim's row cites it")
    rp.add_argument("--deep-width-csv",
                    help="the deep width table (.csv): both deep claims' rows cite it")
    rp.add_argument("--deep-pairs-csv",
                    help="the deep finals' paired differences (.csv; its .md beside it): they "
                         "decide both deep claims")
    rp.add_argument("--near-optimal", type=float, required=True, help="claims.near_optimal")
    rp.add_argument("--escape-csv", help="the tabular escape table (.csv; its .md beside it): "
                    "the OIQL claim's row")
    rp.add_argument("--escape-share", type=float, help="claims.escape_share (with --escape-csv)")
    rp.set_defaults(func=cmd_report)
