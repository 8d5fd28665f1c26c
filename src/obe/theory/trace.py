"""eq. 12's data: :func:`oql_trace` runs OQL with per-update instrumentation (the central
moments of the updated cell before and after each update, the recorded transitions, the three
readings of eq. 11 as explicit splits), :func:`trace_spec_run` runs it for one run spec of
:func:`obe.theory.specs.theory_spec`. The tables built from the traces are
:mod:`obe.theory.moments` and :func:`obe.theory.operator.identity_table`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe.algorithms.tabular import (INERT, OPTIONS, U_HEAD, U_START, U_TIE, U_TRANS, TabularHyper,
                                    definition1_target, init_tables, oql_targets, seed_streams)
from obe.environments.tabular import TabularMDP, make_model
from obe.operators import bonus, central_moment, log_mean_exp
from obe.theory.operator import expected_next_values
from obe.theory.specs import READINGS


def _moments(x: np.ndarray, orders) -> list[float]:
    d = x - x.mean()
    return [float(np.mean(d ** n)) for n in orders]


def _split_alt_target(q_t_next, q_e_next, r, done, gamma, eta, reading):
    """(y~, y_E) of eq. 11 read as typeset, with a' bound to each member's ``argmax Q~_k(s', .)``.

    ``typeset_literal``: ``(1/eta) log mean_k exp(eta gamma max Q~_k + Q_E(s', a'_k))``;
    ``typeset_scaled``: ``(1/eta) log mean_k exp(eta gamma [max Q~_k + Q_E(s', a'_k)])``;
    both minus ``gamma mean_k max Q~_k``.
    """
    if done:
        return float(r), 0.0
    v_tilde = gamma * q_t_next.max(axis=1)                             # (M,)
    q_e_at = q_e_next[q_t_next.argmax(axis=1)]                         # (M,) Q_E(s', a'_k)
    if reading == "typeset_literal":
        x = v_tilde + q_e_at / eta                                     # eta x = eta gamma max Q~ + Q_E
    elif reading == "typeset_scaled":
        x = v_tilde + gamma * q_e_at
    else:
        raise ValueError(f"unknown reading {reading!r}")
    return float(r + v_tilde.mean()), float(log_mean_exp(x, eta) - v_tilde.mean())


def oql_trace(model: TabularMDP, hyper: TabularHyper, seed: int, n_steps: int,
              orders=(2, 3, 4), snapshot_every: int | None = None) -> dict[str, pd.DataFrame]:
    """Run OQL like :func:`obe.algorithms.tabular.reference_run` and record every update.

    The trajectory (initial tables, behaviour, transitions) is exactly reference_run's for the
    same seed. Alongside the split tables (Q~, Q_E) it keeps, on the same transitions, a
    Definition-1 table ``Q_i`` and one split per alternative reading of eq. 11
    (:data:`READINGS`).

    Returns three tables:

    * ``updates``: one row per step: ``step, s, a, n`` (visits of (s, a) including this one),
      ``alpha, done, m2_init`` (cell's M_2 at t = 0), ``u_sample`` (eq. 7 with the sampled s',
      on Q = Q~ + Q_E before the update), and for ``qty`` in (``qtilde``, ``q``):
      ``{qty}_m{n}_before``, ``{qty}_m{n}_after`` and ``{qty}_scale`` (max |member| before or
      after); ``id_{reading}``: max_i |Q_i - (Q~_i + Q_E)| on the updated cell after the update.
    * ``cells``: snapshots every ``snapshot_every`` steps and at the end, one row per (s, a):
      ``n, m2, m2_init, q_e, u_model`` (eq. 7 with the model's expected V', Problem 1).
    * ``identity``: per snapshot and reading, the max abs error over all cells.
    """
    if hyper.algo != "oql":
        raise ValueError(f"oql_trace needs algo 'oql', got {hyper.algo!r}")
    orders = tuple(sorted({int(n) for n in orders} | {2}))          # M_2 is always needed (floors)
    gamma, eta = model.gamma, hyper.eta
    init_rng, rng = seed_streams(seed)
    q, q_e = init_tables(hyper, model, init_rng)                       # (M, S, A), (S, A)
    M, S, A = q.shape
    q_def = q.copy()                                                   # Definition 1 (Q_E = 0 at t=0)
    alts = {rd: (q.copy(), q_e.copy()) for rd in READINGS[1:]}
    m2_init = central_moment(q, 2, axis=0)                             # (S, A)
    n_sa = np.zeros((S, A), np.int64)
    start_cum = np.cumsum(model.start)
    start_cum[-1] = 1.0
    cum = model.cum_prob
    need_reset, s, head, t_ep = True, 0, 0, 0
    snap = snapshot_every or n_steps

    def argmax_tie(row, u):
        ties = np.flatnonzero(row == row.max())
        return int(ties[min(int(u * len(ties)), len(ties) - 1)])

    rec = {k: [] for k in ("step", "s", "a", "n", "alpha", "done", "m2_init", "u_sample")}
    for qty in ("qtilde", "q"):
        for n in orders:
            rec[f"{qty}_m{n}_before"], rec[f"{qty}_m{n}_after"] = [], []
        rec[f"{qty}_scale"] = []
    for rd in READINGS:
        rec[f"id_{rd}"] = []
    cells, ident = [], []

    def snapshot(step):
        q_full = q + q_e[None]
        u_model = bonus(gamma * expected_next_values(q_full, model), eta, axis=0)   # eq. 7
        ss, aa = np.meshgrid(np.arange(S), np.arange(A), indexing="ij")
        cells.append(pd.DataFrame({
            "step": step, "s": ss.ravel(), "a": aa.ravel(), "n": n_sa.ravel(),
            "m2": central_moment(q, 2, axis=0).ravel(), "m2_init": m2_init.ravel(),
            "q_e": q_e.ravel(), "u_model": u_model.ravel()}))
        for rd in READINGS:
            qt, qe = (q, q_e) if rd == "max_inside" else alts[rd]
            ident.append({"step": step, "reading": rd,
                          "max_abs_error": float(np.abs(q_def - (qt + qe[None])).max())})

    snapshot(0)
    for t in range(n_steps):
        u = rng.random(hyper.n_slots)
        if need_reset:
            s = int(min(np.searchsorted(start_cum, u[U_START], side="right"), S - 1))
            head = min(int(u[U_HEAD] * M), M - 1)
            t_ep, need_reset = 0, False
        a = argmax_tie(q[head, s] + q_e[s], u[U_TIE])                  # pi_o of Sec. II-A d)
        k = int(min(np.searchsorted(cum[s, a], u[U_TRANS], side="right"), cum.shape[-1] - 1))
        s2, r = int(model.next_state[s, a, k]), float(model.reward[s, a, k])
        done = bool(model.terminal[s2])
        n_sa[s, a] += 1
        alpha = hyper.alpha_init * (n_sa[s, a] + hyper.alpha_offset) ** (-hyper.alpha_exponent)

        before_t = q[:, s, a].copy()
        before_q = before_t + q_e[s, a]
        u_sample = 0.0 if done else float(bonus(gamma * (q[:, s2] + q_e[s2][None]).max(axis=1), eta))
        # the artifact's split (eqs. 9-11) ...
        y_t, y_e = oql_targets(q[:, s2], q_e[s2], r, done, gamma, eta)
        q[:, s, a] += alpha * (y_t - q[:, s, a])
        q_e[s, a] += alpha * (y_e - q_e[s, a])
        # ... Definition 1 on the same transition ...
        y_def = definition1_target(q_def[:, s2], r, done, gamma, eta)
        q_def[:, s, a] += alpha * (y_def - q_def[:, s, a])
        # ... and the typeset readings of eq. 11
        for rd, (qt, qe) in alts.items():
            ya, yb = _split_alt_target(qt[:, s2], qe[s2], r, done, gamma, eta, rd)
            qt[:, s, a] += alpha * (ya - qt[:, s, a])
            qe[s, a] += alpha * (yb - qe[s, a])

        after_t = q[:, s, a]
        after_q = after_t + q_e[s, a]
        rec["step"].append(t + 1)
        rec["s"].append(s)
        rec["a"].append(a)
        rec["n"].append(int(n_sa[s, a]))
        rec["alpha"].append(alpha)
        rec["done"].append(done)
        rec["m2_init"].append(float(m2_init[s, a]))
        rec["u_sample"].append(u_sample)
        for qty, b, af in (("qtilde", before_t, after_t), ("q", before_q, after_q)):
            for n, mb, ma in zip(orders, _moments(b, orders), _moments(af, orders)):
                rec[f"{qty}_m{n}_before"].append(mb)
                rec[f"{qty}_m{n}_after"].append(ma)
            rec[f"{qty}_scale"].append(float(max(np.abs(b).max(), np.abs(af).max())))
        for rd in READINGS:
            qt, qe = (q, q_e) if rd == "max_inside" else alts[rd]
            rec[f"id_{rd}"].append(float(np.abs(q_def[:, s, a] - (qt[:, s, a] + qe[s, a])).max()))

        t_ep += 1
        if done or t_ep >= model.horizon:
            need_reset = True
        s = s2
        if (t + 1) % snap == 0 or t + 1 == n_steps:
            if not cells or cells[-1].step.iloc[0] != t + 1:
                snapshot(t + 1)
    updates = pd.DataFrame(rec)
    return {"updates": updates, "cells": pd.concat(cells, ignore_index=True),
            "identity": pd.DataFrame(ident)}


def trace_spec_run(spec: dict) -> dict[str, pd.DataFrame]:
    """Run an ``oql_trace`` spec: every schedule on the spec's env; tables carry env and schedule."""
    model = make_model(spec["env"], **spec["model"])
    out = {"updates": [], "cells": [], "identity": []}
    for sch in spec["schedules"]:
        baseline = {k: INERT[k] for k in (*OPTIONS, "alpha_offset")}
        h = dict(baseline, **spec["hyper"], alpha_init=sch["alpha_init"],
                 alpha_exponent=sch["alpha_exponent"])
        hyper = TabularHyper.from_relevant("oql", **h)
        res = oql_trace(model, hyper, spec["seed"], spec["steps"], spec["orders"],
                        spec["snapshot_every"])
        for key, df in res.items():
            df.insert(0, "eta", hyper.eta)
            df.insert(0, "alpha_exponent", sch["alpha_exponent"])
            df.insert(0, "alpha_init", sch["alpha_init"])
            df.insert(0, "schedule", sch["name"])
            df.insert(0, "env", spec["env"])
            out[key].append(df)
    return {k: pd.concat(v, ignore_index=True) for k, v in out.items()}
