"""Snakemake's own cost on a DAG of many short jobs: the published rebuild of every committed
table and Fig. 3 (``source=published``: ~260 restores from data/ and ~45 aggregations, the
largest check of the test suite) with Snakemake's default job-rate timespan and with the one
profiles/default sets.

    python benchmarks/scheduler_overhead.py                  # both settings, one run each
    python benchmarks/scheduler_overhead.py --only profile   # the profile's setting only

One JSON line per run: the setting, the wall time, the CPU seconds of Snakemake's own process
(sampled every second while it runs: its last value) and of everything together (the jobs too;
from the process's rusage), and whether every rebuilt file equals the committed one. Each run
builds a fresh tree under a temporary folder. Run it on an otherwise idle machine: the wall
time counts whatever else runs."""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "figures"
#: Snakemake 9's default ``--max-jobs-per-timespan``; the profile's is in profiles/default.
SETTINGS = {"default": "100/1s", "profile": None}


def _cpu_of(pid: int) -> float | None:
    """User + system CPU seconds of one process (Linux /proc), None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(setting: str) -> dict:
    names = sorted(p.name for p in FIGURES.iterdir() if p.suffix in (".md", ".csv"))
    names.append("fig3.png")
    with tempfile.TemporaryDirectory(prefix="obe_sched_") as tmp:
        out = Path(tmp)
        args = [sys.executable, "-m", "snakemake", "--cores", "2", "--quiet", "all"]
        if SETTINGS[setting]:
            args += ["--max-jobs-per-timespan", SETTINGS[setting]]
        args += ["--config", f"output_root={out}", f"figures_dir={out}/figures",
                 f"report_dir={out}/paper", "source=published", "--",
                 *[str(out / "figures" / n) for n in names]]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        own: list[float] = []

        def sample():
            while proc.poll() is None:
                c = _cpu_of(proc.pid)
                if c is not None:
                    own.append(c)
                time.sleep(1.0)

        t = threading.Thread(target=sample, daemon=True)
        t.start()
        _, err = proc.communicate()
        wall = time.perf_counter() - start
        t.join()
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            raise SystemExit(f"snakemake failed ({setting}):\n{err[-3000:]}")
        same = all((out / "figures" / n).read_bytes() == (FIGURES / n).read_bytes()
                   for n in names)
    total = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"setting": setting, "max_jobs_per_timespan": SETTINGS[setting] or "profiles/default",
            "files": len(names), "wall_s": round(wall, 1),
            "snakemake_process_cpu_s": round(own[-1], 1) if own else None,
            "all_cpu_s": round(total, 1), "byte_identical": same}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=sorted(SETTINGS), help="one setting (default: both)")
    a = ap.parse_args()
    for setting in [a.only] if a.only else list(SETTINGS):
        print(json.dumps(run(setting)), flush=True)


if __name__ == "__main__":
    main()
