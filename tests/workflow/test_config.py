"""Config overlays: the smoke overlay holds only what differs from the paper config."""
from pathlib import Path

import yaml

from obe.workflow.config import PAPER_CONFIG, SMOKE_OVERLAY, load_config, load_smoke, merge


def _leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, prefix + (k,))
        else:
            yield prefix + (k,), v


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def test_smoke_overlay_repeats_no_paper_value():
    paper = yaml.safe_load(PAPER_CONFIG.read_text())
    overlay = yaml.safe_load(SMOKE_OVERLAY.read_text())
    for path, value in _leaves(overlay):
        try:
            same = _get(paper, path) == value
        except KeyError:
            same = False
        assert not same, f"smoke overlay repeats the paper value at {'/'.join(path)}"


def test_smoke_follows_a_changed_paper_value():
    paper = yaml.safe_load(PAPER_CONFIG.read_text())
    overlay = yaml.safe_load(SMOKE_OVERLAY.read_text())
    paper["tabular"]["hyper"]["eta"] = 3.0
    assert merge(paper, overlay)["tabular"]["hyper"]["eta"] == 3.0
    assert load_smoke()["tabular"]["hyper"] == yaml.safe_load(
        PAPER_CONFIG.read_text())["tabular"]["hyper"]


def test_merge_is_recursive_and_lists_replace():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 0}
    assert merge(base, {"a": {"c": [3]}}) == {"a": {"b": 1, "c": [3]}, "d": 0}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 0}  # not modified in place


def test_the_fast_conv_engine_enters_only_the_conv_specs():
    """The paper config runs every conv job on the fused engine with flush-to-zero (issue 22),
    and those keys enter no other spec: the one-hot and Acrobot grid points and finals carry
    neither, so the tables made before the engine existed keep their specs' bytes."""
    from obe.workflow.specs import deep_final_blocks, deep_final_spec, deep_grid_spec, grid_points

    config = load_config(PAPER_CONFIG)
    seen = set()
    for env in ("taxi", "acrobot"):
        specs = [(p["network"], deep_grid_spec(config, env, p["algo"], p["network"],
                                               p["hidden"], p["bootstrap"]))
                 for p in grid_points(config, env)]
        for network, spec in specs:
            seen.add(network)
            if network == "conv":
                assert spec["hyper"]["conv_engine"] == "fused"
                assert spec["hyper"]["flush_denormals"] is True
            else:
                assert "conv_engine" not in spec["hyper"]
                assert "flush_denormals" not in spec["hyper"]
        if env == "acrobot":
            for algo in ("dqn", "bdqn", "odqn"):
                spec = deep_final_spec(config, env, algo, deep_final_blocks(config, env)[0])
                assert "conv_engine" not in spec["hyper"], algo
    assert seen == {"conv", "onehot", "mlp"}


def test_final_block_size_per_env():
    """deep/final/block_size as one size per deep env (Taxi 20, Acrobot 50, as
    config/config.yaml): each env cuts the final seeds by its own size, every final seed
    once; an env without a size, or a size for an env that is not a deep env, is one
    ConfigError naming the key."""
    import copy

    import pytest

    from obe.errors import ConfigError
    from obe.workflow.config import validate
    from obe.workflow.specs import deep_final_blocks, deep_final_spec

    sizes = {"taxi": 20, "acrobot": 50}
    fused = load_config(PAPER_CONFIG)
    assert fused["deep"]["final"]["block_size"] == sizes  # the paper config's sizes
    n = fused["deep"]["final"]["seeds"]["count"]
    first = fused["deep"]["final"]["seeds"]["first"]
    for env in ("taxi", "acrobot"):
        blocks = deep_final_blocks(fused, env)
        assert len(blocks) == -(-n // sizes[env])
        seeds = [s for b in blocks for s in deep_final_spec(fused, env, "odqn", b)["seeds"]]
        assert seeds == list(range(first, first + n))
        assert deep_final_spec(fused, env, "odqn", 1)["seeds"][0] == first + sizes[env]
    base = fused  # the paper config
    one = validate(merge(base, {"deep": {"final": {"block_size": 50}}}), "config")
    assert deep_final_blocks(one, "taxi") == deep_final_blocks(one, "acrobot") == [0, 1]

    for value, key in (({"taxi": 20}, "deep/final/block_size: no entry for deep env 'acrobot'"),
                       ({"taxi": 20, "acrobot": 50, "chain": 5},
                        "deep/final/block_size/chain: 'chain' is not a deep env")):
        c = copy.deepcopy(base)
        c["deep"]["final"]["block_size"] = value
        with pytest.raises(ConfigError, match=key):
            validate(c, "config")
    c = copy.deepcopy(base)
    c["deep"]["final"]["block_size"] = {"taxi": 0, "acrobot": 50}
    with pytest.raises(ConfigError, match="deep/final/block_size"):
        validate(c, "config")
