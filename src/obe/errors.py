"""The two errors every stage raises, and the one-line message format they share.

Message format: ``<file or key path>: <what is wrong>; <the fix>``, one line.
``python -m obe`` prints it as ``error: ...`` and exits with status 2 (:func:`obe.cli.main`).
"""
from __future__ import annotations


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


def _fail(path, problem: str, fix: str = REDO):
    raise InputError(f"{path}: {problem}; {fix}", path, problem)


def _list(values, limit: int = 6) -> str:
    values = list(values)
    shown = ", ".join(str(v) for v in values[:limit])
    return f"[{shown}{', ...' if len(values) > limit else ''}]"


class ConfigError(ValueError):
    """A config file that does not satisfy the schema; the message names the key."""
