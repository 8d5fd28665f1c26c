"""Reading what a job is given: tables, JSON files and JSON arguments, each a one-line
:class:`obe.errors.InputError` naming the file or argument when missing, empty, truncated or
garbled, and output folders checked for writing before any work."""
from __future__ import annotations

import json
import os
import zlib
from pathlib import Path

import pandas as pd

from obe.errors import InputError, _fail
from obe.results.table import _writable_dir, canonical_json


def _short(obj, width: int = 60) -> str:
    text = canonical_json(obj) if not isinstance(obj, str) else repr(obj)
    return text if len(text) <= width else text[:width - 3] + "..."


def check_writable(path, arg: str) -> None:
    """:class:`InputError` naming ``arg`` unless ``path``'s folder is (or can be made) a
    writable folder: checked before a job spends its time, not when it writes."""
    reason = _writable_dir(str(Path(path).parent))
    if reason:
        raise InputError(f"{arg} {path}: cannot be written ({reason}); choose a writable "
                         "output folder", path, reason)


# =============================================================================== reading
def read_csv(path, what: str = "table", allow_empty: bool = False, columns=(),
             **read_options) -> pd.DataFrame:
    """The CSV (or gzip-compressed CSV) table at ``path``; :class:`InputError` if it cannot be
    read: missing, a folder, unreadable, empty (unless ``allow_empty``: a header and no rows),
    truncated or garbled, or without one of ``columns``. ``read_options`` go to
    :func:`pandas.read_csv`."""
    p = Path(path)
    if not p.exists():
        _fail(p, f"no such {what}", "run the rule that makes it (snakemake builds missing "
                                    "inputs)")
    if p.is_dir():
        _fail(p, f"is a folder, not a {what}", "delete it and rerun")
    if not os.access(p, os.R_OK):
        _fail(p, f"{what} is not readable (permission denied)", "fix its permissions")
    try:
        df = pd.read_csv(p, **read_options)
    except (EOFError, OSError, zlib.error, UnicodeDecodeError, pd.errors.ParserError,
            pd.errors.EmptyDataError) as err:
        kind = "gzip-compressed CSV" if p.name.endswith(".gz") else "CSV"
        reason = " ".join(str(err).split()) or type(err).__name__
        _fail(p, f"damaged {what}: cannot be read as {kind} ({reason})")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        _fail(p, f"not a {what}: column(s) {missing} missing (has {list(df.columns)[:8]})")
    if df.empty and not allow_empty:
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
