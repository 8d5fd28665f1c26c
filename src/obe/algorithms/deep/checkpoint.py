"""Checkpoints of a deep training job (issue 22, item 4): save its complete state every K
steps, and let a rerun of the killed job continue from the last one, byte-identical.

What is saved: one pickle of the whole mutable state of the loop of
:func:`obe.training.deep.run_deep_block`, taken together so that shared objects stay shared
(the per-seed generators are held both by the agent's noise streams and by the environment):
the agent (online and target weights, the target table, Adam's moments and step count, the
replay memory with its bootstrap masks, write position and size, the pre-drawn noise buffers
and their positions, the followed members, psi, ODQN's eta, violation counter and constraint
count, the update counter), the environment (states, elapsed steps, pre-drawn uniforms), the
evaluation generators, and the loop's own variables (the next step, the current observations,
the running returns, the first-max steps and every table row recorded so far). numpy's
``Generator`` pickles its bit generator's state and its ``SeedSequence`` (with its spawn
counter, which Acrobot's evaluation advances); torch tensors pickle their exact bits.

Atomicity: written to ``<path>.tmp`` in the same directory, flushed and ``fsync``-ed, then
``os.replace``-d over ``path`` (a kill leaves either the old or the new checkpoint, never a
torn one), then the directory is ``fsync``-ed.

Identity: the checkpoint records a key, the SHA-256 of the job's identity (env, algo, hyper,
seeds, model, device, thread count, kernel switch, torch/numpy/numba versions, numba's
code-generation target (:func:`obe.numba_target.codegen_target`: a retry on a node of another
CPU, e.g. a SLURM requeue, would continue in other bits), this module's format and
:func:`code_hash`, the training code's source). A checkpoint whose key differs is
refused with one line naming the file (:class:`CheckpointMismatch`); it is never silently
used or overwritten. The code hash matters: a pickle restores objects without running their
constructors, so a checkpoint of older code either breaks on an attribute the new code added
or, worse, resumes a run half on one code version and half on another (seen on a benchmark
checkpoint made before issue 23's options; docs/deep_speed.md).

The files are pickles: load only checkpoints this project wrote (they live under
``results/``, next to the job's table).
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
from pathlib import Path

__all__ = ["FORMAT", "CODE", "CheckpointMismatch", "code_hash", "job_key", "save", "load",
           "remove", "path_for"]

#: Bump when the saved state's layout changes (old checkpoints are then refused).
FORMAT = 1


class CheckpointMismatch(RuntimeError):
    """A checkpoint of another job (another spec, code version or thread count)."""


def path_for(out: str | os.PathLike) -> Path:
    """The checkpoint of the job writing table ``out``: ``<out>.ckpt`` (same directory, so under
    ``results/``; a retry of the same job, e.g. SLURM's after a time-out, finds it)."""
    return Path(str(out) + ".ckpt")


#: The sources a deep run's results depend on (relative to the ``obe`` package): the
#: networks, agents and kernels, the training loop and its guards, the environments, the shared
#: maths: every module :mod:`obe.training.deep` imports, directly or not, except the error
#: types and the run-table writer (tests/training/test_deep_checkpoint.py checks it against the
#: import graph). Not the tabular kernel: a change there must not void a deep checkpoint.
CODE = ("algorithms/deep", "training/deep.py", "training/deep_hyper.py", "training/guards.py",
        "environments", "operators.py", "torch_ops.py", "catalog.py", "numba_target.py")


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 of the training code's ``.py`` files (:data:`CODE`), path and bytes."""
    root = Path(__file__).resolve().parents[2]  # src/obe
    files = []
    for part in CODE:
        p = root / part
        files.extend(sorted(p.rglob("*.py")) if p.is_dir() else [p])
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def job_key(identity: dict, code: bool = True) -> str:
    """SHA-256 of the job's identity (canonical JSON), the library versions and (``code``) the
    training code's hash. ``code=False`` only for benchmarks that restore an older checkpoint
    on purpose (benchmarks/deep_late_throughput.py)."""
    import numba
    import numpy
    import torch

    from obe.numba_target import codegen_target

    full = dict(identity, _format=FORMAT, _torch=torch.__version__, _numpy=numpy.__version__,
                _numba=numba.__version__, _codegen=codegen_target())
    if code:
        full["_code"] = code_hash()
    text = json.dumps(full, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def save(path: str | os.PathLike, key: str, step: int, state) -> None:
    """Atomically write ``state`` (any picklable object) as the checkpoint after ``step``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        pickle.dump({"format": FORMAT, "key": key, "step": int(step), "state": state}, f,
                    protocol=pickle.HIGHEST_PROTOCOL)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:  # a file system without directory fsync
        pass


def load(path: str | os.PathLike, key: str):
    """``(step, state)`` of the checkpoint at ``path``, or ``None`` if there is none.

    Raises :class:`CheckpointMismatch` (one line) if it belongs to another job."""
    path = Path(path)
    if not path.exists():
        return None
    with open(path, "rb") as f:
        try:
            data = pickle.load(f)
        except Exception as err:  # noqa: BLE001 - a truncated or foreign file
            raise CheckpointMismatch(f"{path}: not a readable checkpoint ({type(err).__name__}); "
                                     "delete it to start the job afresh") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("key") != key:
        raise CheckpointMismatch(f"{path}: a checkpoint of another run spec, code version or "
                                 "numba target (CPU); delete it to start the job afresh")
    return data["step"], data["state"]


def remove(path: str | os.PathLike) -> None:
    """Delete the checkpoint (and a stale ``.tmp``), if any."""
    path = Path(path)
    for p in (path, path.with_name(path.name + ".tmp")):
        try:
            p.unlink()
        except FileNotFoundError:
            pass
