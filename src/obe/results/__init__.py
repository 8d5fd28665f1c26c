"""Stage: results. The tidy run table every training job writes (:mod:`obe.results.table`, whose
names this package re-exports: ``obe.results.canonical_json``, ``obe.results.write_table``, ...),
the contract a reader checks it against (:mod:`obe.results.contract`) and the published per-seed
data (:mod:`obe.results.published`). Never imports a learner."""
from obe.results.table import (COLUMNS, EVAL_RETURN, MAX_REACHED, METRICS, STEPS_TO_MAX,
                               TRAIN_RETURN, atomic_write_bytes, atomic_write_text,
                               canonical_json, make_table, write_table)

__all__ = ["COLUMNS", "EVAL_RETURN", "MAX_REACHED", "METRICS", "STEPS_TO_MAX", "TRAIN_RETURN",
           "atomic_write_bytes", "atomic_write_text", "canonical_json", "make_table",
           "write_table"]
