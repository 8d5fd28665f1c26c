"""Per grid point of the deep grid search: the score, the final return and the share of seeds
that ever saw the environment's largest reward (Taxi: 15, all three passengers; Acrobot: 0).

Reads the grid run tables under ``<results>/grid/<env>/`` (after a run, or after
``snakemake --cores 2 <results>/grid/taxi_choice.json --config source=published``, which restores
the committed ones) and prints one markdown table: the numbers quoted for the grid in
paper/deviations.md (items 15, 28).

Example: ``python benchmarks/deep_grid_reach.py --results results --envs taxi acrobot``
"""
import argparse
from pathlib import Path

import pandas as pd


def rows(results: Path, env: str):
    for path in sorted((results / "grid" / env).glob("*.csv.gz")):
        df = pd.read_csv(path)
        ev = df[df.metric == "eval_return"]
        last = ev[ev.step == ev.step.max()]
        yield {"env": env, "point": path.name[: -len(".csv.gz")],
               "steps": int(ev.step.max()), "seeds": int(df.seed.nunique()),
               "score": ev.groupby("seed").value.mean().mean(),
               "final": last.value.mean(),
               "saw_max": df[df.metric == "max_reward_reached"].value.mean()}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--results", type=Path, default=Path("results"))
    p.add_argument("--envs", nargs="+", default=["taxi", "acrobot"])
    args = p.parse_args()
    print("| env | grid point | steps | seeds | score (mean over the curve) | final return "
          "| seeds that saw the max reward |")
    print("|---|---|---|---|---|---|---|")
    for env in args.envs:
        for r in rows(args.results, env):
            print(f"| {r['env']} | {r['point']} | {r['steps']:,} | {r['seeds']} | "
                  f"{r['score']:.3f} | {r['final']:.3f} | {r['saw_max']:.0%} |")


if __name__ == "__main__":
    main()
