"""Published data: the per-seed tables behind the committed figures, and the figures' checksums.

Two links, each checked (README "Published data"):

* **data -> figures.** Every per-seed table a figure is computed from (training runs, deep grid
  runs, theory traces) is committed under ``data/`` in a compact form: the table's CSV text,
  with the run's spec (the ``config`` column, the same on every row) written once in a header
  line, xz-compressed. :func:`unpack` restores the exact ``.csv.gz`` bytes that
  :func:`obe.results.write_table` wrote, so the DAG rebuilt from ``data/`` gives the committed
  figures byte for byte (``snakemake --cores 2 <figure> --config source=published``).
* **figures -> checksums.** ``figures/SHA256SUMS`` (``sha256sum -c`` format) records every
  committed figure and table; :func:`check_against` tells, file by file, whether a rerun
  regenerated the same bytes.
"""
from __future__ import annotations

import gzip
import hashlib
import json
import lzma
import os
import time
from pathlib import Path

from obe.results import atomic_write_bytes, atomic_write_text, canonical_json

#: First line of a packed table whose rows all ended in the same ``config`` field.
HEADER = "# obe-published v1 config-field="
#: Same, for a table without a constant ``config`` column (stored as it is).
HEADER_PLAIN = "# obe-published v1 plain"
PACKED_SUFFIX = ".csv.xz"
#: A part's record of the machine each of its files was made on (``python -m obe publish-part``,
#: :func:`machines_record`): provenance, not a table, so
#: :func:`restore_tree` skips it.
MACHINES_FILE = "machines.json"


class PublishedError(ValueError):
    """Published data or a checksum file that cannot be used; the message names the file."""


def _relative(path, root, what: str) -> Path:
    """``path`` relative to ``root``, or a :class:`PublishedError` naming both."""
    try:
        return Path(path).relative_to(root)
    except ValueError:
        raise PublishedError(f"{path}: not under the {what} {root}; give paths under it") \
            from None


def packed_path(run_path: str | Path, results_root: str | Path, data_root: str | Path) -> Path:
    """``results/<rel>.csv.gz`` -> ``data/<rel>.csv.xz``; any other file (a job's benchmark
    ``.tsv``) keeps its name and is stored as it is."""
    rel = _relative(run_path, results_root, "results root")
    if not rel.name.endswith(".csv.gz"):
        return Path(data_root) / rel
    return Path(data_root) / rel.parent / (rel.name[: -len(".csv.gz")] + PACKED_SUFFIX)


def pack(csv_gz: bytes, name: str = "table") -> bytes:
    """The compact form of a ``.csv.gz`` table (see the module docstring)."""
    text = gzip.decompress(csv_gz).decode()
    lines = text.split("\n")
    if lines[-1] != "":
        raise PublishedError(f"{name}: the table does not end in a newline")
    header, rows = lines[0], lines[1:-1]
    field = None
    if header.split(",")[-1] == "config" and rows:
        # the config field is the row's tail after the last value: find it on the first row and
        # require it verbatim on every row
        first = rows[0]
        cut = first.find(',"{') if '"{' in first else first.rfind(",")
        field = first[cut:]
        if not all(r.endswith(field) for r in rows):
            field = None
    if field is None:
        body = HEADER_PLAIN + "\n" + text
    else:
        body = HEADER + field + "\n" + header + "\n" + "".join(
            r[: -len(field)] + "\n" for r in rows)
    return lzma.compress(body.encode(), preset=9 | lzma.PRESET_EXTREME)


def unpack(packed: bytes, name: str = "table") -> bytes:
    """The exact ``.csv.gz`` bytes :func:`obe.results.write_table` wrote for the table."""
    try:
        body = lzma.decompress(packed).decode()
    except lzma.LZMAError as exc:
        raise PublishedError(f"{name}: not a published table ({exc}); restore it with "
                             "`git checkout -- data/`") from None
    first, _, rest = body.partition("\n")
    if first == HEADER_PLAIN:
        text = rest
    elif first.startswith(HEADER):
        field = first[len(HEADER):]
        header, _, rows = rest.partition("\n")
        text = header + "\n" + "".join(r + field + "\n" for r in rows.split("\n")[:-1])
    else:
        raise PublishedError(f"{name}: unknown header {first[:40]!r}")
    return gzip.compress(text.encode(), compresslevel=6, mtime=0)


def publish(run_paths, results_root, data_root) -> list[Path]:
    """Pack every run table into ``data_root``, mirroring its path under ``results_root``."""
    written = []
    for p in run_paths:
        out = packed_path(p, results_root, data_root)
        raw = Path(p).read_bytes()
        packed = pack(raw, str(p)) if str(p).endswith(".csv.gz") else raw
        if packed is not raw and unpack(packed, str(p)) != raw:  # must come back exactly
            raise PublishedError(f"{p}: the packed form does not restore the same bytes")
        atomic_write_bytes(out, packed)
        written.append(out)
    return written


def restore(packed_file, out) -> None:
    """Unpack one published table to the run-table path the DAG expects."""
    packed_file = Path(packed_file)
    if not packed_file.exists():
        raise PublishedError(f"{packed_file}: missing published table; restore it with "
                             "`git checkout -- data/`, or train with --config source=train")
    atomic_write_bytes(out, _read_published(packed_file))


def _read_published(packed_file: Path) -> bytes:
    """The run-table bytes of a published file (a packed table unpacked, any other file as is)."""
    data = packed_file.read_bytes()
    return unpack(data, str(packed_file)) if packed_file.name.endswith(PACKED_SUFFIX) else data


def results_path(packed_file: str | Path, data_root: str | Path,
                 results_root: str | Path) -> Path:
    """Inverse of :func:`packed_path`: ``data/<rel>.csv.xz`` -> ``results/<rel>.csv.gz``."""
    rel = _relative(packed_file, data_root, "data root")
    if rel.name.endswith(PACKED_SUFFIX):
        rel = rel.parent / (rel.name[: -len(PACKED_SUFFIX)] + ".csv.gz")
    return Path(results_root) / rel


#: The folder of ``data/`` that holds the parts of runs made by parts (``partial/<name>/``).
PARTS_DIR = "partial"


def restore_tree(data_root, results_root, replace=False,
                 replaced=None) -> tuple[list[Path], list[Path]]:
    """Restore every table published under ``data_root`` (a run made by parts, e.g.
    ``data/partial/<name>``) to its place under ``results_root``, so that Snakemake resumes
    from it. A table already there with the same bytes is kept; one with other bytes is an
    error naming both files (nothing is overwritten), unless ``replace``: then the published
    one overwrites it (an overlay's part restored over ``data/``'s tree, whose tables of the
    overlay's changed jobs it supersedes) and its path is appended to the list ``replaced``.
    Markdown files (the part's ``README.md`` and ``STATUS.md``) and its
    :data:`MACHINES_FILE` are skipped, and so is a ``partial/`` folder directly under
    ``data_root`` (the parts under ``data/partial/<name>/`` are restored on their own, onto
    ``results_root`` itself). Returns (restored, kept); replaced files count as restored."""
    data_root = Path(data_root)
    if not data_root.is_dir():
        raise PublishedError(f"{data_root}: no such published data directory")
    restored, kept = [], []
    for packed_file in sorted(p for p in data_root.rglob("*") if p.is_file()):
        if packed_file.suffix == ".md" or packed_file.name == MACHINES_FILE or \
                packed_file.relative_to(data_root).parts[0] == PARTS_DIR:
            continue
        out = results_path(packed_file, data_root, results_root)
        data = _read_published(packed_file)
        if out.exists():
            if out.read_bytes() == data:
                kept.append(out)
                continue
            if not replace:
                raise PublishedError(f"{out} exists and differs from {packed_file}; move it "
                                     "away or delete it to restore the published table, or "
                                     "pass --replace if this part supersedes it")
            if replaced is not None:
                replaced.append(out)
        atomic_write_bytes(out, data)
        restored.append(out)
    # one modification time for every restored file: Snakemake reruns a job whose oldest
    # output (its benchmark file counts) is older than an input, and restore order is no
    # dependency order (benchmarks/ sorts before grid/ before runs/)
    now = time.time()
    for out in restored:
        os.utime(out, (now, now))
    return restored, kept


def cpu_model() -> str:
    """This machine's CPU, as ``/proc/cpuinfo`` names it (else ``platform.processor()``)."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def machine() -> dict:
    """What of this machine a deep table's bits and CPU seconds depend on: the CPU (its
    ``/proc/cpuinfo`` name and LLVM's, :func:`obe.numba_target.host_cpu`) and numba's target
    (``obe.numba_target``; "host": numba compiles for this CPU)."""
    from obe.numba_target import host_cpu

    return {"cpu": cpu_model(), "host_cpu": host_cpu(),
            "numba_target": os.environ.get("NUMBA_CPU_NAME") or "host"}


def cpu_label(m: dict) -> str:
    """A machine record's CPU as people read it: its ``/proc/cpuinfo`` name, with LLVM's in
    brackets where the record has it (e.g. ``AMD EPYC (znver1)``)."""
    return m["cpu"] + (f" ({m['host_cpu']})" if m.get("host_cpu") else "")


def read_machines(path) -> dict:
    """A machines record (``{file: machine}``, :data:`MACHINES_FILE`), ``{}`` if there is none."""
    path = Path(path)
    return json.loads(path.read_text()) if path.exists() else {}


def machines_record(previous: dict, files: list[str], changed: set[str], here: dict) -> dict:
    """``{file: machine}`` after a publish: ``here`` for the ``changed`` files (new, or other
    bytes than before: made on this machine, since data are published where they were
    trained), the ``previous`` record for the others (``None``: not recorded), and nothing for
    files no longer published. Their CPU seconds and, on a CPU without the pinned numba target,
    their bits depend on the machine (README *Published data*)."""
    return {f: (dict(here) if f in changed else previous.get(f)) for f in sorted(files)}


def publish_recorded(run_paths, results_root, data_root, *,
                     from_parts: bool) -> tuple[list[Path], dict]:
    """:func:`publish`, then ``data_root``'s :data:`MACHINES_FILE` rewritten by
    :func:`machines_record` for the files just written (``this machine`` for those whose bytes
    changed). ``from_parts`` (``python -m obe publish``, the fold of a run made by parts): a
    changed file that a part under ``data_root/partial/*/`` holds with the same bytes keeps
    that part's record instead (it was trained there). Returns (written, record), the record
    keyed by path relative to ``data_root``."""
    data_root = Path(data_root)
    targets = [packed_path(p, results_root, data_root) for p in run_paths]
    before = {t: t.read_bytes() if t.exists() else None for t in targets}
    written = publish(run_paths, results_root, data_root)
    names = {t: t.relative_to(data_root).as_posix() for t in targets}
    changed = {names[t] for t in targets if before[t] != t.read_bytes()}
    record = machines_record(read_machines(data_root / MACHINES_FILE), list(names.values()),
                             changed, machine())
    if from_parts:
        parts = [(m.parent, read_machines(m))
                 for m in sorted((data_root / "partial").glob(f"*/{MACHINES_FILE}"))]
        for f in sorted(changed):
            data = (data_root / f).read_bytes()
            for part_root, machines in parts:
                copy = part_root / f
                if machines.get(f) and copy.is_file() and copy.read_bytes() == data:
                    record[f] = dict(machines[f])
                    break
    atomic_write_text(data_root / MACHINES_FILE, canonical_json(record) + "\n")
    return written, record


def run_info(source: str) -> dict:
    """Provenance of a results tree: where its tables came from, Python, the pinned packages,
    the CPU and numba's target (the deep bits depend on the target: ``obe.numba_target``), the
    git commit."""
    import platform
    import subprocess
    from importlib import metadata

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    names = ("numpy", "torch", "numba", "scipy", "pandas", "matplotlib", "rliable", "snakemake")
    return {"source": source, "python": platform.python_version(),
            "platform": platform.platform(), **machine(),
            "git_commit": commit, "packages": {n: metadata.version(n) for n in names}}


# --------------------------------------------------------------------------- checksums
def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _name(path, sums_file) -> str:
    """A file's name in a checksum file: relative to the checksum file's folder, so that
    ``cd figures && sha256sum -c SHA256SUMS`` works and any output root can be checked."""
    import os

    return os.path.relpath(path, Path(sums_file).parent)


def write_sums(paths, out) -> None:
    """``sha256sum``-format checksum file of ``paths`` (names relative to its folder, sorted)."""
    lines = sorted(f"{sha256(p)}  {_name(p, out)}" for p in paths)
    atomic_write_text(out, "\n".join(sorted(lines, key=lambda ln: ln[66:])) + "\n")


def read_sums(path) -> dict[str, str]:
    path = Path(path)
    if not path.exists():
        raise PublishedError(f"{path}: missing checksum file; restore it with "
                             f"`git checkout -- {path}`")
    sums = {}
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise PublishedError(f"{path}: not a `sha256sum` checksum file (not UTF-8 text)") \
            from None
    for i, line in enumerate(text.splitlines(), 1):
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64:
            raise PublishedError(f"{path}:{i}: not a `sha256sum` line: {line[:60]!r}")
        sums[name] = digest
    return sums


def check_against(paths, sums_file) -> tuple[list[str], list[str], list[str]]:
    """(identical, different, not recorded) among ``paths`` against ``sums_file``; a missing
    ``sums_file`` (nothing published yet, e.g. a smoke run) records nothing."""
    sums = read_sums(sums_file) if Path(sums_file).exists() else {}
    same, diff, new = [], [], []
    for p in sorted(map(str, paths)):
        name = _name(p, sums_file)
        if name not in sums:
            new.append(name)
        elif sha256(p) == sums[name]:
            same.append(name)
        else:
            diff.append(name)
    return same, diff, new


def check_markdown(same, diff, new, sums_file) -> str:
    total = len(same) + len(diff) + len(new)
    lines = [f"**{len(same)} of {total} regenerated figures and tables are byte-identical to the "
             f"committed ones** (`{sums_file}`)."]
    if diff:
        lines.append("Different: " + ", ".join(f"`{p}`" for p in diff) + ".")
    if not Path(sums_file).exists():
        lines.append(f"`{sums_file}` does not exist: nothing was published for this "
                     "configuration yet (`snakemake --cores 2 publish` records it).")
    elif new:
        lines.append("Not in the committed checksums: " + ", ".join(f"`{p}`" for p in new) + ".")
    return "\n\n".join(lines) + "\n"
