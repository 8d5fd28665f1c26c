"""A gymnasium toy-text environment as a tabular env by config alone (issue 36 item 4): the
model is gymnasium's own table, the config and the run spec accept it, a run trains on it and
the DAG plans its figure, with no code beyond the config."""
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from obe.environments.tabular import make_model, toy_text
from obe.errors import ConfigError
from obe.workflow.config import PAPER_CONFIG, load_config, validate
from obe.workflow.specs import tabular_spec

ROOT = Path(__file__).resolve().parents[2]
CLIFF = {"model": {"gym_id": "CliffWalking-v1", "gamma": 0.99, "horizon": 200},
         "oiql_init": 0.0, "steps": 2000, "eval_every": 500}


def test_the_model_is_gymnasiums_table():
    model = make_model("cliffwalking", **CLIFF["model"])
    env = gym.make("CliffWalking-v1")
    want = {s: {a: [(float(p), int(s2), float(r), bool(t)) for p, s2, r, t in env.unwrapped.P[s][a]
                    if p > 0] for a in env.unwrapped.P[s]} for s in env.unwrapped.P}
    assert model.gym_P() == want
    assert model.horizon == 200 and model.max_reward == -1.0  # the largest reward in the table
    assert model.start.tolist() == list(env.unwrapped.initial_state_distrib)


def test_the_horizon_comes_from_the_registration_or_the_config():
    assert toy_text("fl", "FrozenLake-v1").horizon == 100  # registered time limit
    with pytest.raises(ValueError, match="registers no time limit.*cliffwalking/model/horizon"):
        toy_text("cliffwalking", "CliffWalking-v1")
    with pytest.raises(ValueError, match="not a toy-text env"):
        toy_text("cart", "CartPole-v1")


def _config():
    cfg = load_config(PAPER_CONFIG)
    cfg["tabular"]["envs"]["cliffwalking"] = json.loads(json.dumps(CLIFF))
    return cfg


def test_the_config_accepts_a_toy_text_env_and_checks_it():
    validate(_config())
    bad = _config()
    bad["tabular"]["envs"]["cliffwalking"]["model"]["gym_idd"] = "CliffWalking-v1"
    with pytest.raises(ConfigError, match="gym_idd"):
        validate(bad)


def test_a_run_trains_on_it(tmp_path):
    spec = tabular_spec(_config(), "cliffwalking", "oql", 0)
    spec["seeds"] = spec["seeds"][:2]
    out = tmp_path / "run.csv.gz"
    subprocess.run([sys.executable, "-m", "obe", "train", "--spec", json.dumps(spec), "--out",
                    str(out), "--threads", "1"], check=True, capture_output=True, timeout=300)
    import pandas as pd

    rows = pd.read_csv(out, comment="#")
    assert set(rows.env) == {"cliffwalking"} and set(rows.seed) == {0, 1}
    assert (rows[rows.metric == "eval_return"].value >= -200 * 100).all()


def test_the_dag_plans_its_figure(tmp_path):
    overlay = tmp_path / "cliff.yaml"
    overlay.write_text(yaml.safe_dump({"tabular": {"envs": {"cliffwalking": CLIFF}}}))
    target = f"{tmp_path}/figures/fig3_returns_cliffwalking.png"
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run(
        [str(Path(sys.executable).parent / "snakemake"), "-n", target, "--configfile",
         "config/smoke.yaml", str(overlay), "--config", f"output_root={tmp_path}/results",
         f"figures_dir={tmp_path}/figures", f"report_dir={tmp_path}/paper",
         f"data_dir={tmp_path}/data", "--quiet", "rules"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "train_tabular" in proc.stdout and "fig3_returns" in proc.stdout
