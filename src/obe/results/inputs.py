"""Reading what a job is given: tables, JSON files and JSON arguments, each a one-line
:class:`obe.errors.InputError` naming the file or argument when missing, empty, truncated or
garbled, and output folders checked for writing before any work."""
from __future__ import annotations

import json
import math
import os
import zlib
from pathlib import Path


from obe.errors import InputError, _fail
from obe.results.files import _writable_dir, canonical_json


def _short(obj, width: int = 60) -> str:
    text = canonical_json(obj) if not isinstance(obj, str) else repr(obj)
    return text if len(text) <= width else text[:width - 3] + "..."


# =============================================================================== run specs
def check_keys(d: dict, allowed, what: str) -> None:
    """:class:`ValueError` naming every unknown and every missing key of the spec ``d`` (one
    line, ``what`` first): a run spec has exactly the keys ``allowed``."""
    allowed = set(allowed)
    unknown, missing = sorted(set(d) - allowed), sorted(allowed - set(d))
    if unknown or missing:
        parts = ([f"unknown key(s) {unknown}"] if unknown else []) + \
            ([f"missing key(s) {missing}"] if missing else [])
        raise ValueError(f"{what}: {', '.join(parts)}; allowed: {', '.join(sorted(allowed))}")


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: The kinds of value a run spec's key holds (:func:`check_value`): a test and what it says.
#: ``"[kind]"`` is a non-empty list of that kind.
VALUE_KINDS = {
    "int": (_is_int, "an integer"),
    "count": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "seed": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "number": (_is_number, "a finite number"),
    "positive": (lambda v: _is_number(v) and v > 0, "a finite number > 0"),
    "nonneg": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "str": (lambda v: isinstance(v, str) and v != "", "a non-empty string"),
    "object": (lambda v: isinstance(v, dict), "a JSON object"),
}


def check_value(value, kind: str, where: str) -> None:
    """:class:`ValueError` ``<where> must be <kind>, got <value>`` unless ``value`` is of
    ``kind`` (a key of :data:`VALUE_KINDS`, or ``"[kind]"``: a non-empty list of it)."""
    if kind.startswith("["):
        inner = kind[1:-1]
        if not isinstance(value, list) or not value:
            raise ValueError(f"{where} must be a non-empty list (each item "
                             f"{VALUE_KINDS[inner][1]}), got {_short(value)}")
        for i, item in enumerate(value):
            check_value(item, inner, f"{where}[{i}]")
        return
    test, text = VALUE_KINDS[kind]
    if not test(value):
        raise ValueError(f"{where} must be {text}, got {_short(value)}")


def check_fields(d, fields: dict, what: str) -> None:
    """The spec ``d`` has exactly the keys of ``fields`` (:func:`check_keys`), each value of its
    kind (:func:`check_value`, naming ``what`` and the key); :class:`ValueError` otherwise."""
    if not isinstance(d, dict):
        raise ValueError(f"{what} must be a JSON object, got {_short(d)}")
    check_keys(d, fields, what)
    for key, kind in fields.items():
        check_value(d[key], kind, f"{what}: {key}")


def check_writable(path, arg: str) -> None:
    """:class:`InputError` naming ``arg`` unless ``path``'s folder is (or can be made) a
    writable folder: checked before a job spends its time, not when it writes."""
    reason = _writable_dir(str(Path(path).parent))
    if reason:
        raise InputError(f"{arg} {path}: cannot be written ({reason}); choose a writable "
                         "output folder", path, reason)


# =============================================================================== reading
def read_csv(path, what: str = "table", allow_empty: bool = False, columns=(),
             **read_options) -> "pd.DataFrame":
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
        import pandas as pd  # here, not at the top: a restore job imports this module too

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


_JSON_NAMES = {dict: "object", list: "list", str: "string"}


def parse_json_arg(text: str, arg: str, kind: type | None = None):
    """A JSON command-line argument (of Python type ``kind`` where given: ``dict`` for a JSON
    object, ``list``), or an :class:`InputError` naming it."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{arg}: not valid JSON ({err}); pass canonical JSON as the "
                         "Snakefile builds it (obe.results.canonical_json)") from None
    if kind is not None and not isinstance(value, kind):
        raise InputError(f"{arg}: needs a JSON {_JSON_NAMES.get(kind, kind.__name__)}, got "
                         f"{_short(value)}")
    return value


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
