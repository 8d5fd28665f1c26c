"""The tidy run table every training job writes, and atomic file writes.

One row per (seed, step, metric): columns ``env, algo, seed, step, metric,
value, config``. ``config`` is the canonical JSON (sorted keys) of everything
the job ran with, repeated on every row (gzip makes the repetition free), so a
table is self-describing. Files are ``.csv.gz`` written with a zero gzip mtime
so identical results give byte-identical files.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from obe.results.files import (atomic_write_bytes, atomic_write_text,  # noqa: F401 - re-exported
                               canonical_json)

COLUMNS = ["env", "algo", "seed", "step", "metric", "value", "config"]

#: Greedy (unbiased / majority-vote) policy's expected return, at each evaluation step.
EVAL_RETURN = "eval_return"
#: Mean undiscounted return of the training episodes that ended in (previous eval, this eval].
TRAIN_RETURN = "train_return"
#: Training steps until a reward >= the MDP's maximum reward was first observed
#: (censored at the budget: then equal to the budget and ``MAX_REWARD_REACHED`` = 0).
STEPS_TO_MAX = "steps_to_max_reward"
#: 1 if the maximum reward was observed within the budget, else 0.
MAX_REACHED = "max_reward_reached"

METRICS = (EVAL_RETURN, TRAIN_RETURN, STEPS_TO_MAX, MAX_REACHED)


def make_table(env: str, algo: str, config: dict, rows: dict[str, np.ndarray]) -> pd.DataFrame:
    """Assemble the tidy table from columns ``seed, step, metric, value`` (arrays)."""
    df = pd.DataFrame({
        "env": env,
        "algo": algo,
        "seed": np.asarray(rows["seed"], dtype=np.int64),
        "step": np.asarray(rows["step"], dtype=np.int64),
        "metric": np.asarray(rows["metric"], dtype=object),
        "value": np.asarray(rows["value"], dtype=np.float64),
        "config": canonical_json(config),
    })
    return df[COLUMNS].sort_values(["seed", "metric", "step"], kind="stable").reset_index(drop=True)


def write_table(df: pd.DataFrame, path: str | os.PathLike) -> None:
    """Write a tidy table atomically; ``.csv.gz`` (reproducible bytes) or ``.csv``."""
    import gzip

    path = Path(path)
    text = df.to_csv(index=False, lineterminator="\n").encode()
    if path.name.endswith(".gz"):
        text = gzip.compress(text, compresslevel=6, mtime=0)
    atomic_write_bytes(path, text)
