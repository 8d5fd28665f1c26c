"""Diagnostic: how much of training each algorithm spends on self-loop transitions.

A self-loop is a transition whose next state is the current state (pushing against an end
of the chain, or into a wall in Taxi). A greedy learner whose value for such an action is the
largest in the state keeps taking it, and with gamma = 0.99 the value of the loop decays only
by a factor (1 - alpha (1 - gamma)) per step; epsilon-greedy QL escapes by chance, the
head-greedy ensembles (BQL, OQL) only when a member's estimate moves. Printed per algorithm,
with the paper-scale hyper-parameters of config/config.yaml (32 seeds, 100k steps): the
fraction of training steps expected to be self-loops (visit counts x model), OQL's largest
Q_E, and the fraction of seeds that saw the maximum reward.
Run: python benchmarks/oql_self_loops.py   (about 20 s)
"""
import json

import numpy as np

from obe.algorithms.tabular import RELEVANT, TabularHyper, init_block, run_chunk
from obe.workflow.config import REPO, load_config
from obe.environments import make_model

cfg = load_config(REPO / "config" / "config.yaml")["tabular"]
for env in ("chain", "taxi"):
    model = make_model(env, **cfg["envs"][env]["model"])
    self_p = (model.prob * (model.next_state == np.arange(model.n_states)[:, None, None])).sum(-1)
    for algo in ("ql", "oiql", "bql", "oql"):
        avail = dict(cfg["hyper"], init_value=cfg["envs"][env]["oiql_init"])
        h = TabularHyper.from_relevant(algo, **{k: avail[k] for k in RELEVANT[algo]})
        state, rngs = init_block(h, model, range(32))
        steps = 100_000
        run_chunk(h, model, state, rngs, steps, np.zeros(32), np.zeros(32, np.int64))
        frac = (state.n_sa * self_p[None]).sum((1, 2)) / steps
        q_e_max = float(state.q_e.max()) if algo == "oql" else None
        print(json.dumps({"env": env, "algo": algo, "self_loop_fraction_mean": round(float(frac.mean()), 3),
                          "q_e_max": q_e_max, "reached_max": float((state.first_max > 0).mean())}))
