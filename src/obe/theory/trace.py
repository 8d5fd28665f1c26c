"""eq. 12's data: :func:`oql_trace` runs OQL (the per-seed reference loop
:func:`obe.algorithms.tabular.reference_run`, through its observer) with per-update
instrumentation (the central
moments of the updated cell before and after each update, the recorded transitions, the three
readings of eq. 11 as explicit splits), :func:`trace_spec_run` runs it for one run spec of
:func:`obe.theory.specs.theory_spec`. The tables built from the traces are
:mod:`obe.theory.moments` and :func:`obe.theory.operator.identity_table`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe.algorithms.tabular import (INERT, OPTIONS, TabularHyper, definition1_target, init_tables,
                                    reference_run, seed_streams)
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


class _Recorder:
    """The observer of one traced run: the side tables (Definition 1, the typeset readings),
    updated on reference_run's transitions, and the records of :func:`oql_trace`."""

    def __init__(self, model: TabularMDP, hyper: TabularHyper, q0, q_e0, orders, n_steps: int,
                 snapshot_every: int | None):
        self.model, self.gamma, self.eta = model, model.gamma, hyper.eta
        self.orders, self.n_steps = orders, n_steps
        self.q_def = q0.copy()                              # Definition 1 (Q_E = 0 at t=0)
        self.alts = {rd: (q0.copy(), q_e0.copy()) for rd in READINGS[1:]}
        self.m2_init = central_moment(q0, 2, axis=0)                   # (S, A)
        self.snap = snapshot_every or n_steps
        rec = {k: [] for k in ("step", "s", "a", "n", "alpha", "done", "m2_init", "u_sample")}
        for qty in ("qtilde", "q"):
            for n in orders:
                rec[f"{qty}_m{n}_before"], rec[f"{qty}_m{n}_after"] = [], []
            rec[f"{qty}_scale"] = []
        for rd in READINGS:
            rec[f"id_{rd}"] = []
        self.rec, self.cells, self.ident = rec, [], []

    def split(self, rd, q, q_e):
        return (q, q_e) if rd == "max_inside" else self.alts[rd]

    def snapshot(self, step, q, q_e, n_sa):
        _, S, A = q.shape
        q_full = q + q_e[None]
        u_model = bonus(self.gamma * expected_next_values(q_full, self.model), self.eta,
                        axis=0)                                        # eq. 7
        ss, aa = np.meshgrid(np.arange(S), np.arange(A), indexing="ij")
        self.cells.append(pd.DataFrame({
            "step": step, "s": ss.ravel(), "a": aa.ravel(), "n": n_sa.ravel(),
            "m2": central_moment(q, 2, axis=0).ravel(), "m2_init": self.m2_init.ravel(),
            "q_e": q_e.ravel(), "u_model": u_model.ravel()}))
        for rd in READINGS:
            qt, qe = self.split(rd, q, q_e)
            self.ident.append({"step": step, "reading": rd,
                               "max_abs_error": float(np.abs(self.q_def - (qt + qe[None])).max())})

    def __call__(self, ev):  # one OQL update of reference_run (the artifact's split, eqs. 9-11)
        s, a, r, s2, done, alpha = ev.s, ev.a, ev.r, ev.s2, ev.done, ev.alpha
        gamma, eta, q_def, rec = self.gamma, self.eta, self.q_def, self.rec
        before_t = ev.q_sa_before
        before_q = before_t + ev.q_e_sa_before
        u_sample = 0.0 if done else float(
            bonus(gamma * (ev.q_next_before + ev.q_e_next_before[None]).max(axis=1), eta))
        # Definition 1 on the same transition ...
        y_def = definition1_target(q_def[:, s2], r, done, gamma, eta)
        q_def[:, s, a] += alpha * (y_def - q_def[:, s, a])
        # ... and the typeset readings of eq. 11
        for rd, (qt, qe) in self.alts.items():
            ya, yb = _split_alt_target(qt[:, s2], qe[s2], r, done, gamma, eta, rd)
            qt[:, s, a] += alpha * (ya - qt[:, s, a])
            qe[s, a] += alpha * (yb - qe[s, a])

        after_t = ev.q[:, s, a]
        after_q = after_t + ev.q_e[s, a]
        rec["step"].append(ev.step)
        rec["s"].append(s)
        rec["a"].append(a)
        rec["n"].append(int(ev.n_sa[s, a]))
        rec["alpha"].append(alpha)
        rec["done"].append(done)
        rec["m2_init"].append(float(self.m2_init[s, a]))
        rec["u_sample"].append(u_sample)
        for qty, b, af in (("qtilde", before_t, after_t), ("q", before_q, after_q)):
            for n, mb, ma in zip(self.orders, _moments(b, self.orders), _moments(af, self.orders)):
                rec[f"{qty}_m{n}_before"].append(mb)
                rec[f"{qty}_m{n}_after"].append(ma)
            rec[f"{qty}_scale"].append(float(max(np.abs(b).max(), np.abs(af).max())))
        for rd in READINGS:
            qt, qe = self.split(rd, ev.q, ev.q_e)
            rec[f"id_{rd}"].append(float(np.abs(q_def[:, s, a] - (qt[:, s, a] + qe[s, a])).max()))
        if ev.step % self.snap == 0 or ev.step == self.n_steps:
            if not self.cells or self.cells[-1].step.iloc[0] != ev.step:
                self.snapshot(ev.step, ev.q, ev.q_e, ev.n_sa)

    def tables(self) -> dict[str, pd.DataFrame]:
        return {"updates": pd.DataFrame(self.rec),
                "cells": pd.concat(self.cells, ignore_index=True),
                "identity": pd.DataFrame(self.ident)}


def oql_trace(model: TabularMDP, hyper: TabularHyper, seed: int, n_steps: int,
              orders=(2, 3, 4), snapshot_every: int | None = None) -> dict[str, pd.DataFrame]:
    """Run OQL with :func:`obe.algorithms.tabular.reference_run` and record every update.

    The run is reference_run's own (its ``observer`` hands this function every update), so
    the trajectory and the split tables (Q~, Q_E) are reference_run's for the same seed.
    Alongside them it keeps, on the same transitions, a Definition-1 table ``Q_i`` and one
    split per alternative reading of eq. 11 (:data:`READINGS`). These side tables take the
    visit's rate and start from Q_E = 0, so the trace needs the baseline ``alpha_counter``
    (visit), ``qe_terminal`` (absorbing) and ``qe_init`` (0).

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
    if (hyper.alpha_counter, hyper.qe_terminal, hyper.qe_init) != ("visit", "absorbing", 0.0):
        raise ValueError("oql_trace implements the baseline alpha_counter 'visit', qe_terminal "
                         f"'absorbing' and qe_init 0; got {hyper.alpha_counter!r}, "
                         f"{hyper.qe_terminal!r}, {hyper.qe_init!r}")
    orders = tuple(sorted({int(n) for n in orders} | {2}))          # M_2 is always needed (floors)
    q0, q_e0 = init_tables(hyper, model, seed_streams(seed)[0])        # reference_run's start
    recorder = _Recorder(model, hyper, q0, q_e0, orders, n_steps, snapshot_every)
    recorder.snapshot(0, q0, q_e0, np.zeros(q0.shape[1:], np.int64))
    reference_run(hyper, model, seed, n_steps, observer=recorder)
    return recorder.tables()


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
