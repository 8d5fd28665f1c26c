"""The fused conv engine's versions side by side, whole loop, in one process (issue 22).

Trains the same BDQN/ODQN conv block with: ``autograd`` (today's committed path), ``v1`` (the
fused engine's first version: ``conv_fused.conv_loss_grad`` as of ``--v1-commit``, loaded from
git) and ``v2`` (the current one), printing process CPU seconds and wall seconds per 1000 steps
for each (one JSON line per variant). CPU seconds are the steadier measure on a shared machine.

Run: ``python benchmarks/deep_fused_versions.py --seeds 50 --steps 400`` (``--ftz``: with
flush_denormals for all variants). Acting uses the current code for v1 and v2 (only the loss
gradient differs), so v1 here is slightly faster than it was in its own commit.
"""
import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from deep_throughput import CONFIG, pinned_hyper  # noqa: E402

import obe.algorithms.deep.conv_fused as conv_fused  # noqa: E402
import obe.algorithms.deep.networks as networks  # noqa: E402
from obe.catalog import with_network  # noqa: E402
from obe.training.deep import train_deep_block  # noqa: E402
from obe.workflow.config import load_config  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def load_v1(commit: str):
    src = subprocess.run(["git", "show", f"{commit}:src/obe/algorithms/deep/conv_fused.py"],
                         cwd=ROOT, capture_output=True, text=True, check=True,
                         timeout=60).stdout
    path = Path(tempfile.mkdtemp()) / "conv_fused_v1.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("conv_fused_v1", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.conv_loss_grad


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--algo", default="bdqn", choices=["bdqn", "odqn"])
    p.add_argument("--seeds", type=int, default=50)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--ftz", action="store_true")
    p.add_argument("--v1-commit", default="c8ce019")
    p.add_argument("--variants", nargs="+", default=["autograd", "v1", "v2"])
    args = p.parse_args()
    torch.set_num_threads(1)
    v1 = load_v1(args.v1_commit) if "v1" in args.variants else None
    cfg = load_config(CONFIG)
    for variant in args.variants:
        h = with_network(dict(pinned_hyper(cfg, "taxi", args.algo, args.steps),
                              hidden=args.hidden), "conv")
        h["eval_every"] = args.steps
        h["conv_engine"] = "autograd" if variant == "autograd" else "fused"
        if args.ftz:
            h["flush_denormals"] = True
        networks.conv_loss_grad = v1 if variant == "v1" else conv_fused.conv_loss_grad
        c0, t0 = time.process_time(), time.perf_counter()
        train_deep_block("taxi", args.algo, h, list(range(args.seeds)), threads=1)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        print(json.dumps({"algo": args.algo, "variant": variant, "seeds": args.seeds,
                          "steps": args.steps, "ftz": args.ftz,
                          "cpu_s_per_1000_steps": round(cpu / args.steps * 1000, 2),
                          "s_per_1000_steps": round(wall / args.steps * 1000, 2)}), flush=True)


if __name__ == "__main__":
    main()
