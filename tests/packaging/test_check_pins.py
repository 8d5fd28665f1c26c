"""The logic of .ci/check_pins.py (which CI runs against pip's configured index), offline.

The parsing of pip's answers and the table logic run on hand-built pip outputs; the pip command
the script builds runs for real on hand-built wheels in a local folder (pip with no config file
and no index: nothing leaves this machine).
"""
import base64
import hashlib
import importlib.metadata
import importlib.util
import os
import re
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml
from packaging.specifiers import SpecifierSet

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_pins", ROOT / ".ci" / "check_pins.py")
cp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cp)


# --- pip for real, on hand-built wheels ---------------------------------------------------------

def _wheel(folder: Path, filename: str, requires_python: str | None = None) -> None:
    """A minimal, valid wheel `filename` (metadata only) in `folder`."""
    name, version = filename.split("-")[:2]
    info = f"{name}-{version}.dist-info"
    meta = f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n"
    if requires_python:
        meta += f"Requires-Python: {requires_python}\n"
    files = {f"{info}/METADATA": meta,
             f"{info}/WHEEL": "Wheel-Version: 1.0\nGenerator: test\nRoot-Is-Purelib: true\n"
                              f"Tag: {'-'.join(filename[:-4].split('-')[-3:])}\n"}
    record = ""
    for path, text in files.items():
        digest = base64.urlsafe_b64encode(hashlib.sha256(text.encode()).digest()).rstrip(b"=")
        record += f"{path},sha256={digest.decode()},{len(text.encode())}\n"
    files[f"{info}/RECORD"] = record + f"{info}/RECORD,,\n"
    with zipfile.ZipFile(folder / filename, "w") as z:
        for path, text in files.items():
            z.writestr(path, text)


WHEELS = {
    "a": ["a-1.0-cp312-cp312-manylinux_2_17_x86_64.manylinux2014_x86_64.whl"],
    "b": ["b-1.0-cp312-abi3-manylinux_2_28_x86_64.whl"],
    "c": [("c-1.0-py3-none-any.whl", ">=3.11,<3.14")],
    "d": ["d-1.0-cp313-cp313-macosx_14_0_arm64.whl",
          "d-1.0-cp313-cp313-win_amd64.whl",
          "d-1.0-cp313-cp313-manylinux_2_28_aarch64.whl",
          "d-1.0-cp313-cp313-musllinux_1_2_x86_64.whl",
          "d-1.0-cp313-cp313t-manylinux_2_28_x86_64.whl",  # free-threaded build
          "d-1.1-cp313-cp313-manylinux_2_28_x86_64.whl",  # another version
          "d-1.0-cp313-cp313-manylinux_2_34_x86_64.whl"],  # newer glibc than assumed
    "py-yaml": ["Py_Yaml-6.0.4-cp311-cp311-manylinux_2_17_x86_64.manylinux2014_x86_64.whl"],
}


@pytest.fixture(scope="module")
def local_index(tmp_path_factory):
    """pip's environment for a folder of hand-built wheels: no config file, no index."""
    folder = tmp_path_factory.mktemp("wheels")
    for files in WHEELS.values():
        for f in files:
            _wheel(folder, *(f if isinstance(f, tuple) else (f,)))
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_NO_INDEX="1", PIP_FIND_LINKS=str(folder),
               PIP_NO_CACHE_DIR="1")
    return env


def _pip_table(env, pins, minors, **kw):
    ask = lambda some, minor, sdist_ok: cp.ask_pip(some, minor, sdist_ok=sdist_ok, env=env,
                                                   timeout=5, **kw)
    return cp.resolve_table(pins, ask, minors=minors, jobs=len(minors), pure_sdist={})


OLD_PIP = pytest.mark.skipif(bool(cp.pip_too_old()), reason=cp.pip_too_old()
                             or "pip new enough")


def test_pip_too_old_is_named():
    assert "pip 24.0 is too old" in cp.pip_too_old("24.0") and "--upgrade pip" in cp.pip_too_old("24.0")
    assert cp.pip_too_old("25.0") == "" and cp.pip_too_old("26.3.1") == ""


@OLD_PIP
def test_pip_applies_tags_and_requires_python(local_index):
    """cpXY only on its own version, abi3 from its minimum on, py3-none-any within its
    Requires-Python; other platforms, builds, versions and newer glibc do not count."""
    pins = {"a": "1.0", "b": "1.0", "c": "1.0", "d": "1.0"}
    table = _pip_table(local_index, pins, minors=(11, 12, 13, 14))
    have = {n: [m for m in table if table[m][n]] for n in pins}
    assert have == {"a": [12], "b": [12, 13, 14], "c": [11, 12, 13], "d": []}
    assert table[12]["a"] == WHEELS["a"][0]


@OLD_PIP
def test_pip_glibc_and_name_normalisation(local_index):
    table = _pip_table(local_index, {"d": "1.0", "Py.YAML": "6.0.4.0"}, minors=(13,),
                       glibc_minor=34)
    assert table[13]["d"] == "d-1.0-cp313-cp313-manylinux_2_34_x86_64.whl"
    assert table[13]["Py.YAML"] is None  # cp311 only
    table = _pip_table(local_index, {"Py.YAML": "6.0.4.0"}, minors=(11,))
    assert table[11]["Py.YAML"] == WHEELS["py-yaml"][0]


@OLD_PIP
def test_unreachable_index_is_one_line_and_exit_2(monkeypatch, capsys):
    """Nothing listens on 127.0.0.1:9: pip cannot answer, the script says so in one line."""
    for k in [k for k in os.environ if k.startswith("PIP_")]:
        monkeypatch.delenv(k)
    monkeypatch.setenv("PIP_CONFIG_FILE", os.devnull)
    monkeypatch.setenv("PIP_INDEX_URL", "http://127.0.0.1:9/")  # nothing listens there
    monkeypatch.setenv("PIP_NO_CACHE_DIR", "1")
    assert cp.main(["--timeout", "2", "--jobs", "1"]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert len(out.err.strip().splitlines()) == 1
    assert "pip cannot say" in out.err and "configured" in out.err


# --- pip's answers, hand-built -------------------------------------------------------------------

def _report(*items):
    return {"install": [{"download_info": {"url": f"https://index.invalid/files/{f}"},
                         "metadata": {"name": n}} for n, f in items]}


def test_report_gives_the_file_of_each_pin():
    report = _report(("torch", "torch-2.13.0%2Bcpu-cp311-cp311-manylinux_2_28_x86_64.whl"),
                     ("import_linter", "import_linter-2.17-py3-none-any.whl"))
    files = cp.interpret(0, report, "", ["torch", "import-linter"])
    assert files == {"torch": "torch-2.13.0+cpu-cp311-cp311-manylinux_2_28_x86_64.whl",
                     "import-linter": "import_linter-2.17-py3-none-any.whl"}
    with pytest.raises(cp.CannotAsk):  # a pin asked about is not in the report
        cp.interpret(0, report, "", ["torch", "import-linter", "numpy"])
    with pytest.raises(cp.CannotAsk):
        cp.interpret(0, None, "", ["torch"])


@pytest.mark.parametrize("stderr, named", [
    ("ERROR: Could not find a version that satisfies the requirement numpy==2.4.6 (from "
     "versions: 1.26.4, 2.2.6)\nERROR: No matching distribution found for numpy==2.4.6\n",
     {"numpy"}),
    ("ERROR: Package 'arch' requires a different Python: 3.14.0 not in '<3.14,>=3.10'\n",
     {"arch"}),
    ("ERROR: Packages require a different Python. 3.10.0 not in:\n'>=3.11' (required by "
     "scipy 1.17.1 (from x))\n'>=3.11' (required by Numpy 2.4.6 (from y))\n", {"scipy", "numpy"}),
    ("ERROR: Cannot install torch==2.13.0 because these package versions have conflicting "
     "dependencies.\nERROR: ResolutionImpossible: for help visit ...\n", {"torch"}),
    ("ERROR: Cannot install a==1, b==2 and c==3 because these package versions have "
     "conflicting dependencies.\n", {"a", "b", "c"}),
])
def test_pins_pip_names_are_not_found(stderr, named):
    with pytest.raises(cp.NotFound) as err:
        cp.interpret(1, None, "WARNING: Location 'file:///x/' is ignored\n" + stderr,
                     ["numpy", "scipy", "arch", "torch", "a", "b", "c"])
    assert err.value.names == named


@pytest.mark.parametrize("stderr", [
    "WARNING: Retrying (Retry(total=0, connect=None, read=None, redirect=None, status=None)) "
    "after connection broken by 'NewConnectionError(...)': /simple/numpy/\n"
    "ERROR: Could not find a version that satisfies the requirement numpy==2.4.6 (from versions: "
    "none)\nERROR: No matching distribution found for numpy==2.4.6\n",
    "ERROR: No matching distribution found for otherpkg==1.0\n",  # not a pin asked about
    "ERROR: Exception:\nTraceback (most recent call last):\n  ...\nOSError: disk full\n",
    "",
])
def test_anything_else_is_cannot_ask_in_one_line(stderr):
    with pytest.raises(cp.CannotAsk) as err:
        cp.interpret(1, None, stderr, ["numpy"])
    assert "\n" not in str(err.value)


def test_pip_args_ask_for_one_python_on_linux():
    args = cp.pip_args({"numpy": "2.4.6", "torch": "2.13.0"}, 12, Path("r.json"), timeout=7)
    assert args[:2] == ["install", "--dry-run"]
    for flag in ("--ignore-installed", "--no-deps", "--only-binary=:all:", "--no-input"):
        assert flag in args
    pairs = set(zip(args, args[1:]))
    assert {("--python-version", "3.12"), ("--implementation", "cp"), ("--abi", "cp312"),
            ("--report", "r.json"), ("--timeout", "7"), ("--retries", str(cp.TRIES - 1)),
            ("--platform", "manylinux_2_28_x86_64"), ("--platform", "manylinux2014_x86_64"),
            ("--platform", "linux_x86_64")} <= pairs
    assert ("--platform", "manylinux_2_29_x86_64") not in pairs
    assert args[-2:] == ["numpy==2.4.6", "torch==2.13.0"]
    assert not any("index" in a or "find-links" in a for a in args)  # pip's config decides
    assert "--only-binary=:all:" not in cp.pip_args({"rliable": "1.2.0"}, 12, Path("r"),
                                                    sdist_ok=True)


def test_linux_platforms():
    plats = cp.linux_platforms(28)
    assert plats[0] == "manylinux_2_28_x86_64" and plats[-1] == "linux_x86_64"
    assert {"manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"} <= set(plats)
    assert "manylinux_2_29_x86_64" not in plats


# --- the table ----------------------------------------------------------------------------------

def _fake_ask(have, calls=None):
    """ask() over `have` = {minor: {name: file}}, raising NotFound for the first pin missing,
    as pip does."""
    def ask(some, minor, sdist_ok):
        if calls is not None:
            calls.append((minor, tuple(some), sdist_ok))
        for name in some:
            f = have.get(minor, {}).get(name)
            if f is None or (f.endswith(".tar.gz") and not sdist_ok):
                raise cp.NotFound([name])
        return {n: have[minor][n] for n in some}
    return ask


def test_table_verdict_and_suggestion():
    w = lambda n, m: f"{n}-1.0-cp3{m}-cp3{m}-manylinux_2_17_x86_64.whl"
    have = {m: {"a": w("a", m), "b": w("b", m), "c": w("c", m), "d": w("d", m),
                "s": "s-1.0.tar.gz"} for m in cp.MINORS}
    del have[10]["a"], have[10]["b"], have[14]["d"]
    have[13]["s"] = "s-1.0-py3-none-any.whl"  # a wheel wins where there is one
    pins = {"a": "1.0", "b": "1.0", "c": "1.0", "d": "1.0", "s": "1.0"}
    calls = []
    table = cp.resolve_table(pins, _fake_ask(have, calls), pure_sdist={"s": "pure Python"})
    assert table[10] == {"a": None, "b": None, "c": w("c", 10), "d": w("d", 10),
                         "s": "s-1.0.tar.gz"}
    assert table[14]["d"] is None and table[13]["s"].endswith(".whl")
    # one run per Python and kind, and one more for each pin marked NO
    assert len(calls) == 2 * len(cp.MINORS) + 3
    assert all(sdist_ok == (names == ("s",)) for _, names, sdist_ok in calls)
    ok, adm = cp.verdict(table, ">=3.11,<3.14")
    assert ok == adm == {11, 12, 13}
    assert cp.suggest(ok) == ">=3.11,<3.14"
    ok, adm = cp.verdict(table, ">=3.11,<3.12")
    assert ok != adm
    text = cp.render(table, pins, ok, adm)
    assert "a==1.0" in text and "NO" in text and "sdist" in text
    assert cp.suggest(set()) == "(none)"
    assert cp.suggest({11, 13}).startswith("(not one contiguous range")
    # an sdist outside the exceptions does not count
    table = cp.resolve_table(pins, _fake_ask(have), pure_sdist={})
    assert table[12]["s"] is None and table[13]["s"].endswith(".whl")


def test_cannot_ask_goes_through_the_table():
    def ask(some, minor, sdist_ok):
        raise cp.CannotAsk("no network")
    with pytest.raises(cp.CannotAsk):
        cp.resolve_table({"a": "1.0"}, ask, jobs=3)


# --- the project's own pins ---------------------------------------------------------------------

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


def test_the_script_names_no_index():
    """pip's configuration says where to look: the script, .ci/run and this file name no host."""
    url = re.compile(r"[a-z][a-z0-9+.-]*:" + r"//([^/\s'\"]*)")
    for path in (ROOT / ".ci" / "check_pins.py", ROOT / ".ci" / "run", Path(__file__)):
        hosts = set(url.findall(path.read_text()))
        assert hosts <= {"index.invalid", "127.0.0.1:9", ""}, (path, hosts)
