"""Cluster resources from measurements: the SLURM profile's per-rule ``runtime`` and ``mem_mb`` for
every rule with committed benchmark files (``data/benchmarks/``, Snakemake ``benchmark:`` TSVs of
the published run), at MARGIN times the largest measured wall time (``s``) and peak resident
memory (``max_rss``, MB) of that rule, rounded up.

    python -m obe slurm-resources            # print the block and the table, change nothing
    python -m obe slurm-resources --write    # rewrite them in profiles/slurm and docs/cluster.md

The generated block sits between the ``BEGIN measured`` and ``END measured`` lines of
``profiles/slurm/config.yaml`` (under ``set-resources:``) and the table between the same
markers in ``docs/cluster.md``; tests/workflow/test_slurm_profile.py checks that both are what this module
makes of the committed files and that no committed benchmark exceeds its rule's limit / MARGIN.
Rules without committed benchmarks (aggregation, figures, tables: seconds) keep hand-set entries.
"""
from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from obe.errors import InputError

#: Limit / largest measurement, for both runtime and memory. The measurements are wall times on
#: the 2-core development machine with two jobs (and other work) sharing it, so a node's own core
#: is usually faster; the margin absorbs a slower node or file system, not a larger config (a
#: larger budget, block or seed count needs new measurements: runtime grows linearly with steps
#: and block size).
MARGIN = 1.5
RUNTIME_STEP_MIN = 10   # runtime rounded up to whole 10 minutes (the scheduler's granularity)
RUNTIME_FLOOR_MIN = 10
MEM_STEP_MB = 100
MEM_FLOOR_MB = 1000     # interpreter + numba/torch/pandas imports, whatever the job

ROOT = Path(__file__).resolve().parents[3]
BEGIN, END = "BEGIN measured", "END measured"


def rule_of(rel: str) -> str:
    """The rule whose ``benchmark:`` file ``rel`` (a path under data/benchmarks/) is."""
    parts = Path(rel).parts
    if parts[0] == "theory":
        return "theory_trace" if parts[-1].startswith("trace_") else "theory_taylor_data"
    return parts[0]


@dataclass
class Measured:
    rule: str
    files: int
    max_s: float
    max_rss_mb: float
    max_cpu_s: float
    slowest: str

    @property
    def runtime(self) -> int:
        """Minutes: MARGIN x the slowest job's wall time, rounded up."""
        need = MARGIN * self.max_s / 60
        return max(RUNTIME_FLOOR_MIN, RUNTIME_STEP_MIN * math.ceil(need / RUNTIME_STEP_MIN))

    @property
    def mem_mb(self) -> int:
        need = MARGIN * self.max_rss_mb
        return max(MEM_FLOOR_MB, MEM_STEP_MB * math.ceil(need / MEM_STEP_MB))


def read_benchmark(path: Path) -> dict[str, float]:
    with open(path, newline="") as fh:
        row = next(csv.DictReader(fh, delimiter="\t"))
    return {k: float(row[k]) for k in ("s", "max_rss", "cpu_time")}


def measure(bench_dir: Path = ROOT / "data" / "benchmarks") -> dict[str, Measured]:
    """Per rule: the largest wall time, peak RSS and CPU time over its committed files: those
    under ``bench_dir`` and, for a job not there, a part's under ``<bench_dir>/../partial/*/
    benchmarks/`` (a rule whose jobs are published by parts, e.g. the width runs, is measured on
    every job done so far, not only on those folded into data/)."""
    rows: dict[str, list[tuple[str, dict]]] = {}
    seen = set()
    parts = sorted(bench_dir.parent.glob("partial/*/benchmarks"))
    for root in [bench_dir, *parts]:
        for path in sorted(root.rglob("*.tsv")):
            rel = path.relative_to(root).as_posix()
            if rel in seen:
                continue
            seen.add(rel)
            rows.setdefault(rule_of(rel), []).append((rel, read_benchmark(path)))
    out = {}
    for rule, items in sorted(rows.items()):
        slowest = max(items, key=lambda it: it[1]["s"])
        out[rule] = Measured(rule, len(items), max(b["s"] for _, b in items),
                             max(b["max_rss"] for _, b in items),
                             max(b["cpu_time"] for _, b in items), slowest[0])
    return out


def profile_block(measured: dict[str, Measured]) -> list[str]:
    """The set-resources entries (indented two spaces, as under ``set-resources:``)."""
    lines = [f"  # {BEGIN}: by `python -m obe slurm-resources --write` from data/benchmarks/ "
             "(and data/partial/*/benchmarks/)",
             f"  # ({MARGIN}x the largest wall time and peak RSS of the rule's committed jobs, "
             f"rounded up to {RUNTIME_STEP_MIN} min",
             f"  # and {MEM_STEP_MB} MB, at least {RUNTIME_FLOOR_MIN} min and {MEM_FLOOR_MB} MB); "
             "regenerate it, do not edit it."]
    for m in measured.values():
        lines += [f"  {m.rule}:  # {m.files} job(s): <= {m.max_s:.0f} s wall, "
                  f"<= {m.max_rss_mb:.0f} MB (slowest: {Path(m.slowest).name})",
                  f"    mem_mb: {m.mem_mb}", f"    runtime: {m.runtime}", "    cpus_per_task: 1"]
    lines.append(f"  # {END}")
    return lines


def doc_table(measured: dict[str, Measured]) -> list[str]:
    lines = [f"<!-- {BEGIN}: `python -m obe slurm-resources --write` (from data/benchmarks/ "
             "and data/partial/*/benchmarks/) -->",
             "", "| rule | jobs | largest wall time | largest CPU time | largest peak RSS "
             f"| `runtime` ({MARGIN}x, min) | `mem_mb` ({MARGIN}x) |", "|---|---|---|---|---|---|---|"]
    for m in measured.values():
        lines.append(f"| `{m.rule}` | {m.files} | {m.max_s:,.0f} s ({m.max_s / 60:.1f} min) | "
                     f"{m.max_cpu_s:,.0f} s | {m.max_rss_mb:.0f} MB | {m.runtime} | {m.mem_mb} |")
    lines += ["", f"<!-- {END} -->"]
    return lines


def splice(text: str, block: list[str], path: Path) -> str:
    """``text`` with the lines from the BEGIN to the END marker line replaced by ``block``."""
    lines = text.splitlines()
    starts = [i for i, ln in enumerate(lines) if BEGIN in ln]
    ends = [i for i, ln in enumerate(lines) if END in ln]
    if len(starts) != 1 or len(ends) != 1 or ends[0] < starts[0]:
        raise InputError(f"{path}: needs one '{BEGIN}' line and one '{END}' line after it")
    return "\n".join(lines[:starts[0]] + block + lines[ends[0] + 1:]) + "\n"
