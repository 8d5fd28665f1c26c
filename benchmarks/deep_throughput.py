"""Training throughput of the deep learners: seed-steps per second.

Prints one JSON object per line:
{"algo", "env", "seeds", "impl": "batched"|"reference"|"sb3", "seed_steps_per_s", ...}

* "batched": :func:`obe.training.deep.train_deep_block` on a block of ``--seeds``
  seeds, the whole loop (acting, environment, replay, learning, and the
  evaluation at step 0 and every ``eval_every`` steps), with the hyper-parameters
  of ``config/config.yaml`` (``final`` pinned hidden units, or ``--hidden``)
  except the budget ``--steps``, after an untimed one-seed warm-up (numba
  kernels loaded or compiled). Extra keys: ``hidden``, ``s_per_1000_steps``
  (wall seconds per 1000 steps of the whole block), ``cpu_s_per_1000_steps`` (the process's
  CPU seconds: on a loaded machine the steadier number), ``device``, and on Acrobot
  ``x_sb3`` (seed-steps/s over SB3's steps/s in the same run).
* "reference": the same networks as one plain ``nn.Module`` (+ ``torch.optim.Adam``)
  per seed, looped over the seeds: per step one action forward, one target
  forward and one forward/backward/Adam step on a batch of synthetic data
  (no environment, no replay: a lower bound on its cost).
* "sb3": stable-baselines3's DQN on Acrobot-v1 with SB3's defaults (MlpPolicy [64, 64],
  train_freq=1, batch 32, one gradient step per step, 1 thread), and "sb3_same_work": the
  same work per step as one of our members (one hidden layer of 64, batch 100, one gradient
  step per environment step, target update every 100, replay 5000, learning rate 1e-4, one
  thread), if stable-baselines3 is installed (``pip install -e '.[bench]'``; optional).
  Acrobot lines carry ``x_sb3`` and ``x_sb3_same_work``: seed-steps/s over SB3's steps/s
  (``..._cpu``: the same ratio from process CPU seconds, steadier on a loaded machine).
* "torch": the batched population on the networks' torch path (autograd, no fused kernels:
  ``train_deep_block(..., kernels=False)``), the baseline the kernels are measured against.
  Taxi's conv heads: "torch" is ``conv_engine: autograd`` (the path of every committed table)
  and "batched" is ``conv_engine: fused`` (:mod:`obe.algorithms.deep.conv_fused`, issue 22).

Every Taxi line names its ``network`` (``--networks``: conv, onehot); every batched/torch line
its ``threads`` (``--threads 1 2``: numba's prange over seeds and torch's intra-op threads; a
seed's results are the same on any thread count).

Run: ``python benchmarks/deep_throughput.py`` (``--help`` for options).
"""
import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from obe.algorithms.deep import ReferenceConvHeads, ReferenceMLP, taxi_images
from obe.workflow.specs import deep_hyper
from obe.workflow.config import load_config
from obe.catalog import with_network
from obe.environments.tabular import taxi
from obe.training.deep import keep_freed_memory, train_deep_block

CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def pinned_hyper(config: dict, env: str, algo: str, steps: int) -> dict:
    """The final runs' hyper dict with the config's pinned (network, hidden, bootstrap)."""
    pin = config["deep"]["final"]["pin"][env]
    h = dict(deep_hyper(config, env, algo, steps), hidden=pin["hidden"],
             bootstrap=pin["bootstrap"] and algo != "dqn")  # DQN never bootstraps (grid)
    return with_network(h, pin["network"])


def bench_batched(cfg, env, algo, seeds, steps, device, hidden=None, network=None,
                  kernels=True, threads=1):
    h = pinned_hyper(cfg, env, algo, steps)
    if hidden is not None:
        h["hidden"] = hidden
    if network is not None:
        h = with_network(h, network)
    if h["network"] == "conv":  # issue 22: "batched" = the fused engine, "torch" = autograd
        h["conv_engine"] = "fused" if kernels else "autograd"
    # warm-up (not timed): load or compile the numba kernels, first-touch allocations
    warm = dict(h, n_steps=h["initial_replay"] + 100, eval_every=h["initial_replay"] + 100)
    train_deep_block(env, algo, warm, [0], threads=threads, device=device, kernels=kernels)
    t0, c0 = time.perf_counter(), time.process_time()
    train_deep_block(env, algo, h, list(range(seeds)), threads=threads, device=device,
                     kernels=kernels)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"algo": algo, "env": env, "network": h["network"], "seeds": seeds,
            "impl": "batched" if kernels else "torch", "threads": threads,
            "seed_steps_per_s": round(seeds * steps / dt), "hidden": h["hidden"],
            "s_per_1000_steps": round(dt / steps * 1000, 2),
            "cpu_s_per_1000_steps": round(cpu / steps * 1000, 2), "device": device}


def bench_reference(cfg, env, algo, seeds, steps):
    h = pinned_hyper(cfg, env, algo, steps)
    M = h["n_members"]
    B = h["batch_size"]
    data = np.random.default_rng(0)
    if env == "acrobot":
        nets = [ReferenceMLP(6, 3, M, h["hidden"]) for _ in range(seeds)]
        obs = torch.from_numpy(data.normal(size=(B, 6)).astype(np.float32))
        obs1 = obs[:1]
        n_actions = 3
    else:
        images = taxi_images(taxi())
        nets = [ReferenceConvHeads(images, 4, M, h["hidden"], h["conv_channels"], h["conv_stride"])
                for _ in range(seeds)]
        obs = torch.from_numpy(data.integers(0, images.shape[0], B))
        obs1 = obs[:1]
        n_actions = 4
    targets = [copy.deepcopy(n) for n in nets]
    opts = [torch.optim.Adam(n.parameters(), lr=h["lr"], eps=h["adam_eps"]) for n in nets]
    act = torch.from_numpy(data.integers(0, n_actions, B))
    r = torch.zeros(B)
    t0 = time.perf_counter()
    for _ in range(steps):
        for net, tgt, opt in zip(nets, targets, opts):
            with torch.no_grad():
                net(obs1).argmax(-1)  # acting
                y = r + h["gamma"] * tgt(obs).amax(-1)  # (M, B)
            q = net(obs)  # (M, B, A)
            q_sa = torch.gather(q, 2, act.view(1, B, 1).expand(M, -1, 1)).squeeze(-1)
            loss = ((y - q_sa) ** 2).mean(-1).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
    dt = time.perf_counter() - t0
    return {"algo": algo, "env": env, "seeds": seeds, "impl": "reference",
            "seed_steps_per_s": round(seeds * steps / dt), "hidden": h["hidden"]}


def bench_sb3(steps, same_work=False, hidden=64):
    try:
        from stable_baselines3 import DQN as SB3DQN
    except ImportError:
        print("stable-baselines3 not installed: no sb3 line", file=sys.stderr)
        return None
    if same_work:  # one of our members' work per step (config/config.yaml deep.common), at
        # our members' width (one hidden layer of ``hidden`` units)
        kw = dict(policy_kwargs={"net_arch": [hidden]}, batch_size=100, target_update_interval=100,
                  buffer_size=5000, learning_rate=1e-4)
    else:  # SB3's defaults
        kw = dict(batch_size=32)
    model = SB3DQN("MlpPolicy", "Acrobot-v1", train_freq=1, gradient_steps=1,
                   learning_starts=100, seed=0, device="cpu", verbose=0, **kw)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"algo": "dqn", "env": "acrobot", "seeds": 1,
            "impl": "sb3_same_work" if same_work else "sb3",
            "seed_steps_per_s": round(steps / dt), "cpu_seed_steps_per_s": round(steps / cpu),
            **({"hidden": hidden} if same_work else {})}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--steps", type=int, default=2000, help="batched budget (eval every 1000)")
    p.add_argument("--reference-steps", type=int, default=10)
    p.add_argument("--sb3-steps", type=int, default=5000)
    p.add_argument("--envs", nargs="+", default=["acrobot", "taxi"])
    p.add_argument("--algos", nargs="+", default=["dqn", "bdqn", "odqn"])
    p.add_argument("--impls", nargs="+", default=["batched", "reference", "sb3", "sb3_same_work"],
                   help="batched reference torch sb3 sb3_same_work")
    p.add_argument("--networks", nargs="+", default=None,
                   help="Taxi networks (default: the config's final pin)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--hidden", type=int, default=None,
                   help="hidden units (default: the config's deep.final.pin; the grid chose 64)")
    p.add_argument("--threads", nargs="+", type=int, default=[1],
                   help="threads of the batched/torch runs, one line each (SB3: always 1); a "
                        "job that runs alone may use both cores")
    args = p.parse_args()
    torch.set_num_threads(1)
    keep_freed_memory()
    cfg = load_config(CONFIG)
    sb3 = {}
    sb3_hidden = args.hidden or cfg["deep"]["final"]["pin"]["acrobot"]["hidden"]  # ours' width
    for impl in ("sb3", "sb3_same_work"):
        if impl in args.impls:
            line = bench_sb3(args.sb3_steps, same_work=impl == "sb3_same_work", hidden=sb3_hidden)
            if line:
                sb3[impl] = (line["seed_steps_per_s"], line["cpu_seed_steps_per_s"])
                print(json.dumps(line), flush=True)
    for env in args.envs:
        networks = (args.networks or [None]) if env == "taxi" else [None]
        for algo in args.algos:
            for network in networks:
                for impl in ("batched", "torch"):
                    if impl not in args.impls:
                        continue
                    for threads in args.threads:
                        line = bench_batched(cfg, env, algo, args.seeds, args.steps,
                                             args.device, args.hidden, network,
                                             kernels=impl == "batched", threads=threads)
                        if env == "acrobot":  # per-seed speed-up over SB3 in the same run
                            cpu_rate = args.seeds * args.steps / (line["cpu_s_per_1000_steps"]
                                                                  * args.steps / 1000)
                            for name, (rate, cpu_sb3) in sb3.items():
                                line[f"x_{name}"] = round(line["seed_steps_per_s"] / rate, 1)
                                line[f"x_{name}_cpu"] = round(cpu_rate / cpu_sb3, 1)
                        print(json.dumps(line), flush=True)
            if "reference" in args.impls:
                print(json.dumps(bench_reference(cfg, env, algo, args.seeds,
                                                 args.reference_steps)), flush=True)


if __name__ == "__main__":
    main()
