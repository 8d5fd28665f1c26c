"""A deep regeneration made by parts: `obe.workflow.parts.deep_part` counts a table only if it holds
the run the DAG expects at its path, and `publish-part` -> `restore-tree` round-trips a part."""
import gzip
import json

import numpy as np
import pytest

from obe import cli, results
from obe.results.contract import spec_budget
from obe.workflow.specs import deep_final_spec, deep_grid_spec, grid_points, grid_tag
from obe.workflow.config import load_smoke
from obe.catalog import merge_choice
from obe.workflow.parts import deep_part
from obe.results.published import restore_tree

CHOICE = {"bdqn": {"network": "mlp", "hidden": 16, "bootstrap": True},
          "dqn": {"network": "mlp", "hidden": 16, "bootstrap": False},
          "odqn": {"network": "mlp", "hidden": 16, "bootstrap": True}}


def _config(root):
    """The smoke config on ``root``, Acrobot only (3 grid points, one final block per algo)."""
    c = load_smoke()
    c = dict(c, output_root=str(root))
    c["deep"] = dict(c["deep"], envs={"acrobot": c["deep"]["envs"]["acrobot"]})
    return c


def _write_run(spec, table, bench):
    """A valid run table of ``spec`` (every metric at every step the contract asks for)."""
    steps, every = spec_budget(spec)
    evals = list(range(0, steps + 1, every))
    rows = {"seed": [], "step": [], "metric": [], "value": []}
    for seed in spec["seeds"]:
        for metric, at, value in ((results.EVAL_RETURN, evals, -500.0),
                                  (results.TRAIN_RETURN, evals[1:], -500.0),
                                  (results.STEPS_TO_MAX, [steps], float(steps)),
                                  (results.MAX_REACHED, [steps], 0.0)):
            rows["seed"] += [seed] * len(at)
            rows["step"] += at
            rows["metric"] += [metric] * len(at)
            rows["value"] += [value] * len(at)
    df = results.make_table(spec["env"], spec["algo"], {"spec": spec},
                            {k: np.array(v) for k, v in rows.items()})
    table.parent.mkdir(parents=True, exist_ok=True)
    results.write_table(df, table)
    bench.parent.mkdir(parents=True, exist_ok=True)
    bench.write_text("s\tcpu_time\n1.0\t0.9\n")


def _grid(c, root):
    for p in grid_points(c, "acrobot"):
        tag = grid_tag(p)
        _write_run(deep_grid_spec(c, "acrobot", p["algo"], p["network"], p["hidden"],
                                  p["bootstrap"]),
                   root / "grid" / "acrobot" / f"{tag}.csv.gz",
                   root / "benchmarks" / "train_deep_grid" / f"acrobot_{tag}.tsv")


def _final(c, root, algo, choice=CHOICE):
    spec = deep_final_spec(c, "acrobot", algo, 0)
    spec = dict(spec, hyper=merge_choice(spec["hyper"], choice, algo))
    _write_run(spec, root / "runs" / "deep" / "acrobot" / algo / "block0.csv.gz",
               root / "benchmarks" / "train_deep" / f"acrobot_{algo}_block0.tsv")


def _select(root):
    scores = gzip.compress(b"env,score\n", compresslevel=6, mtime=0)  # as write_table writes
    (root / "grid" / "acrobot_scores.csv.gz").write_bytes(scores)
    (root / "grid" / "acrobot_choice.json").write_text(json.dumps(CHOICE))


def test_only_this_configs_outputs_count(tmp_path):
    root = tmp_path / "results"
    c = _config(root)
    empty = deep_part(c)
    assert empty.done == []
    assert sum(m.startswith("grid point acrobot") for m in empty.missing) == 3
    assert "grid selection acrobot: waits for its grid points" in empty.missing
    assert all("waits for the grid selection" in m for m in empty.missing if "final" in m)

    _grid(c, root)
    part = deep_part(c)
    assert len(part.done) == 6  # 3 tables + their benchmark files
    assert "grid selection acrobot: not run on these grid tables" in part.missing

    _select(root)
    _final(c, root, "dqn")
    _final(c, root, "bdqn", choice=dict(CHOICE, bdqn=dict(CHOICE["bdqn"], hidden=32)))
    _final(c, root, "odqn")
    (root / "benchmarks" / "train_deep" / "acrobot_odqn_block0.tsv").unlink()
    part = deep_part(c)
    names = [p.relative_to(root).as_posix() for p in part.done]
    assert "grid/acrobot_choice.json" in names and "runs/deep/acrobot/dqn/block0.csv.gz" in names
    assert "runs/deep/acrobot/bdqn/block0.csv.gz" not in names  # another setting than chosen
    assert any(m.startswith("final acrobot bdqn block0: holds a run of another spec")
               for m in part.missing)
    assert any(m.startswith("final acrobot odqn block0: its benchmark file") for m in part.missing)

    other = _config(root)  # the same tables are not done for another budget
    other["deep"] = dict(other["deep"], grid=dict(other["deep"]["grid"], n_steps=999))
    assert not any("grid/acrobot/" in str(p) for p in deep_part(other).done)


def test_publish_part_then_restore_tree_resumes(tmp_path, monkeypatch):
    root = tmp_path / "results"
    c = _config(root)
    _grid(c, root)
    _select(root)
    _final(c, root, "dqn")
    monkeypatch.setattr("obe.workflow.config.load_config", lambda *paths: c)
    data = tmp_path / "data" / "partial" / "x"
    args = ["publish-part", "--config", "config/config.yaml", "config/smoke.yaml",
            "--data", str(data)]
    cli.main(args)
    status = (data / "STATUS.md").read_text()
    assert "runs/deep/acrobot/dqn/block0.csv.gz" in status
    assert "final acrobot bdqn block0: not trained" in status
    before = sorted(p.relative_to(root).as_posix() for p in deep_part(c).done)

    fresh = tmp_path / "fresh"
    restore_tree(data, fresh)
    assert not (fresh / "STATUS.md").exists()
    c_fresh = dict(c, output_root=str(fresh))
    assert sorted(p.relative_to(fresh).as_posix() for p in deep_part(c_fresh).done) == before

    (data / "grid" / "left_over.json").write_text("{}")
    with pytest.raises(SystemExit, match="not done outputs of this config"):
        cli.main(args)
    cli.main(args + ["--prune"])
    assert not (data / "grid" / "left_over.json").exists()
    c["data_dir"] = str(data)  # never into the committed figures' data/
    with pytest.raises(SystemExit, match="is the published data of the committed figures"):
        cli.main(args)


def test_publish_part_records_the_machine_of_each_file(tmp_path, monkeypatch):
    """machines.json: the publishing machine for new or changed files, the earlier record for
    the unchanged ones, nothing for files gone; STATUS.md names it; restore-tree skips it."""
    root = tmp_path / "results"
    c = _config(root)
    _grid(c, root)
    _select(root)
    monkeypatch.setattr("obe.workflow.config.load_config", lambda *paths: c)
    intel = {"cpu": "Intel(R) Xeon(R) Processor", "numba_target": "skylake-avx512"}
    amd = {"cpu": "AMD EPYC", "numba_target": "skylake-avx512"}
    monkeypatch.setattr("obe.results.published.machine", lambda: dict(intel))
    data = tmp_path / "part"
    args = ["publish-part", "--config", "config/config.yaml", "--data", str(data)]
    cli.main(args)
    first = json.loads((data / "machines.json").read_text())
    grid_file = "grid/acrobot/" + grid_tag(grid_points(c, "acrobot")[0]) + ".csv.xz"
    assert first[grid_file] == intel and set(map(str, first.values())) == {str(intel)}
    assert len(first) == len(deep_part(c).done)
    assert "made on Intel(R) Xeon(R) Processor, numba target skylake-avx512" in \
        (data / "STATUS.md").read_text()

    monkeypatch.setattr("obe.results.published.machine", lambda: dict(amd))
    _final(c, root, "dqn")  # a new table, and the old ones republished unchanged
    cli.main(args)
    second = json.loads((data / "machines.json").read_text())
    assert second["runs/deep/acrobot/dqn/block0.csv.xz"] == amd
    assert second["benchmarks/train_deep/acrobot_dqn_block0.tsv"] == amd
    assert second[grid_file] == intel  # same bytes: the record stays
    bench = f"benchmarks/train_deep_grid/acrobot_{grid_tag(grid_points(c, 'acrobot')[0])}.tsv"
    (root / bench).write_text("s\tcpu_time\n2.0\t1.9\n")  # retrained elsewhere: other bytes
    cli.main(args)
    third = json.loads((data / "machines.json").read_text())
    assert third[bench] == amd and third[grid_file] == intel

    fresh = tmp_path / "fresh"
    restore_tree(data, fresh)
    assert not (fresh / "machines.json").exists()
    cli.main(args + ["--prune"])  # the record is not a stale output
    assert (data / "machines.json").exists()


def test_machines_record_forgets_files_the_part_no_longer_holds():
    from obe.workflow.parts import machines_record

    here = {"cpu": "B", "numba_target": "host"}
    rec = machines_record({"a": {"cpu": "A", "numba_target": "host"}, "gone": None},
                          ["b", "a", "c"], {"b"}, here)
    assert rec == {"a": {"cpu": "A", "numba_target": "host"}, "b": here, "c": None}
    assert list(rec) == ["a", "b", "c"]


def test_publish_folds_the_parts_machine_records_into_data(tmp_path, monkeypatch):
    """`python -m obe publish` (the fold of a run made by parts) writes data/machines.json: a
    table a part holds with the same bytes keeps the part's machine, a table made here gets
    this machine, an unchanged one keeps data/'s record, and a table whose bytes differ from
    the part's copy (retrained here after the part) is not credited to the part."""
    results_root, data = tmp_path / "results", tmp_path / "data"
    for name, text in (("a.tsv", "s\n1\n"), ("b.tsv", "s\n2\n"), ("c.tsv", "s\n3\n"),
                       ("d.tsv", "s\n4\n")):
        (results_root / "benchmarks").mkdir(parents=True, exist_ok=True)
        (results_root / "benchmarks" / name).write_text(text)
    runs = [str(results_root / "benchmarks" / n) for n in ("a.tsv", "b.tsv", "c.tsv", "d.tsv")]
    part = data / "partial" / "p"
    trained = {"cpu": "AMD EPYC", "host_cpu": "znver4", "numba_target": "skylake-avx512"}
    (part / "benchmarks").mkdir(parents=True)
    (part / "benchmarks" / "a.tsv").write_text("s\n1\n")  # the part's copy, same bytes
    (part / "benchmarks" / "d.tsv").write_text("s\nold\n")  # the part's, retrained since
    (part / "machines.json").write_text(json.dumps(
        {"benchmarks/a.tsv": trained, "benchmarks/d.tsv": trained}))
    (data / "benchmarks").mkdir(parents=True)
    (data / "benchmarks" / "c.tsv").write_text("s\n3\n")  # published before, unchanged
    old = {"cpu": "Intel(R) Xeon(R) Processor", "host_cpu": "icelake-server",
           "numba_target": "skylake-avx512"}
    (data / "machines.json").write_text(json.dumps({"benchmarks/c.tsv": old}))
    here = {"cpu": "here", "host_cpu": "znver3", "numba_target": "host"}
    monkeypatch.setattr("obe.results.published.machine", lambda: dict(here))
    cli.main(["publish", "--results", str(results_root), "--data", str(data), "--runs", *runs])
    rec = json.loads((data / "machines.json").read_text())
    assert rec == {"benchmarks/a.tsv": trained, "benchmarks/b.tsv": here,
                   "benchmarks/c.tsv": old, "benchmarks/d.tsv": here}
    (data / "machines.json").unlink()  # no earlier record: an unchanged file is not recorded
    cli.main(["publish", "--results", str(results_root), "--data", str(data), "--runs", *runs])
    assert json.loads((data / "machines.json").read_text())["benchmarks/c.tsv"] is None


def test_drop_stale_removes_only_the_tables_of_another_run(tmp_path, monkeypatch, capsys):
    """A table that holds another run than the config expects at its path (with its benchmark
    file) is stale: `drop-stale` removes it and nothing else, naming it; a done table, a missing
    one and a table whose job cannot be judged yet (no grid selection) stay."""
    root = tmp_path / "results"
    c = _config(root)
    _grid(c, root)
    # before the selection the finals cannot be judged: an odd final table is not stale yet
    _final(c, root, "bdqn", choice=dict(CHOICE, bdqn=dict(CHOICE["bdqn"], hidden=32)))
    assert deep_part(c).stale == []
    _select(root)
    _final(c, root, "dqn")
    part = deep_part(c)
    bdqn = root / "runs" / "deep" / "acrobot" / "bdqn" / "block0.csv.gz"
    bench = root / "benchmarks" / "train_deep" / "acrobot_bdqn_block0.tsv"
    assert part.stale == [bdqn, bench]
    done = sorted(part.done)
    monkeypatch.setattr("obe.workflow.config.load_config", lambda *paths: c)
    args = ["drop-stale", "--config", "config/config.yaml", "config/smoke.yaml"]
    cli.main(args + ["--dry-run"])
    assert bdqn.exists() and "would remove" in capsys.readouterr().err
    cli.main(args)
    assert f"removed {bdqn}" in capsys.readouterr().err
    assert not bdqn.exists() and not bench.exists()
    after = deep_part(c)
    assert sorted(after.done) == done and after.stale == []
    assert "final acrobot bdqn block0: not trained" in after.missing
