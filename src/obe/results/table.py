"""The tidy run table every training job writes, and atomic file writes.

One row per (seed, step, metric): columns ``env, algo, seed, step, metric,
value, config``. ``config`` is the canonical JSON (sorted keys) of everything
the job ran with, repeated on every row (gzip makes the repetition free), so a
table is self-describing. Files are ``.csv.gz`` written with a zero gzip mtime
so identical results give byte-identical files.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from obe.errors import InputError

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


def canonical_json(obj) -> str:
    """Deterministic JSON (sorted keys, no whitespace) of plain config data."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_to_plain)


def _to_plain(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (tuple, set)):
        return list(o)
    raise TypeError(f"not JSON-serialisable in a config: {o!r}")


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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temp file in the same folder and a rename, so a killed
    job never leaves a file that looks complete (a SIGKILL can leave the hidden temp file
    ``.<name>.*.tmp``, never ``path``). The file gets the usual permissions (``0666 & ~umask``),
    not the temp file's 0600, so others on a shared file system can read the results.
    A folder that cannot be written is an :class:`obe.errors.InputError` naming it."""
    path = Path(path)
    if path.is_dir():  # else the rename fails after the work, naming the temp file
        raise InputError(f"{path}: is a folder; give a file path for this output") from None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as err:
        reason = _writable_dir(str(path.parent)) or err.strerror or str(err)
        raise InputError(f"{path}: cannot be written ({reason}); choose a writable output "
                         "folder") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_table(df: pd.DataFrame, path: str | os.PathLike) -> None:
    """Write a tidy table atomically; ``.csv.gz`` (reproducible bytes) or ``.csv``."""
    import gzip

    path = Path(path)
    text = df.to_csv(index=False, lineterminator="\n").encode()
    if path.name.endswith(".gz"):
        text = gzip.compress(text, compresslevel=6, mtime=0)
    atomic_write_bytes(path, text)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode())
