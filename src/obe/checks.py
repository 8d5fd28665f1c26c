"""Checks of everything a job reads, and numerical guards of what a learner computes.

Every reader of a run table or a summary goes through this module, so a damaged, stale or
misplaced file stops the job with one line that names the file and the fix, instead of a
traceback or, worse, a silently different table:

* :func:`read_csv` reads a ``.csv``/``.csv.gz`` table; a missing, empty, truncated or garbled
  file is an :class:`InputError` naming it.
* :func:`check_run_table` checks a training job's table against the spec the DAG expects at
  its path (the recorded ``config`` JSON, env, algo, the complete seed set, every evaluation
  step, the columns, and the NaN/inf contract of each metric, :data:`METRIC_CONTRACT`).
* :func:`check_scores`, :func:`check_curves`, :func:`check_grid_scores`,
  :func:`check_summary` and :func:`read_choice` do the same for the summaries.
* :func:`check_finite_block` (tabular state) and :func:`check_finite_tensors` (deep weights,
  eta) stop a job at the first evaluation period with a NaN or inf, naming the seed, the step
  and the values, so that a non-finite number never reaches a table.
* :func:`check_config` holds the config checks a JSON schema cannot express (contradictory
  settings, unwritable output folders); :func:`obe.config.validate` calls it.

Message format: ``<file or key path>: <what is wrong>; <the fix>``, one line.
``python -m obe`` prints it as ``error: ...`` and exits with status 2 (:func:`obe.cli.main`).
"""
from __future__ import annotations

import json
import os
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from . import results

#: The fix for a damaged or stale file that a rule of the DAG produced.
REDO = "delete it and rerun"


class InputError(ValueError):
    """A bad input file or command-line argument; the message is one line naming it.
    ``path`` and ``problem`` hold the file (or argument) and what is wrong with it."""

    def __init__(self, message: str, path=None, problem: str | None = None):
        super().__init__(message)
        self.path, self.problem = path, problem if problem is not None else message


class NumericalError(ArithmeticError):
    """A NaN or inf in a learner's tables or weights; the message names seed, step and values."""


# =============================================================================== small helpers
def _short(obj, width: int = 60) -> str:
    text = results.canonical_json(obj) if not isinstance(obj, str) else repr(obj)
    return text if len(text) <= width else text[:width - 3] + "..."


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


def _fail(path, problem: str, fix: str = REDO):
    raise InputError(f"{path}: {problem}; {fix}", path, problem)


def check_writable(path, arg: str) -> None:
    """:class:`InputError` naming ``arg`` unless ``path``'s folder is (or can be made) a
    writable folder: checked before a job spends its time, not when it writes."""
    reason = _writable_dir(str(Path(path).parent))
    if reason:
        raise InputError(f"{arg} {path}: cannot be written ({reason}); choose a writable "
                         "output folder", path, reason)


def _list(values, limit: int = 6) -> str:
    values = list(values)
    shown = ", ".join(str(v) for v in values[:limit])
    return f"[{shown}{', ...' if len(values) > limit else ''}]"


# =============================================================================== reading
def read_csv(path, what: str = "table") -> pd.DataFrame:
    """The CSV (or gzip-compressed CSV) table at ``path``; :class:`InputError` if it cannot be
    read: missing, a folder, unreadable, empty, truncated or garbled."""
    p = Path(path)
    if not p.exists():
        _fail(p, f"no such {what}", "run the rule that makes it (snakemake builds missing "
                                    "inputs)")
    if p.is_dir():
        _fail(p, f"is a folder, not a {what}", "delete it and rerun")
    if not os.access(p, os.R_OK):
        _fail(p, f"{what} is not readable (permission denied)", "fix its permissions")
    try:
        df = pd.read_csv(p)
    except (EOFError, OSError, zlib.error, UnicodeDecodeError, pd.errors.ParserError,
            pd.errors.EmptyDataError) as err:
        kind = "gzip-compressed CSV" if p.name.endswith(".gz") else "CSV"
        reason = " ".join(str(err).split()) or type(err).__name__
        _fail(p, f"damaged {what}: cannot be read as {kind} ({reason})")
    if df.empty:
        _fail(p, f"empty {what} (a header and no rows)")
    return df


def read_json(path, what: str = "JSON file"):
    p = Path(path)
    if not p.exists():
        _fail(p, f"no such {what}", "run the rule that makes it (snakemake builds missing "
                                    "inputs)")
    try:
        return json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        _fail(p, f"damaged {what}: not valid JSON ({' '.join(str(err).split())})")


def parse_json_arg(text: str, arg: str):
    """A JSON command-line argument, or an :class:`InputError` naming it."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{arg}: not valid JSON ({err}); pass canonical JSON as the "
                         "Snakefile builds it (obe.results.canonical_json)") from None


def parse_expect(text: str | None, n: int, arg: str, what: str) -> list:
    """``--expect``: a JSON list with one entry per input file (``n`` of them)."""
    if text is None:
        return [None] * n
    value = parse_json_arg(text, arg)
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise InputError(f"{arg}: needs a JSON list of {n} {what} (one per input file, in "
                         f"order), got {got}")
    return value


# =============================================================================== run specs
DEEP_SPEC_KEYS = {"kind", "env", "algo", "hyper", "model", "seeds", "device"}


def _seeds_ok(seeds) -> bool:
    return (isinstance(seeds, list) and bool(seeds) and len(set(seeds)) == len(seeds)
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds))


def _keys(d: dict, allowed: set, what: str) -> None:
    unknown, missing = sorted(set(d) - allowed), sorted(allowed - set(d))
    if unknown or missing:
        parts = ([f"unknown key(s) {unknown}"] if unknown else []) + \
            ([f"missing key(s) {missing}"] if missing else [])
        raise ValueError(f"{what}: {', '.join(parts)}; allowed: {', '.join(sorted(allowed))}")


def validate_spec(spec, arg: str = "--spec") -> None:
    """Check a training job's run spec before anything runs (keys, types, ranges, the model
    and the hyper-parameters, as the learners will read them): :class:`InputError` naming
    ``arg`` and the problem. A deep final spec must already hold its grid choice."""
    if not isinstance(spec, dict):
        raise InputError(f"{arg}: a run spec is a JSON object, got {type(spec).__name__}")
    kind = spec.get("kind")
    if kind not in ("tabular", "deep"):
        raise InputError(f"{arg}: kind is {kind!r}; allowed: 'tabular', 'deep'")
    if not _seeds_ok(spec.get("seeds")):
        raise InputError(f"{arg}: seeds must be a non-empty list of distinct integers >= 0, "
                         f"got {_short(spec.get('seeds'))}")
    try:
        if kind == "tabular":
            from .algorithms.tabular import TabularHyper
            from .environments.tabular import make_model
            from .train import SPEC_KEYS

            _keys(spec, SPEC_KEYS, "tabular run spec")
            steps, every = spec["steps"], spec["eval_every"]
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in (steps, every)) \
                    or steps < 1 or every < 1 or steps % every:
                raise ValueError(f"steps ({steps!r}) must be a positive multiple of eval_every "
                                 f"({every!r})")
            if not isinstance(spec["model"], dict) or not isinstance(spec["hyper"], dict):
                raise ValueError("model and hyper must be JSON objects")
            make_model(spec["env"], **spec["model"])
            TabularHyper.from_relevant(spec["algo"], **spec["hyper"])
        else:
            from .algorithms.deep import ALGOS
            from .train_deep import validate_hyper

            _keys(spec, DEEP_SPEC_KEYS, "deep run spec")
            if spec["algo"] not in ALGOS:
                raise ValueError(f"unknown deep algorithm {spec['algo']!r}; known: "
                                 f"{list(ALGOS)}")
            if not isinstance(spec["hyper"], dict) or not isinstance(spec["model"], dict):
                raise ValueError("model and hyper must be JSON objects")
            hp, _ = validate_hyper(spec["env"], spec["hyper"])
            if (spec["algo"] == "dqn") != (hp.n_members == 1):
                raise ValueError(f"{spec['algo']} with n_members={hp.n_members}: dqn needs "
                                 "exactly 1 member, bdqn/odqn more")
            if spec["env"] == "acrobot" and spec["model"]:
                raise ValueError(f"acrobot takes no model parameters, got {sorted(spec['model'])}")
            if spec["env"] == "taxi":
                from .environments.tabular import taxi

                taxi(**spec["model"])
            device = spec["device"]
            if not isinstance(device, str) or not (
                    device in ("cpu", "cuda") or (device.startswith("cuda:")
                                                  and device[5:].isdigit())):
                raise ValueError(f"device {device!r}; allowed: cpu, cuda, cuda:N")
    except (ValueError, TypeError, KeyError) as err:
        text = " ".join(str(err).split()) or type(err).__name__
        if isinstance(err, KeyError):
            text = f"missing key {err}"
        raise InputError(f"{arg}: {text}") from None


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
    ``{..., "spec": spec}`` (see :func:`obe.cli.cmd_train`)."""
    return config["spec"] if "spec" in config else config


def check_run_table(df: pd.DataFrame, path, spec: dict | None = None) -> dict:
    """Check one training job's table; return the spec it records.

    ``spec`` is what the DAG expects at ``path`` (``None``: the table is only checked
    against the spec it records itself). Raises :class:`InputError`.
    """
    if list(df.columns) != results.COLUMNS:
        _fail(path, f"columns are {list(df.columns)}, expected {results.COLUMNS}")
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
    want = got
    try:
        steps, every = spec_budget(want)
        seeds = [int(s) for s in want["seeds"]]
        env, algo = want["env"], want["algo"]
    except (KeyError, TypeError, ValueError):
        _fail(path, "the recorded run spec lacks env, algo, seeds or the step budget")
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
    return got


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


# =============================================================================== summaries
SCORES_COLUMNS = ["env", "algo", "seed", "final_return", "auc", "steps_to_max", "budget",
                  "reached"]
CURVES_COLUMNS = ["env", "algo", "metric", "step", "n", "mean", "ci_low", "ci_high"]
GRID_COLUMNS = ["env", "algo", "network", "hidden", "bootstrap", "n", "score", "ci_low",
                "ci_high"]


def _columns(df: pd.DataFrame, path, want: list[str]) -> None:
    if sorted(df.columns) != sorted(want):
        missing = sorted(set(want) - set(df.columns))
        extra = sorted(set(df.columns) - set(want))
        _fail(path, f"columns differ from {want} (missing {missing}, unexpected {extra})")


def _finite(df: pd.DataFrame, path, cols: list[str], what: str = "") -> None:
    for c in cols:
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        if not np.isfinite(v).all():
            i = int(np.flatnonzero(~np.isfinite(v))[0])
            _fail(path, f"column {c} has {int((~np.isfinite(v)).sum())} non-finite or "
                        f"non-numeric value(s){what}, e.g. row {i + 2}: {df[c].iloc[i]}")


def _single_env(df: pd.DataFrame, path, env: str | None) -> str:
    envs = sorted(map(str, df.env.unique()))
    if len(envs) != 1:
        _fail(path, f"holds several environments {envs}, expected one")
    if env is not None and envs[0] != env:
        _fail(path, f"is the summary of env {envs[0]!r}, expected {env!r}")
    return envs[0]


def check_scores(df: pd.DataFrame, path, expect: dict | None = None) -> None:
    """Per-seed scores of one env (:func:`obe.aggregate.per_seed_scores`). ``expect``:
    ``{"env", "algos", "seeds", "budget"}`` (:func:`expected_scores`) or ``None``."""
    expect = expect or {}
    _columns(df, path, SCORES_COLUMNS)
    _single_env(df, path, expect.get("env"))
    _finite(df, path, ["seed", "final_return", "auc", "steps_to_max", "budget"])
    if df.duplicated(["algo", "seed"]).any():
        _fail(path, "duplicate (algo, seed) rows")
    if not df.reached.isin([True, False]).all():
        _fail(path, "column reached must be True or False")
    if ((df.steps_to_max < 1) | (df.steps_to_max > df.budget)).any():
        _fail(path, "steps_to_max outside [1, budget]")
    seeds = {a: sorted(g.seed.tolist()) for a, g in df.groupby("algo")}
    first = next(iter(seeds.values()))
    for a, s in seeds.items():
        if s != first:
            _fail(path, f"algorithms have different seed sets ({a}: {_list(s)}, "
                        f"{next(iter(seeds))}: {_list(first)})")
    if "algos" in expect and sorted(seeds) != sorted(expect["algos"]):
        _fail(path, f"holds algorithms {sorted(seeds)}, expected {sorted(expect['algos'])}")
    if "seeds" in expect and first != sorted(expect["seeds"]):
        _fail(path, f"seed set {_list(first)} differs from the configured "
                    f"{_list(sorted(expect['seeds']))}")
    if "budget" in expect and set(df.budget) != {int(expect["budget"])}:
        _fail(path, f"budget {sorted(set(df.budget))} differs from the configured "
                    f"{expect['budget']}")


def check_curves(df: pd.DataFrame, path, expect: dict | None = None) -> None:
    """Learning curves of one env (:func:`obe.aggregate.curves`). NaN is allowed only where
    no seed has a value (``n = 0``: train_return of an interval in which no episode ended);
    inf never. ``expect``: ``{"env", "algos", "seeds"}`` or ``None``."""
    expect = expect or {}
    _columns(df, path, CURVES_COLUMNS)
    _single_env(df, path, expect.get("env"))
    _finite(df, path, ["step", "n"])
    unknown = sorted(set(df.metric) - {results.EVAL_RETURN, results.TRAIN_RETURN})
    if unknown:
        _fail(path, f"unknown metric(s) {unknown}")
    if df.duplicated(["algo", "metric", "step"]).any():
        _fail(path, "duplicate (algo, metric, step) rows")
    vals = df[["mean", "ci_low", "ci_high"]].to_numpy(float)
    if np.isinf(vals).any():
        _fail(path, "inf in mean or confidence bounds")
    empty = df.n.to_numpy() == 0
    if (np.isnan(vals).any(axis=1) & ~empty).any():
        i = int(np.flatnonzero(np.isnan(vals).any(axis=1) & ~empty)[0])
        _fail(path, f"NaN where seeds have values (row {i + 2}: {df.iloc[i].to_dict()})")
    ev = df[df.metric == results.EVAL_RETURN]
    if ev.empty:
        _fail(path, f"no {results.EVAL_RETURN} rows")
    n = set(ev.n)
    if len(n) != 1 or 0 in n:
        _fail(path, f"{results.EVAL_RETURN} is averaged over different seed counts "
                    f"{sorted(n)}, expected the same positive count at every step")
    if (df.n > next(iter(n))).any():
        _fail(path, "a train_return row counts more seeds than eval_return")
    steps = {a: sorted(g.step.tolist()) for a, g in ev.groupby("algo")}
    if len({tuple(s) for s in steps.values()}) != 1:
        _fail(path, "algorithms have different evaluation steps")
    if "algos" in expect and sorted(steps) != sorted(expect["algos"]):
        _fail(path, f"holds algorithms {sorted(steps)}, expected {sorted(expect['algos'])}")
    if "seeds" in expect and next(iter(n)) != len(expect["seeds"]):
        _fail(path, f"averaged over {next(iter(n))} seeds, expected {len(expect['seeds'])}")


def check_grid_scores(df: pd.DataFrame, path, env: str | None = None) -> None:
    """The grid search's per-point scores of one env (:func:`obe.grid.score_grid`)."""
    _columns(df, path, GRID_COLUMNS)
    _single_env(df, path, env)
    _finite(df, path, ["hidden", "n", "score", "ci_low", "ci_high"])
    if df.duplicated(["algo", "network", "hidden", "bootstrap"]).any():
        _fail(path, "duplicate grid points (algo, network, hidden, bootstrap)")


def read_choice(path, algos=None) -> dict:
    """The grid's choice file ``{algo: {"network": str, "hidden": int, "bootstrap": bool}}``,
    checked."""
    from .config import ALL_NETWORKS as networks

    choice = read_json(path, "grid choice file")
    if not isinstance(choice, dict) or not choice:
        _fail(path, "a grid choice file must be a JSON object {algo: {network, hidden, "
                    "bootstrap}}")
    for algo, c in choice.items():
        ok = (isinstance(c, dict) and set(c) == {"network", "hidden", "bootstrap"}
              and c["network"] in networks
              and isinstance(c["hidden"], int) and not isinstance(c["hidden"], bool)
              and c["hidden"] >= 1 and isinstance(c["bootstrap"], bool))
        if not ok:
            _fail(path, f"entry {algo!r} must be {{\"network\": {'|'.join(networks)}, "
                        f"\"hidden\": positive int, \"bootstrap\": true|false}}, got "
                        f"{_short(c)}")
    for algo in algos or []:
        if algo not in choice:
            _fail(path, f"has no setting for {algo!r} (has {sorted(choice)})")
    return choice


def check_summary(df: pd.DataFrame, path) -> None:
    """A per-half summary table (:func:`obe.aggregate.summary_table`): one row per (env,
    algo), no inf, NaN only in the probability-of-improvement columns (the method's own row)
    and in the Kaplan-Meier columns (a median not reached within the budget)."""
    for col in ("env", "algo", "n"):
        if col not in df.columns:
            _fail(path, f"column {col!r} missing: not a summary table")
    if df.duplicated(["env", "algo"]).any():
        _fail(path, "duplicate (env, algo) rows")
    num = df.select_dtypes(include="number")
    if np.isinf(num.to_numpy(float)).any():
        _fail(path, "inf in a summary table")
    may_nan = [c for c in num.columns if c.startswith(("p_improve", "km_"))]
    _finite(df, path, [c for c in num.columns if c not in may_nan])


# =============================================================================== expectations
def expected_scores(config: dict, half: str, env: str) -> dict:
    """What the per-seed scores of ``env`` must hold under ``config``: env label, algorithms,
    seeds and budget (the Snakefile passes this to the table rules as ``--expect``)."""
    from .config import DEEP_ENV_LABEL, seed_list

    if half == "tabular":
        tab = config["tabular"]
        return {"env": env, "algos": list(tab["algorithms"]), "seeds": seed_list(tab["seeds"]),
                "budget": int(tab["envs"][env]["steps"])}
    final = config["deep"]["final"]
    return {"env": DEEP_ENV_LABEL[env], "algos": list(config["deep"]["algos"]),
            "seeds": seed_list(final["seeds"]), "budget": int(final["n_steps"])}


# =============================================================================== numerical guards
def _non_finite_report(named: dict, step: int, seeds, limit: int = 3) -> str | None:
    """None if every array of ``named`` ({name: array with a leading seed axis}) is finite,
    else one line naming the first seed (in block order) with a NaN/inf, the step and up to
    ``limit`` of its values."""
    seeds = list(seeds)
    bad = {}  # name -> (array, indices of its non-finite entries)
    for name, arr in named.items():
        a = np.asarray(arr, dtype=float)
        if a.ndim == 0 or a.shape[0] != len(seeds):
            raise ValueError(f"{name}: expected a leading axis of {len(seeds)} seeds, got "
                             f"shape {a.shape}")
        idx = np.argwhere(~np.isfinite(a))
        if len(idx):
            bad[name] = (a, idx)
    if not bad:
        return None
    positions = sorted({int(k[0]) for _, idx in bad.values() for k in idx})
    first = positions[0]
    shown = []
    for name, (a, idx) in bad.items():
        for k in idx[idx[:, 0] == first]:
            if len(shown) < limit:
                where = ", ".join(str(int(i)) for i in k[1:])
                shown.append(f"{name}[{where}] = {a[tuple(k)]}")
    total = sum(len(idx) for _, idx in bad.values())
    others = [seeds[i] for i in positions[1:]]
    more = f"; also seeds {_list(others)}" if others else ""
    return (f"non-finite values at step {step}, seed {seeds[first]}: {'; '.join(shown)} "
            f"({total} non-finite entries in all{more}); the job stops and writes no table: "
            f"check the run's hyper-parameters")


def check_finite_block(state, step: int, seeds) -> None:
    """Tabular guard: raise :class:`NumericalError` if a table of ``state``
    (:class:`obe.algorithms.tabular.BlockState`: Q or Q~ per member, Q_E, the running
    episode return) holds a NaN or inf after ``step`` steps; names seed, step and values."""
    named = {"q": state.q, "q_e": state.q_e, "episode_return": state.ep_return}
    msg = _non_finite_report(named, step, seeds)
    if msg:
        raise NumericalError(msg)


def check_finite_tensors(named: dict, step: int, seeds) -> None:
    """Deep guard: raise :class:`NumericalError` if a tensor of ``named`` ({name: tensor with
    a leading seed axis}, e.g. the population's weights and ODQN's eta) holds a NaN or inf."""
    import torch

    arrays = {}
    for name, t in named.items():
        if isinstance(t, torch.Tensor):
            if bool(torch.isfinite(t).all()):
                continue
            t = t.detach().to("cpu", torch.float64).numpy()
        arrays[name] = t
    msg = _non_finite_report(arrays, step, seeds)
    if msg:
        raise NumericalError(msg)


# =============================================================================== config
def _writable_dir(path: str) -> str | None:
    """None if ``path`` is (or can be created as) a writable folder, else the reason."""
    p = Path(path).absolute()
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is a file, not a folder"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable"
    return None


def check_config(config: dict, source: str = "config") -> None:
    """What the schema cannot express: contradictory settings and unwritable output folders.
    Raises :class:`obe.config.ConfigError` naming the key path and what is allowed."""
    from .config import ConfigError, seed_list

    def bad(key: str, problem: str):
        raise ConfigError(f"{source}: {key}: {problem}")

    for key in ("output_root", "figures_dir", "report_dir"):
        reason = _writable_dir(config[key])
        if reason:
            bad(key, f"{config[key]!r} cannot be written ({reason}); choose a writable folder")
    trace = config["theory"]["oql_trace"]
    names = ["config"] if trace["include_config_schedule"] else []
    for i, sch in enumerate(trace["extra_schedules"]):
        if sch["name"] in names:
            bad(f"theory/oql_trace/extra_schedules/{i}/name",
                f"{sch['name']!r} is taken (" + ("reserved for the config's own schedule while "
                "include_config_schedule is true" if sch["name"] == "config" and
                trace["include_config_schedule"] else "by an earlier schedule") +
                "); schedule names must be unique")
        names.append(sch["name"])
    if not names:
        bad("theory/oql_trace/extra_schedules", "no schedule to trace (include_config_schedule "
                                                "is false); add one")
    bt = config["theory"]["bonus_taylor"]["etas"]
    if not bt["min"] < bt["max"]:
        bad("theory/bonus_taylor/etas", f"min ({bt['min']}) must be below max ({bt['max']})")

    deep = config["deep"]
    common = deep["common"]
    for sec in ("grid", "final"):
        n = deep[sec]["n_steps"]
        if n % common["eval_every"]:
            bad(f"deep/{sec}/n_steps", f"{n} must be a multiple of deep/common/eval_every "
                                       f"({common['eval_every']})")
    for sec in ("grid", "final"):
        n = deep[sec]["n_steps"]
        if common["initial_replay"] >= n:
            bad("deep/common/initial_replay", f"{common['initial_replay']} random warm-up steps "
                                              f"leave nothing to learn in deep/{sec}/n_steps "
                                              f"({n}); must be below it")
        if common["target_update"] > n - common["initial_replay"]:
            bad("deep/common/target_update", f"{common['target_update']} gradient steps between "
                                             f"target (and eta) updates: never reached in "
                                             f"deep/{sec}/n_steps ({n}) minus initial_replay "
                                             f"({common['initial_replay']})")
    if common["eps_start"] < common["eps_end"]:
        bad("deep/common/eps_start", f"{common['eps_start']} is below eps_end "
                                     f"({common['eps_end']}): epsilon would rise during training")
    if not common["eta_min"] <= common["eta_init"] <= common["eta_max"]:
        bad("deep/common/eta_init", f"{common['eta_init']} must lie in [eta_min, eta_max] = "
                                    f"[{common['eta_min']}, {common['eta_max']}]")
    if common["initial_replay"] < common["batch_size"]:
        bad("deep/common/initial_replay", f"{common['initial_replay']} must be >= batch_size "
                                          f"({common['batch_size']})")
    if common["replay_capacity"] < common["initial_replay"]:
        bad("deep/common/replay_capacity", f"{common['replay_capacity']} must be >= "
                                           f"initial_replay ({common['initial_replay']})")
    for algo, over in deep["algos"].items():
        m = over.get("n_members", common["n_members"])
        if algo == "odqn" and m < 3:
            where = "deep/algos/odqn/n_members" if "n_members" in over else \
                "deep/common/n_members"
            bad(where, f"ODQN needs >= 3 members (Q_E and >= 2 unbiased), got {m}")
    device = deep["device"]
    if not (device == "cpu" or device == "cuda" or
            (device.startswith("cuda:") and device[5:].isdigit())):
        bad("deep/device", f"{device!r} is not a device; allowed: cpu, cuda, cuda:N")
    if "taxi" in deep["envs"] and "taxi" not in config["tabular"]["envs"]:
        bad("deep/envs/taxi", "deep Taxi is built from tabular/envs/taxi/model, which is "
                              "missing; add tabular/envs/taxi or drop deep/envs/taxi")
    # checked with use_grid false too: a bad extension is an error before it is ever used
    grid = deep["grid"]
    for env, exts in grid["extend"].items():
        where = f"deep/grid/extend/{env}"
        if env not in deep["envs"]:
            bad(where, f"{env!r} is not a deep env ({_list(sorted(deep['envs']))})")
        for i, ext in enumerate(exts):
            if ext["algo"] not in grid["algorithms"]:
                bad(f"{where}/{i}/algo", f"{ext['algo']!r} is not a grid algorithm "
                                         f"({_list(grid['algorithms'])})")
            if ext["network"] not in grid["network"].get(env, []):
                bad(f"{where}/{i}/network", f"{ext['network']!r} is not in "
                                            f"deep/grid/network/{env}")
            if ext["hidden"] in grid["hidden"].get(env, []):
                bad(f"{where}/{i}/hidden", f"{ext['hidden']} is already in "
                                           f"deep/grid/hidden/{env}")
    final = deep["final"]
    if final["use_grid"]:
        for env in deep["envs"]:
            if env not in grid["hidden"]:
                bad("deep/grid/hidden", f"no entry for deep env {env!r}; add "
                                        f"deep/grid/hidden/{env}: [sizes]")
            if env not in grid["network"]:
                bad("deep/grid/network", f"no entry for deep env {env!r}; add "
                                         f"deep/grid/network/{env}: [networks]")
        needs = {"dqn": "dqn", "bdqn": "bdqn", "odqn": "bdqn"}
        for algo in deep["algos"]:
            if needs[algo] not in grid["algorithms"]:
                bad("deep/grid/algorithms", f"{algo} takes its setting from the grid's "
                                            f"{needs[algo]} points; add {needs[algo]!r}")
        overlap = sorted(set(seed_list(grid["seeds"])) & set(seed_list(final["seeds"])))
        if overlap:
            bad("deep/grid/seeds and deep/final/seeds",
                f"share seeds {_list(overlap)}; the grid must pick on seeds disjoint from "
                "deep/final/seeds (move deep/grid/seeds/first or deep/final/seeds/first)")
    else:
        for env in deep["envs"]:
            if env not in final["pin"]:
                bad("deep/final/pin", f"no entry for deep env {env!r} (use_grid is false); "
                                      f"add deep/final/pin/{env}: {{network, hidden, bootstrap}}")
