"""obe: reproduction of "Exploration Driven by an Optimistic Bellman Equation" (IJCNN 2019)."""
from importlib.metadata import PackageNotFoundError as _NotInstalled
from importlib.metadata import version as _version

from .numba_target import pin as _pin_numba_target

_pin_numba_target()  # before anything loads numba: the deep bits then do not depend on the CPU

try:
    __version__ = _version("obe-artifact")  # one source: pyproject.toml
except _NotInstalled:  # a source tree on PYTHONPATH that was never installed
    __version__ = "unknown"
# `import obe` imports neither gymnasium nor pandas (issue 37: a `python -m obe restore` job of the
# published rebuild starts in ~0.1 s, not ~0.8 s): the gymnasium ids obe/Chain-v0 and obe/Taxi-v0
# are registered by `import obe.environments` (which every learner and `gym.make` user imports).
