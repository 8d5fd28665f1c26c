"""Quick learning-curve check of one deep (env, algo) outside the DAG.

Trains a block of seeds with the ``deep:`` settings of ``config/config.yaml`` (the ``final``
pin's hidden units unless ``--hidden`` is given) for ``--steps`` steps and prints the mean
evaluation return at every evaluation, then the time-to-max statistics.

Example (the deep-Taxi budget check of paper/deviations.md, ~18 min on one core):
``python benchmarks/deep_curve.py taxi dqn --seeds 4 --steps 40000 --hidden 32 --no-bootstrap``
"""
import argparse
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

from obe.workflow.config import load_config
from obe.catalog import with_network  # noqa: E402
from obe.training.deep import train_deep_block  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("env", choices=["taxi", "acrobot"])
    p.add_argument("algo", choices=["dqn", "bdqn", "odqn"])
    p.add_argument("--seeds", type=int, required=True, help="seeds 0..N-1")
    p.add_argument("--steps", type=int, required=True)
    p.add_argument("--hidden", type=int, default=None)
    p.add_argument("--no-bootstrap", action="store_true", help="(DQN never bootstraps)")
    p.add_argument("--network", default=None, choices=["conv", "onehot", "mlp"],
                   help="the env's network (default: the config's final pin)")
    p.add_argument("--eval-every", type=int, default=None,
                   help="evaluation period (default: the config's)")
    args = p.parse_args()
    cfg = load_config(CONFIG)
    h = pinned_hyper(cfg, args.env, args.algo, args.steps)
    if args.hidden is not None:
        h["hidden"] = args.hidden
    if args.no_bootstrap:
        h["bootstrap"] = False
    if args.network is not None:
        h = with_network(h, args.network)
    if args.eval_every is not None:
        h["eval_every"] = args.eval_every
    t0 = time.perf_counter()
    df = train_deep_block(args.env, args.algo, h, list(range(args.seeds)), progress=True)
    ev = df[df.metric == "eval_return"].groupby("step").value.mean()
    print(f"{args.env} {args.algo} {h['network']} hidden {h['hidden']} bootstrap "
          f"{h['bootstrap']}: {time.perf_counter() - t0:.0f} s")
    print(" ".join(f"{s // 1000}k:{v:.2f}" for s, v in ev.items()))
    for m in ("steps_to_max_reward", "max_reward_reached"):
        v = df[df.metric == m].value
        print(f"{m}: mean {v.mean():.3f}, median {v.median():.1f}, per seed "
              f"{' '.join(f'{x:g}' for x in v)}")


if __name__ == "__main__":
    main()
