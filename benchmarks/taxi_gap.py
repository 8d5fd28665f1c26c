"""Issue 34 item 2: is ODQN's Taxi grid-seed/final-seed gap chance, the seed range, the machine
or a defect? From the published per-seed data (data/) and, where they exist, this machine's
reruns under results/.

    python benchmarks/taxi_gap.py [--data data] [--results results] [--reps 100000]

Prints one JSON line per 20-seed group of each algorithm on deep Taxi at its final spec (the
final blocks, the grid's run at the pick, the readings' controls, the width run at the pick:
seeds, machine, seeds that saw 15, curve mean), then per algorithm the two permutation tests of
obe.analysis.homogeneity (saw-15 table and curve means over the groups) and the Fisher test of the
issue's 7/20 against 9/100; then, for every rerun of a published job found under --results
(same spec, same seeds), the per-seed comparison: identical bits, saw-15 and curve mean per seed.
"""
from __future__ import annotations

import argparse
import gzip
import io
import json
from pathlib import Path

import pandas as pd

from obe.analysis.aggregate import per_seed_scores
from obe.analysis.homogeneity import fisher_2x2, group_scores, homogeneity
from obe.results.published import _read_published, read_machines

#: Per algorithm, its 20-seed groups at the final spec: (group name, published path under data/,
#: the same job rerun here under results/, used only where the published one is absent: a
#: rerun of the same seeds is not another sample). The grid's pick (conv 256 no-boot for the
#: ensembles, one-hot 256 for DQN: figures/table_grid_search.md); ODQN's grid-seed run is the
#: odqn_baseline reading, and the width run at the pick has its spec (issue 34).
GROUPS = {
    "odqn": [(f"final block{b}", f"runs/deep/taxi/odqn/block{b}.csv.xz", None) for b in range(5)]
    + [("grid seeds: odqn_baseline reading", "runs/deep_readings/odqn_baseline/block0.csv.xz",
        "width/taxi/odqn_conv_h256_noboot.csv.gz")],
    "bdqn": [(f"final block{b}", f"runs/deep/taxi/bdqn/block{b}.csv.xz", None) for b in range(5)]
    + [("grid seeds: grid run at the pick", "grid/taxi/bdqn_conv_h256_noboot.csv.xz", None),
       ("grid seeds: bdqn_baseline_common reading",
        "runs/deep_readings/bdqn_baseline_common/block0.csv.xz", None)],
    "dqn": [(f"final block{b}", f"runs/deep/taxi/dqn/block{b}.csv.xz", None) for b in range(5)]
    + [("grid seeds: grid run at the pick", "grid/taxi/dqn_onehot_h256_noboot.csv.xz", None)],
}
#: Reruns here of published jobs with the same spec and seeds: (published, rerun under results/).
#: The second: seeds 20-22 of final block 1 alone (`python -m obe train` with block 1's spec,
#: seeds [20, 21, 22]; issue 34 item 2(b)); the comparison is over the seeds both hold.
RERUNS = [("runs/deep_readings/odqn_baseline/block0.csv.xz",
           "width/taxi/odqn_conv_h256_noboot.csv.gz"),
          ("runs/deep/taxi/odqn/block1.csv.xz", "gap/odqn_block1_seeds20-22.csv.gz")]


def _table(raw: bytes) -> pd.DataFrame:
    return pd.read_csv(io.BytesIO(gzip.decompress(raw)))


def _machine(machines: dict, rel: str) -> str:
    m = machines.get(rel)
    return "not recorded" if not m else f"{m.get('cpu')} {m.get('host_cpu', '')}".strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="data")
    ap.add_argument("--results", default="results")
    ap.add_argument("--reps", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    data, res = Path(args.data), Path(args.results)
    machines = read_machines(data / "machines.json") if (data / "machines.json").exists() else {}
    for algo, groups in GROUPS.items():
        tables, where = {}, {}
        for name, pub, rerun in groups:
            if pub and (data / pub).exists():
                tables[name], where[name] = _table(_read_published(data / pub)), _machine(machines, pub)
            elif rerun and (res / rerun).exists():
                tables[name], where[name] = _table((res / rerun).read_bytes()), "this machine"
        scores = group_scores(tables)
        h = homogeneity(scores, args.reps, args.seed)
        for g in h.groups.itertuples():
            print(json.dumps({"algo": algo, "group": g.group, "machine": where[g.group],
                              "seeds": f"{g.first_seed}-{g.last_seed}", "n": int(g.n),
                              "saw_15": int(g.saw_max), "curve_mean": round(float(g.curve), 4)}))
        finals = h.groups[h.groups.group.str.startswith("final")]
        grid = h.groups[~h.groups.group.str.startswith("final")]
        out = {"algo": algo, "test": "homogeneity over the groups", "groups": len(h.groups),
               "p_saw_15": h.p_saw_max, "p_curve_mean": h.p_curve, "n_resamples": h.n_resamples}
        if len(grid):
            g0 = grid.iloc[0]
            out["fisher_first_grid_group_vs_finals"] = fisher_2x2(
                int(g0.saw_max), int(g0.n), int(finals.saw_max.sum()), int(finals.n.sum()))
        print(json.dumps(out))
    for pub, rerun in RERUNS:
        if not ((data / pub).exists() and (res / rerun).exists()):
            continue
        a, b = _table(_read_published(data / pub)), _table((res / rerun).read_bytes())
        a = a[a.seed.isin(set(b.seed))]
        key = ["seed", "step", "metric"]
        a_s, b_s = per_seed_scores(a).set_index("seed"), per_seed_scores(b).set_index("seed")
        merged = a.merge(b, on=key, suffixes=("_pub", "_here"))
        same = merged.groupby("seed").apply(
            lambda g: bool((g.value_pub.to_numpy() == g.value_here.to_numpy()).all()),
            include_groups=False)
        print(json.dumps({"rerun": rerun, "of": pub, "published_on": _machine(machines, pub),
                          "seeds_bit_identical": int(same.sum()), "seeds": int(len(same)),
                          "saw_15_published": int(a_s.reached.sum()),
                          "saw_15_here": int(b_s.reached.sum()),
                          "saw_15_same_seed": int((a_s.reached == b_s.reached.reindex(a_s.index)).sum()),
                          "curve_mean_published": round(float(a_s.auc.mean()), 4),
                          "curve_mean_here": round(float(b_s.auc.mean()), 4)}))


if __name__ == "__main__":
    main()
