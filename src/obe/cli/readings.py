"""``python -m obe deep-readings``: the deep readings' run tables (issue 23) -> their table,
curves and report section."""
from __future__ import annotations

from obe.cli.common import _level, _with_choice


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
    from obe.results.contract import read_run_tables
    from obe.results.inputs import parse_expect, parse_json_arg

    names, runs = args.names, args.runs
    if len(runs) != len(names):
        raise InputError(f"--runs: {len(runs)} entries for {len(names)} --names")
    meta = parse_json_arg(args.readings, "--readings")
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
    max_reward = float(taxi(**base_spec["model"]).max_reward)
    results.atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.6g",
                                                     lineterminator="\n"))
    results.atomic_write_text(args.md, dr.table_markdown(table, args.ci, budget, max_reward,
                                                         args.baseline))
    results.write_table(dr.readings_curves(tables, args.ci), args.curves)
    results.atomic_write_text(args.section, dr.section_markdown(table, args.ci, args.baseline,
                                                                args.figure))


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
    d.set_defaults(func=cmd_deep_readings)
