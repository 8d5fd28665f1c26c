"""Size limits of src/obe (issue 20): a function over ``MAX_FUNCTION_LINES`` or a module over
``MAX_MODULE_LINES`` is a concept that wants splitting. The test names every offender, so a new
one is seen where it is written, not in a review months later."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2] / "src" / "obe"
#: Issue 20's guide: a function a reader takes in at once (decorators and docstring included).
MAX_FUNCTION_LINES = 80
#: Every module of the package was under this at the restructure (largest: networks.py, 436).
MAX_MODULE_LINES = 500


def _long_functions(tree: ast.AST, limit: int) -> list[tuple[str, int]]:
    return [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            and n.end_lineno - n.lineno + 1 > limit]


def test_no_function_over_the_limit():
    found = []
    for f in sorted(ROOT.rglob("*.py")):
        found += [f"{f.relative_to(ROOT)}::{name} ({n} lines)"
                  for name, n in _long_functions(ast.parse(f.read_text()), MAX_FUNCTION_LINES)]
    assert not found, f"functions over {MAX_FUNCTION_LINES} lines: {found}"


def test_no_module_over_the_limit():
    found = [f"{f.relative_to(ROOT)} ({n} lines)" for f in sorted(ROOT.rglob("*.py"))
             if (n := len(f.read_text().splitlines())) > MAX_MODULE_LINES]
    assert not found, f"modules over {MAX_MODULE_LINES} lines: {found}"


def test_the_scan_sees_a_long_function():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    tree = ast.parse(f"def short():\n    return 1\n\ndef long():\n{body}\n")
    assert _long_functions(tree, MAX_FUNCTION_LINES) == [("long", MAX_FUNCTION_LINES + 1)]
