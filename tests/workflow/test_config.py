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
