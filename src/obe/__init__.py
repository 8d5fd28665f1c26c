"""obe: reproduction of "Exploration Driven by an Optimistic Bellman Equation" (IJCNN 2019)."""
from .environments import register as _register

__version__ = "0.1.0"
_register()
