#!/usr/bin/env python3
"""Check that `requires-python` admits exactly the CPython versions for which every pin has a wheel.

Reads every `name==version` pin of pyproject.toml's [project] dependencies and its `test` extra
and asks pip itself, through whatever index pip is configured to use (pip.conf, PIP_INDEX_URL,
PIP_EXTRA_INDEX_URL, PIP_FIND_LINKS: this script names none), which file it would install for
each pin on each CPython 3.10 ... 3.14 on linux x86_64 (manylinux up to glibc 2.28, the floor
torch's wheels need anyway; the default, non-free-threaded build):

    python -m pip install --dry-run --ignore-installed --no-deps --only-binary=:all:
        --python-version 3.X --implementation cp --abi cp3X --platform manylinux_2_28_x86_64 ...
        --report REPORT.json name==version ...

`--dry-run` installs nothing; pip reads each wheel's metadata from the index (PEP 658) rather
than downloading the wheel (torch: about 1 GB a wheel) where the index serves it, as the usual
public index does. pip applies its own rules: compatible tags (cpXY, abi3 with a lower minimum,
py3-none-any), the file's and the metadata's Requires-Python, yanked files for an exact pin,
and any constraint file its configuration names. One pip run asks for all pins of one Python at
once; when a pin has nothing there, pip names it, it is marked NO, and the rest are asked again
(one run more per NO; the Python versions are asked in parallel, --jobs). An sdist-only pin counts as not resolvable, except
the few named in PURE_SDIST: pure-Python projects that publish no wheel, which pip builds locally
into a py3-none-any wheel without a compiler; they are asked without --only-binary (shown as
"sdist"; tests/packaging/test_check_pins.py checks that the installed copy is such a wheel).

Prints a table and exits 1 unless the versions on which every pin installs are exactly the ones
`requires-python` admits, and 2, with one line, if pip cannot answer (no network, no index, an
error that is not "no such file"): each request has a timeout and three tries, and each pip run
a time limit, so a failure is reported, never waited out.

Usage: python .ci/check_pins.py [--pyproject pyproject.toml] [--glibc 2.28] [--timeout 30]
                                [--jobs 5]
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import tomllib
import urllib.parse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
MINORS = range(10, 15)  # CPython 3.10 ... 3.14
TRIES = 3  # per request: pip's --retries is TRIES - 1
#: The oldest pip that applies a wheel's Requires-Python to --python-version in a dry run
#: (tried: 24.0 installs a py3-none-any wheel on a Python its metadata excludes; 25.0, 25.3,
#: 26.0 and 26.3 do not). A fresh venv's pip may be older: `.ci/run` upgrades it first.
MIN_PIP = Version("25.0")
# Pins that publish only an sdist but are pure Python (no extension modules), so that pip builds
# them on any CPython without a compiler. Keep this list short and say why for each.
PURE_SDIST = {
    "rliable": "1.2.0 is published as an sdist only; pure Python (pip builds py3-none-any)",
}
PIN = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._\-]*)\s*==\s*([^\s;,]+)\s*$")
# What pip prints when it names a pin that has no file for the Python asked about: no file at
# all, files whose metadata's Requires-Python excludes it (one pin or several), or (where pip's
# configuration has a constraint file naming the pin) a "conflict" with that constraint.
_NAME = r"([A-Za-z0-9][A-Za-z0-9._\-]*)"
NOT_FOUND = (
    re.compile(r"No matching distribution found for " + _NAME),
    re.compile(r"Package '([^']+)' requires a different Python"),
    re.compile(r"\(required by " + _NAME),
)
CONFLICT = re.compile(r"Cannot install (.+?) because these package versions have conflicting")
# What pip prints when a request failed (an answer it could not get, not a "no").
NETWORK = re.compile(
    r"Retrying \(Retry\(|Could not fetch URL|connection error|NewConnectionError|"
    r"ConnectTimeout|ReadTimeout|timed out|SSLError|ProxyError|Max retries exceeded|"
    r"Temporary failure in name resolution|Name or service not known|Network is unreachable|"
    r"error responses", re.IGNORECASE)


class CannotAsk(OSError):
    """pip gave no answer to rely on (no network, no index, an unexpected error)."""


class NotFound(Exception):
    """pip answered that these pins have no installable file for the Python asked about."""

    def __init__(self, names):
        super().__init__(", ".join(sorted(names)))
        self.names = frozenset(names)


def read_pins(pyproject: Path, extras=("test",)) -> tuple[dict[str, str], str]:
    """{canonical name: pinned version} of [project] dependencies + `extras`, and requires-python."""
    project = tomllib.loads(pyproject.read_text())["project"]
    lines = list(project.get("dependencies", []))
    for extra in extras:
        lines += project.get("optional-dependencies", {}).get(extra, [])
    pins = {}
    for line in lines:
        m = PIN.match(line.split(";")[0])
        if m is None:
            raise SystemExit(f"check_pins: not an exact `name==version` pin: {line!r}")
        pins[canonicalize_name(m.group(1))] = m.group(2)
    return pins, project["requires-python"]


def linux_platforms(glibc_minor: int) -> list[str]:
    """Platform tags pip accepts on linux x86_64 with glibc 2.`glibc_minor`, most specific first."""
    legacy = {5: "manylinux1", 12: "manylinux2010", 17: "manylinux2014"}
    out = []
    for minor in range(glibc_minor, 4, -1):
        out.append(f"manylinux_2_{minor}_x86_64")
        if minor in legacy:
            out.append(f"{legacy[minor]}_x86_64")
    return out + ["linux_x86_64"]


def pip_args(pins: dict[str, str], minor: int, report: Path, *, sdist_ok: bool = False,
             glibc_minor: int = 28, timeout: float = 30.0, tries: int = TRIES) -> list[str]:
    """The `pip install --dry-run` arguments that ask which file each pin has on CPython 3.`minor`.

    Without `sdist_ok`, only wheels count (--only-binary=:all:); with it (PURE_SDIST pins) pip
    takes a wheel if there is one and else the sdist. No index option: pip's own configuration
    says where it looks.
    """
    args = ["install", "--dry-run", "--ignore-installed", "--no-deps", "--quiet", "--no-input",
            "--disable-pip-version-check", "--report", str(report),
            "--timeout", f"{timeout:g}", "--retries", str(max(tries - 1, 0)),
            "--python-version", f"3.{minor}", "--implementation", "cp", "--abi", f"cp3{minor}",
            # pip < 23.3 takes platform options only with --target (nothing is written there
            # under --dry-run): a fresh venv's pip, before any upgrade, is one of those
            "--target", str(report.parent / "target")]
    for platform in linux_platforms(glibc_minor):
        args += ["--platform", platform]
    if not sdist_ok:
        args.append("--only-binary=:all:")
    return args + [f"{name}=={version}" for name, version in pins.items()]


def one_line(text: str, limit: int = 300) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def files_of_report(report: dict) -> dict[str, str]:
    """{canonical name: file name} of what a pip `--report` would install."""
    out = {}
    for item in report.get("install", []):
        url = item["download_info"]["url"]
        name = urllib.parse.unquote(urllib.parse.urlsplit(url).path.rsplit("/", 1)[-1])
        out[canonicalize_name(item["metadata"]["name"])] = name
    return out


def interpret(returncode: int, report: dict | None, stderr: str, asked) -> dict[str, str]:
    """{name: file} for the pins `asked`, from one pip run; raises NotFound or CannotAsk.

    A failed run counts as an answer ("no file for these pins") only if pip named pins that were
    asked and no request of it failed; anything else is CannotAsk.
    """
    asked = {canonicalize_name(n) for n in asked}
    if returncode == 0:
        if report is None:
            raise CannotAsk("pip exited 0 but wrote no report")
        try:
            files = files_of_report(report)
        except (KeyError, TypeError, AttributeError) as err:
            raise CannotAsk(f"pip's report lacks {err}") from None
        if set(files) != asked:
            raise CannotAsk(f"pip's report names {sorted(files)}, not the pins asked, "
                            f"{sorted(asked)}")
        return files
    trouble = [line for line in stderr.splitlines() if NETWORK.search(line)]
    if trouble:
        raise CannotAsk(one_line(trouble[-1]))
    named = {canonicalize_name(m) for pattern in NOT_FOUND for m in pattern.findall(stderr)}
    for listed in CONFLICT.findall(stderr):  # "a==1", "a==1 and b==2", "a==1, b==2 and c==3"
        for part in re.split(r",\s*|\s+and\s+", listed):
            m = re.match(_NAME, part.strip())
            if m:
                named.add(canonicalize_name(m.group(1)))
    if named and named <= asked:
        raise NotFound(named)
    lines = [line for line in stderr.splitlines() if line.strip()]
    raise CannotAsk(f"pip exited {returncode}: " + one_line(lines[-1] if lines else "(no message)"))


def ask_pip(pins: dict[str, str], minor: int, *, sdist_ok: bool = False, glibc_minor: int = 28,
            timeout: float = 30.0, tries: int = TRIES, python: str = sys.executable,
            env=None) -> dict[str, str]:
    """Run pip once for `pins` on CPython 3.`minor`: {name: file}, or NotFound / CannotAsk."""
    with tempfile.TemporaryDirectory(prefix="check_pins-") as tmp:
        report = Path(tmp) / "report.json"
        cmd = [python, "-m", "pip"] + pip_args(pins, minor, report, sdist_ok=sdist_ok,
                                               glibc_minor=glibc_minor, timeout=timeout,
                                               tries=tries)
        # every request of one run may be retried and time out, but one run does not go on
        # for ever: pins x tries x timeout is the worst a slow index can make it take
        limit = 60 + 2 * len(pins) * tries * timeout
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=limit,
                                  stdin=subprocess.DEVNULL, env=env, cwd=tmp)
        except subprocess.TimeoutExpired:
            raise CannotAsk(f"pip gave no answer within {limit:g} s") from None
        except OSError as err:
            raise CannotAsk(f"cannot run pip: {err}") from None
        try:
            data = json.loads(report.read_text()) if report.exists() else None
        except ValueError as err:
            raise CannotAsk(f"pip's report is not JSON: {err}") from None
        return interpret(done.returncode, data, done.stderr, pins)


def resolve_minor(pins: dict[str, str], minor: int, ask, pure_sdist=PURE_SDIST):
    """{name: file or None} for every pin on CPython 3.`minor`, with `ask(pins, minor, sdist_ok)`.

    Asks for all wheel-only pins at once, then for the `pure_sdist` ones; each NotFound marks
    the pins it names None and asks again for the rest. CannotAsk goes through.
    """
    out = {}
    sdists = {canonicalize_name(n) for n in pure_sdist}
    for sdist_ok in (False, True):
        left = {n: v for n, v in pins.items() if (canonicalize_name(n) in sdists) == sdist_ok}
        while left:
            try:
                out.update(ask(left, minor, sdist_ok))  # keyed by canonical name
                break
            except NotFound as err:
                gone = [n for n in left if canonicalize_name(n) in err.names]
                if not gone:  # would ask the same again for ever
                    raise CannotAsk(f"pip named {sorted(err.names)}, not a pin asked") from err
                for name in gone:
                    out[canonicalize_name(name)] = None
                    del left[name]
    return {n: out[canonicalize_name(n)] for n in pins}


def resolve_table(pins: dict[str, str], ask, minors=MINORS, jobs: int = 1,
                  pure_sdist=PURE_SDIST):
    """{minor: {name: file or None}} for every pin and CPython 3.`minor` (minors in parallel)."""
    with ThreadPoolExecutor(max_workers=max(jobs, 1)) as pool:
        futures = {m: pool.submit(resolve_minor, pins, m, ask, pure_sdist) for m in minors}
        try:
            return {m: futures[m].result() for m in minors}
        except BaseException:
            for f in futures.values():
                f.cancel()
            raise


def admitted(requires_python: str, minors=MINORS) -> set[int]:
    spec = SpecifierSet(requires_python)
    return {m for m in minors if spec.contains(Version(f"3.{m}.0"), prereleases=True)}


def verdict(table, requires_python: str, minors=MINORS) -> tuple[set[int], set[int]]:
    """(minors where every pin has a wheel, minors that requires-python admits)."""
    ok = {m for m in minors if all(table[m].values())}
    return ok, admitted(requires_python, minors)


def suggest(ok: set[int]) -> str:
    if not ok:
        return "(none)"
    lo, hi = min(ok), max(ok)
    if set(range(lo, hi + 1)) != ok:
        return "(not one contiguous range: " + ", ".join(f"3.{m}" for m in sorted(ok)) + ")"
    return f">=3.{lo},<3.{hi + 1}"


def _cell(filename) -> str:
    if filename is None:
        return "   NO"
    return "  yes" if filename.endswith(".whl") else "sdist"


def render(table, pins: dict[str, str], ok: set[int], adm: set[int], minors=MINORS) -> str:
    width = max(len(f"{n}=={v}") for n, v in pins.items())
    head = f"{'pin':<{width}}  " + "  ".join(f"{f'3.{m}':>5}" for m in minors)
    rows = [head, "-" * len(head)]
    for n, v in pins.items():
        cells = (_cell(table[m][n]) for m in minors)
        rows.append(f"{f'{n}=={v}':<{width}}  " + "  ".join(cells))
    rows.append("-" * len(head))
    rows.append(f"{'all pins':<{width}}  " + "  ".join(
        f"{'yes' if m in ok else 'NO':>5}" for m in minors))
    rows.append(f"{'requires-python':<{width}}  " + "  ".join(
        f"{'admit' if m in adm else '-':>5}" for m in minors))
    return "\n".join(rows)


def pip_too_old(version: str | None = None) -> str:
    """Why this Python's pip cannot answer (empty when it can): older than :data:`MIN_PIP`."""
    if version is None:
        from importlib.metadata import version as installed

        version = installed("pip")
    if Version(version) >= MIN_PIP:
        return ""
    return (f"pip {version} is too old to apply Requires-Python to --python-version (needs "
            f">= {MIN_PIP}: python -m pip install --upgrade pip)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pyproject", type=Path, default=ROOT / "pyproject.toml")
    ap.add_argument("--glibc", default="2.28", help="glibc version assumed (manylinux tags)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per request of pip")
    ap.add_argument("--jobs", type=int, default=len(MINORS),
                    help="Python versions asked about at once (one pip run each)")
    args = ap.parse_args(argv)
    glibc_minor = int(args.glibc.split(".")[1])
    too_old = pip_too_old()
    if too_old:
        print(f"check_pins: FAILED: {too_old}", file=sys.stderr)
        return 2
    pins, requires_python = read_pins(args.pyproject)

    def ask(some, minor, sdist_ok):
        return ask_pip(some, minor, sdist_ok=sdist_ok, glibc_minor=glibc_minor,
                       timeout=args.timeout)

    try:
        table = resolve_table(pins, ask, jobs=args.jobs)
    except CannotAsk as err:
        print(f"check_pins: FAILED: pip cannot say which files the pins have ({one_line(str(err))}); "
              "this check needs the index pip is configured to use (pip.conf, PIP_INDEX_URL) "
              "to answer", file=sys.stderr)
        return 2
    ok, adm = verdict(table, requires_python)
    print(f"What pip would install from its configured index for each pin on CPython, linux "
          f"x86_64 (manylinux, glibc {args.glibc}): yes = a wheel, sdist = pure-Python sdist "
          "(PURE_SDIST), NO = neither")
    print(render(table, pins, ok, adm))
    if ok != adm:
        print(f"check_pins: FAILED: requires-python = {requires_python!r} admits "
              f"{[f'3.{m}' for m in sorted(adm)]}, but every pin installs on "
              f"{[f'3.{m}' for m in sorted(ok)]}; set requires-python = {suggest(ok)!r}",
              file=sys.stderr)
        return 1
    print(f"check_pins: OK: requires-python = {requires_python!r} admits exactly the CPython "
          "versions on which every pin installs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
