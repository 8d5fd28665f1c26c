"""The logic of .ci/check_pins.py (which CI runs against PyPI), on hand-built file lists: offline."""
import importlib.util
import importlib.metadata
import tomllib
from pathlib import Path

import pytest
import yaml
from packaging.specifiers import SpecifierSet

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_pins", ROOT / ".ci" / "check_pins.py")
cp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cp)


def _ok(files, minor, name="pkg", pin="1.0", **kw):
    return cp.installable([{"filename": f} if isinstance(f, str) else f for f in files],
                          name, pin, minor, **kw)


def test_cpython_wheel_only_for_its_own_version():
    files = ["pkg-1.0-cp312-cp312-manylinux_2_17_x86_64.manylinux2014_x86_64.whl"]
    assert [m for m in cp.MINORS if _ok(files, m)] == [12]


def test_abi3_wheel_covers_its_minimum_and_later():
    files = ["pkg-1.0-cp312-abi3-manylinux_2_28_x86_64.whl"]
    assert [m for m in cp.MINORS if _ok(files, m)] == [12, 13, 14]


def test_pure_python_wheel_respects_its_requires_python():
    assert [m for m in cp.MINORS if _ok(["pkg-1.0-py3-none-any.whl"], m)] == list(cp.MINORS)
    files = [{"filename": "pkg-1.0-py3-none-any.whl", "requires-python": ">=3.11,<3.14"}]
    assert [m for m in cp.MINORS if _ok(files, m)] == [11, 12, 13]


def test_other_platforms_builds_and_versions_do_not_count():
    files = [
        "pkg-1.0-cp313-cp313-macosx_14_0_arm64.whl",
        "pkg-1.0-cp313-cp313-win_amd64.whl",
        "pkg-1.0-cp313-cp313-manylinux_2_28_aarch64.whl",
        "pkg-1.0-cp313-cp313-musllinux_1_2_x86_64.whl",
        "pkg-1.0-cp313-cp313t-manylinux_2_28_x86_64.whl",  # free-threaded build
        "pkg-1.1-cp313-cp313-manylinux_2_28_x86_64.whl",  # another version
        "other-1.0-cp313-cp313-manylinux_2_28_x86_64.whl",  # another project
        "pkg-1.0-cp313-cp313-manylinux_2_34_x86_64.whl",  # newer glibc than assumed
    ]
    assert _ok(files, 13) is None
    assert _ok(files, 13, glibc_minor=34) == "pkg-1.0-cp313-cp313-manylinux_2_34_x86_64.whl"


def test_name_and_version_are_normalised():
    files = ["Py_Yaml-6.0.4-cp311-cp311-manylinux_2_17_x86_64.manylinux2014_x86_64.whl"]
    assert _ok(files, 11, name="Py.YAML", pin="6.0.4.0")


def test_sdist_only_counts_only_for_named_pure_python_projects():
    files = ["pkg-1.0.tar.gz", "pkg-1.0.tar.bz2", "pkg-1.0.win-amd64-py2.7.exe"]
    assert _ok(files, 12, pure_sdist={}) is None
    assert _ok(files, 12, pure_sdist={"pkg": "pure Python"}) == "pkg-1.0.tar.gz"
    # a wheel is preferred over the sdist
    files.append("pkg-1.0-py3-none-any.whl")
    assert _ok(files, 12, pure_sdist={"pkg": "pure Python"}) == "pkg-1.0-py3-none-any.whl"


def test_table_verdict_and_suggestion():
    lists = {
        "a": ["a-2.0-cp311-cp311-manylinux_2_17_x86_64.whl",
              "a-2.0-cp312-cp312-manylinux_2_17_x86_64.whl",
              "a-2.0-cp313-cp313-manylinux_2_17_x86_64.whl",
              "a-2.0-cp314-cp314-manylinux_2_17_x86_64.whl"],
        "b": [{"filename": "b-1.0-py3-none-any.whl", "requires-python": ">=3.11"}],
        "c": ["c-3.0-cp310-abi3-manylinux_2_28_x86_64.whl"],
        "d": ["d-1.0-cp310-cp310-manylinux_2_28_x86_64.whl",
              "d-1.0-cp311-cp311-manylinux_2_28_x86_64.whl",
              "d-1.0-cp312-cp312-manylinux_2_28_x86_64.whl",
              "d-1.0-cp313-cp313-manylinux_2_28_x86_64.whl"],
    }
    pins = {"a": "2.0", "b": "1.0", "c": "3.0", "d": "1.0"}
    files_of = lambda n: [{"filename": f} if isinstance(f, str) else f for f in lists[n]]
    table = cp.resolve_table(pins, files_of)
    ok, adm = cp.verdict(table, ">=3.11,<3.14")
    assert ok == adm == {11, 12, 13}
    assert cp.suggest(ok) == ">=3.11,<3.14"
    ok, adm = cp.verdict(table, ">=3.11,<3.12")
    assert ok != adm
    text = cp.render(table, pins, ok, adm)
    assert "d==1.0" in text and "NO" in text
    assert cp.suggest(set()) == "(none)"
    assert cp.suggest({11, 13}).startswith("(not one contiguous range")


def test_every_dependency_and_test_pin_is_exact():
    pins, requires_python = cp.read_pins(ROOT / "pyproject.toml")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert len(pins) == len(project["dependencies"]) + len(project["optional-dependencies"]["test"])
    assert pins["torch"] == "2.13.0"
    assert SpecifierSet(requires_python)


def test_python_of_the_committed_figures_is_admitted():
    """The conda env's Python (the one that made the figures) is one that requires-python admits."""
    _, requires_python = cp.read_pins(ROOT / "pyproject.toml")
    env = yaml.safe_load((ROOT / "envs" / "obe.yaml").read_text())
    python = next(d for d in env["dependencies"] if isinstance(d, str) and d.startswith("python="))
    minor = int(python.split("=")[1].split(".")[1])
    assert minor in cp.admitted(requires_python)


@pytest.mark.parametrize("name", sorted(cp.PURE_SDIST))
def test_sdist_exceptions_really_are_pure_python(name):
    """What pip built here from the sdist is a py3-none-any, purelib wheel (no extension module)."""
    dist = importlib.metadata.distribution(name)
    wheel = dist.read_text("WHEEL")
    assert "Tag: py3-none-any" in wheel and "Root-Is-Purelib: true" in wheel
    assert not any(str(f).endswith((".so", ".pyd")) for f in dist.files or [])


def test_unreachable_index_is_a_clear_failure(monkeypatch, capsys):
    monkeypatch.setattr(cp, "INDEX", "http://127.0.0.1:9/simple/")  # nothing listens there
    monkeypatch.setattr(cp.time, "sleep", lambda s: None)
    assert cp.main(["--timeout", "2"]) == 2
    assert "needs network access to pypi.org" in capsys.readouterr().err
