"""Resumable deep jobs (issue 22, item 4): a job SIGKILLed after a checkpoint and rerun gives
the byte-identical table of an uninterrupted run; the checkpoint is removed once the table is
written; a checkpoint of another spec is refused with one line."""
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from obe.workflow.config import load_config
from obe.workflow.specs import deep_grid_spec

ROOT = Path(__file__).resolve().parents[2]


def small_spec(env: str, algo: str, **hyper) -> dict:
    cfg = load_config(ROOT / "config" / "config.yaml")
    network = "conv" if env == "taxi" else "mlp"
    spec = deep_grid_spec(cfg, env, "bdqn", network, 16, True)
    spec["algo"] = algo  # ODQN's hyper dict is BDQN's (no per-algo settings)
    spec["hyper"].update(n_steps=600, eval_every=100, **hyper)
    if env == "acrobot":
        spec["hyper"].update(eval_episodes=2, max_episode_steps=100)
    spec["seeds"] = [3, 11]
    return spec


def train(spec: dict, out: Path, every: int, **kw) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "obe", "train", "--spec", json.dumps(spec), "--out", str(out),
           "--threads", "1", "--checkpoint-every", str(every)]
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def finish(proc: subprocess.Popen) -> str:
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return err


@pytest.mark.parametrize("env,algo,hyper", [
    ("taxi", "odqn", {}),                          # eta, violations, Q_E; conv autograd path
    ("taxi", "bdqn", {"conv_engine": "fused"}),    # the fast path
    ("acrobot", "odqn", {}),                       # evaluation generators' spawn counters
    ("taxi", "odqn", {"qe_torso": "own", "head_draw": "step",
                      "qe_terminal": "continuing"}),  # issue 23: Q_E's own conv in Adam's state
])
def test_sigkilled_job_resumes_byte_identical(env, algo, hyper, tmp_path):
    spec = small_spec(env, algo, **hyper)
    whole = tmp_path / "whole.csv.gz"
    reference = train(spec, whole, every=0)  # the uninterrupted run, beside the killed one
    out = tmp_path / "killed.csv.gz"
    ckpt = Path(str(out) + ".ckpt")
    proc = train(spec, out, every=100)
    deadline = time.time() + 600
    # kill after the k-th of the 5 checkpoints (steps 100-500) at a random moment, so the kill
    # lands at a random step with a checkpoint behind it (waiting in seconds instead let a fast
    # machine finish the job first)
    k, seen, stamp = random.randint(1, 4), 0, None
    while seen < k:
        assert proc.poll() is None and time.time() < deadline, "no checkpoint appeared"
        now = ckpt.stat().st_mtime_ns if ckpt.exists() else None
        if now is not None and now != stamp:
            seen, stamp = seen + 1, now
        time.sleep(0.01)
    time.sleep(random.uniform(0.0, 0.3))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finish(reference)
    if out.exists():  # finished before the kill: nothing to resume, try again smaller
        pytest.skip("the job ended before the kill")
    assert ckpt.exists()
    err = finish(train(spec, out, every=100))
    assert "resumed from" in err
    assert out.read_bytes() == whole.read_bytes()
    assert not ckpt.exists() and not Path(str(ckpt) + ".tmp").exists()


def test_checkpoint_of_another_spec_is_refused(tmp_path):
    spec = small_spec("taxi", "bdqn")
    out = tmp_path / "t.csv.gz"
    proc = train(spec, out, every=100)
    ckpt = Path(str(out) + ".ckpt")
    while not ckpt.exists():
        assert proc.poll() is None
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    other = dict(spec, seeds=[3, 12])
    proc = train(other, out, every=100)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode != 0
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "another run spec" in lines[0] and str(ckpt) in lines[0], err
    assert ckpt.exists() and not out.exists()  # neither used nor overwritten


def test_snakemake_rerun_after_sigkill_resumes_byte_identical(tmp_path):
    """Through the DAG: the grid job's `python -m obe train` is SIGKILLed after a checkpoint
    (what a SLURM time-out does to the job step), Snakemake is rerun with the same command, and
    the job's table is byte-identical to an uninterrupted run's. The checkpoint lives next to
    the table under the output root, so a retry of the same job (same path) finds it."""
    import shutil

    import yaml

    smk_bin = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))
    over = tmp_path / "over.yaml"
    over.write_text(yaml.safe_dump({"deep": {"grid": {"n_steps": 1200}, "checkpoint_every": 200}}))
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    rel = "grid/taxi/bdqn_conv_h16_boot.csv.gz"

    def smk(root, **kw):
        args = [smk_bin, "--cores", "1", f"{root}/{rel}", "--configfile", "config/smoke.yaml",
                str(over), "--config", f"output_root={root}"]
        return subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, **kw)

    whole = smk(tmp_path / "a")
    assert whole.wait(timeout=900) == 0, whole.stdout.read()
    root = tmp_path / "b"
    out, ckpt = root / rel, Path(str(root / rel) + ".ckpt")
    run = smk(root)
    deadline = time.time() + 900
    while not ckpt.exists():
        assert run.poll() is None and time.time() < deadline, run.stdout.read()
        time.sleep(0.05)
    time.sleep(random.uniform(0.0, 1.0))
    job = subprocess.run(["pgrep", "-f", "--", f"--out {out}"], capture_output=True, text=True,
                         timeout=30)
    pids = [int(p) for p in job.stdout.split()]
    assert pids, "the training job was not found"
    for pid in pids:  # the job's processes only (its shell and python), by id
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    run.wait(timeout=300)
    assert not out.exists() and ckpt.exists()
    again = smk(root)
    log = again.communicate(timeout=900)[0]
    assert again.returncode == 0, log
    assert "resumed from" in (root / "logs/train_deep_grid/taxi_bdqn_conv_h16_boot.log").read_text()
    assert out.read_bytes() == (tmp_path / "a" / rel).read_bytes()
    assert not ckpt.exists()


def test_checkpoint_of_other_training_code_is_refused(tmp_path, monkeypatch):
    """The key holds the training code's hash: a checkpoint written by other code (here: the
    same job with a patched hash) is refused instead of resuming half on each version."""
    from obe.algorithms.deep import checkpoint as ck

    ident = {"env": "taxi", "algo": "bdqn", "hyper": {"n_steps": 10}, "seeds": [0]}
    path = tmp_path / "t.csv.gz.ckpt"
    ck.save(path, ck.job_key(ident), 5, {"x": 1})
    assert ck.load(path, ck.job_key(ident)) == (5, {"x": 1})
    assert ck.job_key(ident) != ck.job_key(ident, code=False)
    monkeypatch.setattr(ck, "code_hash", lambda: "0" * 64)
    with pytest.raises(ck.CheckpointMismatch, match="another run spec, code version or numba"):
        ck.load(path, ck.job_key(ident))


def test_checkpoint_of_another_numba_target_is_refused(tmp_path, monkeypatch):
    """The key holds numba's code-generation target: a job is not resumed on a CPU that would
    sum the deep kernels in another order (a SLURM requeue on another node type), nor is the
    host target of one CPU taken for another's."""
    from obe import numba_target
    from obe.algorithms.deep import checkpoint as ck

    ident = {"env": "acrobot", "algo": "odqn", "hyper": {"n_steps": 10}, "seeds": [0]}
    path = tmp_path / "a.csv.gz.ckpt"
    monkeypatch.setenv("NUMBA_CPU_NAME", "skylake-avx512")
    ck.save(path, ck.job_key(ident), 5, {"x": 1})
    assert ck.load(path, ck.job_key(ident)) == (5, {"x": 1})
    monkeypatch.delenv("NUMBA_CPU_NAME")
    monkeypatch.setattr(numba_target, "host_cpu", lambda: "znver3")
    assert numba_target.codegen_target() == "host:znver3"
    with pytest.raises(ck.CheckpointMismatch, match="numba target"):
        ck.load(path, ck.job_key(ident))
    host = ck.job_key(ident)
    monkeypatch.setattr(numba_target, "host_cpu", lambda: "znver1")
    assert ck.job_key(ident) != host


def test_code_hash_covers_the_training_code():
    from obe.algorithms.deep import checkpoint as ck

    root = Path(ck.__file__).resolve().parents[2]
    for part in ck.CODE:
        assert (root / part).exists(), part  # a renamed module would drop out silently
    assert len(ck.code_hash()) == 64
    # every module the deep training imports (directly or not) is hashed, but the error types
    # and the run-table writer (they do not change a run's state)
    import grimp

    graph = grimp.build_graph("obe")
    used = graph.find_upstream_modules("obe.training.deep") | {"obe.training.deep"}
    used -= {"obe.errors", "obe.results", "obe.results.table"}
    for mod in sorted(used):
        rel = mod.split(".", 1)[1].replace(".", "/")
        assert any(rel == part.removesuffix(".py") or rel.startswith(part + "/")
                   or rel == part for part in ck.CODE), f"{mod} is not in CODE"
