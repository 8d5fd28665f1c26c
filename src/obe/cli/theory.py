"""``python -m obe theory <check> ...``: the theory checks (workflow/rules/theory.smk).

Data commands take a run spec (JSON from :func:`obe.theory.specs.theory_spec`) and write tidy
``.csv.gz`` tables; table and figure commands only read those.

    trace            OQL with per-update records (eq. 12, bonus vs visits, eqs. 9-11 identity)
    moment-table     eq. 12: table_moment_scaling.{csv,md}
    moment-figure    eq. 12: moment_scaling.{pdf,png}
    visits-table     bonus vs visits: table_bonus_visits.{csv,md}
    visits-figure    bonus vs visits: bonus_vs_visits.{pdf,png}
    taylor           eq. 8 data on random ensembles
    taylor-table     eq. 8: table_bonus_taylor.{csv,md}
    taylor-figure    eq. 8: bonus_taylor.{pdf,png}
    obe-operator     contraction, fixed point, identity: table_obe_operator.{csv,md}
"""
from __future__ import annotations

import argparse
import sys
import time


from obe.cli.common import _int_at_least, _nonneg_float, _positive_float
from obe.results.inputs import parse_json_arg, read_csv


def _spec(args, check: str) -> dict:
    """``--spec``: the run spec of theory check ``check``, validated before anything runs."""
    from obe.theory.specs import validate_theory_spec

    spec = parse_json_arg(args.spec, "--spec")
    validate_theory_spec(spec, check, "--spec")
    return spec


#: The columns the commands read of each kind of theory table (the trace's and the Taylor data's),
#: and what an error calls it.
KINDS = {
    "updates": (("env", "schedule", "eta", "step", "s", "a", "n", "m2_init", "u_sample"),
                "trace updates table"),
    "cells": (("env", "schedule", "eta", "step", "s", "a", "n", "m2", "q_e", "u_model"),
              "trace cells table"),
    "identity": (("env", "schedule", "step", "reading", "max_abs_error"), "trace identity table"),
    "data": (("ensemble", "gamma", "eta", "u", "m2"), "Taylor data table"),
}


def _read(args, kind: str) -> "pd.DataFrame":
    import pandas as pd

    """The theory tables of the argument ``--<kind>``, concatenated, each checked for the
    columns the commands read."""
    columns, what = KINDS[kind]
    return pd.concat([read_csv(p, what, allow_empty=True, columns=columns)
                      for p in getattr(args, kind)], ignore_index=True)


def _fmt(x, spec: str = ".3g") -> str:
    import numpy as np
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "**no**"
    if isinstance(x, (int, np.integer)):
        return f"{x:,}"
    if isinstance(x, (float, np.floating)):
        return "—" if np.isnan(x) else format(x, spec)
    return str(x)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown(df: "pd.DataFrame", columns: dict, caption: str) -> str:
    """``columns``: {column: (header, format)}; a caption in italics below."""
    head = "| " + " | ".join(_cell(h) for h, _ in columns.values()) + " |"
    sep = "|" + "---|" * len(columns)
    body = ["| " + " | ".join(_cell(_fmt(getattr(r, c), f)) for c, (_, f) in columns.items()) + " |"
            for r in df.itertuples(index=False)]
    return "\n".join([head, sep, *body]) + f"\n\n*{caption}*\n"


def _write_tables(df: "pd.DataFrame", csv: str, md: str, text: str) -> None:
    from obe import results

    results.write_table(df, csv)
    results.atomic_write_text(md, text)


# --------------------------------------------------------------------------- commands
def cmd_trace(args) -> None:
    from obe import results
    from obe.theory.trace import trace_spec_run

    spec = _spec(args, "oql_trace")
    t0 = time.perf_counter()
    res = trace_spec_run(spec)
    results.write_table(res["updates"], args.updates)
    results.write_table(res["cells"], args.cells)
    results.write_table(res["identity"], args.identity)
    print(f"trace {spec['env']}: {len(res['updates'])} updates, "
          f"{time.perf_counter() - t0:.1f}s", file=sys.stderr)


def cmd_moment_table(args) -> None:
    from obe.theory.moments import moment_scaling_table

    df = moment_scaling_table(_read(args, "updates"), args.orders, args.spread_floor,
                              args.standardized_floor, args.rel_tol)
    cols = {"env": ("env", ""), "schedule": ("alpha schedule", ""),
            "alpha_init": ("alpha_1", "g"), "alpha_exponent": ("exponent", "g"),
            "quantity": ("table", ""), "n": ("n", ""), "updates": ("updates", ""),
            "checked": ("checked (alpha<1)", ""), "max_rel_error": ("max rel. error", ".2e"),
            "median_rel_error": ("median rel. error", ".1e"),
            "max_standardized_error": ("max error / spread^n", ".2e"),
            "alpha_one_updates": ("alpha=1 updates", ""),
            "max_collapse_residual": ("alpha=1 residual", ".1e"), "verdict": ("verdict", "")}
    caption = (
        "Eq. 12 on OQL runs (Definition 1 in the split of eqs. 9-11): for every update, the n-th "
        "central moment over the M members of the updated cell after the update against "
        "(1 - alpha)^n times the moment before. Table qtilde = Q~, q = Q~ + Q_E. Checked: "
        f"updates with alpha < 1 whose members were spread above rounding before the update "
        f"(std > {args.spread_floor:g} x magnitude) and |M_n| > {args.standardized_floor:g} "
        f"M_2^(n/2). Rel. error = |M_after - (1-alpha)^n M_before| / ((1-alpha)^n |M_before|); "
        "error / spread^n divides the same difference by ((1-alpha)^2 M_2)^(n/2) instead "
        f"(verdict: <= {args.rel_tol:g}); for n = 3 the relative error is inflated where M_3 is "
        "near 0 by symmetry. alpha = 1 updates (the config schedule's first visit of a cell) "
        "predict M_n = 0: the residual is |M_after| / |M_before|, float64 rounding; after them "
        "the cell never has spread again, so the config schedule tests eq. 12 only trivially.")
    _write_tables(df, args.csv, args.md, markdown(df, cols, caption))


def cmd_moment_figure(args) -> None:
    from obe.theory import plots as theory_plots
    from obe.theory.moments import moment_points

    pts = moment_points(_read(args, "updates"), args.orders, args.spread_floor,
                        args.standardized_floor)
    theory_plots.figure_moment_scaling(pts, args.out)


def cmd_visits_table(args) -> None:
    from obe.theory.moments import bonus_visits_table

    df = bonus_visits_table(_read(args, "updates"), _read(args, "cells"), args.spread_floor,
                            args.rel_tol)
    cols = {"env": ("env", ""), "schedule": ("alpha schedule", ""),
            "alpha_init": ("alpha_1", "g"), "alpha_exponent": ("exponent", "g"),
            "checked": ("updates checked", ""), "max_n_checked": ("max visits checked", ""),
            "max_rel_error_m2_product": ("max rel. error of prod law", ".2e"),
            "verdict": ("verdict", ""), "min_u_sample": ("min U (sampled s')", ".1e"),
            "min_u_model": ("min U (model)", ".1e"),
            "median_u_unvisited": ("median U, n=0", ".3g"),
            "median_u_visited": ("median U, n>0", ".3g"),
            "spearman_u_vs_n": ("Spearman(U, n)", ".2f"),
            "cells_visited": ("cells visited", ""), "cells": ("cells", "")}
    caption = (
        "Bonus vs visits. Product law: M_2 of Q~(s,a) after its N-th visit against "
        "prod_{i<=N} (1 - alpha_i)^2 times its M_2 at t = 0, on updates whose spread is above "
        f"rounding (std > {args.spread_floor:g} x magnitude); verdict at rel. error <= "
        f"{args.rel_tol:g}. U: eq. 7 on Q = Q~ + Q_E, with the sampled next state at each update "
        "and with the model's expected next values V' (Problem 1) at the end of the run; "
        "Spearman rank correlation of U with n(s,a) over the visited cells at the end. U >= 0 "
        "everywhere (Jensen).")
    _write_tables(df, args.csv, args.md, markdown(df, cols, caption))


def cmd_visits_figure(args) -> None:
    from obe.theory import plots as theory_plots
    from obe.theory.moments import bonus_by_visits, m2_product_points

    theory_plots.figure_bonus_vs_visits(m2_product_points(_read(args, "updates")),
                                        bonus_by_visits(_read(args, "cells")), args.out)


def cmd_taylor(args) -> None:
    from obe import results
    from obe.theory.taylor import bonus_taylor, eta_grid

    spec = _spec(args, "bonus_taylor")
    df = bonus_taylor(spec["n_members"], spec["gammas"], eta_grid(spec["etas"]),
                             spec["n_ensembles"], spec["value_std"], spec["seed"])
    results.write_table(df, args.data)


def cmd_taylor_table(args) -> None:
    from obe.theory.taylor import taylor_fit_table

    df = taylor_fit_table(_read(args, "data"), args.eta_fit_max)
    cols = {"gamma": ("gamma", "g"), "ensembles": ("ensembles", ""),
            "etas_in_fit": ("etas in fit", ""), "c1_mean": ("fitted c1 (mean)", ".6f"),
            "c1_min": ("min", ".6f"), "c1_max": ("max", ".6f"),
            "c1_predicted": ("expansion: 1/2", ".3g"), "c1_paper": ("eq. 8 printed: 1/gamma", ".4f"),
            "paper_coef_mean": ("fit in paper units U/(eta gamma M2)", ".4f"),
            "max_abs_err_c2": ("max |c2 - gamma M3/(6 M2)|", ".1e")}
    caption = (
        "Eq. 8 on random ensembles V'_m ~ N(0, sigma): fit U / (gamma^2 M_2) = c1 eta + c2 eta^2 "
        f"for eta <= {args.eta_fit_max:g}, per ensemble. The expansion of (1/eta) log mean "
        "exp(eta gamma V') gives U = eta gamma^2 M_2 / 2 + eta^2 gamma^3 M_3 / 6 + O(eta^3), "
        "i.e. c1 = 1/2; eq. 8 as printed (U = eta gamma M_2 + O(eta^2), M_2 of V') claims "
        "c1 = 1/gamma, i.e. a coefficient of 1 in the paper's units where we measure gamma/2. "
        "Erratum: a factor 1/2 and a factor gamma are missing in eq. 8.")
    _write_tables(df, args.csv, args.md, markdown(df, cols, caption))


def cmd_taylor_figure(args) -> None:
    from obe.theory import plots as theory_plots
    from obe.theory.taylor import taylor_fit_table

    data = _read(args, "data")
    theory_plots.figure_bonus_taylor(data, taylor_fit_table(data, args.eta_fit_max), args.out)


def cmd_obe_operator(args) -> None:
    from obe.theory.operator import (contraction_table, fixed_point_table, identity_table,
                                     obe_operator_table)
    from obe.environments.tabular import make_model

    spec = _spec(args, "obe_operator")
    updates, snapshots = _read(args, "updates"), _read(args, "identity")  # before the work
    t0 = time.perf_counter()
    models = {env: make_model(env, **kw) for env, kw in spec["envs"].items()}
    contraction = contraction_table(models, spec["n_members"], spec["etas"], spec["families"],
                                           spec["n_pairs"], spec["value_std"],
                                           spec["perturbation_std"], spec["seed"])
    fixed = fixed_point_table(models, spec["n_members"], spec["etas"], spec["value_std"],
                                     spec["tol"], spec["max_iter"], spec["n_random_inits"],
                                     spec["seed"])
    identity = identity_table(updates, snapshots)
    df = obe_operator_table(contraction, fixed, identity, spec["identity_tol"])
    cols = {"check": ("check", ""), "env": ("env", ""), "eta": ("eta", "g"),
            "setting": ("setting", ""), "n": ("n", ""), "measured": ("measured", ".6g"),
            "bound": ("bound", ".3g"), "holds": ("holds", ""),
            "as_expected": ("as expected", ""), "detail": ("detail", "")}
    caption = (
        "Optimistic Bellman operator on the known tabular models: T(Q)_i(s,a) = R(s,a) + "
        "(1/eta) log mean_m exp(eta gamma V'_m(s,a)), V'_m(s,a) = sum_s' P(s'|s,a) max_a' "
        "Q_m(s',a') (Problem 1, eq. 4), terminal successors worth 0. Contraction: max over "
        f"{spec['n_pairs']} random pairs of ensembles (M = {spec['n_members']}) per family "
        "(independent draws; small perturbation; common shift Q' = Q + c, where the ratio is "
        "exactly gamma; per-member shifts), bound gamma up to float64 rounding. T(Q) is the "
        "same for every member, so after one application the ensemble has no spread and "
        "optimistic VI is ordinary VI: its fixed point is Q* from any initial ensemble "
        f"(bound 2 tol gamma / (1 - gamma), tol = {spec['tol']:g}). Identity: a Definition-1 "
        "table updated on the recorded OQL transitions against Q~ + Q_E of the split (eqs. "
        "9-11), for our reading of eq. 11 (max_inside: the exponent is eta gamma max_a' "
        "[Q~_k + Q_E](s',a')) and two readings of the formula as typeset (Q_E added outside "
        "the max at a' = argmax Q~_k; typeset_literal also outside eta gamma): only "
        "max_inside keeps the identity.")
    _write_tables(df, args.csv, args.md, markdown(df, cols, caption))
    print(f"obe-operator: {len(df)} rows, {time.perf_counter() - t0:.1f}s", file=sys.stderr)


# --------------------------------------------------------------------------- parser
def add_subcommands(parent) -> None:
    """Register ``theory`` and its checks on the ``python -m obe`` parser ``parent``."""
    p = parent.add_parser("theory", help="the theory checks of Sec. II (trace, tables, figures)",
                          description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="check", required=True)

    def floors(sp, tol=True):
        sp.add_argument("--orders", type=_int_at_least(2), nargs="+", required=True)
        sp.add_argument("--spread-floor", type=_positive_float, required=True)
        sp.add_argument("--standardized-floor", type=_nonneg_float, required=True)
        if tol:
            sp.add_argument("--rel-tol", type=_positive_float, required=True)

    s = sub.add_parser("trace", help="OQL with per-update records (one env, every schedule)")
    s.add_argument("--spec", required=True)
    s.add_argument("--updates", required=True)
    s.add_argument("--cells", required=True)
    s.add_argument("--identity", required=True)
    s.set_defaults(func=cmd_trace)

    s = sub.add_parser("moment-table", help="eq. 12 table")
    s.add_argument("--updates", nargs="+", required=True)
    floors(s)
    s.add_argument("--csv", required=True)
    s.add_argument("--md", required=True)
    s.set_defaults(func=cmd_moment_table)

    s = sub.add_parser("moment-figure", help="eq. 12 figure")
    s.add_argument("--updates", nargs="+", required=True)
    floors(s, tol=False)
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_moment_figure, draws_figure=True)  # obe.numpy_target

    s = sub.add_parser("visits-table", help="bonus vs visits table")
    s.add_argument("--updates", nargs="+", required=True)
    s.add_argument("--cells", nargs="+", required=True)
    s.add_argument("--spread-floor", type=_positive_float, required=True)
    s.add_argument("--rel-tol", type=_positive_float, required=True)
    s.add_argument("--csv", required=True)
    s.add_argument("--md", required=True)
    s.set_defaults(func=cmd_visits_table)

    s = sub.add_parser("visits-figure", help="bonus vs visits figure")
    s.add_argument("--updates", nargs="+", required=True)
    s.add_argument("--cells", nargs="+", required=True)
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_visits_figure, draws_figure=True)  # obe.numpy_target

    s = sub.add_parser("taylor", help="eq. 8 data on random ensembles")
    s.add_argument("--spec", required=True)
    s.add_argument("--data", required=True)
    s.set_defaults(func=cmd_taylor)

    s = sub.add_parser("taylor-table", help="eq. 8 table")
    s.add_argument("--data", nargs="+", required=True)
    s.add_argument("--eta-fit-max", type=_positive_float, required=True)
    s.add_argument("--csv", required=True)
    s.add_argument("--md", required=True)
    s.set_defaults(func=cmd_taylor_table)

    s = sub.add_parser("taylor-figure", help="eq. 8 figure")
    s.add_argument("--data", nargs="+", required=True)
    s.add_argument("--eta-fit-max", type=_positive_float, required=True)
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_taylor_figure, draws_figure=True)  # obe.numpy_target

    s = sub.add_parser("obe-operator", help="contraction, fixed point and identity table")
    s.add_argument("--spec", required=True)
    s.add_argument("--updates", nargs="+", required=True, help="trace updates (identity)")
    s.add_argument("--identity", nargs="+", required=True, help="trace identity snapshots")
    s.add_argument("--csv", required=True)
    s.add_argument("--md", required=True)
    s.set_defaults(func=cmd_obe_operator)

