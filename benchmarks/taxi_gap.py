"""Issue 34 item 2: is ODQN's Taxi grid-seed/final-seed gap chance, the seed range, the machine
or a defect? The DAG's table (`figures/table_deep_homogeneity.md`, rule table_deep_homogeneity)
answers it from `data/`; this script adds the runs that are not (yet) published there: the
width runs of a part under `data/partial/*/`, and reruns of published jobs under `--results`
(e.g. seeds 20-22 of Taxi ODQN's final block 1, `results/gap/odqn_block1_seeds20-22.csv.gz`).

    python benchmarks/taxi_gap.py [--data data] [--results results] [--resamples 100000]

Prints the homogeneity table (obe.analysis.homogeneity: the same groups, reruns and tests as the
DAG's table, with these runs among them) and, per table read, the machine `data/machines.json`
(or the part's) records for it.
"""
from __future__ import annotations

import argparse
import gzip
import io
from pathlib import Path

import pandas as pd

from obe.analysis.homogeneity import homogeneity_markdown, homogeneity_table, seed_groups
from obe.results.published import PACKED_SUFFIX, _read_published, read_machines


def _table(raw: bytes) -> pd.DataFrame:
    return pd.read_csv(io.BytesIO(gzip.decompress(raw)))


def _name(rel: Path) -> str:
    return str(rel)[: -len(PACKED_SUFFIX)] if str(rel).endswith(PACKED_SUFFIX) else str(rel)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="data")
    ap.add_argument("--results", default="results")
    ap.add_argument("--env", default="taxi")
    ap.add_argument("--resamples", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--alpha", type=float, default=0.05)
    args = ap.parse_args()
    data, res = Path(args.data), Path(args.results)
    finals, others, machines = {}, {}, {}
    roots = [data] + sorted(p for p in (data / "partial").glob("*") if p.is_dir())
    for root in roots:
        record = read_machines(root / "machines.json")
        files = (sorted(root.glob(f"runs/deep/{args.env}/*/block*{PACKED_SUFFIX}")),
                 sorted(root.glob(f"grid/{args.env}/*{PACKED_SUFFIX}"))
                 + (sorted(root.glob(f"runs/deep_readings/*/block*{PACKED_SUFFIX}"))
                    if args.env == "taxi" else [])
                 + sorted(root.glob(f"width/{args.env}/*{PACKED_SUFFIX}")))
        for into, paths in zip((finals, others), files):
            for p in paths:
                rel = p.relative_to(root)
                name = _name(rel) if root == data else f"{root.name}: {_name(rel)}"
                into[name] = _table(_read_published(p))
                m = record.get(str(rel))
                machines[name] = "not recorded" if not m else " ".join(
                    str(m[k]) for k in ("cpu", "host_cpu") if m.get(k))
    for p in sorted((res / "gap").glob("*.csv.gz")) if (res / "gap").exists() else []:
        others[f"here: {p.name}"] = _table(p.read_bytes())
        machines[f"here: {p.name}"] = "this machine"
    table = homogeneity_table({args.env: seed_groups(finals, others)}, args.resamples, args.seed)
    print(homogeneity_markdown(table, args.alpha))
    used = set(table.name) | set(table.of)
    for name in sorted(n for n in machines if n in used):
        print(f"- {name}: {machines[name]}")


if __name__ == "__main__":
    main()
