"""Property-based fuzz of every ``python -m obe`` subcommand (issue 25): random bad arguments
(missing files, folders where files belong, empty, garbled or non-JSON files, paths under a
regular file, non-finite, negative, huge or non-numeric numbers) give exactly one ``error:``
line naming the argument or the file, exit status 2, no traceback, and nothing written.

The subcommands and their arguments are read off the one parser (``obe.cli.parser``), so a new
subcommand is fuzzed without editing this file. In-process (``obe.cli.run``, the error boundary
``python -m obe`` uses), seeded (``derandomize``), bounded to about a minute.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from obe.cli import parser, run

PARSER = parser()
SUBPARSERS = next(a for a in PARSER._actions
                  if isinstance(a, argparse._SubParsersAction)).choices


def _options(sub: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in sub._actions if a.option_strings and not isinstance(
        a, (argparse._HelpAction, argparse._StoreTrueAction, argparse._StoreFalseAction))]


def _leaf_commands():
    """(argv prefix, subparser) of every runnable command, nested groups (``theory X``) too."""
    out = []
    for name, sub in SUBPARSERS.items():
        nested = [a for a in sub._actions if isinstance(a, argparse._SubParsersAction)]
        if nested:
            out += [((name, inner), p) for inner, p in nested[0].choices.items()]
        else:
            out.append(((name,), sub))
    return out


COMMANDS = _leaf_commands()
NUMBER_BAD = ["nan", "inf", "-1", "0", "1e999", "abc", "99999999999999999999999"]
PATH_BAD = ["missing", "folder", "empty", "garbled", "not-json", "under-a-file"]


def _make(kind: str, tmp: Path, i: int) -> str:
    """A bad path of ``kind`` under ``tmp`` (created now, before the snapshot)."""
    p = tmp / f"arg{i}_{kind}"
    if kind == "folder":
        p.mkdir()
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "garbled":
        p.write_bytes(b"\x1f\x8b\x08\x00garbage\xff\xfe")
    elif kind == "not-json":
        p.write_text("{not json")
    elif kind == "under-a-file":
        (tmp / f"arg{i}_file").write_text("")
        p = tmp / f"arg{i}_file" / "x" / "out.csv.gz"
    return str(p)


def _is_numeric(action: argparse.Action) -> bool:
    return action.type not in (None, str, Path)


def _argv(prefix, sub, target: int, bad: str, tmp: Path) -> list[str]:
    """Every option of ``sub`` given (required ones always, optional ones too): option
    ``target`` gets the bad value ``bad``, the others a plausible value (a missing file, 1)."""
    argv = list(prefix)
    for i, action in enumerate(_options(sub)):
        if action.choices:
            value = [str(next(iter(action.choices)))]
        elif i == target:
            value = [bad if _is_numeric(action) else _make(bad, tmp, i)]
        elif _is_numeric(action):
            value = ["1"]
        else:
            value = [str(tmp / f"arg{i}_missing")]
        if action.nargs in ("+", "*") or isinstance(action.nargs, int):
            value = value * (action.nargs if isinstance(action.nargs, int) else 1)
        argv += [action.option_strings[0], *value]
    positionals = [a for a in sub._actions if not a.option_strings
                   and not isinstance(a, argparse._SubParsersAction)]
    for a in positionals:
        argv.append(str(tmp / "positional_missing"))
    return argv


def _cases():
    for prefix, sub in COMMANDS:
        for target, action in enumerate(_options(sub)):
            if action.choices:
                continue
            for bad in (NUMBER_BAD if _is_numeric(action) else PATH_BAD):
                yield prefix, target, bad


CASES = list(_cases())


def _snapshot(root: Path) -> set:
    return {(str(p.relative_to(root)), p.is_dir() or p.stat().st_size) for p in root.rglob("*")}


#: Bad values a command may rightly accept (exit 0), with the reason. Besides these, a command
#: may succeed when the bad path was an *output* it wrote (a missing path, or a file it
#: overwrote): the test sees that from the file having been written.
ACCEPTED = {
    ("restore-tree", "--data", "folder"): "an empty data folder restores nothing, and says so",
    ("progress", "--results", "folder"): "an empty results folder has no running job, and says so",
    ("check", "--sums", "empty"): "no checksum recorded: the verdict reports every file as new",
    ("check", "--sums", "missing"): "no checksum file: nothing published for this config yet "
                                    "(a smoke run), which the verdict reports",
    ("check", "--sums", "under-a-file"): "no checksum file: nothing published for this config "
                                         "yet (a smoke run), which the verdict reports",
    **{("restore", "--packed", kind): "a published file that is not a packed table (.csv.xz) "
                                      "is stored and restored as it is (a benchmark .tsv)"
       for kind in ("empty", "garbled", "not-json")},
}


def _verdict(case, tmp: Path) -> str | None:
    """None if the command behaved (one line, exit 2, nothing written; or a rightful success),
    else what went wrong. Any exception but SystemExit propagates: a traceback fails the test."""
    prefix, target, bad = case
    sub = dict(COMMANDS)[prefix]
    argv = _argv(prefix, sub, target, bad, tmp)
    before = _snapshot(tmp)
    err, cwd = io.StringIO(), os.getcwd()
    os.chdir(tmp)  # nothing may appear in the working folder either
    try:
        with contextlib.redirect_stderr(err):
            try:
                run(PARSER.parse_args(argv))
                code = 0
            except SystemExit as exit_:
                code = exit_.code
    finally:
        os.chdir(cwd)
    err = err.getvalue()
    new = {name for name, _ in _snapshot(tmp) - before}
    option = _options(sub)[target].option_strings[0]
    target_rel = next((str(Path(t).relative_to(tmp)) for t in argv
                       if t.startswith(str(tmp / f"arg{target}_"))), None)
    if code in (0, None):
        if target_rel and any(n.startswith(target_rel) for n in new):
            return None  # an output, written: a missing or existing file is fine there
        if (prefix[0], option, bad) in ACCEPTED:
            return None
        return f"exit 0 on a bad {option} ({bad}): {argv}"
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    if code != 2 or len(lines) != 1 or "Traceback" in err:
        return f"exit {code}, {len(lines)} error lines: {argv}\n{err[-600:]}"
    names = [t for t in argv if t.startswith("--") or t.startswith(str(tmp))]
    if not any(n in lines[0] or n.lstrip("-") in lines[0] for n in names):
        return f"names no argument or file: {lines[0]}"
    if new:
        return f"wrote {sorted(new)} before failing: {argv}"
    return None


@settings(max_examples=250, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.sampled_from(CASES))
def test_bad_argument_gives_one_line_exit_2_and_writes_nothing(tmp_path_factory, case):
    problem = _verdict(case, tmp_path_factory.mktemp("cli"))
    assert problem is None, problem


def test_every_subcommand_is_fuzzed():
    fuzzed = {c[0] for c in CASES}
    assert {p for p, _ in COMMANDS} == fuzzed | {p for p, s in COMMANDS if not [
        a for a in _options(s) if not a.choices]}
    assert len(COMMANDS) >= 20
