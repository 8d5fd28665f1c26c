"""Every subprocess a test or the package starts and waits for has a time limit: a hung
Snakemake or training job fails its test with a TimeoutExpired naming the command, instead of
holding CI until its global limit."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WAITING = {"run", "check_output", "check_call", "call"}


def _calls_without_timeout(path: Path) -> list[int]:
    tree = ast.parse(path.read_text(), str(path))
    return [node.lineno for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr in WAITING and getattr(node.func.value, "id", None) == "subprocess"
            and not any(k.arg in ("timeout", None) for k in node.keywords)]  # None: **kwargs


@pytest.mark.parametrize("tree", ["tests", "src", "benchmarks"])
def test_every_waited_subprocess_has_a_timeout(tree):
    missing = [f"{p.relative_to(ROOT)}:{line}" for p in sorted((ROOT / tree).rglob("*.py"))
               for line in _calls_without_timeout(p)]
    assert not missing, "subprocess calls without timeout=: " + ", ".join(missing)


def test_the_scan_finds_a_call_without_timeout(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import subprocess\nsubprocess.run(['true'])\n"
                   "subprocess.run(['true'], timeout=5)\nsubprocess.run(['true'], **kw)\n")
    assert _calls_without_timeout(bad) == [2]
