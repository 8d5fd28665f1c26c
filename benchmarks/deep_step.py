"""Milliseconds per Acrobot training step (sample, target forward, loss gradient, Adam):
the fused numba kernels against torch's batched ``bmm`` path on the same CPU.

Prints one JSON object per line: {"algo", "seeds", "hidden", "path": "kernels"|"bmm",
"ms_per_train_step"}. The replay is filled with synthetic transitions (no environment), so
only the learner is timed; the other settings are the config's (``deep.final.pin``). The
bmm path is forced by overriding ``MLPEnsemble.uses_kernels`` in this process (the agents
use it on CUDA).

Run: ``python benchmarks/deep_step.py`` (``--help`` for options; ~1 min).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

from obe.algorithms.deep import MLPEnsemble, make_agent, seed_streams  # noqa: E402
from obe.workflow.config import load_config  # noqa: E402
from obe.training.deep import keep_freed_memory, validate_hyper  # noqa: E402


def agent_for(cfg: dict, algo: str, seeds: int, hidden: int):
    """An Acrobot agent with the config's settings (final pin, ``hidden`` units) and a replay
    of 1000 synthetic transitions per seed."""
    hp, _ = validate_hyper("acrobot", dict(pinned_hyper(cfg, "acrobot", algo, 1000),
                                           hidden=hidden))
    M = hp.n_members
    agent = make_agent(algo, MLPEnsemble(6, 3, M, hidden), hp,
                       [seed_streams(s) for s in range(seeds)], (6,), torch.float32,
                       torch.device("cpu"))
    data = np.random.default_rng(0)
    for _ in range(1000):
        agent.replay.add(data.normal(size=(seeds, 6)), data.integers(0, 3, seeds),
                         -np.ones(seeds), data.normal(size=(seeds, 6)), np.zeros(seeds),
                         (data.random((seeds, M)) < hp.mask_prob).astype(np.float32))
    return agent


def time_steps(agent, steps: int) -> float:
    for _ in range(10):  # warm-up: kernels loaded/compiled, buffers allocated
        agent.train_step()
    t0 = time.perf_counter()
    for _ in range(steps):
        agent.train_step()
    return (time.perf_counter() - t0) / steps * 1e3


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--hidden", type=int, nargs="+", default=[32, 64])
    p.add_argument("--algos", nargs="+", default=["dqn", "bdqn", "odqn"])
    p.add_argument("--steps", type=int, default=100)
    args = p.parse_args()
    torch.set_num_threads(1)
    keep_freed_memory()
    cfg = load_config(CONFIG)
    kernels = MLPEnsemble.uses_kernels
    for hidden in args.hidden:
        for algo in args.algos:
            for path in ("kernels", "bmm"):
                MLPEnsemble.uses_kernels = (kernels if path == "kernels"
                                            else (lambda self, params: False))
                ms = time_steps(agent_for(cfg, algo, args.seeds, hidden), args.steps)
                print(json.dumps({"algo": algo, "seeds": args.seeds, "hidden": hidden,
                                  "path": path, "ms_per_train_step": round(ms, 2)}), flush=True)
    MLPEnsemble.uses_kernels = kernels


if __name__ == "__main__":
    main()
