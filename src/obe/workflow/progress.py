"""Where a run stands: every running job's latest progress line, and what a planned run costs.

    python -m obe progress                       # running jobs of results/: log, latest bar
    python -m obe progress --results results/smoke
    python -m obe plan figures          # planned jobs and their estimated CPU time
    python -m obe plan figures --configfile config/smoke.yaml

Each job writes its progress (a tqdm bar with its rate and ETA) to its own log,
``<output_root>/logs/<rule>/<job>.log``; Snakemake's console shows only when jobs start and end.
A job counts as running while its log was written in the last ``--since`` seconds and its last
segment is a progress bar (the training jobs'; the other jobs take seconds and draw none).

``plan`` asks Snakemake for the jobs a command would run (``snakemake -n <targets> --quiet
rules`` with the arguments given; ``--quiet`` last, or it takes the targets for its choices)
and prices each rule at the mean CPU and wall time of its committed benchmark files
(``data/benchmarks/``, the published run at paper scale; rules without any are counted as
seconds). It is an estimate for the paper config: a smoke run costs far less.
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from obe.errors import InputError

ROOT = Path(__file__).resolve().parents[3]


def latest_line(path: Path, tail: int = 4096) -> str:
    """The last progress segment of a log: tqdm redraws its bar with carriage returns."""
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        size = fh.tell()
        fh.seek(max(0, size - tail))
        text = fh.read().decode("utf-8", errors="replace")
    parts = [p.strip() for p in re.split(r"[\r\n]", text) if p.strip()]
    return parts[-1] if parts else ""


def running(results: Path, since: float, now: float | None = None) -> list[tuple[str, str]]:
    """(log, latest bar) of every job whose log was written in the last ``since`` seconds and
    ends with a tqdm bar (``... 45%|#### | 900/2000 [00:10<00:12, 88.1it/s]``), oldest first."""
    now = time.time() if now is None else now
    logs = sorted((p for p in (results / "logs").rglob("*.log")
                   if now - p.stat().st_mtime <= since), key=lambda p: p.stat().st_mtime)
    out = []
    for log in logs:
        line = latest_line(log)
        if "%|" in line:
            out.append((str(log.relative_to(results)), line[:200]))
    return out


#: A dry run of the whole paper DAG takes ~5 s; ten minutes means it hangs.
PLAN_TIMEOUT = 600


def planned_jobs(args: list[str]) -> dict[str, int]:
    """{rule: count} of the jobs ``snakemake -n <args>`` would run."""
    try:
        proc = subprocess.run([sys.executable, "-m", "snakemake", "-n", *args, "--quiet",
                               "rules"], cwd=ROOT, capture_output=True, text=True,
                              timeout=PLAN_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise InputError(f"plan: `snakemake -n {' '.join(args)}` gave no plan within "
                         f"{PLAN_TIMEOUT} s") from None
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-1:] or ["no output"]
        raise InputError(f"plan: `snakemake -n {' '.join(args)}` failed: {tail[0]}")
    counts, table = {}, False
    for line in proc.stdout.splitlines():
        cells = line.split()
        if cells[:2] == ["job", "count"]:
            table = True
        elif table and len(cells) == 2 and cells[1].isdigit() and cells[0] != "total":
            counts[cells[0]] = int(cells[1])
    return counts


def plan(args: list[str], cores: int = 2) -> str:
    from obe.workflow.resources import read_benchmark, rule_of

    bench = ROOT / "data" / "benchmarks"
    per_rule: dict[str, list[dict]] = {}
    for p in sorted(bench.rglob("*.tsv")):
        per_rule.setdefault(rule_of(p.relative_to(bench).as_posix()), []).append(
            read_benchmark(p))
    counts = planned_jobs(args)
    if not counts:
        return "nothing to be done"
    cpu = sum(n * sum(b["cpu_time"] for b in per_rule[r]) / len(per_rule[r])
              for r, n in counts.items() if r in per_rule)
    longest = max((max(b["cpu_time"] for b in per_rule[r]) for r in counts if r in per_rule),
                  default=0.0)
    wall = max(cpu / cores, longest)
    trained = sum(n for r, n in counts.items() if r in per_rule)
    return (f"{sum(counts.values())} jobs ({trained} training), ~{cpu:,.0f} CPU-s of training "
            f"at the paper-scale mean per rule (data/benchmarks/), about {wall / 3600:.1f} h "
            f"on {cores} cores at least; the other jobs take seconds each")
