#!/usr/bin/env python3
"""Check that `requires-python` admits exactly the CPython versions for which every pin has a wheel.

Reads every `name==version` pin of pyproject.toml's [project] dependencies and its `test` extra,
asks PyPI's simple JSON API (PEP 691; the file list only, no downloads) which files each pinned
release has, and decides for each CPython 3.10 ... 3.14 whether every pin has a wheel that pip
would install there with `--only-binary=:all:` on linux x86_64 (manylinux up to glibc 2.28, the
floor torch's wheels need anyway): a cpXY wheel, an abi3 wheel with a lower minimum, or a
pure-Python (py3-none-any) wheel, whose own `requires-python` admits that version. An sdist-only
pin counts as not resolvable, except the few named in PURE_SDIST: pure-Python projects that
publish no wheel, which pip builds locally into a py3-none-any wheel without a compiler (shown as
"sdist"; tests/packaging/test_check_pins.py checks that the installed copy is such a wheel). Prints a
table and exits 1 unless the versions on which every pin installs are exactly the ones
`requires-python` admits, 2 if PyPI cannot be reached (each request has a timeout and three
tries; a failure is reported, never waited out).

Usage: python .ci/check_pins.py [--pyproject pyproject.toml] [--glibc 2.28] [--timeout 30]
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
import tomllib
import urllib.error
import urllib.request
from pathlib import Path

from packaging.specifiers import SpecifierSet
from packaging.tags import compatible_tags, cpython_tags
from packaging.utils import (InvalidSdistFilename, InvalidWheelFilename, canonicalize_name,
                             parse_sdist_filename, parse_wheel_filename)
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
INDEX = "https://pypi.org/simple/"
ACCEPT = "application/vnd.pypi.simple.v1+json"
MINORS = range(10, 15)  # CPython 3.10 ... 3.14
# Pins that publish only an sdist but are pure Python (no extension modules), so that pip builds
# them on any CPython without a compiler. Keep this list short and say why for each.
PURE_SDIST = {
    "rliable": "1.2.0 is on PyPI as an sdist only; pure Python (pip builds py3-none-any)",
}
PIN = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._\-]*)\s*==\s*([^\s;,]+)\s*$")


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


def supported_tags(minor: int, glibc_minor: int = 28) -> frozenset:
    """The tags CPython 3.`minor` (default, non-free-threaded build) on linux x86_64 installs."""
    version = (3, minor)
    platforms = linux_platforms(glibc_minor)
    tags = set(cpython_tags(version, abis=[f"cp3{minor}"], platforms=platforms))
    tags |= set(compatible_tags(version, interpreter=f"cp3{minor}", platforms=platforms))
    return frozenset(tags)


def installable(files: list[dict], name: str, pin: str, minor: int, glibc_minor: int = 28,
                pure_sdist=PURE_SDIST):
    """The file of `name==pin` that pip would take on CPython 3.`minor`, else None.

    `files` is a PEP 691 "files" list (dicts with "filename" and optionally "requires-python").
    A wheel wins; an sdist counts only for a project named in `pure_sdist`. Yanked files are kept:
    pip still selects a yanked file for an exact `==` pin (PEP 592).
    """
    want, name = Version(pin), canonicalize_name(name)
    tags = supported_tags(minor, glibc_minor)
    python = Version(f"3.{minor}.0")
    sdist = None
    for f in files:
        filename = f["filename"]
        rp = f.get("requires-python")
        if rp and not SpecifierSet(rp).contains(python, prereleases=True):
            continue
        if filename.endswith(".whl"):
            try:
                wname, wversion, _build, wtags = parse_wheel_filename(filename)
            except InvalidWheelFilename:
                continue
            if wname == name and wversion == want and wtags & tags:
                return filename
        elif name in pure_sdist and sdist is None:
            try:
                sname, sversion = parse_sdist_filename(filename)
            except InvalidSdistFilename:
                continue  # legacy formats (.tar.bz2, .exe, .egg): pip ignores them
            if sname == name and sversion == want:
                sdist = filename
    return sdist


def fetch_files(name: str, timeout: float, tries: int = 3) -> list[dict]:
    """PEP 691 file list of project `name` from PyPI; raises OSError after `tries` failed attempts."""
    req = urllib.request.Request(INDEX + canonicalize_name(name) + "/", headers={"Accept": ACCEPT})
    last = None
    for attempt in range(tries):
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:
                return json.load(resp)["files"]
        except urllib.error.HTTPError as err:
            if err.code == 404:
                raise OSError(f"{name}: no such project on PyPI (HTTP 404)") from err
            last = err
        except (urllib.error.URLError, TimeoutError, OSError, ValueError) as err:
            last = err
        if attempt + 1 < tries:
            time.sleep(2 * (attempt + 1))
    raise OSError(f"{INDEX}{name}/: {last}")


def resolve_table(pins: dict[str, str], files_of, minors=MINORS, glibc_minor: int = 28):
    """{minor: {name: wheel filename or None}} for every pin and CPython 3.`minor`."""
    files = {name: files_of(name) for name in pins}
    return {m: {n: installable(files[n], n, v, m, glibc_minor) for n, v in pins.items()}
            for m in minors}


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pyproject", type=Path, default=ROOT / "pyproject.toml")
    ap.add_argument("--glibc", default="2.28", help="glibc version assumed (manylinux tags)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per HTTP request")
    args = ap.parse_args(argv)
    glibc_minor = int(args.glibc.split(".")[1])
    pins, requires_python = read_pins(args.pyproject)
    try:
        table = resolve_table(pins, lambda n: fetch_files(n, args.timeout),
                              glibc_minor=glibc_minor)
    except OSError as err:
        print(f"check_pins: FAILED: cannot read the file lists from {INDEX} ({err}). "
              "This check needs network access to pypi.org.", file=sys.stderr)
        return 2
    ok, adm = verdict(table, requires_python)
    print(f"Pinned files on PyPI for CPython on linux x86_64 (manylinux, glibc {args.glibc}): "
          "yes = a wheel, sdist = pure-Python sdist (PURE_SDIST), NO = neither")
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
