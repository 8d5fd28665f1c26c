"""The committed artifact holds together: data/ -> figures/ and code -> data/.

* data -> figures: every committed table (and Fig. 3) regenerates from the committed per-seed
  data alone (``source=published``: no training job), byte for byte, and the DAG plans no
  training job there.
* code -> data: a sample of the committed per-seed rows, retrained now from the spec recorded
  in the rows (two seeds of every tabular (env, algo) at the full budget; two seeds of one deep
  Acrobot block at the full budget), is bit-identical to the committed rows; seeds are
  batch-invariant, so a sub-block reproduces the block's rows. The tabular kernel is IEEE
  arithmetic without fastmath, so it is checked exactly everywhere; the deep kernels' sums are
  reassociated for numba's target CPU, which obe pins on every AVX-512 host (Intel or AMD,
  ``obe.numba_target``), so they are checked exactly there and against the block's range
  elsewhere.

Tier ``published`` (tests/conftest.py; `python -m pytest -q --tier published`): a seeded sample
(two of the tables, one fresh-clone figure, three of the twelve tabular (env, algo) retrained,
one deep seed); under ``OBE_FULL_CHECKS=1`` (`.ci/run` sets it) everything: every table and
Fig. 3, all twelve retrained, two deep seeds.
"""
import gzip
import hashlib
import io
import json
import os
import random
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from obe import numba_target
from obe.results.published import read_sums, unpack

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"
FIGURES = ROOT / "figures"
pytestmark = [pytest.mark.published,  # the tier (tests/conftest.py)
              pytest.mark.skipif(not (DATA / "run_info.json").exists(),
                                 reason="no published data committed yet (snakemake publish)")]
#: .ci/run's full-scale step sets it: every table and every tabular run instead of the sample.
FULL = os.environ.get("OBE_FULL_CHECKS") == "1"
SAMPLE_SEED = 21
TABLE_STEMS = sorted({p.stem for p in FIGURES.glob("table_*.md")})
TAB_ENVS, TAB_ALGOS = ["chain", "taxi", "frozenlake"], ["ql", "oiql", "bql", "oql"]


def _table_sample() -> list[str]:
    """Every committed table (full scale) or a seeded sample of two (md and csv)."""
    stems = TABLE_STEMS if FULL else sorted(random.Random(SAMPLE_SEED).sample(TABLE_STEMS, 2))
    return [f"{s}{ext}" for s in stems for ext in (".md", ".csv")
            if (FIGURES / f"{s}{ext}").exists()]


def _retrain_sample() -> list[tuple[str, str]]:
    """Every tabular (env, algo) (full scale) or one per env, three distinct algos, seeded."""
    if FULL:
        return [(e, a) for e in TAB_ENVS for a in TAB_ALGOS]
    return list(zip(TAB_ENVS, random.Random(SAMPLE_SEED).sample(TAB_ALGOS, len(TAB_ENVS))))


#: Snakemake's scheduling passes every 10 s instead of every second, for the wide published
#: rebuilds only (tests/workflow/test_workflow.py, WIDE, says why).
WIDE = ("--max-jobs-per-timespan", "1000/10s")


def smk(*args):
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, f"snakemake {' '.join(args)}:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout + proc.stderr


def _restore(rel: str) -> pd.DataFrame:
    return pd.read_csv(io.BytesIO(unpack((DATA / rel).read_bytes(), rel)), compression="gzip")


@pytest.fixture(scope="module")
def published_tree(tmp_path_factory):
    """One results tree made from data/ alone (``source=published``), shared by the two checks
    below: each asks Snakemake for its own targets there, and Snakemake makes what is missing.
    The grid selection that table_grid_search needs (every grid run restored, grid_select)
    is then made once, not once per check; a check run alone still builds all it asks for."""
    root = tmp_path_factory.mktemp("published")
    return root, ["--config", f"output_root={root}", f"figures_dir={root}/figures",
                  f"report_dir={root}/paper", "source=published"]


@pytest.mark.full_scale
def test_published_tables_regenerate_the_committed_ones(published_tree):
    """Every committed table and Fig. 3 (OBE_FULL_CHECKS=1), or a seeded sample of two tables
    (the suite), regenerate from data/ alone, byte for byte."""
    tables = sorted(p.name for p in FIGURES.iterdir() if p.suffix in (".md", ".csv"))
    sums = read_sums(FIGURES / "SHA256SUMS")
    assert {Path(p).name for p in sums} >= set(tables)
    assert len(TABLE_STEMS) * 2 == len(tables)  # every table is an md + csv pair of one rule
    names = _table_sample() + (["fig3.png"] if FULL else [])
    root, over = published_tree
    targets = [str(root / "figures" / n) for n in names]
    plan = smk("-n", *targets, *over, "--quiet", "rules")
    assert "restore_published" in plan and "train_" not in plan and "theory_trace" not in plan
    smk("--cores", "2", *targets, *WIDE, *over)
    for name in names:
        assert (root / "figures" / name).read_bytes() == (FIGURES / name).read_bytes(), name


def test_restored_data_tree_plans_no_training(tmp_path):
    """The README's by-parts recipe on the committed data: `restore-tree` of data/, then
    `snakemake -n figures` by modification time plans no training job but the jobs whose tables
    are not published yet (the width runs of issue 34 while they are made by parts): nothing
    that exists is retrained. (Before the grid's selections were published, grid_select reran
    in a restored tree and its new choice file made every final and reading table out of date:
    Snakemake deleted and retrained them.)"""
    from obe.results.published import packed_path, restore_tree
    from obe.workflow.config import PAPER_CONFIG, load_config
    from obe.workflow.dag import width_runs
    from obe.workflow.specs import width_envs

    results = tmp_path / "results"
    restore_tree(DATA, results)
    for env in ("taxi", "acrobot"):  # the selection is published, and grid_select's own output
        assert (results / "grid" / f"{env}_choice.json").exists(), env
    plan = smk("-n", "--cores", "2", "figures", "--rerun-triggers", "mtime", "--config",
               f"output_root={results}", f"figures_dir={tmp_path}/figures",
               f"report_dir={tmp_path}/paper", "--quiet", "rules")
    jobs = {m.group(1): int(m.group(2))
            for m in re.finditer(r"^(\w+)\s+(\d+)$", plan, re.M)}
    jobs.pop("total", None)
    assert "aggregate_deep" in jobs  # the plan is not empty: it rebuilds the figures
    config = load_config(PAPER_CONFIG)
    unpublished = [r for e in width_envs(config) for r in width_runs(config, e)
                   if not packed_path(r, config["output_root"], DATA).exists()]
    if unpublished:
        assert jobs.pop("train_deep_width") == len(unpublished), plan
    assert not {j for j in jobs if j.startswith("train_") or j == "grid_select"}, plan


@pytest.mark.full_scale
def test_published_grid_selection_is_the_recomputed_one(published_tree):
    """The published choice files are what grid_select computes from the published grid
    tables (published mode recomputes them and never reads the published ones)."""
    root, over = published_tree
    targets = [str(root / "grid" / f"{e}_{k}") for e in ("taxi", "acrobot")
               for k in ("choice.json", "scores.csv.gz")]
    smk("--cores", "2", *targets, *over)
    for env in ("taxi", "acrobot"):
        rel = f"grid/{env}_choice.json"
        assert (root / rel).read_bytes() == (DATA / rel).read_bytes(), rel
        assert (root / "grid" / f"{env}_scores.csv.gz").read_bytes() == \
            unpack((DATA / "grid" / f"{env}_scores.csv.xz").read_bytes(), env)


def test_fresh_clone_regenerates_one_figure_from_published_data(tmp_path):
    """The README's command on a fresh `git clone` of the committed tree: a committed figure
    present in the clone is regenerated (not "Nothing to be done"), from data/ alone, byte for
    byte; a second run does nothing (issue 21, item 1)."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: nothing to clone")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=300)
    target = "figures/fig3_returns_taxi.pdf"
    committed = (clone / target).read_bytes()
    env = dict(os.environ, PYTHONPATH=str(clone / "src"))  # the clone's code, as after pip -e .
    run = [sys.executable, "-m", "snakemake", "--cores", "2", target, "--config",
           "source=published"]
    proc = subprocess.run(run, cwd=clone, env=env, capture_output=True, text=True, timeout=900)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "rule fig3_returns:" in out and "restore_published" in out and "train_" not in out
    assert (clone / "results/logs/fig3_returns/taxi_pdf.log").exists()
    again_bytes = (clone / target).read_bytes()
    assert again_bytes == committed
    assert hashlib.sha256(again_bytes).hexdigest() == \
        read_sums(clone / "figures/SHA256SUMS")["fig3_returns_taxi.pdf"]
    again = subprocess.run([*run, "-n"], cwd=clone, env=env, capture_output=True, text=True,
                           timeout=300)
    assert "Nothing to be done" in again.stdout + again.stderr


def _spec(df: pd.DataFrame) -> dict:
    cfg = json.loads(df.config.iloc[0])
    return cfg.get("spec", cfg)


def _retrain(spec: dict, tmp_path) -> pd.DataFrame:
    """Retrain through the command the DAG runs (`python -m obe train --threads 1`): it fixes
    the thread counts before numba and torch load, as the committed runs had them (an
    in-process run with the host's default thread count differs in the last bits)."""
    out = tmp_path / "again.csv.gz"
    subprocess.run([sys.executable, "-m", "obe", "train", "--spec", json.dumps(spec), "--out",
                    str(out), "--threads", "1"], cwd=ROOT, check=True, capture_output=True,
                   timeout=900)
    return pd.read_csv(out)


class TestRetrainedRowsMatch:
    """code -> data. A class of its own: pyproject's ``--dist loadscope`` makes it a unit of
    work apart from the module's published-tree tests, free to run on the other worker."""

    @pytest.mark.full_scale
    @pytest.mark.parametrize("env, algo", _retrain_sample())
    def test_retrained_tabular_seeds_are_bit_identical(self, env, algo, tmp_path):
        committed = _restore(f"runs/tabular/{env}/{algo}/block0.csv.xz")
        again = _retrain(dict(_spec(committed), seeds=[0, 1]), tmp_path)
        cols = ["seed", "step", "metric", "value"]
        mine = committed[committed.seed.isin([0, 1])][cols].reset_index(drop=True)
        pd.testing.assert_frame_equal(again[cols].reset_index(drop=True), mine, check_exact=True)

    @pytest.mark.full_scale
    def test_retrained_deep_seeds_match(self, tmp_path):
        """Seeds 0 and 1 of the committed Acrobot DQN block (OBE_FULL_CHECKS=1), or seed 0 alone
        (the suite; a sub-block of one is as batch-invariant as one of two), retrained at the full
        budget, give the committed rows: bit for bit wherever numba compiles for the pinned target
        (every AVX-512 host, Intel or AMD: ``obe.numba_target``), in the block's range elsewhere."""
        seeds = [0, 1] if FULL else [0]
        committed = _restore("runs/deep/acrobot/dqn/block0.csv.xz")
        again = _retrain(dict(_spec(committed), seeds=seeds), tmp_path)
        cols = ["seed", "step", "metric", "value"]
        mine = committed[committed.seed.isin(seeds)][cols].reset_index(drop=True)
        got = again[cols].reset_index(drop=True)
        if numba_target.pin() == numba_target.TARGET:  # the target that reproduces data/'s bits
            pd.testing.assert_frame_equal(got, mine, check_exact=True)
            return
        # A host without AVX-512 (obe.numba_target): numba's own target sums the kernels' reductions
        # in another order, the last bits of the first updates differ, and 50k steps of RL amplify
        # them (as on an AMD EPYC before the pin: the retrained seed 0 equals the committed one up
        # to step 14,000, then its curve is another draw). What holds there: the same rows, and
        # each retrained seed's final results inside the committed block's range over its 50 seeds.
        assert got[["seed", "step", "metric"]].equals(mine[["seed", "step", "metric"]])
        last = committed[committed.step == committed.step.max()]
        for metric in ("eval_return", "steps_to_max_reward"):
            block = last[last.metric == metric].value
            mine_final = got[(got.step == got.step.max()) & (got.metric == metric)].value
            assert mine_final.between(block.min(), block.max()).all(), (metric, list(mine_final),
                                                                       block.min(), block.max())


#: The extension rule's last width (config deep.grid.extend: "until the pick is interior or the
#: width reaches 512").
LAST_WIDTH = 512


@pytest.mark.parametrize("env", ["taxi", "acrobot"])
def test_committed_grid_extensions_follow_the_rule(env):
    """Issues 13 and 23's rule, on the committed grid scores (figures/table_grid_search.csv,
    which the test above regenerates from data/): starting from the base widths, an (algo,
    network) gets its next width exactly when the grid so far picks that (algo, network)'s
    largest width, round after round until the pick is interior or the width is the last;
    config deep.grid.extend lists exactly those widths, and the table holds no other point."""
    from obe.workflow.config import PAPER_CONFIG, load_config
    from obe.analysis.grid import choose

    cfg = load_config(PAPER_CONFIG)["deep"]["grid"]
    scores = pd.read_csv(FIGURES / "table_grid_search.csv")
    scores = scores[scores.env == env]
    base = set(cfg["hidden"][env])
    keys = list(scores[["algo", "network", "hidden"]].itertuples(index=False, name=None))
    points = {k for k in keys if k[2] in base}
    want = []
    while True:
        have_now = scores[[k in points for k in keys]]
        new = []
        for algo, c in choose(have_now).items():
            if algo not in cfg["algorithms"]:  # odqn: bdqn's pick
                continue
            widest = max(h for a, n, h in points if (a, n) == (algo, c["network"]))
            if c["hidden"] == widest and widest < LAST_WIDTH:
                new.append((algo, c["network"], 2 * widest))
        if not new:
            break
        want += sorted(new)
        points |= set(new)
    have = [(e["algo"], e["network"], e["hidden"]) for e in cfg["extend"].get(env, [])]
    assert sorted(have) == sorted(want)
    assert set(keys) == points


def _readme_reader():
    """data/README.md's *Reading a table without this package* snippet, as a function of the
    path (the snippet's own code, run as written: no import of this package)."""
    text = (DATA / "README.md").read_text()
    section = text[text.index("## Reading a table without this package"):]
    code = section[section.index("```python\n") + len("```python\n"):]
    code = code[:code.index("```")]
    assert re.search(r'^path = ".*"$', code, re.M), "the snippet names its example path"
    body = re.sub(r'^path = ".*"$', "", code, flags=re.M)

    def read(path):
        scope = {"path": str(path)}
        exec(body, scope)  # noqa: S102 - the documented snippet itself is under test
        return scope["rows"], scope["spec"]
    return read


def test_every_published_table_reads_as_data_readme_says():
    """Issue 36 item 6: the documented plain-pandas call reads every .csv.xz under data/ to the
    rows of the table the DAG restores, and the header's spec is that table's config column."""
    read = _readme_reader()
    files = sorted(DATA.rglob("*.csv.xz"))
    assert len(files) > 200
    for path in files:
        rows, spec = read(path)
        restored = pd.read_csv(io.BytesIO(gzip.decompress(unpack(path.read_bytes(),
                                                                 str(path)))))
        cols = [c for c in restored.columns if c != "config"]
        pd.testing.assert_frame_equal(rows[cols], restored[cols], obj=str(path))
        if spec is None:
            assert "config" not in restored.columns or restored.config.nunique() != 1, path
        else:
            assert rows.config.isna().all(), path
            assert [json.loads(c) for c in set(restored.config)] == [spec], path
