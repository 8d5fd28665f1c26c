"""One training job: one (environment, algorithm) over a block of seeds -> tidy table.

The job is fully described by a *run spec* (plain JSON data, built from the
validated config by :func:`obe.workflow.specs.tabular_spec`): the model parameters,
the hyper-parameters, the seeds and the step budget. Nothing else influences
the result, so the same spec gives a bit-identical table.
"""
from __future__ import annotations

import sys

import numpy as np

from obe.catalog import whole_periods
from obe import results
from obe.training.guards import check_finite_block
from obe.algorithms.tabular import TabularHyper, evaluate_block, init_block, run_chunk
from obe.environments.tabular import make_model

SPEC_KEYS = {"kind", "env", "model", "algo", "hyper", "seeds", "steps", "eval_every"}


def _check_keys(d: dict, allowed: set, where: str) -> None:
    unknown = set(d) - allowed
    missing = allowed - set(d)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    if missing:
        raise ValueError(f"{where}: missing key(s) {sorted(missing)}")


def train_tabular(spec: dict, progress: bool = False):
    """Run a tabular spec and return its tidy table (see :mod:`obe.results`)."""
    _check_keys(spec, SPEC_KEYS, "tabular run spec")
    steps, every = int(spec["steps"]), int(spec["eval_every"])
    if not whole_periods(steps, every):
        raise ValueError(f"steps ({steps}) must be a positive multiple of eval_every ({every})")
    seeds = list(spec["seeds"])
    if not seeds:
        raise ValueError("tabular run spec: empty seed list")
    model = make_model(spec["env"], **spec["model"])
    hyper = TabularHyper.from_relevant(spec["algo"], **spec["hyper"])
    state, rngs = init_block(hyper, model, seeds)
    B = len(seeds)

    n_evals = steps // every + 1
    eval_ret = np.empty((n_evals, B))
    train_ret = np.full((n_evals, B), np.nan)
    eval_ret[0] = evaluate_block(state, model, hyper.eval_policy)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, unit="step", desc=f"{spec['env']}/{spec['algo']} x{B} seeds",
                   file=sys.stderr, mininterval=2.0)
    for i in range(1, n_evals):
        ret_sum, ret_count = np.zeros(B), np.zeros(B, np.int64)
        run_chunk(hyper, model, state, rngs, every, ret_sum, ret_count)
        check_finite_block(state, state.step, seeds)  # NaN/inf stops the job, never written
        with np.errstate(invalid="ignore", divide="ignore"):
            train_ret[i] = np.where(ret_count > 0, ret_sum / np.maximum(ret_count, 1), np.nan)
        eval_ret[i] = evaluate_block(state, model, hyper.eval_policy)
        if bar is not None:
            bar.update(every)
    if bar is not None:
        bar.close()

    eval_steps = np.arange(n_evals) * every
    reached = state.first_max > 0
    steps_to_max = np.where(reached, state.first_max, steps)
    seed_arr = np.asarray(seeds)
    rows = {
        "seed": np.concatenate([np.repeat(seed_arr, n_evals), np.repeat(seed_arr, n_evals - 1),
                                seed_arr, seed_arr]),
        "step": np.concatenate([np.tile(eval_steps, B), np.tile(eval_steps[1:], B),
                                np.full(B, steps), np.full(B, steps)]),
        "metric": np.concatenate([np.full(B * n_evals, results.EVAL_RETURN, object),
                                  np.full(B * (n_evals - 1), results.TRAIN_RETURN, object),
                                  np.full(B, results.STEPS_TO_MAX, object),
                                  np.full(B, results.MAX_REACHED, object)]),
        "value": np.concatenate([eval_ret.T.ravel(), train_ret[1:].T.ravel(),
                                 steps_to_max.astype(float), reached.astype(float)]),
    }
    return results.make_table(spec["env"], spec["algo"], spec, rows)
