"""Snakemake's own conventions, as the Snakemake workflow catalog checks them: `snakemake --lint`
reports nothing and `snakefmt --check .` passes (the Snakefile and workflow/rules/*.smk), and the
rule files' path helpers (obe.workflow.dag) give the paths the rules produce."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from obe.workflow import dag
from obe.workflow.config import load_config
from obe.workflow.specs import reading_spec, tabular_spec

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
ENV = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ['PATH']}")
CLEAN = "Congratulations, your workflow is in a good condition!"


def _tool(name: str) -> str:
    return shutil.which(name, path=ENV["PATH"]) or str(BIN / name)


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run(list(args), cwd=ROOT, capture_output=True, text=True, env=ENV,
                          timeout=300)


@pytest.mark.parametrize("extra", [[], ["--config", "source=published"]],
                         ids=["train", "published"])
def test_snakemake_lint_reports_nothing(extra):
    """Every rule file, with the published-mode rules (workflow/rules/published.smk) included."""
    proc = _run(_tool("snakemake"), "--lint", *extra)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and CLEAN in out and "Lints for" not in out, out


def test_snakefmt_check_passes():
    """`snakefmt --check .` with the settings of pyproject.toml's [tool.snakefmt]."""
    proc = _run(_tool("snakefmt"), "--check", ".")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"run `snakefmt Snakefile workflow/rules/`:\n{out}"
    assert "10 file(s) would be left unchanged" in out, out  # Snakefile and the nine .smk


# ---- obe.workflow.dag: the helpers the rule files import
@pytest.fixture(scope="module")
def smoke():
    return load_config(ROOT / "config" / "config.yaml", ROOT / "config" / "smoke.yaml")


def test_both_names_the_pdf_and_the_png():
    assert dag.both("figures/fig3_{env}.{ext}") == ["figures/fig3_{env}.pdf",
                                                    "figures/fig3_{env}.png"]


def test_grid_runs_are_under_the_output_root(smoke):
    runs = dag.grid_runs(smoke, "taxi")
    assert runs and all(r.startswith(f"{smoke['output_root']}/grid/taxi/") for r in runs)
    assert len(set(runs)) == len(runs)


def test_sensitivity_readings_reuse_the_main_runs_where_the_spec_agrees(smoke):
    root, tab = smoke["output_root"], smoke["tabular"]
    assert dag.sens_jobs(smoke, "baseline") == []
    assert dag.sens_summary(smoke, "baseline") == f"{smoke['figures_dir']}/table_tabular_summary.csv"
    own = dag.sens_jobs(smoke, "eta_1")
    assert own and all(reading_spec(smoke, "eta_1", e, a, b) != tabular_spec(smoke, e, a, b)
                       for e, a, b in own)
    runs = dag.sens_runs(smoke, "eta_1")
    assert len(runs) == len(tab["envs"]) * len(tab["algorithms"]) * len(
        {b for _, _, b in dag._tabular_jobs(smoke)})
    for e, a, b in own:
        assert f"{root}/runs/sensitivity/eta_1/{e}/{a}/block{b}.csv.gz" in runs
    assert dag.sens_summary(smoke, "eta_1") == \
        f"{root}/sensitivity/eta_1/table_tabular_summary.csv"


def test_scaling_run_reads_the_main_chain_run_where_the_spec_agrees(smoke):
    root = smoke["output_root"]
    # config/smoke.yaml: N = 50 is the main chain's length and budget, N = 10 is trained
    assert dag.scaling_run(smoke, 50, "ql", 0) == f"{root}/runs/tabular/chain/ql/block0.csv.gz"
    assert dag.scaling_run(smoke, 10, "ql", 0) == f"{root}/runs/scaling/chain10/ql/block0.csv.gz"


def test_training_benchmarks_keep_the_training_jobs_only():
    got = dag.training_benchmarks(["r/benchmarks/train_tabular/a.tsv", "r/benchmarks/fig3/b.tsv",
                                   "r/benchmarks/theory/trace_chain.tsv",
                                   "r/benchmarks/theory/taylor.tsv",
                                   "r/benchmarks/theory/moment_table.tsv"])
    assert got == ["r/benchmarks/theory/taylor.tsv", "r/benchmarks/theory/trace_chain.tsv",
                   "r/benchmarks/train_tabular/a.tsv"]


def test_tree_mark_is_new_in_a_new_tree_and_as_old_as_an_old_trees_provenance(tmp_path):
    """obe.dag.tree_mark: a new results tree's mark is newer than every file already there (a
    fresh clone's committed figures), so rule run_info, and every figure after it, reruns; an
    older tree's mark is as old as its run_info.json (nothing reruns); a second call keeps it."""
    import os

    committed = tmp_path / "figure.pdf"
    committed.write_text("committed")
    mark = Path(dag.tree_mark(str(tmp_path / "results")))
    assert mark == tmp_path / "results" / ".tree" and mark.exists()
    assert mark.stat().st_mtime_ns > committed.stat().st_mtime_ns
    before = mark.stat().st_mtime_ns
    assert dag.tree_mark(str(tmp_path / "results")) == str(mark)
    assert mark.stat().st_mtime_ns == before
    old = tmp_path / "old"
    old.mkdir()
    (old / "run_info.json").write_text("{}")
    os.utime(old / "run_info.json", ns=(10**18, 10**18))
    assert Path(dag.tree_mark(str(old))).stat().st_mtime_ns == 10**18


def test_published_mode_restores_before_every_training_rule():
    """Every training rule (``rule train_*`` or ``use rule ... as train_*``) is ordered below
    restore_published, else published mode finds two rules for a published table (the Acrobot
    readings' and the reruns' rules once lacked it, caught only by a published-mode run)."""
    import re

    text = "".join(p.read_text() for p in [ROOT / "Snakefile",
                                            *sorted((ROOT / "workflow/rules").glob("*.smk"))])
    training = set(re.findall(r"^(?:rule|use rule \w+ as) (train_\w+)", text, flags=re.M))
    ordered = set(re.findall(r"^ruleorder: restore_published > (\w+)$",
                             (ROOT / "workflow/rules/published.smk").read_text(), flags=re.M))
    assert training and not training - ordered, sorted(training - ordered)
