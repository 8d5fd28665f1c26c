"""``python -m obe scaling-scores|scaling-table|scaling-plot|scaling-section``: the chain
scaling study (:mod:`obe.analysis.scaling`) from run tables to its report section."""
from __future__ import annotations

from obe.cli.common import _int_at_least, _level

# The analysis (scipy.stats, ~0.5 s to import) loads inside the commands, as in the other
# command modules: every `python -m obe` process builds this parser, a restore job included.


# --------------------------------------------------------------------------- command line
def _cmd_scores(args) -> None:
    from obe.analysis.scaling import chain_scores
    from obe.results import write_table

    write_table(chain_scores(args.runs), args.out)


def _cmd_table(args) -> None:
    from obe.analysis.scaling import scaling_markdown, scaling_table
    from obe.results import atomic_write_text, write_table
    from obe.results.inputs import read_csv

    df = scaling_table(read_csv(args.scores, "chain-scaling scores table",
                                columns=("algo", "n_states")), args.ci, args.min_fit,
                       args.resamples, args.seed)
    write_table(df, args.csv)
    atomic_write_text(args.md, scaling_markdown(df, args.ci))


def _cmd_plot(args) -> None:
    from obe.analysis.scaling import figure_chain_scaling

    figure_chain_scaling(_read_table(args.table), args.out, args.ci)


def _read_table(path):
    from obe.results.inputs import read_csv

    # `not_reached` is a list of lengths or empty; everything else numeric or NaN
    return read_csv(path, "chain-scaling table", columns=("algo", "not_reached"),
                    dtype={"not_reached": str}, keep_default_na=False,
                    na_values=["", "NaN", "nan"]).fillna({"not_reached": ""})


def _cmd_gamma_table(args) -> None:
    from obe.analysis.scaling_gamma import gamma_markdown, gamma_scores, gamma_table
    from obe.results import atomic_write_text, write_table

    df = gamma_table(gamma_scores(args.runs), args.ci)
    write_table(df, args.csv)
    atomic_write_text(args.md, gamma_markdown(df, args.ci, args.main_gamma))


def _cmd_section(args) -> None:
    import os
    from pathlib import Path

    from obe.analysis.scaling_section import section_markdown
    from obe.results import atomic_write_text
    from obe.results.inputs import read_csv

    if (args.gamma_table is None) != (args.gamma_table_md is None) \
            or (args.gamma_table is not None and args.main_gamma is None):
        raise SystemExit("scaling-section: --gamma-table, --gamma-table-md and --main-gamma "
                         "go together")
    gamma = None
    if args.gamma_table is not None:
        from obe.analysis.scaling_gamma import gamma_sentence

        g_df = read_csv(args.gamma_table, "chain-scaling gamma-check table",
                        columns=("algo", "gamma", "n_states"))
        gamma = (gamma_sentence(g_df, args.main_gamma), Path(args.gamma_table_md).read_text())
    rel = os.path.relpath(Path(args.figure).resolve(), Path(args.report_dir).resolve())
    text = section_markdown(_read_table(args.table), table_md=Path(args.table_md).read_text(),
                            figure_rel=Path(rel).as_posix(), floor=args.floor,
                            per_n2=args.per_n2, ci=args.ci, gamma=gamma)
    atomic_write_text(args.out, text)


def add_subcommands(sub) -> None:
    """Register ``scaling-scores``, ``scaling-table``, ``scaling-plot``, ``scaling-section``."""
    s = sub.add_parser("scaling-scores", help="chain run tables at any lengths -> per-seed scores")
    s.add_argument("--runs", nargs="+", required=True)
    s.add_argument("--out", required=True, help="output .csv.gz")
    s.set_defaults(func=_cmd_scores)

    t = sub.add_parser("scaling-table", help="per-seed scores -> chain scaling table (.csv + .md)")
    t.add_argument("--scores", required=True)
    t.add_argument("--ci", type=_level, required=True)
    t.add_argument("--min-fit", type=_int_at_least(3), required=True, help="scaling.fit_min_lengths")
    t.add_argument("--resamples", type=_int_at_least(0), required=True,
                   help="stats.bootstrap_resamples (0: no bootstrap, no crossover)")
    t.add_argument("--seed", type=_int_at_least(0, 2 ** 32 - 1), required=True,
                   help="stats.bootstrap_seed")
    t.add_argument("--csv", required=True)
    t.add_argument("--md", required=True)
    t.set_defaults(func=_cmd_table)

    p = sub.add_parser("scaling-plot", help="chain scaling table -> log-log figure")
    p.add_argument("--table", required=True, help="the scaling table (.csv)")
    p.add_argument("--ci", type=_level, required=True, help="as the table was made with")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_cmd_plot, draws_figure=True)  # obe.numpy_target

    g = sub.add_parser("scaling-gamma-table",
                       help="chain run tables at two discounts -> discount-check table "
                            "(.csv + .md)")
    g.add_argument("--runs", nargs="+", required=True,
                   help="the scaling runs and the gamma-check runs of the same lengths")
    g.add_argument("--ci", type=_level, required=True)
    g.add_argument("--main-gamma", type=float, required=True, help="tabular.envs.chain.model.gamma")
    g.add_argument("--csv", required=True)
    g.add_argument("--md", required=True)
    g.set_defaults(func=_cmd_gamma_table)

    r = sub.add_parser("scaling-section", help="chain scaling table -> report section (.md)")
    r.add_argument("--table", required=True, help="the scaling table (.csv)")
    r.add_argument("--table-md", required=True)
    r.add_argument("--figure", required=True, help="the figure (.png) the section shows")
    r.add_argument("--report-dir", required=True, help="folder of the report (figure links)")
    r.add_argument("--floor", type=_int_at_least(1), required=True, help="scaling.budget.floor")
    r.add_argument("--per-n2", type=float, required=True, help="scaling.budget.per_n2")
    r.add_argument("--ci", type=_level, required=True, help="as the table was made with")
    r.add_argument("--gamma-table", help="the discount-check table (.csv), if any")
    r.add_argument("--gamma-table-md", help="the discount-check table (.md)")
    r.add_argument("--main-gamma", type=float, help="tabular.envs.chain.model.gamma")
    r.add_argument("--out", required=True)
    r.set_defaults(func=_cmd_section)
