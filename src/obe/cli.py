"""Command line: ``python -m obe train|aggregate|table|plot ...`` (called by the Snakefile)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time


def _int_at_least(low: int):
    """argparse type: an integer >= ``low`` (one message format for every such argument)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is not allowed: must be >= {low}")
        return value

    return parse


_positive_int = _int_at_least(1)
_nonneg_int = _int_at_least(0)


def _level(text: str) -> float:
    """argparse type: a confidence level strictly between 0 and 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: must lie in (0, 1), "
                                         "e.g. 0.95")
    return value


def _threads(n: int) -> None:
    """Make numba, torch and BLAS use exactly ``n`` threads (Snakemake's ``threads``)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = str(n)
    import numba

    numba.set_num_threads(n)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)


def _with_choice(spec: dict, choice_path: str | None) -> dict:
    """A deep spec with the grid choice file's (network, hidden, bootstrap) merged into its hyper."""
    from . import checks

    if not choice_path:
        return spec
    if spec.get("kind") != "deep":
        raise checks.InputError("--choice: only deep final runs read a grid choice file")
    from .grid import merge_choice

    choice = checks.read_choice(choice_path, [spec.get("algo")])
    try:
        return dict(spec, hyper=merge_choice(spec["hyper"], choice, spec["algo"]))
    except (ValueError, TypeError) as err:
        raise checks.InputError(f"--choice {choice_path}: {err}") from None


def cmd_train(args) -> None:
    from . import checks, results

    _threads(args.threads)
    spec = checks.parse_json_arg(args.spec, "--spec")
    if isinstance(spec, dict):
        spec = _with_choice(spec, args.choice)  # the table records the setting that ran
    checks.validate_spec(spec)
    checks.check_writable(args.out, "--out")
    t0 = time.perf_counter()
    if spec["kind"] == "tabular":
        from .train import train_tabular

        df = train_tabular(spec, progress=True)
    else:
        from .train_deep import train_deep_block

        from .algorithms.deep import checkpoint as ckpt

        ckpt_path = ckpt.path_for(args.out) if args.checkpoint_every > 0 else None
        try:
            df = train_deep_block(spec["env"], spec["algo"], spec["hyper"], spec["seeds"],
                                  progress=True, threads=args.threads, device=spec["device"],
                                  model=spec["model"], checkpoint=ckpt_path,
                                  checkpoint_every=args.checkpoint_every)
        except ckpt.CheckpointMismatch as err:
            raise checks.InputError(str(err)) from None
        cfg = json.loads(df.config.iloc[0])
        df["config"] = results.canonical_json({**cfg, "spec": spec})
    try:  # never write a table that breaks the contract (e.g. a NaN evaluation return)
        checks.check_run_table(df, args.out, spec)
    except checks.InputError as err:
        raise checks.NumericalError(f"{args.out}: not written: {err.problem}") from None
    results.write_table(df, args.out)
    if spec["kind"] == "deep":  # issue 22: the table is written, its checkpoint has served
        from .algorithms.deep import checkpoint as ckpt

        ckpt.remove(ckpt.path_for(args.out))
    print(f"wrote {args.out}: {len(df)} rows, {len(spec['seeds'])} seeds, "
          f"{time.perf_counter() - t0:.1f}s", file=sys.stderr)


def _expected_specs(runs: list, expect: str | None, choice: str | None = None) -> list:
    """``--expect``: the DAG's run spec per ``--runs`` file (deep finals: with ``--choice``)."""
    from . import checks

    specs = checks.parse_expect(expect, len(runs), "--expect", "run specs")
    return [_with_choice(s, choice) if s is not None else None for s in specs]


def cmd_aggregate(args) -> None:
    from . import aggregate, results

    runs = results.read_tables(args.runs, _expected_specs(args.runs, args.expect, args.choice))
    if args.env_label:
        runs["env"] = args.env_label
    results.write_table(aggregate.curves(runs, args.ci), args.curves)
    results.write_table(aggregate.per_seed_scores(runs), args.scores)


def cmd_grid(args) -> None:
    from . import grid, results

    runs = results.read_tables(args.runs, _expected_specs(args.runs, args.expect),
                               unique=("config", "seed"))  # grid points share the grid seeds
    scores = grid.score_grid(runs, args.ci)
    if not grid.is_finite_scores(scores):  # cannot happen after the run-table checks
        raise SystemExit(f"error: grid: non-finite scores {scores.to_dict('records')}")
    results.write_table(scores, args.scores)
    results.atomic_write_text(args.choice, results.canonical_json(grid.choose(scores)) + "\n")


def cmd_grid_table(args) -> None:
    import pandas as pd

    from . import grid, results

    from . import checks

    if len(args.scores) != len(args.choices):
        raise checks.InputError(f"--scores ({len(args.scores)} files) and --choices "
                                f"({len(args.choices)}) must pair up, one of each per env")
    per_env = [checks.read_csv(p, "grid scores table") for p in args.scores]
    for df, p in zip(per_env, args.scores):
        checks.check_grid_scores(df, p)
    scores = pd.concat(per_env, ignore_index=True)
    choices = {}
    for env_scores, c_path in zip(per_env, args.choices):
        choices[env_scores.env.iloc[0]] = checks.read_choice(c_path, sorted(set(env_scores.algo)))
    results.write_table(scores, args.csv)
    results.atomic_write_text(args.md, grid.grid_markdown(scores, choices, args.ci))


def cmd_table(args) -> None:
    import pandas as pd

    from . import aggregate, results

    from . import checks

    expect = checks.parse_expect(args.expect, len(args.scores), "--expect",
                                 "score expectations {env, algos, seeds, budget}")
    frames = []
    for p, e in zip(args.scores, expect):
        frames.append(checks.read_csv(p, "per-seed scores table"))
        checks.check_scores(frames[-1], p, e)
    scores = pd.concat(frames, ignore_index=True)
    envs = [f.env.iloc[0] for f in frames]
    if len(set(envs)) != len(envs):
        raise checks.InputError(f"--scores: two files hold the same env ({envs})")
    df = aggregate.summary_table(scores, args.half, args.ci, args.reps, args.seed)
    results.write_table(df, args.csv)
    results.atomic_write_text(args.md, aggregate.summary_markdown(df, args.half, args.ci, args.reps))


def cmd_runs_summary(args) -> None:
    from . import aggregate, results

    scores = aggregate.per_seed_scores(results.read_tables(args.runs))
    df = aggregate.summary_table(scores, args.half, args.ci, args.reps, args.seed)
    results.write_table(df, args.csv)
    results.atomic_write_text(args.md, aggregate.summary_markdown(df, args.half, args.ci, args.reps))


def cmd_sensitivity(args) -> None:
    import pandas as pd

    from . import results, sensitivity

    readings = json.loads(args.readings)
    if len(args.names) != len(args.summaries):
        raise SystemExit(f"sensitivity: {len(args.names)} --names for {len(args.summaries)} "
                         "--summaries (one summary table per reading, in the same order)")
    unknown = [n for n in args.names if n not in readings]
    if unknown:
        raise SystemExit(f"sensitivity: --names {unknown} are not in --readings {sorted(readings)}")
    summaries = {n: pd.read_csv(p) for n, p in zip(args.names, args.summaries)}
    table = sensitivity.sensitivity_table(summaries, {n: readings[n] for n in args.names})
    results.write_table(table, args.csv)
    results.atomic_write_text(args.md, sensitivity.sensitivity_markdown(table))
    results.atomic_write_text(args.section, sensitivity.section_markdown(table) + "\n"
                              + f"![Sensitivity of the tabular verdicts]({args.figure})\n\n"
                              + sensitivity.sensitivity_markdown(table))


def cmd_run_info(args) -> None:
    from . import results
    from .published import run_info

    results.atomic_write_text(args.out, results.canonical_json(run_info(args.source)) + "\n")


def cmd_publish(args) -> None:
    from . import published

    written = published.publish(args.runs, args.results, args.data)
    total = sum(p.stat().st_size for p in written)
    print(f"published {len(written)} tables under {args.data}: {total / 1e6:.2f} MB",
          file=sys.stderr)


def cmd_publish_part(args) -> None:
    from . import config as cfg
    from . import parts, published, results

    config = cfg.load_config(*args.config)
    if args.results:
        config = dict(config, output_root=args.results)
    root = config["output_root"]
    if os.path.realpath(args.data) == os.path.realpath(config["data_dir"]):
        raise SystemExit(f"error: --data {args.data} is the published data of the committed "
                         "figures; a part goes under data/partial/<name> (a complete run is "
                         "published by `snakemake --cores 2 publish`)")
    part = parts.deep_part(config)
    keep = [published.packed_path(p, root, args.data) for p in part.done]
    stale = parts.stale_files(args.data, keep)
    if stale and not args.prune:
        raise SystemExit(f"error: {args.data} holds {len(stale)} file(s) that are not done "
                         f"outputs of this config under {root}, e.g. {stale[0]}: restore "
                         f"the part first (`python -m obe restore-tree --data {args.data} "
                         f"--results {root}`) if they come from an earlier part, or rerun "
                         "with --prune to delete them (git keeps the old ones)")
    written = published.publish(part.done, root, args.data)
    for p in stale:
        p.unlink()
    status = parts.status_markdown(part, root, " + ".join(args.config))
    results.atomic_write_text(os.path.join(args.data, "STATUS.md"), status)
    total = sum(p.stat().st_size for p in written)
    print(f"published {len(written)} files under {args.data} ({total / 1e6:.2f} MB), "
          f"pruned {len(stale)}; {len(part.missing)} deep jobs missing"
          + "".join(f"\n  {m}" for m in part.missing), file=sys.stderr)


def cmd_restore(args) -> None:
    from . import published

    published.restore(args.packed, args.out)


def cmd_restore_tree(args) -> None:
    from . import published

    restored, kept = published.restore_tree(args.data, args.results)
    print(f"restored {len(restored)} tables from {args.data} under {args.results} "
          f"({len(kept)} already there, identical)", file=sys.stderr)


def cmd_sums(args) -> None:
    from . import published

    published.write_sums(args.files, args.out)


def cmd_check(args) -> None:
    from . import published, results

    same, diff, new = published.check_against(args.files, args.sums)
    text = published.check_markdown(same, diff, new, args.sums)
    results.atomic_write_text(args.out, text)
    print(text, end="", file=sys.stderr)


def cmd_table_join(args) -> None:
    import pandas as pd

    from . import aggregate, results

    from . import checks

    halves = {}
    for half, p in (("tabular", args.tabular), ("deep", args.deep)):
        halves[half] = checks.read_csv(p, f"{half} summary table")
        checks.check_summary(halves[half], p)
    try:
        df = aggregate.joined_summary(halves)
    except ValueError as err:
        raise checks.InputError(f"--tabular {args.tabular}, --deep {args.deep}: {err}; "
                                "rebuild both tables with the same code") from None
    results.write_table(df, args.csv)
    results.atomic_write_text(args.md, aggregate.summary_markdown(df, aggregate.BOTH, args.ci,
                                                                  args.reps))


def cmd_plot(args) -> None:
    import pandas as pd

    from . import plots

    from . import checks

    def summary(kind: str, path: str, env: str):
        df = checks.read_csv(path, f"{kind} table")
        (checks.check_curves if kind == "curves" else checks.check_scores)(df, path,
                                                                           {"env": env})
        return df

    def need(arg: str, values: list, n: int | None = 1):
        if not values or (n is not None and len(values) != n):
            raise checks.InputError(f"plot {args.kind}: needs {arg} "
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
        from .sensitivity import figure_sensitivity

        figure_sensitivity(pd.read_csv(args.table), args.out)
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
    t.add_argument("--threads", type=_positive_int, required=True)
    t.add_argument("--choice", help="deep final runs: the grid rule's choice file (JSON)")
    t.add_argument("--checkpoint-every", type=int, default=0,
                   help="deep runs: save the job's state to <out>.ckpt every this many steps "
                        "(0: never; config deep.checkpoint_every); a rerun resumes from it")
    t.set_defaults(func=cmd_train)

    a = sub.add_parser("aggregate", help="run tables of one env -> curves + per-seed scores")
    a.add_argument("--runs", nargs="+", required=True)
    a.add_argument("--curves", required=True)
    a.add_argument("--scores", required=True)
    a.add_argument("--ci", type=_level, required=True)
    a.add_argument("--env-label", help="name of the env in the summaries (e.g. taxi_deep)")
    a.add_argument("--expect", help="JSON list: the run spec the DAG expects in each --runs "
                                    "file, in order (obe.checks.check_run_table)")
    a.add_argument("--choice", help="deep finals: the grid choice file the expected specs "
                                    "take (network, hidden, bootstrap) from")
    a.set_defaults(func=cmd_aggregate)

    g = sub.add_parser("grid", help="grid-search tables -> scores, choice file, grid table")
    g.add_argument("--runs", nargs="+", required=True)
    g.add_argument("--ci", type=_level, required=True)
    g.add_argument("--expect", help="JSON list: the run spec the DAG expects in each --runs "
                                    "file, in order")
    g.add_argument("--scores", required=True, help="output .csv.gz of per-point scores")
    g.add_argument("--choice", required=True, help="output JSON {algo: {network, hidden, bootstrap}}")
    g.set_defaults(func=cmd_grid)

    gt = sub.add_parser("grid-table", help="per-env grid scores + choices -> grid table")
    gt.add_argument("--scores", nargs="+", required=True)
    gt.add_argument("--choices", nargs="+", required=True)
    gt.add_argument("--ci", type=_level, required=True)
    gt.add_argument("--csv", required=True)
    gt.add_argument("--md", required=True)
    gt.set_defaults(func=cmd_grid_table)

    tb = sub.add_parser("table", help="per-seed scores -> summary table (.csv + .md)")
    tb.add_argument("--scores", nargs="+", required=True)
    tb.add_argument("--half", choices=["tabular", "deep"], required=True)
    tb.add_argument("--ci", type=_level, required=True)
    tb.add_argument("--reps", type=_positive_int, required=True)
    tb.add_argument("--seed", type=_nonneg_int, required=True)
    tb.add_argument("--expect", help="JSON list: {env, algos, seeds, budget} the DAG expects "
                                     "of each --scores file, in order")
    tb.add_argument("--csv", required=True)
    tb.add_argument("--md", required=True)
    tb.set_defaults(func=cmd_table)

    rs = sub.add_parser("runs-summary", help="run tables -> per-seed scores -> summary table")
    rs.add_argument("--runs", nargs="+", required=True)
    rs.add_argument("--half", choices=["tabular", "deep"], required=True)
    rs.add_argument("--ci", type=float, required=True)
    rs.add_argument("--reps", type=int, required=True)
    rs.add_argument("--seed", type=int, required=True)
    rs.add_argument("--csv", required=True)
    rs.add_argument("--md", required=True)
    rs.set_defaults(func=cmd_runs_summary)

    se = sub.add_parser("sensitivity", help="per-reading summary tables -> sensitivity table, "
                                            "report section")
    se.add_argument("--readings", required=True, help="JSON: the config's sensitivity readings")
    se.add_argument("--names", nargs="+", required=True, help="the readings, in report order")
    se.add_argument("--summaries", nargs="+", required=True, help="their summary tables (.csv)")
    se.add_argument("--csv", required=True)
    se.add_argument("--md", required=True)
    se.add_argument("--section", required=True, help="output: the report section (.md)")
    se.add_argument("--figure", required=True,
                    help="the sensitivity figure's path relative to the report (for its link)")
    se.set_defaults(func=cmd_sensitivity)

    ri = sub.add_parser("run-info", help="provenance of a results tree (Python, packages, CPU)")
    ri.add_argument("--source", choices=["train", "published"], required=True)
    ri.add_argument("--out", required=True)
    ri.set_defaults(func=cmd_run_info)

    pu = sub.add_parser("publish", help="pack run tables into the committed data/ tree")
    pu.add_argument("--results", required=True, help="the output root the runs live under")
    pu.add_argument("--data", required=True, help="the published data root (data/)")
    pu.add_argument("--runs", nargs="+", required=True)
    pu.set_defaults(func=cmd_publish)

    pp = sub.add_parser("publish-part", help="pack the deep outputs done so far of a run made "
                        "by parts (config/config.yaml and its overlays) under data/partial/<name>")
    pp.add_argument("--config", nargs="+", required=True,
                    help="config/config.yaml, then its overlays (as Snakemake's --configfile)")
    pp.add_argument("--data", required=True, help="e.g. data/partial/<name>")
    pp.add_argument("--results", help="results root (default: the config's output_root)")
    pp.add_argument("--prune", action="store_true",
                    help="delete files under --data that are not done outputs of this config")
    pp.set_defaults(func=cmd_publish_part)

    ro = sub.add_parser("restore", help="unpack one published table to its run-table path")
    ro.add_argument("--packed", required=True)
    ro.add_argument("--out", required=True)
    ro.set_defaults(func=cmd_restore)

    rt = sub.add_parser("restore-tree", help="unpack every table published under a data "
                                             "directory into the results tree (resume a run "
                                             "made by parts)")
    rt.add_argument("--data", required=True, help="e.g. data/partial/<name>")
    rt.add_argument("--results", required=True, help="the output root (results)")
    rt.set_defaults(func=cmd_restore_tree)

    su = sub.add_parser("sums", help="write a sha256sum-format checksum file")
    su.add_argument("--out", required=True)
    su.add_argument("files", nargs="+")
    su.set_defaults(func=cmd_sums)

    ck = sub.add_parser("check", help="regenerated files vs the committed checksums")
    ck.add_argument("--sums", required=True)
    ck.add_argument("--out", required=True, help="output: the verdict (.md)")
    ck.add_argument("files", nargs="+")
    ck.set_defaults(func=cmd_check)

    tj = sub.add_parser("table-join", help="the tabular and deep summary tables as one")
    tj.add_argument("--tabular", required=True, help="the tabular summary table (.csv)")
    tj.add_argument("--deep", required=True, help="the deep summary table (.csv)")
    tj.add_argument("--ci", type=_level, required=True, help="as the tables were made with")
    tj.add_argument("--reps", type=_positive_int, required=True,
                    help="as the tables were made with")
    tj.add_argument("--csv", required=True)
    tj.add_argument("--md", required=True)
    tj.set_defaults(func=cmd_table_join)

    pl = sub.add_parser("plot", help="draw one figure from summary tables")
    pl.add_argument("kind", choices=["entropic_map", "returns", "time_to_max", "fig3",
                                     "sensitivity"])
    pl.add_argument("--table", help="sensitivity: the sensitivity table (.csv)")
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

    from .scaling import add_subcommands as add_scaling

    add_scaling(sub)  # scaling-scores, scaling-table, scaling-plot, scaling-section

    args = p.parse_args(argv)
    run(args)


def run(args) -> None:
    """Run a parsed command. The project's own errors (a bad config, input file, argument or
    run spec; a NaN/inf in a learner) print one line ``error: ...`` and exit with status 2,
    without a traceback (set ``OBE_TRACEBACK=1`` to see it); anything else is a bug and keeps
    its traceback."""
    from .checks import InputError, NumericalError
    from .config import ConfigError

    try:
        args.func(args)
    except (ConfigError, InputError, NumericalError) as err:
        if os.environ.get("OBE_TRACEBACK"):
            raise
        for line in str(err).splitlines() or [type(err).__name__]:
            print(f"error: {line.strip()}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
