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


def test_the_deep_fused_overlay_changes_only_the_conv_jobs():
    """config/deep_fused.yaml (issue 22's regeneration, issue 23's grid round, by parts) loads on
    the paper config, and changes the spec of the conv jobs only: every one-hot and Acrobot
    grid point keeps its spec, every conv one takes the fast engine and flush-to-zero."""
    from obe.workflow.specs import deep_grid_spec, grid_points

    base = load_config(PAPER_CONFIG)
    fused = load_config(PAPER_CONFIG, Path(PAPER_CONFIG).with_name("deep_fused.yaml"))
    old = {(e, p["algo"], p["network"], p["hidden"], p["bootstrap"])
           for e in ("taxi", "acrobot") for p in grid_points(base, e)}
    for env in ("taxi", "acrobot"):
        for p in grid_points(fused, env):
            key = (env, p["algo"], p["network"], p["hidden"], p["bootstrap"])
            spec = deep_grid_spec(fused, env, p["algo"], p["network"], p["hidden"], p["bootstrap"])
            if p["network"] == "conv":
                assert spec["hyper"]["conv_engine"] == "fused"
                assert spec["hyper"]["flush_denormals"] is True
            elif key in old:
                assert spec == deep_grid_spec(base, *key)
    new = {(e, p["hidden"]) for e in ("taxi", "acrobot") for p in grid_points(fused, e)} - {
        (k[0], k[3]) for k in old}
    # the second width round, and the third where the second was picked again
    assert new == {("taxi", 256), ("acrobot", 256), ("taxi", 512), ("acrobot", 512)}


def test_final_block_size_per_env():
    """deep/final/block_size as one size per deep env (Taxi 20, Acrobot 50, as
    config/deep_fused.yaml): each env cuts the final seeds by its own size, every final seed
    once; an env without a size, or a size for an env that is not a deep env, is one
    ConfigError naming the key."""
    import copy

    import pytest

    from obe.errors import ConfigError
    from obe.workflow.config import validate
    from obe.workflow.specs import deep_final_blocks, deep_final_spec

    sizes = {"taxi": 20, "acrobot": 50}
    fused = validate(merge(load_config(PAPER_CONFIG),
                           {"deep": {"final": {"block_size": sizes}}}), "config")
    n = fused["deep"]["final"]["seeds"]["count"]
    first = fused["deep"]["final"]["seeds"]["first"]
    for env in ("taxi", "acrobot"):
        blocks = deep_final_blocks(fused, env)
        assert len(blocks) == -(-n // sizes[env])
        seeds = [s for b in blocks for s in deep_final_spec(fused, env, "odqn", b)["seeds"]]
        assert seeds == list(range(first, first + n))
        assert deep_final_spec(fused, env, "odqn", 1)["seeds"][0] == first + sizes[env]
    base = load_config(PAPER_CONFIG)  # one size for both: the same blocks in both envs
    assert deep_final_blocks(base, "taxi") == deep_final_blocks(base, "acrobot")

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
