"""Property-based fuzz of the config (issue 25): a random single-key mutation of any leaf of
the smoke configuration (config/config.yaml + config/smoke.yaml) either stops with one line
naming the key path, or is a valid value that reaches the run specs as written.

The bulk goes through ``obe.workflow.config.validate``, the function the Snakefile calls before any job;
``test_snakemake_prints_the_same_line`` links a sample of cases to the real console. Seeded
(``derandomize``) and bounded, so a failure is reproducible and the test costs seconds.
"""
from __future__ import annotations

import copy
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from obe.errors import ConfigError
from obe.workflow.config import PAPER_CONFIG, SMOKE_OVERLAY, load_config, validate
from obe.workflow.specs import (deep_final_blocks, deep_final_spec, deep_grid_spec,
                                deep_reading_spec, deep_readings, grid_points,
                                reading_spec, scaling_lengths, scaling_spec,
                                sensitivity_readings, tabular_blocks, tabular_spec)
from obe.workflow.strict import read_yaml

ROOT = Path(__file__).resolve().parents[2]
BASE = load_config(PAPER_CONFIG, SMOKE_OVERLAY)
INT64 = 2 ** 63


def _leaves(node, path=()):
    """Every scalar leaf and every list of ``node``, with its key path."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, path + (key,))
    elif isinstance(node, list):
        yield path, node
        for i, value in enumerate(node):
            if not isinstance(value, (dict, list)):
                yield path + (i,), value
            else:
                yield from _leaves(value, path + (i,))
    else:
        yield path, node


LEAVES = [(p, v) for p, v in _leaves(BASE) if p]
#: Maps whose keys are names the user chooses (readings): a new key there is not a misspelling.
FREE_KEYS = {("sensitivity", "readings"), ("deep_readings", "readings")}


def _mutations(value):
    """The classes of bad or unusual values of the issue, for a leaf holding ``value``."""
    out = [("null", None), ("string", "x"), ("mapping", {"x": 1}), ("nan", math.nan),
           ("inf", math.inf), ("-inf", -math.inf), ("huge-int", 10 ** 30), ("huge-float", 1e300),
           ("negative-int", -1), ("negative-float", -1e9), ("zero", 0), ("bool", True),
           ("enum-typo", "bogus")]
    if isinstance(value, int) and not isinstance(value, bool):
        out.append(("integral-float", float(value)))
    if isinstance(value, list):
        out += [("empty-list", []), ("duplicated-list", value + value[:1] if value else [1, 1])]
    return out


def _set(config, path, value):
    d = config
    for key in path[:-1]:
        d = d[key]
    d[path[-1]] = value


def _ints_and_floats(node):
    if isinstance(node, dict):
        for v in node.values():
            yield from _ints_and_floats(v)
    elif isinstance(node, list):
        for v in node:
            yield from _ints_and_floats(v)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield node


def _specs(config):
    """Every run spec the DAG would build from ``config`` (tabular, readings, scaling, deep)."""
    tab = config["tabular"]
    for env in tab["envs"]:
        for algo in tab["algorithms"]:
            for block in tabular_blocks(config):
                yield tabular_spec(config, env, algo, block)
                for reading in sensitivity_readings(config):
                    yield reading_spec(config, reading, env, algo, block)
    for n in scaling_lengths(config):
        for algo in tab["algorithms"]:
            yield scaling_spec(config, n, algo, 0)
    for env in config["deep"]["envs"]:
        for p in grid_points(config, env):
            yield deep_grid_spec(config, env, p["algo"], p["network"], p["hidden"],
                                 p["bootstrap"])
        for algo in config["deep"]["algos"]:
            for block in deep_final_blocks(config, env):
                if config["deep"]["final"]["use_grid"]:
                    yield deep_final_spec(config, env, algo, block)
    for reading in deep_readings(config):
        yield deep_reading_spec(config, reading)


def _judge(config, path: tuple, original, value) -> str:
    """'refused' (after checking the one line) or 'accepted' (after checking the specs)."""
    where = "/".join(map(str, path))
    try:
        validate(config, "config")
    except ConfigError as err:
        lines = str(err).splitlines()
        assert len(lines) >= 1 and all(line.startswith("config: ") for line in lines), lines
        # the leaf's key path; for an item of a list, the list's path (a duplicate is the list's)
        names = (where, where.rsplit("/", 1)[0]) if isinstance(path[-1], int) else (where,)
        assert any(n in line for line in lines for n in names), (where, lines)
        assert "Traceback" not in str(err)
        return "refused"
    # accepted: the value is an ordinary value of the leaf's kind, and every spec the DAG would
    # build from it is finite, fits int64 and is JSON (what the training jobs receive)
    if isinstance(original, int) and not isinstance(original, bool) \
            and isinstance(value, (int, float)) and not isinstance(value, bool):
        assert isinstance(value, int), f"{where}: integral float {value!r} accepted for an int"
    for spec in _specs(config):
        for x in _ints_and_floats(spec):
            assert math.isfinite(x), f"{where} = {value!r} accepted: spec holds {x!r}"
            assert abs(x) < INT64, f"{where} = {value!r} accepted: spec holds {x!r} (int64)"
        json.dumps(spec, allow_nan=False)
    for x in _ints_and_floats(config):
        assert math.isfinite(x), f"{where} = {value!r} accepted a non-finite number"
    return "accepted"


CASES = [(path, name, value, original) for path, original in LEAVES
         for name, value in _mutations(original)]


@settings(max_examples=400, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(CASES))
def test_single_key_mutation_is_refused_in_one_line_or_reaches_the_specs(case):
    path, _, value, original = case
    config = copy.deepcopy(BASE)
    _set(config, path, copy.deepcopy(value))
    _judge(config, path, original, value)


PARENTS = sorted({p[:-1] for p, _ in LEAVES
                  if isinstance(p[-1], str) and p[:-1] not in FREE_KEYS})


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.sampled_from(PARENTS), st.sampled_from(["x", "_", "s", "2"]))
def test_misspelled_sibling_key_is_refused_naming_it(parent, suffix):
    d = copy.deepcopy(BASE)
    node = d
    for key in parent:
        node = node[key]
    name = sorted(k for k in node if isinstance(k, str))[0]
    node[name + suffix] = node[name]
    where = "/".join(map(str, parent)) or "<root>"
    with pytest.raises(ConfigError) as err:
        validate(d, "config")
    line = str(err.value)
    assert where in line and repr(name + suffix) in line, line


def test_every_number_in_the_schema_has_a_stated_range():
    """A number without an upper bound accepts 1e300 (a vacuous tolerance, an overflowing
    budget); one without a lower bound accepts -1e300."""
    schema = read_yaml(ROOT / "config" / "schema.yaml")
    unbounded = []

    def walk(node, where):
        if isinstance(node, dict):
            if node.get("type") in ("number", "integer"):
                lo = "minimum" in node or "exclusiveMinimum" in node
                hi = "maximum" in node or "exclusiveMaximum" in node
                if not (lo and hi):
                    unbounded.append(where)
            for k, v in node.items():
                walk(v, f"{where}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}/{i}")

    walk(schema, "")
    assert unbounded == []


@pytest.mark.parametrize("text, needle", [
    ("a: 1\na: 2\n", "key 'a' is written twice"),
    ("a: [1\n", "not valid YAML (line 2"),
    ("- 1\n", "expected a mapping at the top level, got list"),
])
def test_config_file_errors_name_the_file(tmp_path, text, needle):
    bad = tmp_path / "overlay.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(PAPER_CONFIG, bad)
    assert str(bad) in str(err.value) and needle in str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_every_committed_yaml_has_no_duplicate_key():
    for path in [*ROOT.glob("config/*.yaml"), *ROOT.glob("profiles/*/config.yaml"),
                 ROOT / "envs" / "obe.yaml", ROOT / "CITATION.cff"]:
        read_yaml(path)  # raises naming the file and both lines


@pytest.mark.parametrize("overlay, needle", [
    ({"deep": {"common": {"lr": ".nan"}}}, "deep/common/lr: nan is not a finite number"),
    ({"deep": {"final": {"block_size": 4.0}}}, "deep/final/block_size: 4.0 is a float where an "
                                               "integer is meant; write 4"),
    ({"tabular": {"steps_dup": None}}, "tabular: unknown key(s) 'steps_dup'"),
    ({"deep": {"common": {"initial_replay": 400}}}, "deep/common/initial_replay: 400 random "
                                                   "warm-up steps leave nothing to learn"),
])
def test_snakemake_prints_the_same_line(tmp_path, overlay, needle):
    """The Snakefile's console shows the line validate() gives (a sample; the rest above)."""
    text = yaml.safe_dump(overlay).replace("'.nan'", ".nan")
    path = tmp_path / "overlay.yaml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "snakemake", "-n", "figures", "--configfile",
                           str(SMOKE_OVERLAY), str(path)], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0 and f"error: config: {needle}" in out, out[-2000:]
    assert "Traceback" not in out


@pytest.mark.parametrize("index, name, needle", [
    (1, "half", "extra_schedules/1/name: 'half' is taken (by an earlier schedule)"),
    (0, "config", "extra_schedules/0/name: 'config' is taken (reserved"),
])
def test_theory_schedule_names_are_unique_before_any_job(index, name, needle):
    config = copy.deepcopy(BASE)
    config["theory"]["oql_trace"]["extra_schedules"][index]["name"] = name
    with pytest.raises(ConfigError, match=re.escape(needle)):
        validate(config, "config")


def test_source_published_without_data_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "snakemake", "-n", "figures", "--configfile",
                           str(SMOKE_OVERLAY), "--config", "source=published",
                           f"data_dir={tmp_path}/none"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0 and "Traceback" not in out and "File \"" not in out, out[-2000:]
    assert f"error: config: source: 'published', but" in out and f"{tmp_path}/none" in out
