"""The conda env file for `--sdm conda` pins exactly what pyproject.toml pins."""
import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def _pins(lines):
    out = {}
    for line in lines:
        m = re.match(r"^([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
        if m:
            out[m.group(1).lower()] = m.group(2)
    return out


def test_conda_env_pins_match_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    want = _pins(project["dependencies"])
    env = yaml.safe_load((ROOT / "envs" / "obe.yaml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict) and "pip" in d)
    got = _pins(pip)
    assert got == want
    assert want["torch"] == "2.13.0"


def test_report_dependency_is_a_base_dependency():
    """`snakemake --report` (the README's, after the README's own `pip install -e .`) needs
    pygments, which snakemake does not require: it is a pinned base dependency, not a test one."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "pygments" in _pins(project["dependencies"])
