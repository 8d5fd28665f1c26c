"""Subnormal ("denormal") float32 values: what they cost the deep half's Adam pass and matmuls.

Why it matters (issue 13): late in a deep run, parameters that stop receiving gradient (a dead
ReLU unit's weights, for instance) keep Adam moments that decay geometrically (m by beta1 = 0.9,
v by beta2 = 0.999 per step) through the subnormal range (below 1.2e-38) towards 0; v stays
there for ~16,000 steps. x86 cores take a slow microcode path for every subnormal operand, so
the Adam pass slows down as such parameters accumulate. The likely case in point: the 50k
conv-Taxi BDQN blocks ran at ~10 steps/s early and ~8 later, with `adam_update` a quarter of
the samples of a py-spy profile (`py-spy record -p <pid> -d 30 -f raw`) of a running block,
~30 ms per step where normal moments take ~8 (this script's "normal" case).

Flush-to-zero / denormals-are-zero (`torch.set_flush_denormal(True)`, which sets the calling
thread's MXCSR, so it also covers numba code on that thread) removes the slow path, but it
changes results in the last bits wherever a subnormal would have fed a normal value, so the
DAG does *not* set it: turning it on is a semantics change that needs every deep table
regenerated. This script only measures.

Example: ``python benchmarks/denormals.py --params 6500000`` (50 seeds x 10 members of the conv
Taxi heads at 128 units hold ~6.5 M parameters).
"""
import argparse
import json
import time

import numpy as np
import torch

from obe.algorithms.deep.kernels import adam_update


def _adam_ms(g, m, v, repeats):
    p = np.zeros_like(g)
    kw = dict(beta1=0.9, beta2=0.999, floor=0.0, bias_correction2_sqrt=1.0, eps=1e-8,
              step_size=1e-4)
    adam_update(p, g, m.copy(), v.copy(), **kw)  # compile / warm up
    mm, vv = m.copy(), v.copy()
    t = time.process_time()
    for _ in range(repeats):
        adam_update(p, g, mm, vv, **kw)
    return (time.process_time() - t) / repeats * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=int, default=6_500_000)
    ap.add_argument("--subnormal-share", type=float, default=0.3,
                    help="share of the parameters whose Adam moments are subnormal (grad 0)")
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    n = args.params
    g = (rng.normal(size=n) * 1e-3).astype(np.float32)
    sub = rng.random(n) < args.subnormal_share
    cases = {
        "normal": (g, g, g * g),
        "subnormal": (np.where(sub, 0, g).astype(np.float32),
                      np.where(sub, 1e-40, g).astype(np.float32),
                      np.where(sub, 1e-40, g * g).astype(np.float32)),
    }
    for ftz in (False, True):
        torch.set_flush_denormal(ftz)
        for name, (gg, m, v) in cases.items():
            ms = _adam_ms(gg, m, v, args.repeats)
            print(json.dumps({"op": "adam_update", "params": n, "moments": name,
                              "subnormal_share": args.subnormal_share if name != "normal"
                              else 0.0, "flush_denormal": ftz, "ms_cpu": round(ms, 2)}))
    torch.set_flush_denormal(False)


if __name__ == "__main__":
    main()
