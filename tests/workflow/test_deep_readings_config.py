"""The ``deep_readings:`` config section (issue 23): strict validation, the readings' run specs
(the grid's run at the choice for a reading that changes nothing), the DAG's paths, and the
published mode that leaves the readings out until their tables are published."""
import copy
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from obe.catalog import merge_choice
from obe.errors import ConfigError
from obe.workflow.config import PAPER_CONFIG, load_config, load_smoke, validate
from obe.workflow.dag import (deep_reading_grid_runs, deep_reading_run, deep_reading_trained,
                              grid_runs)
from obe.workflow.parts import deep_part
from obe.workflow.specs import (deep_grid_spec, deep_reading_is_grid_run, deep_reading_spec,
                                deep_readings, grid_points)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def paper():
    return load_config(PAPER_CONFIG)


def _with(config, patch):
    c = copy.deepcopy(config)
    for path, value in patch.items():
        d = c
        *head, last = path.split("/")
        for k in head:
            d = d[k]
        d[last] = value
    return c


def test_the_baseline_is_the_grids_run_and_the_others_train(paper):
    assert deep_readings(paper)[0] == "bdqn_baseline"  # the shipped selection (by parts)
    paper = _with(paper, {"deep_readings/selected": "all"})
    names = deep_readings(paper)
    assert names[0] == "bdqn_baseline" and len(names) == 9
    # the shipped `common` (the fast engine): only bdqn_baseline is the grid's own run
    assert [r for r in names if deep_reading_is_grid_run(paper, r)] == ["bdqn_baseline"]
    assert len(deep_reading_trained(paper)) == 8
    bare = _with(paper, {"deep_readings/common": {}})  # no common: the _common reading is too
    assert [r for r in names if deep_reading_is_grid_run(bare, r)] == ["bdqn_baseline",
                                                                        "bdqn_baseline_common"]
    trained = deep_reading_trained(bare)
    assert len(trained) == 7 and "odqn_baseline" in trained
    assert deep_reading_run(paper, "odqn_chi_1") == "results/runs/deep_readings/odqn_chi_1/block0.csv.gz"
    # the grid tables a grid reading is picked from: every BDQN point on Taxi
    assert deep_reading_grid_runs(paper) == [
        p for p, pt in zip(grid_runs(paper, "taxi"), grid_points(paper, "taxi"))
        if pt["algo"] == "bdqn"]


def test_a_reading_without_overrides_is_exactly_the_grid_point_at_the_choice(paper):
    """What lets bdqn_baseline read the grid's table: its spec + the choice == the grid spec;
    with a `common` setting the _common reading is its own (retrained) job."""
    choice = {"bdqn": {"network": "conv", "hidden": 128, "bootstrap": True}}
    bare = _with(paper, {"deep_readings/common": {}})
    for name in ("bdqn_baseline", "bdqn_baseline_common"):
        spec = deep_reading_spec(bare, name)
        got = dict(spec, hyper=merge_choice(spec["hyper"], choice, "bdqn"))
        assert got == deep_grid_spec(bare, "taxi", "bdqn", "conv", 128, True)
    per_step = _with(paper, {"deep_readings/common": {"head_draw": "step"}})
    validate(per_step)
    assert not deep_reading_is_grid_run(per_step, "bdqn_baseline_common")
    assert deep_reading_is_grid_run(per_step, "bdqn_baseline")
    assert deep_reading_spec(per_step, "odqn_chi_1")["hyper"]["head_draw"] == "step"
    assert "head_draw" not in deep_reading_spec(per_step, "bdqn_baseline")["hyper"]
    # the paper config's common (the grid's own engine settings) still counts as an override:
    # bdqn_baseline_common is its own job, with exactly the grid point's spec
    assert not deep_reading_is_grid_run(paper, "bdqn_baseline_common")
    spec = deep_reading_spec(paper, "bdqn_baseline_common")
    assert dict(spec, hyper=merge_choice(spec["hyper"], choice, "bdqn")) == \
        deep_grid_spec(paper, "taxi", "bdqn", "conv", 128, True)
    # a default written out where the grid is at the default too is no override: no spec
    # changes, nothing is retrained
    same = _with(paper, {"deep_readings/common": {"head_draw": "episode"}})
    assert deep_reading_is_grid_run(same, "bdqn_baseline_common")
    assert deep_reading_spec(same, "odqn_baseline") == deep_reading_spec(bare, "odqn_baseline")
    # ... but a default over a grid value off it is a change, not silently the grid's value:
    # the autograd engine over Taxi's fused one leaves conv_engine (and its bits) to the default
    assert bare["deep"]["envs"]["taxi"]["conv_engine"] == "fused"
    assert deep_reading_spec(bare, "odqn_baseline")["hyper"]["conv_engine"] == "fused"
    slow = _with(paper, {"deep_readings/common": {"conv_engine": "autograd"}})
    assert not deep_reading_is_grid_run(slow, "bdqn_baseline_common")
    hyper = deep_reading_spec(slow, "odqn_baseline")["hyper"]
    assert "conv_engine" not in hyper and hyper["flush_denormals"] is True
    assert hyper == {k: v for k, v in deep_reading_spec(bare, "odqn_baseline")["hyper"].items()
                     if k != "conv_engine"}


def test_readings_run_on_the_grid_seeds_and_budget(paper):
    spec = deep_reading_spec(paper, "odqn_qe_own_torso")
    g = paper["deep"]["grid"]
    assert spec["seeds"] == list(range(g["seeds"]["first"], g["seeds"]["first"] + g["seeds"]["count"]))
    assert spec["hyper"]["n_steps"] == g["n_steps"] == 50000 and len(spec["seeds"]) == 20
    assert spec["hyper"]["qe_torso"] == "own" and spec["algo"] == "odqn"
    assert "hidden" not in spec["hyper"] and "network" not in spec["hyper"]  # from the choice


@pytest.mark.parametrize("patch, message", [
    ({"deep_readings/selected": ["odqn_chi_1"]}, "select it too"),
    ({"deep_readings/selected": ["bdqn_baseline", "nope"]}, "deep_readings/selected/1: unknown"),
    ({"deep_readings/readings/bdqn_baseline/hyper": {"chi": 0.5}}, "must be BDQN with no override"),
    ({"deep_readings/readings/odqn_chi_1/hyper": {"hidden": 64}}, "odqn_chi_1/hyper: unknown key"),
    ({"deep_readings/readings/odqn_chi_1/hyper": {"chi": 2.0}}, "odqn_chi_1/hyper"),
    ({"deep_readings/readings/odqn_chi_1/hyper": {"chii": 1.0}}, "odqn_chi_1/hyper: unknown key"),
    ({"deep_readings/readings/bdqn_head_per_step/hyper": {"qe_torso": "own"}},
     "bdqn_head_per_step/hyper/qe_torso"),
    ({"deep_readings/readings/odqn_head_per_step/algo": "dqn"}, "head_draw is read by"),
    ({"deep_readings/common": {"hidden": 64}}, "deep_readings/common: unknown key"),
    ({"deep_readings/other_envs": {"acrobot": ["bdqn_head_per_step"]}},
     "other_envs/acrobot: every reading is compared to 'bdqn_baseline'"),
    ({"deep_readings/other_envs": {"acrobot": ["bdqn_baseline", "nope"]}},
     "other_envs/acrobot/1: unknown reading 'nope'"),
    ({"deep_readings/readings/bdqn_head_per_step/hyper": {"head_draw": "sometimes"}},
     "bdqn_head_per_step/hyper"),
    ({"deep_readings/readings/odqn_chi_1/control": "odqn_chi_2"},
     "odqn_chi_1/control: 'odqn_chi_2' is not another configured reading"),
    ({"deep_readings/readings/odqn_chi_1/control": "odqn_chi_1"},
     "odqn_chi_1/control: 'odqn_chi_1' is not another"),
])
def test_bad_readings_fail_naming_the_key(paper, patch, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")
                       .replace("(", r"\(")):
        validate(_with(paper, patch))


def test_smoke_selects_a_few_readings():
    smoke = load_smoke()
    names = deep_readings(smoke)
    assert names[0] == "bdqn_baseline" and "odqn_qe_continuing" in names
    assert deep_reading_spec(smoke, "odqn_baseline")["hyper"]["n_steps"] == 400


def test_publish_part_waits_for_the_grid_and_lists_the_readings(paper, tmp_path):
    part = deep_part(dict(paper, output_root=str(tmp_path)))
    waiting = [m for m in part.missing if m.startswith("deep reading ")]
    # every trained reading: Taxi's 8 with the shipped common, Acrobot's 3 (issue 34 item 3)
    want = len(deep_reading_trained(paper)) + len(deep_reading_trained(paper, "acrobot"))
    assert want == 11
    assert len(waiting) == want and all("waits for the grid selection" in m for m in waiting)


def test_published_mode_leaves_unpublished_readings_out(tmp_path):
    """A data/ that holds no readings' tables (the committed one before they were published):
    `figures` from published data plans neither their training nor their table (and still
    builds), instead of failing on missing data. The data/ here is the committed one, linked
    entry by entry, without ``runs/deep_readings``."""
    data = tmp_path / "data"
    (data / "runs").mkdir(parents=True)
    for entry in (ROOT / "data").iterdir():
        if entry.name != "runs":
            (data / entry.name).symlink_to(entry)
    for entry in (ROOT / "data" / "runs").iterdir():
        if entry.name != "deep_readings":
            (data / "runs" / entry.name).symlink_to(entry)
    snakemake = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))
    proc = subprocess.run([snakemake, "-n", "figures", "--config", "source=published",
                           f"data_dir={data}", f"output_root={tmp_path}/r", "--quiet", "rules"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = proc.stdout + proc.stderr
    assert "deep readings' tables are not published" in text
    assert "train_deep_reading" not in proc.stdout and "table_deep_readings" not in proc.stdout
    assert "table_deep_summary" in proc.stdout      # the rest of `figures` is still planned


def test_acrobot_readings_differ_from_its_grid_pick_by_their_own_hyper_only(paper):
    """Issue 34 item 3: on Acrobot a reading is the grid's run at the pick (BDQN; ODQN: the
    width point there) with the reading's own ``hyper``; Taxi's ``common`` (conv engine,
    flush-to-zero), which Acrobot's grid did not run on, is not applied."""
    from obe.workflow.specs import deep_reading_envs, deep_width_spec

    assert deep_reading_envs(paper) == ["taxi", "acrobot"]
    assert deep_readings(paper, "acrobot") == ["bdqn_baseline", "odqn_baseline",
                                               "bdqn_head_per_step", "odqn_head_per_step"]
    assert deep_reading_trained(paper, "acrobot") == ["odqn_baseline", "bdqn_head_per_step",
                                                      "odqn_head_per_step"]
    spec = deep_reading_spec(paper, "odqn_baseline", "acrobot")
    pick = {"network": "mlp", "hidden": 512, "bootstrap": False}
    assert dict(spec, hyper=merge_choice(spec["hyper"], {"odqn": pick}, "odqn")) == \
        deep_width_spec(paper, "acrobot", "mlp", 512, False)  # a rerun of the width point
    assert deep_reading_is_grid_run(paper, "bdqn_baseline", "acrobot")
    for reading, control in (("bdqn_head_per_step", deep_grid_spec(paper, "acrobot", "bdqn",
                                                                   "mlp", 512, False)),
                             ("odqn_head_per_step", deep_width_spec(paper, "acrobot", "mlp",
                                                                    512, False))):
        spec = deep_reading_spec(paper, reading, "acrobot")
        spec = dict(spec, hyper=merge_choice(spec["hyper"], {spec["algo"]: pick}, spec["algo"]))
        assert spec == dict(control, hyper=dict(control["hyper"], head_draw="step"))
    # its tables under the env's folder, beside Taxi's (whose paths do not move)
    assert deep_reading_run(paper, "bdqn_head_per_step", "acrobot").endswith(
        "/runs/deep_readings/acrobot/bdqn_head_per_step/block0.csv.gz")
    assert deep_reading_run(paper, "bdqn_head_per_step").endswith(
        "/runs/deep_readings/bdqn_head_per_step/block0.csv.gz")
    assert deep_reading_grid_runs(paper, "acrobot") == [
        p for p in grid_runs(paper, "acrobot") if "/bdqn_" in p]


def test_a_config_without_acrobot_has_no_acrobot_readings(paper):
    from obe.workflow.specs import deep_reading_envs

    c = _with(paper, {"deep/envs": {"taxi": paper["deep"]["envs"]["taxi"]}})
    assert deep_readings(c, "acrobot") == [] and deep_reading_envs(c) == ["taxi"]
