"""Provisional width table (issue 34) while the width runs are trained by parts: the width points
whose tables exist under --results, each against BDQN's published grid run at the same point
(data/), judged exactly as the table_deep_width rule judges them (obe.analysis.width: the same
run-spec checks against config/config.yaml, the same pairing, CI and margin). Provisional
because the pipeline's table waits for every point of an env.

    python benchmarks/deep_width_provisional.py [--results results] [--data data]

Prints the markdown table and the report section's text (nothing is written)."""
from __future__ import annotations

import argparse
import gzip
import io
from pathlib import Path

import pandas as pd

from obe.analysis import width
from obe.results.contract import check_run_table
from obe.results.published import _read_published, packed_path
from obe.results.summaries import read_choice
from obe.workflow.config import PAPER_CONFIG, load_config
from obe.workflow.dag import grid_choice, width_against_runs, width_runs
from obe.workflow.specs import (deep_grid_spec, deep_width_spec, width_envs, width_margins,
                                width_points)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--data", default="data")
    ap.add_argument("--ci", type=float, default=0.95)
    args = ap.parse_args()
    config = load_config(PAPER_CONFIG)
    root, data = config["output_root"], Path(args.data)
    pairs, picks = [], {}
    for env in width_envs(config):
        choice = packed_path(grid_choice(config, env), root, data)
        if choice.exists():
            picks[env] = read_choice(choice, ["bdqn"])["bdqn"]
        for p, run, ref in zip(width_points(config, env), width_runs(config, env),
                               width_against_runs(config, env)):
            mine = Path(args.results) / Path(run).relative_to(root)
            if not mine.exists():
                continue
            odqn = pd.read_csv(mine)
            check_run_table(odqn, mine, deep_width_spec(config, env, p["network"], p["hidden"],
                                                        p["bootstrap"]))
            raw = _read_published(packed_path(ref, root, data))
            bdqn = pd.read_csv(io.BytesIO(gzip.decompress(raw)))
            check_run_table(bdqn, ref, deep_grid_spec(config, env, "bdqn", p["network"],
                                                      p["hidden"], p["bootstrap"]))
            pairs.append((env, odqn, bdqn))
    if not pairs:
        raise SystemExit(f"no width run under {args.results}/width/ yet")
    table = width.width_table(pairs, width_margins(config), args.ci, picks)
    budget = int(config["deep"]["grid"]["n_steps"])
    print(width.table_markdown(table, args.ci, budget))
    print(width.section_markdown(table, args.ci, None))


if __name__ == "__main__":
    main()
