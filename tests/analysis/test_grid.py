"""The deep grid search: scoring, the deterministic choice, and its hand-over to final runs."""
import json

import pandas as pd
import pytest

from obe.workflow.config import check_config
from obe.workflow.config import REPO, load_config, load_smoke
from obe.errors import ConfigError
from obe.workflow.specs import deep_final_spec, deep_grid_spec, grid_points
from obe.analysis.grid import choose, grid_markdown, pick_shares, score_grid, seed_scores
from obe.catalog import merge_choice


def _runs(points):
    rows = []
    for (algo, hidden, boot, *net), curve in points.items():
        network = net[0] if net else "conv"
        cfg = json.dumps({"hyper": {"hidden": hidden, "bootstrap": boot}, "network": network})
        for seed in (0, 1):
            for step, v in enumerate(curve):
                rows.append(dict(env="taxi", algo=algo, seed=seed, step=step, metric="eval_return",
                                 value=v + 0.1 * seed, config=cfg))
    return pd.DataFrame(rows)


def test_score_is_mean_over_whole_curve_and_choice_is_best():
    runs = _runs({("bdqn", 16, False): [0, 0, 3], ("bdqn", 32, True): [1, 1, 1],
                  ("dqn", 16, False): [0, 2, 2], ("dqn", 32, False): [0, 0, 0]})
    scores = score_grid(runs, 0.95).set_index(["algo", "hidden", "bootstrap"])
    assert scores.loc[("bdqn", 16, False), "score"] == pytest.approx(1.05)
    assert scores.loc[("bdqn", 32, True), "score"] == pytest.approx(1.05)
    choice = choose(score_grid(runs, 0.95))
    # tie on the score -> smaller network; ODQN takes BDQN's setting
    conv = {"network": "conv", "hidden": 16, "bootstrap": False}
    assert choice["bdqn"] == conv == choice["odqn"]
    assert choice["dqn"] == conv


def test_grid_table_says_when_a_pick_is_the_widest_searched():
    """A chosen width that is the largest the grid tried for its (algo, network) is marked: the
    scores show no peak there (issue 23: the picks sat at the grid's edge)."""
    runs = _runs({("bdqn", 16, False): [0, 0, 1], ("bdqn", 32, False): [0, 2, 2],
                  ("bdqn", 64, False): [0, 1, 1],  # interior pick at 32
                  ("dqn", 16, False): [0, 0, 1], ("dqn", 32, False): [0, 2, 2]})  # edge: 32
    scores = score_grid(runs, 0.95)
    md = grid_markdown(scores, {"taxi": choose(scores)}, 0.95)
    rows = {tuple(c.strip() for c in line.split("|")[2:5]): line for line in md.splitlines()
            if line.startswith("| taxi")}
    assert rows[("BDQN", "conv", "32")].endswith("| **yes** |")
    assert rows[("DQN", "conv", "32")].endswith("| **yes** (widest searched) |")
    assert '"Widest searched"' in md
    interior = score_grid(_runs({("dqn", 16, False): [0, 2, 2], ("dqn", 32, False): [0, 0, 1]}),
                          0.95)
    md = grid_markdown(interior, {"taxi": choose(interior)}, 0.95)
    assert "widest searched" not in md.lower()


def test_pick_shares_resample_the_seeds_the_points_share():
    # bdqn 32 beats 16 on every seed: picked in every replicate; dqn 16 and 32 split the
    # seeds (each best on one), so each is picked in some replicates and never anything else
    runs = _runs({("bdqn", 16, False): [0, 0, 1], ("bdqn", 32, False): [0, 2, 2],
                  ("dqn", 16, False): [0, 1, 1], ("dqn", 32, False): [0, 1, 1.1]})
    runs.loc[(runs.algo == "dqn") & (runs.seed == 1) & (runs.config.str.contains('"hidden": 32')),
             "value"] -= 0.2
    per_seed = seed_scores(runs)
    shares = pick_shares(per_seed, 400, 0)
    assert shares["bdqn"] == {"conv 32 noboot": 1.0}
    assert set(shares["dqn"]) == {"conv 16 noboot", "conv 32 noboot"}
    assert 0.1 < shares["dqn"]["conv 32 noboot"] < 0.9
    assert sum(shares["dqn"].values()) == pytest.approx(1.0)
    assert pick_shares(per_seed, 400, 0) == shares  # seeded
    with pytest.raises(ValueError, match="share their seeds"):
        pick_shares(per_seed.drop(per_seed.index[0]), 10, 0)  # one point lacks seed 0


def test_grid_table_picked_in_column():
    """Each point's share of the seed resamples in which it is picked (the grid-stability
    file's content), the chosen point's included; without it, no column. (The command and the
    rule run in the smoke DAG, tests/workflow.)"""
    runs = _runs({("bdqn", 16, False): [0, 0, 1], ("bdqn", 32, False): [0, 2, 2],
                  ("dqn", 16, False): [0, 1, 1]})
    got = {"reps": 50, "seed": 0, "shares": pick_shares(seed_scores(runs), 50, 0)}
    assert got["shares"] == {"bdqn": {"conv 32 noboot": 1.0}, "dqn": {"conv 16 noboot": 1.0}}
    scores = score_grid(runs, 0.95)
    md = grid_markdown(scores, {"taxi": choose(scores)}, 0.95, {"taxi": got})
    assert "| chosen | picked in (seed resamples) |" in md
    assert md.count("| **yes** (widest searched) | 100% |") == 2  # bdqn 32, dqn 16
    assert md.count("|  | |") == 1  # bdqn 16: never picked
    assert "taxi 50 replicates" in md
    rare = {"taxi": dict(got, shares={"bdqn": {"conv 16 noboot": 0.004}, "dqn": {}})}
    assert "| BDQN | conv | 16 | off | 2 | 0.383 [-0.252, 1.019] |  | <1% |" in grid_markdown(
        scores, {"taxi": choose(scores)}, 0.95, rare)  # rare, not "0%"
    assert "picked in" not in grid_markdown(scores, {"taxi": choose(scores)}, 0.95).lower()


def test_choice_includes_the_network_and_ties_go_to_the_first_listed():
    runs = _runs({("bdqn", 16, False, "onehot"): [0, 0, 3], ("bdqn", 32, True, "conv"): [1, 1, 1],
                  ("dqn", 16, False, "onehot"): [0, 2, 3], ("dqn", 16, False, "conv"): [0, 2, 2]})
    choice = choose(score_grid(runs, 0.95))
    # bdqn: equal scores (1.05), conv is listed first for taxi although its width is larger
    assert choice["bdqn"] == {"network": "conv", "hidden": 32, "bootstrap": True}
    assert choice["dqn"] == {"network": "onehot", "hidden": 16, "bootstrap": False}


def test_final_spec_reads_setting_from_choice_only():
    cfg = load_smoke()
    spec = deep_final_spec(cfg, "taxi", "odqn", 0)
    assert "hidden" not in spec["hyper"] and "bootstrap" not in spec["hyper"]
    assert "network" not in spec["hyper"]
    merged = merge_choice(spec["hyper"], {"odqn": {"network": "conv", "hidden": 64,
                                                   "bootstrap": True}}, "odqn")
    assert merged["hidden"] == 64 and merged["bootstrap"] is True and merged["network"] == "conv"
    assert merged["conv_channels"] == cfg["deep"]["envs"]["taxi"]["conv_channels"]
    onehot = merge_choice(spec["hyper"], {"odqn": {"network": "onehot", "hidden": 64,
                                                   "bootstrap": True}}, "odqn")
    assert onehot["network"] == "onehot" and "conv_channels" not in onehot  # not read by it
    with pytest.raises(ValueError, match="no setting for 'odqn'"):
        merge_choice(spec["hyper"], {"bdqn": {"network": "conv", "hidden": 1,
                                              "bootstrap": True}}, "odqn")


def test_grid_points_and_pin():
    cfg = load_config(REPO / "config" / "config.yaml")
    cfg["deep"]["grid"]["extend"] = {}  # the product alone (extensions: test below)
    pts = grid_points(cfg, "acrobot")
    assert {"algo": "dqn", "network": "mlp", "hidden": 16, "bootstrap": True} not in pts  # no boot
    n_hidden = len(cfg["deep"]["grid"]["hidden"]["acrobot"])
    assert len(pts) == n_hidden * 2 + n_hidden
    cfg["deep"]["grid"]["network"]["taxi"] = ["conv", "onehot"]
    taxi_pts = grid_points(cfg, "taxi")
    assert {p["network"] for p in taxi_pts} == {"conv", "onehot"}
    assert len(taxi_pts) == 2 * len(grid_points(cfg, "acrobot"))
    onehot = deep_grid_spec(cfg, "taxi", "bdqn", "onehot", 16, True)
    assert onehot["hyper"]["network"] == "onehot" and "conv_stride" not in onehot["hyper"]
    spec = deep_grid_spec(cfg, "acrobot", "bdqn", "mlp", 32, True)
    assert len(spec["seeds"]) == 20 and spec["hyper"]["n_steps"] == cfg["deep"]["grid"]["n_steps"]
    assert set(spec["seeds"]).isdisjoint(range(cfg["deep"]["final"]["seeds"]["count"]))
    cfg["deep"]["final"]["use_grid"] = False
    pinned = deep_final_spec(cfg, "acrobot", "bdqn", 0)
    assert pinned["hyper"]["hidden"] == cfg["deep"]["final"]["pin"]["acrobot"]["hidden"]
    assert pinned["hyper"]["network"] == "mlp"


def test_grid_extension_adds_one_width_for_one_algo_and_network():
    cfg = load_config(REPO / "config" / "config.yaml")
    g = cfg["deep"]["grid"]
    g["extend"] = {}
    g["network"]["taxi"] = ["conv"]
    base = grid_points(cfg, "taxi")
    g["network"]["taxi"] = ["conv", "onehot"]
    g["extend"] = {"taxi": [{"algo": "bdqn", "network": "onehot", "hidden": 128},
                            {"algo": "dqn", "network": "onehot", "hidden": 128}]}
    check_config(cfg)
    pts = grid_points(cfg, "taxi")
    extra = [p for p in pts if p["hidden"] == 128]
    # bdqn with both bootstrap values, dqn without; conv gets no 128
    assert extra == [{"algo": "bdqn", "network": "onehot", "hidden": 128, "bootstrap": b}
                     for b in g["bootstrap"]] + \
        [{"algo": "dqn", "network": "onehot", "hidden": 128, "bootstrap": False}]
    assert len(pts) == 2 * len(base) + len(extra)
    for ext, where, match in [
            ({"algo": "bdqn", "network": "mlp", "hidden": 128}, "network", "not in"),
            ({"algo": "bdqn", "network": "onehot", "hidden": 64}, "hidden", "already in")]:
        g["extend"] = {"taxi": [ext]}
        with pytest.raises(ConfigError, match=f"deep/grid/extend/taxi/0/{where}: .*{match}"):
            check_config(cfg)
    cfg["deep"]["final"]["use_grid"] = False  # a bad extension is an error even when unused
    with pytest.raises(ConfigError, match="deep/grid/extend/taxi/0/hidden: .*already in"):
        check_config(cfg)
