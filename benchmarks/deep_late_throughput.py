"""Throughput late in a deep block, from a checkpoint (issue 22): the conv engines, and
flush-to-zero, compared on the same restored state.

Step 1 (``--make``): train ``--seeds`` seeds of (env, algo) to ``--at`` steps (the run-spec
settings of ``deep_throughput.py``, n_steps = at + window), saving the job's checkpoint at
``--at`` (obe.algorithms.deep.checkpoint), then finishing the block. Step 2 (default): for each
``--engines`` x ``--ftz`` value, restore that checkpoint and time the remaining ``--window``
steps of the whole loop (acting, environment, replay, learning, the evaluation at the end).

Prints one JSON line per variant: {"engine", "ftz", "from_step", "steps", "seeds",
"s_per_1000_steps", "seed_steps_per_s"}. The replay is full from step 5,000 (capacity), so a
window after it sees the batches' late-run share of distinct states.

Run: ``python benchmarks/deep_late_throughput.py --make`` once, then without ``--make``
(``--profile``: where the window's time goes, by torch op).
"""
import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

from obe.algorithms.deep import checkpoint as ckpt  # noqa: E402
from obe.catalog import with_network  # noqa: E402
from obe.workflow.config import load_config  # noqa: E402
from obe.training.deep import keep_freed_memory, train_deep_block  # noqa: E402


def identity(env, algo, hyper, seeds, code=True):
    """The key train_deep_block gives this job (its defaults: model None, cpu, 1 thread);
    ``code=False``: without the training code's hash (the made checkpoint, which may be older
    than the code; :func:`upgrade`)."""
    return ckpt.job_key({"env": env, "algo": algo, "hyper": hyper, "seeds": seeds,
                         "model": None, "device": "cpu", "threads": 1, "kernels": True},
                        code=code)


def load_made(base, env, algo, made, seeds):
    """The made checkpoint: of this code, else of an older one (upgraded, :func:`upgrade`)."""
    try:
        return ckpt.load(base, identity(env, algo, made, seeds))
    except ckpt.CheckpointMismatch:
        step, state = ckpt.load(base, identity(env, algo, made, seeds, code=False))
        upgrade(state)
        return step, state


def upgrade(state) -> None:
    """A checkpoint made before issue 23's deep options (head_draw, qe_terminal, qe_torso):
    give the restored objects those settings at their defaults, today's behaviour, so a
    benchmark checkpoint of an hour's work stays usable (a training job refuses such a
    checkpoint instead: its key holds the training code's hash)."""
    from obe.algorithms.deep.hyper import OPTIONAL

    agent = state[0]
    agent.net.__dict__.setdefault("qe_torso", OPTIONAL["qe_torso"])
    agent.__dict__.setdefault("restart_state", None)
    for name, value in OPTIONAL.items():
        if not hasattr(agent.hp, name):
            object.__setattr__(agent.hp, name, value)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--env", default="taxi")
    p.add_argument("--algo", default="bdqn")
    p.add_argument("--network", default="conv")
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--seeds", type=int, default=50)
    p.add_argument("--at", type=int, default=6000)
    p.add_argument("--window", type=int, default=1000)
    p.add_argument("--make", action="store_true")
    p.add_argument("--make-engine", default="fused")
    p.add_argument("--dir", default="results/bench_late")
    p.add_argument("--engines", nargs="+", default=["autograd", "fused"])
    p.add_argument("--ftz", nargs="+", type=int, default=[0])
    p.add_argument("--profile", action="store_true",
                   help="torch.profiler over each window: the 12 most expensive ops (self CPU)")
    args = p.parse_args()
    torch.set_num_threads(1)
    keep_freed_memory()
    cfg = load_config(CONFIG)
    h = with_network(dict(pinned_hyper(cfg, args.env, args.algo, args.at + args.window),
                          hidden=args.hidden), args.network)
    h["eval_every"] = args.at + args.window if (args.at + args.window) % h["eval_every"] else \
        h["eval_every"]
    seeds = list(range(args.seeds))
    d = Path(args.dir)
    base = d / f"{args.env}_{args.algo}_{args.network}_h{args.hidden}_x{args.seeds}_at{args.at}"
    if args.make:
        hm = dict(h, conv_engine=args.make_engine) if args.network == "conv" else h
        base.parent.mkdir(parents=True, exist_ok=True)
        ckpt.remove(base)
        t0 = time.perf_counter()
        train_deep_block(args.env, args.algo, hm, seeds, threads=1, checkpoint=base,
                         checkpoint_every=args.at)
        print(f"made {base} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        return
    made = dict(h, conv_engine=args.make_engine) if args.network == "conv" else h
    step, state = load_made(base, args.env, args.algo, made, seeds)
    for engine in args.engines:
        for ftz in args.ftz:
            he = dict(h, conv_engine=engine) if args.network == "conv" else h
            state[0].net.engine = engine
            if hasattr(state[0].net, "_grads"):
                state[0].net._grads = None
            copy = base.with_name(base.name + f".{engine}")
            ckpt.save(copy, identity(args.env, args.algo, he, seeds), step, state)
            torch.set_flush_denormal(bool(ftz))
            prof = torch.profiler.profile() if args.profile else None
            if prof is not None:
                prof.__enter__()
            t0, c0 = time.perf_counter(), time.process_time()
            train_deep_block(args.env, args.algo, he, seeds, threads=1, checkpoint=copy,
                             checkpoint_every=0)
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            if prof is not None:
                prof.__exit__(None, None, None)
                print(f"# {engine} ftz={ftz}\n" + prof.key_averages().table(
                    sort_by="self_cpu_time_total", row_limit=12), file=sys.stderr)
            torch.set_flush_denormal(False)
            ckpt.remove(copy)
            print(json.dumps({"env": args.env, "algo": args.algo, "network": args.network,
                              "hidden": args.hidden, "engine": engine, "ftz": bool(ftz),
                              "from_step": step, "steps": args.window, "seeds": args.seeds,
                              "s_per_1000_steps": round(dt / args.window * 1000, 2),
                              "cpu_s_per_1000_steps": round(cpu / args.window * 1000, 2),
                              "seed_steps_per_s": round(args.seeds * args.window / dt)}),
                  flush=True)
        # restore for the next engine from the same bytes
        step, state = load_made(base, args.env, args.algo, made, seeds)


if __name__ == "__main__":
    main()
