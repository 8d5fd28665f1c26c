"""The committed Snakemake profiles (profiles/slurm, profiles/local) and the SLURM CI test.

Fast checks: the profiles parse, every key is an option Snakemake (or the SLURM executor
plugin) knows, the training rule has cluster resources, every rule named exists. The real
test (.ci/slurm_test.sh: a single-node SLURM, the smoke DAG through it, byte-identical tables)
runs only with OBE_SLURM_TEST=1, as root on Debian/Ubuntu; it takes several minutes.
"""
from __future__ import annotations

import os
import re
import subprocess
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
SLURM_PROFILE = REPO / "profiles" / "slurm" / "config.yaml"
LOCAL_PROFILE = REPO / "profiles" / "local" / "config.yaml"
SLURM_TEST = REPO / ".ci" / "slurm_test.sh"
CLUSTER_RESOURCES = {"mem_mb", "runtime", "cpus_per_task"}


def _load(path: Path) -> dict:
    profile = yaml.safe_load(path.read_text())
    assert isinstance(profile, dict) and profile, f"{path}: not a YAML mapping"
    return profile


def _snakemake_options() -> set[str]:
    from snakemake.cli import get_argument_parser

    return {opt for action in get_argument_parser()._actions for opt in action.option_strings}


def _slurm_plugin_options() -> set[str]:
    plugin = pytest.importorskip("snakemake_executor_plugin_slurm",
                                 reason="snakemake-executor-plugin-slurm not installed "
                                        "(pip install -e '.[slurm]')")
    return {"--slurm-" + f.name.replace("_", "-") for f in fields(plugin.ExecutorSettings)}


def _rule_names() -> set[str]:
    files = [REPO / "Snakefile", *sorted((REPO / "workflow").rglob("*.smk"))]
    pattern = r"^(?:rule (\w+):|use rule \w+ as (\w+)(?: with)?:)"  # a rule, or one by `use`
    return {a or b for f in files for a, b in re.findall(pattern, f.read_text(), re.M)}


@pytest.fixture(scope="module")
def slurm() -> dict:
    return _load(SLURM_PROFILE)


@pytest.fixture(scope="module")
def known_options() -> set[str]:
    return _snakemake_options()


def test_slurm_profile_core_keys_are_snakemake_options(slurm, known_options):
    unknown = [k for k in slurm if not k.startswith("slurm-") and f"--{k}" not in known_options]
    assert not unknown, f"{SLURM_PROFILE}: not Snakemake options: {unknown}"


def test_slurm_profile_plugin_keys_are_plugin_options(slurm):
    known = _slurm_plugin_options()
    unknown = [k for k in slurm if k.startswith("slurm-") and f"--{k}" not in known]
    assert not unknown, f"{SLURM_PROFILE}: not options of the SLURM plugin: {unknown}"


def test_slurm_profile_executor_and_status_settings(slurm):
    assert slurm["executor"] == "slurm"
    assert isinstance(slurm["jobs"], int) and slurm["jobs"] >= 1
    assert slurm["slurm-status-command"] in ("sacct", "squeue")
    init = slurm["slurm-init-seconds-before-status-checks"]
    assert isinstance(init, int) and 1 <= init <= 60  # squeue needs MinJobAge >= 3 x this


def test_slurm_profile_default_resources(slurm):
    default = slurm["default-resources"]
    missing = ({"slurm_partition"} | CLUSTER_RESOURCES) - set(default)
    assert not missing, f"default-resources lacks {sorted(missing)}"


def test_slurm_profile_training_rule_resources(slurm):
    train = slurm["set-resources"]["train_tabular"]
    assert CLUSTER_RESOURCES <= set(train), f"train_tabular lacks {CLUSTER_RESOURCES - set(train)}"
    assert all(isinstance(train[r], int) and train[r] > 0 for r in CLUSTER_RESOURCES)
    # The job gets the CPUs that the rule's command pins numba/torch/BLAS to.
    assert train["cpus_per_task"] == slurm["set-threads"]["train_tabular"]


def test_slurm_profile_names_only_existing_rules(slurm):
    rules = _rule_names()
    assert "train_tabular" in rules
    named = set(slurm["set-resources"]) | set(slurm.get("set-threads", {}))
    assert named <= rules, f"{SLURM_PROFILE} names rules the workflow lacks: {named - rules}"


def test_local_profile(known_options):
    local = _load(LOCAL_PROFILE)
    assert local["executor"] == "local"
    assert isinstance(local["cores"], int) and local["cores"] >= 1
    unknown = [k for k in local if f"--{k}" not in known_options]
    assert not unknown, f"{LOCAL_PROFILE}: not Snakemake options: {unknown}"


def test_slurm_test_script_is_executable_bash():
    assert SLURM_TEST.is_file(), f"{SLURM_TEST} missing"
    assert os.access(SLURM_TEST, os.X_OK), f"{SLURM_TEST} is not executable"
    subprocess.run(["bash", "-n", str(SLURM_TEST)], check=True, timeout=30)


@pytest.mark.slurm  # the tier (tests/conftest.py); .ci/run runs the script itself
@pytest.mark.skipif(os.environ.get("OBE_SLURM_TEST") != "1",
                    reason="real SLURM test: set OBE_SLURM_TEST=1 (root, apt; several minutes)")
def test_smoke_dag_on_real_slurm():
    """Install and start a one-node SLURM, run the smoke DAG through profiles/slurm."""
    proc = subprocess.run(["bash", str(SLURM_TEST)], cwd=REPO, capture_output=True, text=True,
                          timeout=2400)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-6000:]
    if "SKIP:" in out:
        pytest.skip(next(line for line in out.splitlines() if "SKIP:" in line))
    assert "PASS: SLURM integration test" in out, out[-6000:]


# ---- resources from measurements (issue 21, item 4)
BENCHMARKS = REPO / "data" / "benchmarks"
MARGIN = 1.5  # the stated margin: every limit >= 1.5x the largest committed measurement


@pytest.mark.skipif(not BENCHMARKS.is_dir(), reason="no committed benchmark files (data/)")
def test_no_committed_benchmark_exceeds_its_rules_limit_over_the_margin(slurm):
    """Every training job of the published run (data/benchmarks/<rule>/*.tsv: wall time `s`,
    peak `max_rss` in MB) fits its rule's SLURM limits divided by 1.5 (set-resources, else
    default-resources)."""
    from obe.workflow.resources import read_benchmark, rule_of

    rules, over = _rule_names(), []
    files = sorted(BENCHMARKS.rglob("*.tsv"))
    assert len(files) > 100
    for path in files:
        rel = path.relative_to(BENCHMARKS).as_posix()
        rule = rule_of(rel)
        assert rule in rules, f"{rel}: no rule {rule}"
        limits = dict(slurm["default-resources"], **slurm["set-resources"].get(rule, {}))
        b = read_benchmark(path)
        if b["s"] > limits["runtime"] * 60 / MARGIN:
            over.append(f"{rel}: {b['s']:.0f} s > runtime {limits['runtime']} min / {MARGIN}")
        if b["max_rss"] > limits["mem_mb"] / MARGIN:
            over.append(f"{rel}: {b['max_rss']:.0f} MB > mem_mb {limits['mem_mb']} / {MARGIN}")
    assert not over, "\n".join(over)


@pytest.mark.skipif(not BENCHMARKS.is_dir(), reason="no committed benchmark files (data/)")
def test_measured_resources_are_what_the_generator_makes():
    """The profile's generated block and docs/cluster.md's table are what
    `python -m obe slurm-resources --write` makes of the committed benchmark files now."""
    from obe.workflow import resources as sr

    measured = sr.measure(BENCHMARKS)
    assert sr.MARGIN >= MARGIN
    assert {"train_tabular", "train_deep", "train_deep_grid"} <= set(measured)
    for path, block in ((SLURM_PROFILE, sr.profile_block(measured)),
                        (REPO / "docs" / "cluster.md", sr.doc_table(measured))):
        text = path.read_text()
        assert sr.splice(text, block, path) == text, \
            f"{path.name}: stale; run `python -m obe slurm-resources --write`"
    deep = measured["train_deep"]
    assert deep.runtime * 60 >= MARGIN * deep.max_s and deep.mem_mb >= MARGIN * deep.max_rss_mb


def test_default_workflow_profile_composes_with_the_others(known_options, slurm):
    """profiles/default (applied to every run here, its keys winning over --profile's): a failed
    job's log in the console, incomplete outputs rerun, and nothing about where jobs run, so it
    changes no setting of profiles/slurm or profiles/local."""
    default = _load(REPO / "profiles" / "default" / "config.yaml")
    assert default["show-failed-logs"] is True and default["rerun-incomplete"] is True
    unknown = [k for k in default if f"--{k}" not in known_options]
    assert not unknown, f"profiles/default: not Snakemake options: {unknown}"
    where = {"executor", "cores", "jobs", "local-cores", "default-resources", "set-resources",
             "set-threads", "resources", "latency-wait", "retries"}
    assert not where & set(default), sorted(where & set(default))
    assert not any(k.startswith("slurm-") for k in default)
    for other in (slurm, _load(LOCAL_PROFILE)):
        clash = {k for k in set(default) & set(other) if other[k] != default[k]}
        assert not clash, f"profiles/default overrides {sorted(clash)}"
