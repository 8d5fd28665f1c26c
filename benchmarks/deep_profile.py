"""cProfile of one deep training block: where a population training step spends its time.

Example (the profile quoted in the deep issue's note; ~25 s):
``python benchmarks/deep_profile.py acrobot bdqn --seeds 100 --steps 600 --hidden 32``
Prints the wall time per environment step and the 18 most expensive calls (tottime).
One evaluation at step 0 and one at the end (eval_every = steps).

Taxi's conv engines (issue 22): ``python benchmarks/deep_profile.py taxi bdqn --seeds 50
--steps 500 --hidden 128 --network conv --conv-engine fused --ftz`` (``--sort cumulative``
shows acting, Adam and the loss gradient as wholes).
"""
import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

from obe.workflow.config import load_config  # noqa: E402
from obe.training.deep import train_deep_block  # noqa: E402
from obe.catalog import with_network  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("env", choices=["taxi", "acrobot"])
    p.add_argument("algo", choices=["dqn", "bdqn", "odqn"])
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--hidden", type=int, default=None)
    p.add_argument("--network", default=None, help="Taxi: conv or onehot (default: the pin)")
    p.add_argument("--conv-engine", default=None, choices=["autograd", "fused"])
    p.add_argument("--ftz", action="store_true", help="flush_denormals: true")
    p.add_argument("--sort", default="tottime", choices=["tottime", "cumulative"])
    args = p.parse_args()
    cfg = load_config(CONFIG)
    h = pinned_hyper(cfg, args.env, args.algo, args.steps)
    if args.hidden is not None:
        h["hidden"] = args.hidden
    if args.network is not None:
        h = with_network(h, args.network)
    if args.conv_engine is not None:
        h["conv_engine"] = args.conv_engine
    if args.ftz:
        h["flush_denormals"] = True
    h["eval_every"] = args.steps
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    train_deep_block(args.env, args.algo, h, list(range(args.seeds)), threads=1)
    prof.disable()
    dt = time.perf_counter() - t0
    print(f"{args.env} {args.algo} x{args.seeds} hidden {h['hidden']}: {dt:.1f} s, "
          f"{dt / args.steps * 1000:.1f} ms per step (profiled)")
    pstats.Stats(prof).sort_stats(args.sort).print_stats(18)


if __name__ == "__main__":
    main()
