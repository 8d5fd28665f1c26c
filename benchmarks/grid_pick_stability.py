"""How stable is the deep grid's pick? The grid's selection rule (obe.analysis.grid.choose) on
bootstrap resamples of the grid seeds: each replicate draws the grid seeds with replacement
(the same draw for every point, since the points share their seeds), scores every point as the
mean of the drawn seeds' curve means (the rule's score) and picks as the rule does. Prints, per
algorithm, how often each setting is picked (one JSON line per env), so a reader can judge how
much the final runs' setting rests on the grid's noise.

    python benchmarks/grid_pick_stability.py --env taxi             # the tables under results/
    python benchmarks/grid_pick_stability.py --env acrobot --reps 5000

Reads every grid table under ``<results>/grid/<env>/`` (restore a part first:
``python -m obe restore-tree --data data/partial/<name> --results results``); the tables must
share their seeds."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from obe.analysis.grid import pick_shares, seed_scores
from obe.catalog import SETTING


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True, choices=["taxi", "acrobot"])
    ap.add_argument("--results", default="results")
    ap.add_argument("--reps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.reps < 1:
        raise SystemExit("error: --reps must be at least 1")
    files = sorted(Path(args.results, "grid", args.env).glob("*.csv.gz"))
    if not files:
        raise SystemExit(f"error: no grid table under {args.results}/grid/{args.env}/")
    per_seed = seed_scores(pd.concat([pd.read_csv(f) for f in files], ignore_index=True))
    n_seeds = per_seed.index.get_level_values("seed").nunique()
    try:
        shares = pick_shares(per_seed, args.reps, args.seed)
    except ValueError as err:
        raise SystemExit(f"error: {err}")
    print(json.dumps({"env": args.env, "points": int(per_seed.groupby(
        level=["algo", *SETTING]).ngroups), "grid_seeds": int(n_seeds), "reps": args.reps,
        "pick_share": shares}, sort_keys=True))


if __name__ == "__main__":
    main()
