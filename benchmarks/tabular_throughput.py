"""Training throughput of the tabular learners: seed-steps per second on one core.

Prints one JSON object per line:
{"algo", "env", "seeds", "impl": "vectorised"|"reference", "seed_steps_per_s"}
"vectorised" is the seed-batched compiled kernel (obe.algorithms.tabular.run_chunk, all
seeds of the block in one call); "reference" is the plain per-seed Python loop
(reference_run) of the same algorithm. Run: python benchmarks/tabular_throughput.py
"""
import argparse
import json
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from obe.algorithms.tabular import TabularHyper, init_block, reference_run, run_chunk  # noqa: E402
from obe.environments import make_model  # noqa: E402


def hyper(algo, init_value):
    return TabularHyper(algo=algo, n_members=1 if algo in ("ql", "oiql") else 10, eta=10.0,
                        init_mean=0.0, init_std=2.0, init_value=init_value, alpha_init=1.0,
                        alpha_exponent=0.3, epsilon_init=1.0, epsilon_exponent=0.5,
                        bootstrap_prob=1.0)


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seeds", type=int, default=64)
    p.add_argument("--steps", type=int, default=50_000)
    p.add_argument("--reference-steps", type=int, default=5_000)
    args = p.parse_args()
    numba.set_num_threads(1)
    for env in ("chain", "taxi", "frozenlake"):
        model = make_model(env)
        for algo in ("ql", "oiql", "bql", "oql"):
            h = hyper(algo, 15.0 if env == "taxi" else 1.0)
            state, rngs = init_block(h, model, range(args.seeds))
            rs, rc = np.zeros(args.seeds), np.zeros(args.seeds, np.int64)
            run_chunk(h, model, state, rngs, 10, rs, rc)  # compile / load cache
            t0 = time.perf_counter()
            run_chunk(h, model, state, rngs, args.steps, rs, rc)  # includes drawing the uniforms
            dt = time.perf_counter() - t0
            print(json.dumps({"algo": algo, "env": env, "seeds": args.seeds, "impl": "vectorised",
                              "seed_steps_per_s": round(args.seeds * args.steps / dt)}), flush=True)
            t0 = time.perf_counter()
            reference_run(h, model, 0, args.reference_steps)
            dt = time.perf_counter() - t0
            print(json.dumps({"algo": algo, "env": env, "seeds": 1, "impl": "reference",
                              "seed_steps_per_s": round(args.reference_steps / dt)}), flush=True)


if __name__ == "__main__":
    main()
