"""The results stage's file helpers that need neither pandas nor numpy (issue 37: what a
``python -m obe restore`` job imports): deterministic JSON of a run spec and atomic writes.
:mod:`obe.results.table` and :mod:`obe.results` re-export them."""
from __future__ import annotations

import json
import numbers
import os
import tempfile
from pathlib import Path

from obe.errors import InputError


def canonical_json(obj) -> str:
    """Deterministic JSON (sorted keys, no whitespace) of plain config data."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_to_plain)


def _to_plain(o):
    numpy_scalar = type(o).__module__ == "numpy"  # np.int64, np.float32, ... (numpy not imported)
    if numpy_scalar and isinstance(o, numbers.Integral):
        return int(o)
    if numpy_scalar and isinstance(o, numbers.Real):
        return float(o)
    if isinstance(o, (tuple, set)):
        return list(o)
    raise TypeError(f"not JSON-serialisable in a config: {o!r}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _writable_dir(path: str) -> str | None:
    """None if ``path`` is (or can be created as) a writable folder, else the reason."""
    p = Path(path).absolute()
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is a file, not a folder"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable"
    return None


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temp file in the same folder and a rename, so a killed
    job never leaves a file that looks complete (a SIGKILL can leave the hidden temp file
    ``.<name>.*.tmp``, never ``path``). The file gets the usual permissions (``0666 & ~umask``),
    not the temp file's 0600, so others on a shared file system can read the results.
    A folder that cannot be written is an :class:`obe.errors.InputError` naming it."""
    path = Path(path)
    if path.is_dir():  # else the rename fails after the work, naming the temp file
        raise InputError(f"{path}: is a folder; give a file path for this output") from None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as err:
        reason = _writable_dir(str(path.parent)) or err.strerror or str(err)
        raise InputError(f"{path}: cannot be written ({reason}); choose a writable output "
                         "folder") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode())
