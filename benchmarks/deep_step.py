"""Milliseconds per Acrobot training step (sample, target forward, loss gradient, Adam):
the fused numba kernels against torch's batched ``bmm`` path on the same CPU.

Prints one JSON object per line: {"algo", "seeds", "hidden", "path": "kernels"|"bmm",
"ms_per_train_step"}. The replay is filled with synthetic transitions (no environment), so
only the learner is timed. The bmm path is forced by overriding
``MLPEnsemble.uses_kernels`` in this process (the agents use it on CUDA).

Run: ``python benchmarks/deep_step.py`` (``--help`` for options; ~1 min).
"""
import argparse
import json
import time

import numpy as np
import torch

from obe.algorithms.deep import DeepHyper, MLPEnsemble, make_agent, seed_streams
from obe.train_deep import keep_freed_memory


def agent_for(algo: str, seeds: int, hidden: int):
    M = 1 if algo == "dqn" else 10
    hp = DeepHyper(n_steps=1000, n_members=M, hidden=hidden, bootstrap=algo != "dqn",
                   mask_prob=2 / 3, batch_size=100, initial_replay=100, replay_capacity=5000,
                   target_update=100, lr=1e-4, adam_eps=1e-8, gamma=0.99, eval_every=1000,
                   eps_start=1.0, eps_end=0.05, eps_decay_fraction=0.1, chi=0.25, iota_max=1.0,
                   eta_init=1.0, eta_min=1e-6, eta_max=1e6, qe_init_scale=0.01)
    agent = make_agent(algo, MLPEnsemble(6, 3, M, hidden), hp,
                       [seed_streams(s) for s in range(seeds)], (6,), torch.float32,
                       torch.device("cpu"))
    data = np.random.default_rng(0)
    for _ in range(1000):
        agent.replay.add(data.normal(size=(seeds, 6)), data.integers(0, 3, seeds),
                         -np.ones(seeds), data.normal(size=(seeds, 6)), np.zeros(seeds),
                         (data.random((seeds, M)) < 2 / 3).astype(np.float32))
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
    kernels = MLPEnsemble.__dict__["uses_kernels"]  # the staticmethod object itself
    for hidden in args.hidden:
        for algo in args.algos:
            for path in ("kernels", "bmm"):
                MLPEnsemble.uses_kernels = (kernels if path == "kernels"
                                            else staticmethod(lambda params: False))
                ms = time_steps(agent_for(algo, args.seeds, hidden), args.steps)
                print(json.dumps({"algo": algo, "seeds": args.seeds, "hidden": hidden,
                                  "path": path, "ms_per_train_step": round(ms, 2)}), flush=True)
    MLPEnsemble.uses_kernels = kernels


if __name__ == "__main__":
    main()
