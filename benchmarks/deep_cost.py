"""What the deep half cost, from the jobs' own benchmark files (Snakemake's ``cpu_time``), by
group: the grid per env, the finals per (env, algo), the readings; with the machines each group
ran on (``machines.json`` of the data root, where there is one).

    python benchmarks/deep_cost.py                     # the published runs (data/)
    python benchmarks/deep_cost.py --root results      # a run's own files

One JSON line per group, then the total. The CPU seconds are the machines' as they ran: jobs of
one group may have run on different CPUs, beside other jobs, and a job resumed from a checkpoint
counts only the part after its last start (its benchmark file is the last run's)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

RULES = ("train_deep_grid", "train_deep", "train_deep_reading")  # the deep training rules


def group_of(rule: str, stem: str) -> str:
    """The group of one benchmark file: ``grid <env>``, ``finals <env> <algo>``, ``readings``."""
    parts = stem.split("_")
    if rule == "train_deep_grid":
        return f"grid {parts[0]}"
    if rule == "train_deep":
        return f"finals {parts[0]} {parts[1]}"
    return "readings"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default="data", help="data root with benchmarks/ (default: data)")
    args = ap.parse_args()
    root = Path(args.root)
    machines_file = root / "machines.json"
    machines = json.loads(machines_file.read_text()) if machines_file.exists() else {}
    groups: dict[str, dict] = {}
    for rule in RULES:
        for f in sorted((root / "benchmarks" / rule).glob("*.tsv")):
            cpu = float(pd.read_csv(f, sep="\t").cpu_time.iloc[-1])
            g = groups.setdefault(group_of(rule, f.stem), {"jobs": 0, "cpu_s": 0.0, "job_cpu_s": [],
                                                           "machines": set()})
            g["jobs"] += 1
            g["cpu_s"] += cpu
            g["job_cpu_s"].append(cpu)
            m = machines.get(f.relative_to(root).as_posix())
            if m:
                g["machines"].add(m["cpu"])
    if not groups:
        raise SystemExit(f"no deep benchmark files under {root / 'benchmarks'}")
    for name, g in groups.items():
        print(json.dumps({"group": name, "jobs": g["jobs"], "cpu_s": round(g["cpu_s"]),
                          "job_cpu_s": [round(min(g["job_cpu_s"])), round(max(g["job_cpu_s"]))],
                          "machines": sorted(g["machines"])}))
    print(json.dumps({"group": "total", "jobs": sum(g["jobs"] for g in groups.values()),
                      "cpu_s": round(sum(g["cpu_s"] for g in groups.values()))}))


if __name__ == "__main__":
    main()
