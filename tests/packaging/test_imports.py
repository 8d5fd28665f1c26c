"""The import graph of src/obe: no circle, and every import points down the layers of
pyproject.toml's import-linter contracts (README "Design": cli -> workflow -> theory | training
| analysis -> plots | report -> results -> algorithms -> environments -> maths -> names/errors),
with the nevers of the design (maths knows no learner; analysis, plots and the report never
reach training or the learners; results never reach the learners; nothing imports the cli)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[2]
LINT = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))


def _lint(src: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(src))
    return subprocess.run([LINT, "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


def _circles(package: str, src: Path) -> list[list[str]]:
    """The strongly connected groups (size > 1) of the package's module import graph."""
    # grimp finds the package through the import system: set aside an already imported copy
    # (the suite's), else it would draw that one instead of the one under ``src``
    saved = {k: sys.modules.pop(k) for k in list(sys.modules)
             if k == package or k.startswith(package + ".")}
    sys.path.insert(0, str(src))
    try:
        graph = grimp.build_graph(package, cache_dir=None)
    finally:
        sys.path.remove(str(src))
        sys.modules.update(saved)
    adj = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in graph.modules}
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in adj[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for m in sorted(adj):
        if m not in index:
            visit(m)
    return out


def test_the_contracts_hold():
    res = _lint(ROOT / "src")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "5 kept, 0 broken" in res.stdout, res.stdout


def test_no_import_circle():
    assert _circles("obe", ROOT / "src") == []


@pytest.fixture
def broken_copy(tmp_path):
    """A copy of src/obe to which a test adds one wrong import."""
    shutil.copytree(ROOT / "src" / "obe", tmp_path / "obe",
                    ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


@pytest.mark.parametrize("module, line, contract", [
    # an upward import: the results stage reaching the workflow glue
    ("results/table.py", "from obe.workflow import config", "every import points down"),
    # analysis reaching training (also upward: a sibling of the same layer)
    ("analysis/aggregate.py", "import obe.training.tabular", "never reach training"),
    # the maths importing a learner
    ("operators.py", "import obe.algorithms.tabular", "Maths knows no learner"),
])
def test_a_wrong_import_breaks_a_contract(broken_copy, module, line, contract):
    path = broken_copy / "obe" / module
    path.write_text(path.read_text() + f"\n{line}  # noqa: E402\n")
    res = _lint(broken_copy)
    assert res.returncode != 0, res.stdout
    assert "BROKEN" in res.stdout and contract in res.stdout, res.stdout


def test_a_wrong_import_makes_a_circle(broken_copy):
    path = broken_copy / "obe" / "errors.py"
    path.write_text(path.read_text() + "\nfrom obe.results import table  # noqa: E402\n")
    # table -> files -> errors -> table (obe.results.files holds the writes table re-exports)
    assert any({"obe.errors", "obe.results.table"} <= set(c) for c in _circles("obe", broken_copy))


#: What a ``snakemake`` start imports (the Snakefile's and the rule files' imports) and what it
#: runs at parse time (the config check): issue 21, suite time. torch (~1 s) and numba belong to
#: the jobs, not to the DAG.
WORKFLOW_IMPORTS = """
import sys
import obe.workflow.config, obe.workflow.dag, obe.workflow.parts, obe.workflow.specs
import obe.results.published
obe.workflow.config.load_config("config/config.yaml")
print(sorted(m for m in ("torch", "numba") if m in sys.modules))
"""


def test_the_workflow_imports_neither_torch_nor_numba():
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    res = subprocess.run([sys.executable, "-c", WORKFLOW_IMPORTS], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[-2] == "[]", res.stdout


@pytest.mark.parametrize("package", ["obe.algorithms.deep", "obe.algorithms.tabular"])
def test_a_lazy_package_reexports_every_name(package):
    """The two learner packages load their submodules on first access (PEP 562): every name of
    ``__all__`` still resolves (``from ... import *`` too), and an unknown one is an error."""
    import importlib

    pkg = importlib.import_module(package)
    star = {}
    exec(f"from {package} import *", star)
    for name in pkg.__all__:
        assert star[name] is getattr(pkg, name), name
    assert set(pkg.__all__) <= set(dir(pkg))
    with pytest.raises(AttributeError, match="no attribute"):
        getattr(pkg, "no_such_name")
