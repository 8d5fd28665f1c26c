"""``python -m obe deep-readings``: the deep readings' run tables (issue 23) -> their table,
curves and report section; ``python -m obe deep-width``: ODQN at every BDQN grid point (issue
34) -> the width table and its report section."""
from __future__ import annotations

from obe.cli.common import _level, _margins, _with_choice


def _grid_pick(paths: list[str], want: dict):
    """The one grid table among ``paths`` that holds the run ``want`` (the grid point at the
    choice), checked as every run table is."""
    from obe.errors import InputError
    from obe.results.contract import check_run_table
    from obe.results.inputs import read_csv

    hits = []
    for p in paths:
        df = read_csv(p, "run table")
        if check_run_table(df, p) == want:
            hits.append((p, df))
    if len(hits) != 1:
        raise InputError(f"--grid-runs: {len(hits)} of {len(paths)} grid tables hold the grid's "
                         f"run at the choice (algo {want.get('algo')}, hyper network/hidden/"
                         f"bootstrap {[want['hyper'].get(k) for k in ('network', 'hidden', 'bootstrap')]}); "
                         "expected exactly 1")
    return hits[0][1]


def cmd_deep_readings(args) -> None:
    from obe import results
    from obe.analysis import deep_readings as dr
    from obe.environments.tabular import taxi
    from obe.errors import InputError
    from obe.training.deep import ACROBOT_MAX_REWARD
    from obe.results.contract import read_run_tables
    from obe.results.inputs import parse_expect, parse_json_arg

    names, runs = args.names, args.runs
    if len(runs) != len(names):
        raise InputError(f"--runs: {len(runs)} entries for {len(names)} --names")
    meta = parse_json_arg(args.readings, "--readings", dict)
    specs = parse_expect(args.expect, len(names), "--expect", "run specs")
    if args.baseline not in names:
        raise InputError(f"--baseline {args.baseline!r} is not among --names")
    tables = {}
    for name, run, spec in zip(names, runs, specs):
        if name not in meta:
            raise InputError(f"--readings: no entry for {name!r}")
        want = _with_choice(spec, args.choice)
        if run == "grid":
            tables[name] = _grid_pick(args.grid_runs, want)
        else:
            tables[name] = read_run_tables([run], [want])
    try:
        table = dr.readings_table(tables, meta, args.baseline, args.ci)
    except ValueError as err:
        raise InputError(f"deep-readings: {err}") from None
    base_spec = _with_choice(specs[names.index(args.baseline)], args.choice)
    budget = int(base_spec["hyper"]["n_steps"])
    env = base_spec["env"]
    max_reward = (float(taxi(**base_spec["model"]).max_reward) if env == "taxi"
                  else ACROBOT_MAX_REWARD)
    label = env.capitalize()
    results.atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.6g",
                                                     lineterminator="\n"))
    results.atomic_write_text(args.md, dr.table_markdown(table, args.ci, budget, max_reward,
                                                         args.baseline, label))
    results.write_table(dr.readings_curves(tables, args.ci), args.curves)
    results.atomic_write_text(args.section, dr.section_markdown(
        table, args.ci, args.baseline, args.figure, label, args.table_name))


def _env_paths(items: list[str], arg: str) -> dict:
    """``env=path`` arguments as {env: path}."""
    from obe.errors import InputError

    out = {}
    for item in items:
        env, sep, path = item.partition("=")
        if not sep or not env or not path:
            raise InputError(f"{arg}: {item!r} is not env=path")
        if env in out:
            raise InputError(f"{arg}: {env} is given twice")
        out[env] = path
    return out


def cmd_deep_width(args) -> None:
    from obe import results
    from obe.analysis import width
    from obe.errors import InputError
    from obe.results.contract import read_run_tables
    from obe.results.inputs import parse_expect
    from obe.results.summaries import read_choice

    n = len(args.runs)
    if len(args.against) != n:
        raise InputError(f"--against: {len(args.against)} run tables for {n} --runs (one BDQN "
                         "grid table per width point, in the same order)")
    specs = parse_expect(args.expect, n, "--expect", "run specs")
    against = parse_expect(args.expect_against, n, "--expect-against", "run specs")
    margins = _margins(args.margins)
    choices = _env_paths(args.choice, "--choice")
    pairs = []
    for run, ref, spec, ref_spec in zip(args.runs, args.against, specs, against):
        odqn = read_run_tables([run], [spec])
        bdqn = read_run_tables([ref], [ref_spec])
        env = str(odqn.env.iloc[0])  # a deep run table's env is the config's env name
        if str(bdqn.env.iloc[0]) != env:
            raise InputError(f"--against {ref}: an {bdqn.env.iloc[0]} run, compared with {run}'s "
                             f"{env} run")
        if env not in margins:
            raise InputError(f"--margins: no margin for {env!r}")
        pairs.append((env, odqn, bdqn))
    picks = {env: read_choice(path, [args.pick_of])[args.pick_of]
             for env, path in choices.items()}
    try:
        table = width.width_table(pairs, margins, args.ci, picks)
    except ValueError as err:
        raise InputError(f"deep-width: {err}") from None
    budget = int(specs[0]["hyper"]["n_steps"]) if specs[0] else int(pairs[0][1].step.max())
    results.atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.6g",
                                                     lineterminator="\n"))
    results.atomic_write_text(args.md, width.table_markdown(table, args.ci, budget))
    results.atomic_write_text(args.section, width.section_markdown(table, args.ci, args.figure))


def add_subcommands(sub) -> None:
    """Register ``deep-readings`` on the ``python -m obe`` parser ``sub``."""
    d = sub.add_parser("deep-readings", help="the deep readings' run tables -> their table, "
                                             "curves and report section (issue 23)")
    d.add_argument("--names", nargs="+", required=True, help="the readings, in report order")
    d.add_argument("--readings", required=True, help="JSON: the config's deep readings")
    d.add_argument("--runs", nargs="+", required=True,
                   help="per reading its run table, or `grid`: the grid's run at the choice")
    d.add_argument("--grid-runs", nargs="*", default=[],
                   help="the grid tables a `grid` reading is picked from")
    d.add_argument("--expect", required=True,
                   help="JSON list: each reading's run spec (before the grid's choice)")
    d.add_argument("--choice", help="the grid's choice file the specs take their setting from")
    d.add_argument("--baseline", required=True, help="the reading every other is compared to")
    d.add_argument("--ci", type=_level, required=True)
    d.add_argument("--csv", required=True)
    d.add_argument("--md", required=True)
    d.add_argument("--curves", required=True, help="output: the readings' curves (.csv.gz)")
    d.add_argument("--section", required=True, help="output: the report section (.md)")
    d.add_argument("--figure", help="the figure's path relative to the report (its link)")
    d.add_argument("--table-name", default="figures/table_deep_readings.md",
                   help="the markdown table's path as the section names it")
    d.set_defaults(func=cmd_deep_readings)

    w = sub.add_parser("deep-width", help="ODQN at every BDQN grid point -> the width table and "
                                          "its report section (issue 34)")
    w.add_argument("--runs", nargs="+", required=True, help="the width points' run tables")
    w.add_argument("--against", nargs="+", required=True,
                   help="per width point the BDQN grid table at the same point, same order")
    w.add_argument("--expect", help="JSON list: each width table's run spec")
    w.add_argument("--expect-against", help="JSON list: each --against table's run spec")
    w.add_argument("--margins", required=True,
                   help="JSON: env -> equivalence margin on the curve mean (deep_width.margin)")
    w.add_argument("--choice", nargs="*", default=[],
                   help="env=path: the grid's choice file, to mark the pick's row")
    w.add_argument("--pick-of", default="bdqn", help="the algorithm whose pick is marked")
    w.add_argument("--ci", type=_level, required=True)
    w.add_argument("--csv", required=True)
    w.add_argument("--md", required=True)
    w.add_argument("--section", required=True, help="output: the report section (.md)")
    w.add_argument("--figure", help="the figure's path relative to the report (its link)")
    w.set_defaults(func=cmd_deep_width)
