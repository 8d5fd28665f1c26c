"""Provisional grid picks while a regeneration runs by parts (config/deep_fused.yaml): the
committed grid tables (data/grid/<env>/) together with the new width round's tables under
results/grid/<env>/ (those of the widths given), scored and chosen exactly as the grid_select
rule does (obe.analysis.grid.score_grid / choose). Provisional because the Taxi conv points of
the two sources ran on different conv engines (autograd in data/, fused + FTZ in the overlay's
runs); the pipeline's own selection waits until every point exists on the overlay's specs.

    python -m obe restore-tree --data data/partial/deep_fused --results results  # the part
    python benchmarks/grid_provisional.py --env taxi --widths 256 512

Prints the four best points per algorithm and the choice (one JSON line)."""
from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import pandas as pd

from obe.analysis.grid import choose, score_grid
from obe.results.published import unpack


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True, choices=["taxi", "acrobot"])
    ap.add_argument("--widths", type=int, nargs="+", required=True,
                    help="the new widths whose tables are read from --results")
    ap.add_argument("--data", default="data")
    ap.add_argument("--results", default="results")
    ap.add_argument("--ci", type=float, default=0.95)
    args = ap.parse_args()
    tables = []
    for p in sorted(Path(args.data, "grid", args.env).glob("*.csv.xz")):
        tables.append(pd.read_csv(io.BytesIO(unpack(p.read_bytes(), str(p))), compression="gzip"))
    new = [p for w in args.widths
           for p in sorted(Path(args.results, "grid", args.env).glob(f"*_h{w}_*.csv.gz"))]
    if not new:
        raise SystemExit(f"error: no table of widths {args.widths} under "
                         f"{args.results}/grid/{args.env}/")
    tables += [pd.read_csv(p) for p in new]
    scores = score_grid(pd.concat(tables, ignore_index=True), args.ci)
    top = scores.sort_values(["algo", "score"], ascending=[True, False]).groupby("algo").head(4)
    print(top.to_string(index=False))
    print(json.dumps({"env": args.env, "new_tables": [str(p) for p in new],
                      "choice": choose(scores)}, sort_keys=True))


if __name__ == "__main__":
    main()
