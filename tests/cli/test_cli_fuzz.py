"""Property-based fuzz of every ``python -m obe`` subcommand (issue 25): random bad arguments
(missing files, folders where files belong, empty, garbled or non-JSON files, paths under a
regular file, empty paths, non-finite, negative, huge or non-numeric numbers) give exactly one
``error:`` line naming the argument or the file, exit status 2, no traceback, and nothing
written. Every text argument of every command given ``''`` is refused as empty, naming it
(issue 37); every command that takes a run spec (``--spec``) is given specs with a key
missing, an extra key or a key of the wrong type, and names the key (issue 37).

The subcommands and their arguments are read off the one parser (``obe.cli.parser``), so a new
subcommand is fuzzed without editing this file (a new one with a ``--spec`` needs a valid spec
in ``BASE_SPECS``, which a test demands). In-process (``obe.cli.run``, the error boundary
``python -m obe`` uses), seeded (``derandomize``), bounded to well under a minute.
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import os
import re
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
PATH_BAD = ["missing", "folder", "empty", "garbled", "not-json", "under-a-file", "empty-path"]


def _make(kind: str, tmp: Path, i: int) -> str:
    """A bad path of ``kind`` under ``tmp`` (created now, before the snapshot)."""
    p = tmp / f"arg{i}_{kind}"
    if kind == "empty-path":
        return ""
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
    """A number's argument (its own type), not text (a path, JSON, a name): the parser's text
    arguments refuse ``''`` through a wrapper that says what it reads (``text_type``)."""
    return getattr(action.type, "text_type", action.type) not in (None, str, Path)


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
    code, err = _run(argv, tmp)  # in tmp: nothing may appear in the working folder either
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


# --------------------------------------------------------------------------- empty text values
def _text_arguments():
    """(argv prefix, subparser, action) of every text argument (option or positional) of every
    command: paths, JSON, names."""
    out = []
    for prefix, sub in COMMANDS:
        for a in sub._actions:
            if a.nargs == 0 or a.choices or isinstance(a, (argparse._HelpAction,
                                                          argparse._SubParsersAction)):
                continue
            if not _is_numeric(a):
                out.append((prefix, sub, a))
    return out


TEXT_ARGUMENTS = _text_arguments()


def _run(argv, tmp: Path) -> tuple[int, str]:
    err, cwd = io.StringIO(), os.getcwd()
    os.chdir(tmp)
    try:
        with contextlib.redirect_stderr(err):
            try:
                run(PARSER.parse_args(argv))
                code = 0
            except SystemExit as exit_:
                code = exit_.code
    finally:
        os.chdir(cwd)
    return code, err.getvalue()


def _accepts(action, text: str) -> bool:
    try:
        action.type(text)
    except (argparse.ArgumentTypeError, ValueError, TypeError):
        return False
    return True


def _required_argv(prefix, sub, tmp: Path, given: dict) -> list[str]:
    """``prefix``, the ``given`` {option: value}, and a plausible value for every other required
    argument (a missing file, 1, the first choice)."""
    argv = list(prefix)
    for a in sub._actions:
        if isinstance(a, argparse._HelpAction) or a.nargs == 0:
            continue
        name = a.option_strings[0] if a.option_strings else a.dest
        if name in given:
            value = given[name]
        elif not a.required and a.option_strings:
            continue
        elif a.choices:
            value = str(next(iter(a.choices)))
        elif _is_numeric(a):
            value = next(v for v in ("1", "0.5", "3") if _accepts(a, v))
        else:
            value = str(tmp / f"{a.dest}_missing")
        n = a.nargs if isinstance(a.nargs, int) else 1
        argv += ([name] if a.option_strings else []) + [value] * n
    return argv


@pytest.mark.parametrize("prefix, action", [(p, a) for p, _, a in TEXT_ARGUMENTS],
                         ids=[" ".join(p) + " " + (a.option_strings or [a.dest])[0]
                              for p, _, a in TEXT_ARGUMENTS])
def test_empty_text_value_is_refused_naming_it(prefix, action, tmp_path):
    """``''`` for any path (or other text) argument of any command: refused as empty before
    anything runs (an empty path would be the working folder: the answer was once ``.: is a
    folder, not a run table; delete it and rerun``), one line naming the argument, exit 2."""
    sub = dict(COMMANDS)[prefix]
    name = action.option_strings[0] if action.option_strings else action.dest
    code, err = _run(_required_argv(prefix, sub, tmp_path, {name: ""}), tmp_path)
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    shown = action.option_strings[0] if action.option_strings else action.metavar or name
    assert f"argument {shown}" in lines[0] and "empty" in lines[0], lines[0]
    assert not any(tmp_path.iterdir()), "wrote something before failing"


def test_every_path_option_is_checked_for_empty():
    names = {(p[0], (a.option_strings or [a.dest])[0]) for p, _, a in TEXT_ARGUMENTS}
    assert {("aggregate", "--runs"), ("train", "--out"), ("theory", "--data"),
            ("sums", "files"), ("progress", "--results")} <= names


# --------------------------------------------------------------------------- run specs
def _base_specs() -> dict:
    """A valid, small run spec per command that takes ``--spec`` (as the DAG builds them from
    the config, shrunk so that a spec wrongly accepted runs in a moment and fails the test by
    exiting 0)."""
    from obe.theory.specs import theory_spec
    from obe.workflow import specs as dag_specs
    from obe.workflow.config import load_config

    root = Path(__file__).resolve().parents[2]
    config = load_config(root / "config" / "config.yaml")
    tabular = dict(dag_specs.tabular_spec(config, "chain", "oql", 0), seeds=[0], steps=20,
                   eval_every=10)
    deep = []
    for env in ("taxi", "acrobot"):
        spec = dag_specs.deep_grid_spec(config, env, **dag_specs.grid_points(config, env)[0])
        hyper = dict(spec["hyper"], n_steps=spec["hyper"]["eval_every"])  # one period
        deep.append(dict(spec, seeds=[0], hyper=hyper))
    trace = dict(theory_spec(config, "oql_trace", "chain"), steps=20, snapshot_every=10)
    taylor = dict(theory_spec(config, "bonus_taylor"), n_ensembles=2,
                  etas={"min": 0.01, "max": 1.0, "num": 3})
    operator = dict(theory_spec(config, "obe_operator"), n_pairs=1, max_iter=10,
                    n_random_inits=1)
    return {("train",): [tabular, *deep], ("theory", "trace"): [trace],
            ("theory", "taylor"): [taylor], ("theory", "obe-operator"): [operator]}


BASE_SPECS = _base_specs()
SPEC_COMMANDS = [(p, s) for p, s in COMMANDS if any("--spec" in a.option_strings
                                                    for a in s._actions)]


def test_every_spec_command_has_a_base_spec():
    """A new command that takes a run spec gets fuzzed too: it needs a valid spec here."""
    assert {p for p, _ in SPEC_COMMANDS} == set(BASE_SPECS)
    assert len(SPEC_COMMANDS) >= 4


def test_base_specs_are_valid():
    """The unmutated specs pass the commands' checks: a fuzzed failure is the mutation's."""
    from obe.theory.specs import validate_theory_spec
    from obe.training.specs import validate_spec

    for prefix, specs in BASE_SPECS.items():
        for spec in specs:
            if prefix == ("train",):
                validate_spec(spec)
            else:
                validate_theory_spec(spec, spec["check"])


def _wrong(value):
    """Values of another JSON type than ``value``'s (a string for a string key is no typo)."""
    if isinstance(value, bool):
        return ["x", 7, None, [True]]
    if isinstance(value, (int, float)):
        return ["x", None, True, [value], {"v": value}]
    if isinstance(value, str):
        return [12345, None, [value], {"v": value}]
    if isinstance(value, list):
        return ["x", 7, None, {}]
    return ["x", 7, None, [value]]


@st.composite
def _spec_cases(draw):
    prefix = draw(st.sampled_from(sorted(BASE_SPECS)))
    spec = copy.deepcopy(draw(st.sampled_from(BASE_SPECS[prefix])))
    mutation = draw(st.sampled_from(["missing", "extra", "mistyped"]))
    if mutation == "extra":
        key = draw(st.sampled_from(["extra", "seed2", "Kind", "hyper_", "n", "check_"]))
        if key in spec:
            key += "_x"
        spec[key] = draw(st.sampled_from([1, "x", None, [], {}]))
    else:
        key = draw(st.sampled_from(sorted(spec)))
        if mutation == "missing":
            del spec[key]
        else:
            spec[key] = draw(st.sampled_from(_wrong(spec[key])))
    return prefix, spec, mutation, key


def _every_key_case():
    """Every key of every base spec missing, and of the wrong type; an extra key in each."""
    for prefix, specs in BASE_SPECS.items():
        for spec in specs:
            yield prefix, dict(spec, extra=1), "extra", "extra"
            for key in spec:
                yield prefix, {k: v for k, v in spec.items() if k != key}, "missing", key
                yield prefix, dict(spec, **{key: _wrong(spec[key])[0]}), "mistyped", key


EVERY_KEY = list(_every_key_case())


@pytest.mark.parametrize("case", EVERY_KEY, ids=[
    f"{' '.join(p)} {s.get('kind', s.get('check'))}-{s.get('env', '')} {m} {k}"
    for p, s, m, k in EVERY_KEY])
def test_every_spec_key_missing_or_mistyped_is_named(tmp_path, case):
    _check_spec_case(case, tmp_path)


@settings(max_examples=150, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(_spec_cases())
def test_bad_spec_names_the_key(tmp_path_factory, case):
    """Random keys and wrong values of every type, as above."""
    _check_spec_case(case, tmp_path_factory.mktemp("spec"))


TRACE_CASES = [c for c in EVERY_KEY if c[0] == ("train",) and c[1].get("kind") == "tabular"]


@pytest.mark.parametrize("case", TRACE_CASES, ids=[f"{m} {k}" for _, _, m, k in TRACE_CASES])
def test_taxi_trace_jobs_are_checked_as_run_specs(tmp_path, case):
    """``taxi-trace --jobs``: a list of [label, tabular run spec], each checked as ``train``
    checks its ``--spec``."""
    _, spec, mutation, key = case
    _check_spec_case((("taxi-trace",), spec, mutation, key), tmp_path, option="--jobs",
                     text=json.dumps([["label", spec]]))


def _check_spec_case(case, tmp: Path, option: str = "--spec", text: str | None = None) -> None:
    """A run spec with a key missing, an extra key or a key of the wrong type, for every command
    that takes one: one line naming ``--spec`` and the key, exit 2, nothing written."""
    prefix, spec, mutation, key = case
    sub = dict(COMMANDS)[prefix]
    text = json.dumps(spec) if text is None else text
    code, err = _run(_required_argv(prefix, sub, tmp, {option: text}), tmp)
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (mutation, key, err)
    said = lines[0].split("; allowed:")[0]  # the key itself, not the list of allowed keys
    assert option in said, lines[0]
    assert re.search(rf"(?<![A-Za-z0-9_]){re.escape(key)}(?![A-Za-z0-9_])", said), \
        (mutation, key, lines[0])
    assert not any(tmp.iterdir()), "wrote something before failing"
