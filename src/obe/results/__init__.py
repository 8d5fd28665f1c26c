"""Stage: results. The tidy run table every training job writes (:mod:`obe.results.table`, whose
names this package re-exports: ``obe.results.canonical_json``, ``obe.results.write_table``, ...),
the contract a reader checks it against (:mod:`obe.results.contract`) and the published per-seed
data (:mod:`obe.results.published`). Never imports a learner."""
__all__ = ["COLUMNS", "EVAL_RETURN", "MAX_REACHED", "METRICS", "STEPS_TO_MAX", "TRAIN_RETURN",
           "atomic_write_bytes", "atomic_write_text", "canonical_json", "make_table",
           "write_table"]

#: The names of :mod:`obe.results.files` (no pandas, no numpy: what a restore job needs) and of
#: :mod:`obe.results.table`, re-exported on first access (PEP 562), so that importing
#: ``obe.results.published`` does not import pandas.
_FILES = {"atomic_write_bytes", "atomic_write_text", "canonical_json"}


def __getattr__(name):
    if name in __all__:
        import importlib

        module = importlib.import_module("obe.results.files" if name in _FILES
                                         else "obe.results.table")
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'obe.results' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
