"""Numerical guards: :func:`check_finite_block` (tabular state), :func:`check_finite_tensors`
(deep weights, eta) and :func:`check_finite_agent` stop a job at the first evaluation period
with a NaN or inf, naming the seed, the step and the values, so that a non-finite number never
reaches a table."""
from __future__ import annotations

import numpy as np

from obe.errors import NumericalError, _list


# =============================================================================== numerical guards
def _non_finite_report(named: dict, step: int, seeds, limit: int = 3) -> str | None:
    """None if every array of ``named`` ({name: array with a leading seed axis}) is finite,
    else one line naming the first seed (in block order) with a NaN/inf, the step and up to
    ``limit`` of its values."""
    seeds = list(seeds)
    bad = {}  # name -> (array, indices of its non-finite entries)
    for name, arr in named.items():
        a = np.asarray(arr, dtype=float)
        if a.ndim == 0 or a.shape[0] != len(seeds):
            raise ValueError(f"{name}: expected a leading axis of {len(seeds)} seeds, got "
                             f"shape {a.shape}")
        idx = np.argwhere(~np.isfinite(a))
        if len(idx):
            bad[name] = (a, idx)
    if not bad:
        return None
    positions = sorted({int(k[0]) for _, idx in bad.values() for k in idx})
    first = positions[0]
    shown = []
    for name, (a, idx) in bad.items():
        for k in idx[idx[:, 0] == first]:
            if len(shown) < limit:
                where = ", ".join(str(int(i)) for i in k[1:])
                shown.append(f"{name}[{where}] = {a[tuple(k)]}")
    total = sum(len(idx) for _, idx in bad.values())
    others = [seeds[i] for i in positions[1:]]
    more = f"; also seeds {_list(others)}" if others else ""
    return (f"non-finite values at step {step}, seed {seeds[first]}: {'; '.join(shown)} "
            f"({total} non-finite entries in all{more}); the job stops and writes no table: "
            f"check the run's hyper-parameters")


def check_finite_block(state, step: int, seeds) -> None:
    """Tabular guard: raise :class:`NumericalError` if a table of ``state``
    (:class:`obe.algorithms.tabular.BlockState`: Q or Q~ per member, Q_E, the running
    episode return) holds a NaN or inf after ``step`` steps; names seed, step and values."""
    named = {"q": state.q, "q_e": state.q_e, "episode_return": state.ep_return}
    msg = _non_finite_report(named, step, seeds)
    if msg:
        raise NumericalError(msg)


def check_finite_tensors(named: dict, step: int, seeds) -> None:
    """Deep guard: raise :class:`NumericalError` if a tensor of ``named`` ({name: tensor with
    a leading seed axis}, e.g. the population's weights and ODQN's eta) holds a NaN or inf."""
    import torch

    arrays = {}
    for name, t in named.items():
        if isinstance(t, torch.Tensor):
            if bool(torch.isfinite(t).all()):
                continue
            t = t.detach().to("cpu", torch.float64).numpy()
        arrays[name] = t
    msg = _non_finite_report(arrays, step, seeds)
    if msg:
        raise NumericalError(msg)


# =============================================================================== guards
def check_finite_agent(agent, step: int, seeds, eval_return=None) -> None:
    """Stop the job (:class:`obe.errors.NumericalError` naming the seed, the step and the
    values) if the population's online or target weights, ODQN's eta or the evaluation
    returns just computed hold a NaN or inf, so that none reaches a table."""
    named = {f"weights {k}": v for k, v in agent.params.items()}
    named.update({f"target weights {k}": v for k, v in agent.target.items()})
    if getattr(agent, "eta", None) is not None:
        named["eta"] = agent.eta
    if eval_return is not None:
        named["eval_return"] = np.asarray(eval_return, np.float64)
    check_finite_tensors(named, step, seeds)
