"""The run-table contract: what every reader of a training job's table checks.

:func:`check_run_table` checks a table against the spec the DAG expects at its path (the
recorded ``config`` JSON, env, algo, the complete seed set, every evaluation step, the columns,
and the NaN/inf contract of each metric, :data:`METRIC_CONTRACT`); :func:`read_run_tables`
reads and checks any number of them. A damaged, stale or misplaced table stops the job with one
line that names the file and the fix (:mod:`obe.errors`), instead of a traceback or, worse, a
silently different table. The summaries' contract is :mod:`obe.results.summaries`.
"""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from obe import results
from obe.errors import InputError, _fail, _list
from obe.results.inputs import _short, read_csv


#: Top-level spec keys in the order their differences are reported (the telling ones first).
SPEC_KEY_ORDER = ("kind", "env", "algo", "seeds", "steps", "eval_every", "model", "hyper")


def spec_differences(got, want, path: str = "") -> list[str]:
    """Key paths where ``got`` differs from ``want`` (plain JSON data), e.g.
    ``["algo is 'ql', expected 'oql'", "hyper/eta missing"]``."""
    if isinstance(got, dict) and isinstance(want, dict):
        out = []
        first = {k: i for i, k in enumerate(SPEC_KEY_ORDER)} if not path else {}
        for k in sorted(set(got) | set(want), key=lambda k: (first.get(k, len(first)), str(k))):
            p = f"{path}/{k}" if path else str(k)
            if k not in got:
                out.append(f"{p} missing")
            elif k not in want:
                out.append(f"{p} not expected")
            else:
                out += spec_differences(got[k], want[k], p)
        return out
    if results.canonical_json(got) != results.canonical_json(want):
        return [f"{path or 'the spec'} is {_short(got)}, expected {_short(want)}"]
    return []


# =============================================================================== run tables
#: What each metric of a run table may hold (``results.METRICS``): ``finite`` everywhere, or
#: ``nan_ok``: NaN allowed (train_return of an interval in which no training episode ended),
#: inf never.
METRIC_CONTRACT = {
    results.EVAL_RETURN: "finite",
    results.TRAIN_RETURN: "nan_ok",
    results.STEPS_TO_MAX: "finite",
    results.MAX_REACHED: "finite",
}


def spec_budget(spec: dict) -> tuple[int, int]:
    """(training steps, evaluation period) of a tabular or deep run spec."""
    if spec.get("kind") == "deep":
        return int(spec["hyper"]["n_steps"]), int(spec["hyper"]["eval_every"])
    return int(spec["steps"]), int(spec["eval_every"])


def recorded_spec(config: dict) -> dict:
    """The run spec a table records: tabular tables record the spec itself, deep tables
    ``{..., "spec": spec}`` (see :func:`obe.cli.training.cmd_train`)."""
    return config["spec"] if "spec" in config else config


def check_run_table(df: pd.DataFrame, path, spec: dict | None = None) -> dict:
    """Check one training job's table; return the spec it records.

    ``spec`` is what the DAG expects at ``path`` (``None``: the table is only checked
    against the spec it records itself). Raises :class:`InputError`.
    """
    if list(df.columns) != results.COLUMNS:
        _fail(path, f"columns are {list(df.columns)}, expected {results.COLUMNS}")
    got = _recorded_spec(df, path, spec)
    try:
        steps, every = spec_budget(got)
        seeds = [int(s) for s in got["seeds"]]
        env, algo = got["env"], got["algo"]
    except (KeyError, TypeError, ValueError):
        _fail(path, "the recorded run spec lacks env, algo, seeds or the step budget")
    _check_columns(df, path, env, algo)
    _check_rows(df, path, seeds, steps, every)
    _check_values(df, path, steps)
    return got


def _recorded_spec(df: pd.DataFrame, path, spec: dict | None) -> dict:
    """The one run spec the table's config column records (against ``spec`` if given)."""
    configs = df["config"].unique()
    if len(configs) != 1:
        _fail(path, f"rows record {len(configs)} different run specs (config column), "
                    "expected one")
    try:
        config = json.loads(configs[0])
        got = recorded_spec(config)
        if not isinstance(got, dict):
            raise TypeError
    except (TypeError, json.JSONDecodeError):
        _fail(path, "the config column is not a JSON run spec")
    if spec is not None:
        diffs = spec_differences(got, spec)
        if diffs:
            _fail(path, f"holds a run of another spec than the DAG expects here ("
                        f"{'; '.join(diffs[:4])}{'; ...' if len(diffs) > 4 else ''})")
    return got


def _check_columns(df: pd.DataFrame, path, env: str, algo: str) -> None:
    """env/algo as the spec says, integer seed/step, numeric value, known metrics."""
    for col, value in (("env", env), ("algo", algo)):
        found = sorted(map(str, df[col].unique()))
        if found != [value]:
            _fail(path, f"column {col} holds {found}, the spec says {value!r}")
    for col in ("seed", "step"):
        if not pd.api.types.is_integer_dtype(df[col]):
            _fail(path, f"column {col} is not integer ({df[col].dtype})")
    if not pd.api.types.is_float_dtype(df["value"]) and not pd.api.types.is_integer_dtype(
            df["value"]):
        _fail(path, f"column value is not numeric ({df['value'].dtype})")
    unknown = sorted(set(df.metric) - set(results.METRICS))
    if unknown:
        _fail(path, f"unknown metric(s) {unknown}; known: {list(results.METRICS)}")


def _check_rows(df: pd.DataFrame, path, seeds: list[int], steps: int, every: int) -> None:
    """The spec's seeds, each metric once per seed at each of its steps."""
    found_seeds = set(df.seed.tolist())
    if found_seeds != set(seeds):
        missing, extra = sorted(set(seeds) - found_seeds), sorted(found_seeds - set(seeds))
        parts = ([f"missing {_list(missing)}"] if missing else []) + \
            ([f"not in the spec {_list(extra)}"] if extra else [])
        _fail(path, f"seed set incomplete or wrong ({', '.join(parts)})")
    if df.duplicated(["seed", "metric", "step"]).any():
        _fail(path, "duplicate (seed, metric, step) rows")
    eval_steps = list(range(0, steps + 1, every))
    steps_of = {results.EVAL_RETURN: eval_steps, results.TRAIN_RETURN: eval_steps[1:],
                results.STEPS_TO_MAX: [steps], results.MAX_REACHED: [steps]}
    for metric, want_steps in steps_of.items():
        m = df[df.metric == metric]
        if len(m) != len(seeds) * len(want_steps) or not set(m.step) <= set(want_steps):
            _fail(path, f"{metric} has {len(m)} rows at steps {_list(sorted(set(m.step)))}, "
                        f"expected {len(seeds) * len(want_steps)}: one per seed at steps "
                        f"{_list(want_steps)} (truncated, or another budget)")


def _check_values(df: pd.DataFrame, path, steps: int) -> None:
    """Each metric's values as :data:`METRIC_CONTRACT` allows; the max-reward pair coherent."""
    for metric, contract in METRIC_CONTRACT.items():
        v = df.value[df.metric == metric].to_numpy(float)
        bad = ~np.isfinite(v) if contract == "finite" else np.isinf(v)
        if bad.any():
            rows = df[(df.metric == metric)][bad]
            r = rows.iloc[0]
            allowed = "finite values" if contract == "finite" else "finite values or NaN"
            _fail(path, f"{int(bad.sum())} non-finite {metric} value(s), e.g. seed {r.seed} "
                        f"step {r.step}: {r.value} (allowed: {allowed})")
    reached = df.value[df.metric == results.MAX_REACHED].to_numpy(float)
    if not np.isin(reached, (0.0, 1.0)).all():
        _fail(path, f"{results.MAX_REACHED} must be 0 or 1")
    tmax = df[df.metric == results.STEPS_TO_MAX].set_index("seed").value
    hit = df[df.metric == results.MAX_REACHED].set_index("seed").value.reindex(tmax.index)
    if ((tmax < 1) | (tmax > steps) | (tmax != np.round(tmax))).any():
        _fail(path, f"{results.STEPS_TO_MAX} must be an integer in [1, {steps}]")
    if ((hit == 0) & (tmax != steps)).any():
        _fail(path, f"{results.STEPS_TO_MAX} of a seed that never reached the maximum reward "
                    f"must be the budget {steps}")


#: What identifies a run in a set of tables: one run per (env, algo, seed) for the learning
#: curves; the grid search has one per (run spec, seed), its points sharing the grid seeds.
PER_ALGO_SEED = ("env", "algo", "seed")
PER_SPEC_SEED = ("config", "seed")


def read_run_tables(paths, specs=None, unique=PER_ALGO_SEED) -> pd.DataFrame:
    """Read and check run tables (``specs``: the DAG's expectation per path, or ``None``),
    then check them together: no run (``unique`` columns) in two tables, which also catches a
    table copied to a second path when nothing was expected."""
    paths = list(paths)
    if not paths:
        raise InputError("--runs: no run tables given")
    if len(set(map(str, paths))) != len(paths):
        raise InputError(f"--runs: a file is given twice ({_list(paths)})")
    specs = list(specs) if specs is not None else [None] * len(paths)
    frames, seen = [], {}
    for p, spec in zip(paths, specs):
        df = read_csv(p, "run table")
        check_run_table(df, p, spec)
        frames.append(df)
        keys = df[list(unique)].drop_duplicates()
        for key in keys.itertuples(index=False):
            if tuple(key) in seen:
                what = "the same run spec" if "config" in unique else f"{df.env.iloc[0]}/" \
                    f"{df.algo.iloc[0]}"
                _fail(p, f"seed {key.seed} of {what} is also in {seen[tuple(key)]} (a copied or "
                         "stale table)", "delete the stale one and rerun")
            seen[tuple(key)] = p
    return pd.concat(frames, ignore_index=True)
