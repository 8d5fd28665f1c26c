"""The width comparison's points and specs (config ``deep_width:``, issue 34): ODQN at every
point the grid trained for BDQN, the grid's spec there with the algorithm replaced."""
from pathlib import Path

import pytest

from obe.catalog import merge_choice
from obe.errors import ConfigError
from obe.results.summaries import read_choice
from obe.workflow.config import PAPER_CONFIG, load_config
from obe.workflow.dag import width_against_runs, width_runs
from obe.workflow.parts import deep_part
from obe.workflow.specs import (deep_grid_spec, deep_reading_spec, deep_width_spec, grid_points,
                                width_envs, width_margins, width_points)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def paper():
    return load_config(PAPER_CONFIG)


def test_every_bdqn_grid_point_has_its_odqn_point(paper):
    assert width_envs(paper) == ["taxi", "acrobot"]
    for env, n in (("taxi", 18), ("acrobot", 12)):
        bdqn = [p for p in grid_points(paper, env) if p["algo"] == "bdqn"]
        points = width_points(paper, env)
        assert len(points) == len(bdqn) == n
        for p, b in zip(points, bdqn):
            assert p == dict(b, algo="odqn")
            spec = deep_width_spec(paper, env, p["network"], p["hidden"], p["bootstrap"])
            grid = deep_grid_spec(paper, env, "bdqn", p["network"], p["hidden"], p["bootstrap"])
            assert spec == dict(grid, algo="odqn")  # the same spec but the algorithm
        assert [r.replace("/width/", "/grid/").replace("/odqn_", "/bdqn_")
                for r in width_runs(paper, env)] == width_against_runs(paper, env)
    assert width_margins(paper) == {"taxi": 0.75, "acrobot": 25.0}


def test_a_point_off_the_grid_is_refused(paper):
    with pytest.raises(ConfigError, match="not a point of the width comparison"):
        deep_width_spec(paper, "acrobot", "mlp", 1024, True)


@pytest.mark.skipif(not (ROOT / "data/grid/taxi_choice.json").exists(),
                    reason="no committed grid choice (data/grid/)")
def test_the_taxi_pick_is_the_odqn_baseline_reading(paper):
    """Issue 34 item 2(a): the width run at BDQN's Taxi pick has exactly the odqn_baseline
    reading's spec, so it reruns that reading on the machine that trains it."""
    choice = read_choice(ROOT / "data/grid/taxi_choice.json", ["bdqn", "odqn"])
    c = choice["bdqn"]
    reading = deep_reading_spec(paper, "odqn_baseline")
    reading = dict(reading, hyper=merge_choice(reading["hyper"], choice, "odqn"))
    assert deep_width_spec(paper, "taxi", c["network"], c["hidden"], c["bootstrap"]) == reading


def test_publish_part_judges_the_width_points(paper, tmp_path):
    config = dict(paper, output_root=str(tmp_path))
    part = deep_part(config)
    names = [m for m in part.missing if m.startswith("width point")]
    assert len(names) == 30 and "width point acrobot odqn_mlp_h512_noboot: not trained" in names


def test_without_the_section_there_is_no_width_comparison(paper):
    config = {k: v for k, v in paper.items() if k != "deep_width"}
    assert width_envs(config) == []


def test_the_finals_pairs_take_each_deep_envs_margin(paper):
    """Issue 35: table_deep_pairs reads deep_width.margin by deep label; a deep env without a
    margin is one config error, before any job."""
    import copy

    from obe.workflow.specs import deep_margins

    assert deep_margins(paper) == {"taxi_deep": 0.75, "acrobot": 25.0}
    lacking = copy.deepcopy(paper)
    del lacking["deep_width"]["margin"]["acrobot"]
    with pytest.raises(ConfigError, match="deep_width/margin: no margin for acrobot"):
        deep_margins(lacking)


def test_the_rerun_is_the_final_blocks_job_on_its_own_path(paper):
    """Issue 34 item 2(b): config deep_reruns names final blocks; each rerun's table has its own
    path (beside nothing the finals read) and the final block's spec, so the homogeneity table
    can compare the two seed by seed."""
    from obe.workflow.dag import deep_reruns, final_run, rerun_run

    assert deep_reruns(paper) == [("taxi", "odqn", 1)]
    assert rerun_run(paper, "taxi", "odqn", 1).endswith("/reruns/deep/taxi/odqn/block1.csv.gz")
    assert rerun_run(paper, "taxi", "odqn", 1) != final_run(paper, "taxi", "odqn", 1)


@pytest.mark.parametrize("entry, message", [
    ({"env": "taxi", "algo": "odqn", "block": 5}, "no final block 5"),
    ({"env": "chain", "algo": "odqn", "block": 0}, "not a deep env"),
    ({"env": "taxi", "algo": "oql", "block": 0}, "not a deep env and algorithm"),
    ({"env": "acrobot", "algo": "odqn", "block": 2}, "no final block 2"),
])
def test_a_rerun_of_no_final_block_is_refused(paper, entry, message):
    from obe.workflow.dag import deep_reruns

    with pytest.raises(ConfigError, match=message):
        deep_reruns(dict(paper, deep_reruns=[entry]))
    with pytest.raises(ConfigError, match="twice"):
        deep_reruns(dict(paper, deep_reruns=[{"env": "taxi", "algo": "odqn", "block": 0}] * 2))


def test_a_config_without_the_env_drops_its_rerun(paper):
    from obe.workflow.dag import deep_reruns

    acrobot_only = dict(paper, deep=dict(paper["deep"], envs={"acrobot": paper["deep"]["envs"]
                                                              ["acrobot"]}))
    assert deep_reruns(acrobot_only) == []


def test_publish_part_waits_for_the_rerun(paper, tmp_path):
    part = deep_part(dict(paper, output_root=str(tmp_path)))
    assert any(m.startswith("rerun taxi odqn block1") for m in part.missing)
