"""Moved to :mod:`obe.algorithms.deep.kernels`; this alias keeps the old import path working."""
from .deep.kernels import *  # noqa: F401,F403
from .deep.kernels import __all__  # noqa: F401
