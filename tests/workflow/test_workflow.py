"""The Snakemake DAG: dry runs, the whole smoke DAG end to end, idempotence, single-figure
rebuilds (config errors caught before any job runs: tests/results/test_reliability.py)."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from obe.workflow.config import load_smoke
from obe.workflow.specs import deep_readings

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))
#: For the wide runs only (the smoke DAG whole, its published round trip): Snakemake's default
#: `--max-jobs-per-timespan 100/1s` re-runs its scheduling loop once a second per job finished
#: so far (each pass starts a 1 s timer that passes again), ~50% of a core by a few hundred jobs;
#: 10 s passes cut its own CPU 277 -> 34 s on a 154-job published rebuild (table_sensitivity),
#: side by side, the jobs' CPU alike (662 / 652 s; README, Tests). Not for the short runs:
#: Snakemake exits only when the last timer has run out (<= 10 s).
WIDE = ("--max-jobs-per-timespan", "1000/10s")


def smk(*args, check=True):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run([SNAKEMAKE, *args], cwd=ROOT, capture_output=True, text=True, env=env,
                          timeout=900)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.mark.parametrize("configfile", ["config/config.yaml", "config/smoke.yaml"])
def test_dry_run_builds_dag(configfile):
    out = smk("-n", "-F", "figures", "--configfile", configfile, "--quiet", "rules").stdout
    assert "train_tabular" in out and "fig3_returns" in out


def test_dry_run_cuts_each_deep_env_by_its_own_block_size(tmp_path):
    """deep/final/block_size per env (Taxi 20, Acrobot 50, as config/config.yaml; 100 final
    seeds): the DAG plans 5 Taxi and 2 Acrobot final jobs per algorithm."""
    from obe.workflow.config import PAPER_CONFIG, load_config

    sizes = {"taxi": 20, "acrobot": 50}
    overlay = tmp_path / "blocks.yaml"
    overlay.write_text(yaml.safe_dump({"deep": {"final": {"block_size": sizes}}}))
    fused = load_config(PAPER_CONFIG, overlay)
    n = fused["deep"]["final"]["seeds"]["count"]
    per_algo = sum(-(-n // sizes[e]) for e in ("taxi", "acrobot"))
    assert per_algo == 7
    out = smk("-n", "-F", "figures", "--configfile", str(overlay), "--quiet", "rules").stdout
    counts = dict(line.split()[:2] for line in out.splitlines() if len(line.split()) == 2)
    assert counts["train_deep"] == str(per_algo * len(fused["deep"]["algos"]))


@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory):
    """The smoke DAG, run once for the module. Under ``OBE_SMOKE_ROOT`` (a path relative to
    the repository, set by .ci/run) the tree is made there and kept: .ci/slurm_test.sh then
    compares its SLURM run with it instead of running the smoke DAG locally once more."""
    keep = os.environ.get("OBE_SMOKE_ROOT")
    if keep:
        if Path(keep).is_absolute() or ".." in Path(keep).parts:
            raise ValueError(f"OBE_SMOKE_ROOT={keep}: give a path inside the repository, "
                             "relative to it (e.g. results/smoke_local)")
        shutil.rmtree(ROOT / keep, ignore_errors=True)
        root = where = ROOT / keep  # absolute, as the tests' targets below
    else:
        root = where = tmp_path_factory.mktemp("smoke")
    over = ["--configfile", "config/smoke.yaml", "--config", f"output_root={where}",
            f"figures_dir={where}/figures", f"report_dir={where}/paper", f"data_dir={where}/data"]
    proc = smk("--cores", "2", "figures", *WIDE, *over)
    (root / "console.txt").write_text(proc.stdout + proc.stderr)
    return root, over


@pytest.mark.smoke
def test_smoke_console_is_readable(smoke_root):
    """Issue 21 item 3: the console of a normal run (the smoke DAG) has no line over 300
    characters (the job fields are shortened by the obe logger plugin of profiles/default),
    while Snakemake's own log file keeps every line whole."""
    root, _ = smoke_root
    lines = (root / "console.txt").read_text().splitlines()
    assert max(map(len, lines)) <= 300, max(lines, key=len)
    assert any(" chars more)" in line for line in lines)  # the plugin ran and cut a line
    assert any(line.startswith("    input: ") for line in lines)  # Snakemake's job blocks
    log = max((ROOT / ".snakemake" / "log").glob("*.snakemake.log"), key=os.path.getmtime)
    assert max(map(len, log.read_text().splitlines())) > 300  # the whole lines are there


@pytest.mark.smoke
def test_smoke_dag_end_to_end(smoke_root):
    root, over = smoke_root
    smoke = yaml.safe_load((ROOT / "config/smoke.yaml").read_text())
    for env in smoke["tabular"]["envs"]:
        for kind in ("returns", "time_to_max"):
            for ext in ("pdf", "png"):
                assert (root / "figures" / f"fig3_{kind}_{env}.{ext}").stat().st_size > 0
    assert (root / "figures" / "fig1_entropic_map.pdf").exists()
    for name in ("fig3.pdf", "fig3_returns_taxi_deep.pdf", "fig3_returns_acrobot.pdf",
                 "fig3_time_to_max_acrobot.png", "table_grid_search.md", "table_deep_summary.md",
                 "table_moment_scaling.md", "moment_scaling.pdf", "bonus_taylor.pdf"):
        assert (root / "figures" / name).stat().st_size > 0, name
    # the grid's choice file is an input of every final deep run
    assert (root / "grid" / "taxi_choice.json").exists()
    table = (root / "figures" / "table_tabular_summary.md").read_text()
    assert "OQL" in table and "stratified bootstrap" in table
    # the joined table: every tabular and every deep row, numbers as in the per-half tables
    joined = pd.read_csv(root / "figures" / "table_summary.csv")
    for half in ("tabular", "deep"):
        own = pd.read_csv(root / "figures" / f"table_{half}_summary.csv")
        pd.testing.assert_frame_equal(
            joined[joined.half == half].drop(columns="half").reset_index(drop=True), own)
    # the deep readings (issue 23): the grid's own run as the baseline, the trained readings
    readings = pd.read_csv(root / "figures" / "table_deep_readings.csv")
    assert list(readings.reading) == deep_readings(load_smoke())  # config order
    assert readings.verdict.iloc[0] == "baseline" and (readings.n == 2).all()
    assert not (root / "runs" / "deep_readings" / "bdqn_baseline").exists()
    assert (root / "runs" / "deep_readings" / "odqn_qe_continuing" / "block0.csv.gz").exists()
    assert (root / "figures" / "fig_deep_readings.pdf").stat().st_size > 0
    # issue 34 item 2(b): a final block rerun on the same machine is bit for bit the block, and
    # the homogeneity table counts it as a rerun of that block, not as another sample
    rerun = pd.read_csv(root / "reruns" / "deep" / "taxi" / "odqn" / "block0.csv.gz")
    pd.testing.assert_frame_equal(
        rerun, pd.read_csv(root / "runs" / "deep" / "taxi" / "odqn" / "block0.csv.gz"))
    homog = pd.read_csv(root / "figures" / "table_deep_homogeneity.csv")
    row = homog[(homog.kind == "rerun") & homog.name.str.startswith("reruns/deep/taxi/odqn")]
    assert list(row["of"]) == ["runs/deep/taxi/odqn/block0"]
    assert int(row.identical.iloc[0]) == int(row.n.iloc[0]) == 4
    report = (root / "paper" / "report.md").read_text()
    assert "Does any reading make ODQN beat BDQN on Taxi?" in report
    assert "Deviations and errata" in report and "| claim (paper) |" in report
    assert "## Verdicts at a glance" in report and "(#claims-deep-half) |" in report
    appendix = (root / "paper" / "appendix.md").read_text()  # issue 35: the long tables
    assert "(appendix.md)" in report and "## Hyper-parameters" not in report
    assert "| **everything** | `figures` |" in appendix  # claims -> commands -> resources
    assert (root / "paper" / "report.html").exists()
    assert 'id="claims-deep-half"' in (root / "paper" / "report.html").read_text()
    # a second dry run has nothing to do: params are pure
    out = smk("-n", "figures", *over).stdout + smk("-n", "figures", *over).stderr
    assert "Nothing to be done" in out


@pytest.mark.smoke
def test_single_figure_rebuild_touches_only_its_rule(smoke_root):
    root, over = smoke_root
    target = root / "figures" / "fig3_returns_taxi.pdf"
    target.unlink()
    out = smk("-n", str(target), *over, "--quiet", "rules").stdout
    rules = {line.split()[0] for line in out.splitlines()
             if line.strip() and line.split()[0] not in ("Job", "total", "---", "rule")}
    assert "fig3_returns" in rules
    assert not rules & {"train_tabular", "aggregate_tabular", "fig3_time_to_max"}
    smk("--cores", "1", str(target), *over)
    assert target.exists()
    # leave the shared tree complete for the tests after this one: the rebuilt figure is newer
    # than the report that reads it, so the report is (rightly) out of date now
    assert "report" in smk("-n", "figures", *over, "--quiet", "rules").stdout
    smk("--cores", "1", "figures", *over)


# Config errors caught before any job: tests/results/test_reliability.py::test_bad_input runs
# `snakemake -n figures --configfile config/smoke.yaml <overlay>` for every config case, these
# four overlays among them (config-unknown-key, -wrong-type, -empty-seed-set, -unknown-algorithm;
# seeds/first is 0 already), and asserts more of each (exit != 0, no "Job stats": no job was
# built, exactly one error line naming the key path, no traceback). The copy that stood here
# asserted a subset of that on the same four commands; it went to save four Snakemake starts.


def _figure_files(figures: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(figures.iterdir())
            if p.suffix in (".md", ".csv", ".pdf", ".png")}


@pytest.mark.smoke
def test_published_data_regenerate_the_figures_byte_for_byte(smoke_root, tmp_path):
    """data -> figures: `publish` packs the per-seed tables and records the figures' checksums;
    a results tree built from the published data alone (source=published, no training job)
    regenerates every figure and table with the same bytes, and the reproduction check says so."""
    root, over = smoke_root
    smk("--cores", "1", "figures", *over)  # complete whatever an earlier test left stale
    assert "Nothing to be done" in smk("-n", "figures", *over).stdout
    smk("--cores", "1", "publish", *over)
    # the checksums publish just wrote make the reproduction check (and the report) stale
    assert re.search(r"^reproduction_check\s+1$", smk("-n", "figures", *over, "--quiet",
                                                      "rules").stdout, re.M)
    sums = (root / "figures" / "SHA256SUMS").read_text().splitlines()
    packed = sorted((root / "data").rglob("*.csv.xz"))
    assert packed and len(sums) == len(_figure_files(root / "figures"))
    other = tmp_path / "from_data"
    (other / "figures").mkdir(parents=True)
    shutil.copy(root / "figures" / "SHA256SUMS", other / "figures" / "SHA256SUMS")
    again = ["--configfile", "config/smoke.yaml", "--config", f"output_root={other}",
             f"figures_dir={other}/figures", f"report_dir={other}/paper",
             f"data_dir={root}/data", "source=published"]
    plan = smk("-n", "figures", *again, "--quiet", "rules").stdout
    assert "restore_published" in plan
    assert not any(r in plan for r in ("train_tabular", "train_deep", "train_sensitivity",
                                       "train_scaling", "theory_trace"))
    smk("--cores", "2", "figures", *WIDE, *again)
    assert _figure_files(other / "figures") == _figure_files(root / "figures")
    check = (other / "reproduction_check.md").read_text()
    n = len(sums)
    assert f"**{n} of {n} regenerated figures and tables are byte-identical" in check
    assert "Reproduction check" in (other / "paper" / "report.md").read_text()


@pytest.mark.smoke
def test_snakemake_report(smoke_root, tmp_path):
    """`snakemake --report report.zip` after a run: every figure and table (and the reproduction
    report) is registered with report(), with its caption rendered, plus the workflow graph and
    the jobs' runtimes."""
    import zipfile

    root, over = smoke_root
    out = tmp_path / "report.zip"
    smk("--report", str(out), *over)
    assert out.stat().st_size > 0
    with zipfile.ZipFile(out) as z:
        names = {Path(n).name for n in z.namelist() if n.startswith("report/data/raw/")}
        page = z.read("report/report.html").decode()
    figures = set(_figure_files(root / "figures"))
    assert figures and figures <= names, sorted(figures - names)
    assert {"report.md", "report.html", "reproduction_check.md"} <= names
    # captions (Jinja rendered with the config and wildcards), the global description, graph,
    # runtimes
    assert "Fig. 3, top row</strong> (taxi_deep)" in page
    assert "Tests &quot;OQL learns faster" in page and "snakemake.config" not in page
    assert "Reproduction of &quot;Exploration Driven by an Optimistic Bellman Equation" in page
    assert "var rulegraph_spec" in page and "var runtimes_spec" in page
