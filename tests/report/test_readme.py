"""The README's first screen tells a first-time reader what they get and how long each way to run
takes, and its cost numbers are the report's (one source: the resources table that
`obe.report` generates from the jobs' benchmark files)."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
FIRST_SCREEN = "\n".join(README.splitlines()[:45])


def _resources_row(claims: str) -> dict[str, float]:
    """The row of paper/report.md's *Claims, commands and resources* table whose first cell
    starts with ``claims``: CPU s (sum) and the wall time on 2 idle cores (s)."""
    text = (ROOT / "paper" / "report.md").read_text()
    table = text[text.index("## Claims, commands and resources"):]
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0].startswith(claims):
            return {"cpu": float(cells[3]), "wall": float(cells[5])}
    raise AssertionError(f"no row {claims!r} in the report's resources table")


def test_first_screen_says_what_you_get_and_how_to_run():
    for needle in ("## What you get", "![Fig. 3](figures/fig3.png)", "## Three ways to run",
                   "## Install", "pip install -e .",
                   "snakemake --cores 2 figures/fig3_returns_acrobot.pdf --config source=published",
                   "snakemake --cores 2 figures --configfile config/smoke.yaml",
                   "| `snakemake --cores 2 figures` |"):
        assert needle in FIRST_SCREEN, needle
    verdicts = FIRST_SCREEN[FIRST_SCREEN.index("## What you get"):FIRST_SCREEN.index("![Fig. 3]")]
    assert len([ln for ln in verdicts.splitlines() if ln.strip()]) <= 11  # heading + <= 10
    assert "not reproduced" in verdicts


def test_cost_numbers_are_the_reports():
    """The whole DAG's and the deep half's CPU time and wall-time bound, wherever the README
    gives them, are the report's resources table's (no stale 45 min, ~44,000 or 43,116)."""
    everything, deep = _resources_row("**everything**"), _resources_row("Deep claims")
    assert f"| >= {everything['wall'] / 3600:.1f} h |" in FIRST_SCREEN
    assert f"{everything['cpu']:,.0f} CPU-s" in FIRST_SCREEN
    assert f"{deep['cpu']:,.0f}" in FIRST_SCREEN
    assert f"{deep['cpu']:,.0f} CPU-s (>= {deep['wall'] / 3600:.1f} h" in README
    for stale in ("45 min", "~44,000", "43,116"):
        assert stale not in README, stale
    hours = set(re.findall(r">= (\d+\.\d) h", README))
    assert hours <= {f"{everything['wall'] / 3600:.1f}", f"{deep['wall'] / 3600:.1f}"}, hours
