"""Fingerprint of small deep training blocks: a refactor that must change no result is checked
by running this before and after it and comparing the output line for line.

For every (env, algo) asked for, trains one block (``config/config.yaml`` final-run settings,
the pinned hidden units or ``--hidden``, budget ``--steps``) with
:func:`obe.training.deep.run_deep_block` and prints one JSON line with the SHA-256 of the tidy
table (its CSV with every float written by ``repr``, i.e. exactly), of the trained
online and target weights (raw bytes), of eta (ODQN), and the mean final evaluation return
for the eye.

Example (the check of the ``deep/`` package split, ~1 min):
``python benchmarks/deep_digest.py --seeds 2 --steps 300 > before.jsonl``
"""
import argparse
import hashlib
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

from obe.workflow.specs import deep_model
from obe.workflow.config import load_config
from obe.catalog import with_network  # noqa: E402
from obe.training.deep import run_deep_block  # noqa: E402


def _sha(chunks) -> str:
    h = hashlib.sha256()
    for c in chunks:
        h.update(c)
    return h.hexdigest()


def digest(env: str, algo: str, seeds: int, steps: int, hidden: int | None,
           eval_every: int, network: str | None = None) -> dict:
    cfg = load_config(CONFIG)
    h = pinned_hyper(cfg, env, algo, steps)
    if hidden is not None:
        h["hidden"] = hidden
    if network is not None:
        h = with_network(h, network)
    h["eval_every"] = eval_every
    table, agent = run_deep_block(env, algo, h, list(range(seeds)), threads=1,
                                  model=deep_model(cfg, env))
    csv = table.to_csv(index=False, float_format=None).encode()  # floats via repr: exact
    weights = [agent.params[k].detach().numpy().tobytes() for k in sorted(agent.params)]
    target = [agent.target[k].numpy().tobytes() for k in sorted(agent.target)]
    out = {"env": env, "algo": algo, "network": h["network"], "seeds": seeds, "steps": steps,
           "hidden": h["hidden"],
           "rows": len(table), "table_sha256": _sha([csv]), "weights_sha256": _sha(weights),
           "target_sha256": _sha(target),
           "final_eval_mean": float(table[(table.metric == "eval_return")
                                          & (table.step == steps)].value.mean())}
    if hasattr(agent, "eta"):
        out["eta_sha256"] = _sha([agent.eta.numpy().tobytes()])
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["taxi", "acrobot"])
    p.add_argument("--algos", nargs="+", default=["bdqn", "odqn"])
    p.add_argument("--seeds", type=int, default=2, help="seeds 0..N-1")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--hidden", type=int, default=None)
    p.add_argument("--eval-every", type=int, default=100)
    p.add_argument("--taxi-network", default=None, choices=["conv", "onehot"],
                   help="Taxi's network (default: the config's pin)")
    args = p.parse_args()
    torch.manual_seed(0)  # nothing should read torch's global generator; fixed anyway
    for env in args.envs:
        for algo in args.algos:
            net = args.taxi_network if env == "taxi" else None
            print(json.dumps(digest(env, algo, args.seeds, args.steps, args.hidden,
                                    args.eval_every, net)), flush=True)


if __name__ == "__main__":
    main()
