"""Published data: the compact form restores the exact run-table bytes; checksum files."""
import numpy as np
import pandas as pd
import pytest

from obe.results.published import (PublishedError, check_against, pack, packed_path, publish,
                                   read_sums, restore, restore_tree, unpack, write_sums)
from obe.results import make_table, write_table


def _table(tmp_path, with_config=True):
    rng = np.random.default_rng(0)
    n = 300
    rows = {"seed": np.repeat(np.arange(3), n // 3), "step": np.tile(np.arange(n // 3), 3),
            "metric": np.full(n, "eval_return", object), "value": rng.normal(size=n)}
    rows["value"][5] = np.nan  # a train_return-like gap
    df = make_table("chain", "oql", {"hyper": {"eta": 10.0, "note": 'a "quoted", value'}}, rows)
    if not with_config:
        df = df.drop(columns="config")
    path = tmp_path / "results" / "runs" / "x" / "block0.csv.gz"
    path.parent.mkdir(parents=True)
    write_table(df, path)
    return path


@pytest.mark.parametrize("with_config", [True, False])
def test_pack_restores_the_exact_bytes(tmp_path, with_config):
    path = _table(tmp_path, with_config)
    raw = path.read_bytes()
    packed = pack(raw)
    assert unpack(packed) == raw
    if with_config:
        assert len(packed) < len(raw)


def test_publish_and_restore_mirror_the_results_tree(tmp_path):
    path = _table(tmp_path)
    (out,) = publish([path], tmp_path / "results", tmp_path / "data")
    assert out == tmp_path / "data" / "runs" / "x" / "block0.csv.xz"
    assert packed_path(path, tmp_path / "results", tmp_path / "data") == out
    restore(out, tmp_path / "again.csv.gz")
    assert (tmp_path / "again.csv.gz").read_bytes() == path.read_bytes()
    pd.testing.assert_frame_equal(pd.read_csv(path), pd.read_csv(tmp_path / "again.csv.gz"))


def test_restore_tree_resumes_a_run_made_by_parts(tmp_path):
    path = _table(tmp_path)
    bench = tmp_path / "results" / "benchmarks" / "x.tsv"
    bench.parent.mkdir(parents=True)
    bench.write_text("s\tcpu_time\n1.0\t0.9\n")
    part = tmp_path / "data" / "partial" / "run"
    publish([path, bench], tmp_path / "results", part)
    (part / "README.md").write_text("what this is")
    fresh = tmp_path / "fresh"
    restored, kept = restore_tree(part, fresh)
    assert sorted(p.relative_to(fresh).as_posix() for p in restored) == \
        ["benchmarks/x.tsv", "runs/x/block0.csv.gz"]
    assert (fresh / "runs/x/block0.csv.gz").read_bytes() == path.read_bytes()
    assert not (fresh / "README.md").exists() and kept == []
    assert len({p.stat().st_mtime_ns for p in restored}) == 1  # no file newer than another
    assert restore_tree(part, fresh) == ([], restored)  # again: identical files are kept
    (fresh / "benchmarks/x.tsv").write_text("other")
    with pytest.raises(PublishedError, match="x.tsv exists and differs"):
        restore_tree(part, fresh)
    assert (fresh / "benchmarks/x.tsv").read_text() == "other"  # nothing overwritten
    replaced = []  # a part that supersedes the tree's table (an overlay over data/'s tree)
    restored_again, kept = restore_tree(part, fresh, replace=True, replaced=replaced)
    assert replaced == restored_again == [fresh / "benchmarks/x.tsv"]
    assert kept == [fresh / "runs/x/block0.csv.gz"]
    assert (fresh / "benchmarks/x.tsv").read_bytes() == bench.read_bytes()
    with pytest.raises(PublishedError, match="no such published data directory"):
        restore_tree(tmp_path / "nope", fresh)
    # the committed tree (data/) skips its parts (data/partial/<name>/, restored on their own)
    publish([path], tmp_path / "results", tmp_path / "data")
    tree = tmp_path / "tree"
    restored, _ = restore_tree(tmp_path / "data", tree)
    assert [p.relative_to(tree).as_posix() for p in restored] == ["runs/x/block0.csv.gz"]
    assert not (tree / "partial").exists()


def test_damaged_or_missing_published_table_names_the_file(tmp_path):
    bad = tmp_path / "bad.csv.xz"
    bad.write_bytes(b"not xz at all")
    with pytest.raises(PublishedError, match="bad.csv.xz: not a published table"):
        restore(bad, tmp_path / "out.csv.gz")
    with pytest.raises(PublishedError, match="gone.csv.xz: missing published table"):
        restore(tmp_path / "gone.csv.xz", tmp_path / "out.csv.gz")
    assert not (tmp_path / "out.csv.gz").exists()


def test_checksums_tell_identical_different_and_new(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, text in (("a.md", "a"), ("b.md", "b")):
        (tmp_path / name).write_text(text)
    write_sums(["a.md", "b.md"], "SUMS")
    assert set(read_sums("SUMS")) == {"a.md", "b.md"}
    (tmp_path / "b.md").write_text("changed")
    (tmp_path / "c.md").write_text("c")
    assert check_against(["a.md", "b.md", "c.md"], "SUMS") == (["a.md"], ["b.md"], ["c.md"])
    (tmp_path / "sub").mkdir()
    write_sums([tmp_path / "a.md"], tmp_path / "sub" / "SUMS")  # names relative to its folder
    assert set(read_sums(tmp_path / "sub" / "SUMS")) == {"../a.md"}
    (tmp_path / "SUMS").write_text("nonsense\n")
    with pytest.raises(PublishedError, match="SUMS:1: not a `sha256sum` line"):
        read_sums("SUMS")
