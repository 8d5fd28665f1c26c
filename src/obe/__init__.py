"""obe: reproduction of "Exploration Driven by an Optimistic Bellman Equation" (IJCNN 2019)."""
from importlib.metadata import PackageNotFoundError as _NotInstalled
from importlib.metadata import version as _version

from .numba_target import pin as _pin_numba_target

_pin_numba_target()  # before anything loads numba: the deep bits then do not depend on the CPU

from .environments import register as _register  # noqa: E402

try:
    __version__ = _version("obe-artifact")  # one source: pyproject.toml
except _NotInstalled:  # a source tree on PYTHONPATH that was never installed
    __version__ = "unknown"
_register()
