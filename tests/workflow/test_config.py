"""Config overlays: the smoke overlay holds only what differs from the paper config."""
import yaml

from obe.workflow.config import PAPER_CONFIG, SMOKE_OVERLAY, load_smoke, merge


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
