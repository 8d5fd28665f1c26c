"""pyproject's pytest addopts keep the tests of one module on one pytest-xdist worker, so a
module-scoped fixture (the smoke tree, the published tree) is made once. Run on a probe suite
with the project's own addopts: under the ``loadgroup`` mode that this replaced, pytest 9.2
spread a group over both workers (pytest-xdist issue 1386) and two workers built one tree."""
import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = '''
import json, os, pytest

@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    with open({log!r}, "a") as f:
        f.write(json.dumps({{"setup": os.environ["PYTEST_XDIST_WORKER"]}}) + "\\n")
    return 1

@pytest.mark.parametrize("i", range(6))
def test_uses_tree(tree, i):
    with open({log!r}, "a") as f:
        f.write(json.dumps({{"test": os.environ["PYTEST_XDIST_WORKER"]}}) + "\\n")
'''


def test_a_module_and_its_fixture_stay_on_one_worker(tmp_path):
    addopts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"][
        "ini_options"]["addopts"]
    assert "-n" in addopts.split()  # the property matters only when the suite is distributed
    suite = tmp_path / "suite"
    suite.mkdir()
    logs = {}
    for name in ("a", "b"):
        logs[name] = tmp_path / f"{name}.jsonl"
        (suite / f"test_{name}.py").write_text(PROBE.format(log=str(logs[name])))
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-o", f"addopts={addopts}", "--rootdir", str(suite), str(suite)],
                          cwd=suite, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for name, log in logs.items():
        rows = [json.loads(line) for line in log.read_text().splitlines()]
        setups = [r["setup"] for r in rows if "setup" in r]
        workers = {r["test"] for r in rows if "test" in r}
        assert len(setups) == 1, (name, rows)  # the fixture made once
        assert workers == set(setups), (name, rows)  # every test on the worker that made it
